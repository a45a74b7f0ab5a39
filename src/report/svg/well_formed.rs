//! An XML well-formedness check of the SVG documents the figures are rendered into (for tests
//! and the figure checks): no I/O, a string in, the first problem out.

/// An XML well-formedness check of an SVG document (for tests): one `<svg>` root in the SVG
/// namespace, every element closed in order, attributes as `name="value"` (each once), no raw
/// `<` in values, `&` only in the five XML entities or a character reference.
pub fn is_well_formed(svg: &str) -> std::result::Result<(), String> {
    let t = svg.trim();
    let t = match t.strip_prefix("<?xml") {
        Some(rest) => rest.split_once("?>").ok_or("an unclosed XML declaration")?.1.trim_start(),
        None => t,
    };
    if !t.starts_with("<svg") || !t.ends_with("</svg>") {
        return Err("not an <svg> document".into());
    }
    let entities_ok = |text: &str| -> std::result::Result<(), String> {
        let mut rest = text;
        while let Some(i) = rest.find('&') {
            rest = &rest[i + 1..];
            let end = rest.find(';').ok_or_else(|| format!("a bare '&' in {text:?}"))?;
            let name = &rest[..end];
            let ok = matches!(name, "amp" | "lt" | "gt" | "quot" | "apos")
                || name.strip_prefix("#x").is_some_and(|h| !h.is_empty() && h.chars().all(|c| c.is_ascii_hexdigit()))
                || name.strip_prefix('#').is_some_and(|d| !d.is_empty() && d.chars().all(|c| c.is_ascii_digit()));
            if !ok {
                return Err(format!("an unknown entity &{name}; in {text:?}"));
            }
        }
        Ok(())
    };
    let mut stack: Vec<&str> = Vec::new();
    let mut roots = 0;
    let mut rest = t;
    while let Some(i) = rest.find('<') {
        let text = &rest[..i];
        if stack.is_empty() && !text.trim().is_empty() {
            return Err(format!("text {text:?} outside the root element"));
        }
        entities_ok(text)?;
        rest = &rest[i + 1..];
        if let Some(c) = rest.strip_prefix("!--") {
            rest = c.split_once("-->").ok_or("an unclosed comment")?.1;
            continue;
        }
        // The tag ends at the first '>' outside quotes.
        let mut quoted = false;
        let end = rest
            .char_indices()
            .find(|&(_, c)| {
                if c == '"' {
                    quoted = !quoted;
                }
                c == '>' && !quoted
            })
            .map(|(k, _)| k)
            .ok_or("an unclosed tag")?;
        let tag = &rest[..end];
        rest = &rest[end + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            match stack.pop() {
                Some(open) if open == name.trim() => {}
                other => return Err(format!("</{name}> closes {other:?}")),
            }
            continue;
        }
        let self_closing = tag.ends_with('/');
        let body = tag.trim_end_matches('/');
        let name_end = body.find(char::is_whitespace).unwrap_or(body.len());
        let name = &body[..name_end];
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | ':' | '.')) {
            return Err(format!("a bad element name in <{tag}>"));
        }
        // Attributes: name="value" pairs, each name once.
        let mut attrs = body[name_end..].trim();
        let mut seen: Vec<&str> = Vec::new();
        while !attrs.is_empty() {
            let (key, after) =
                attrs.split_once('=').ok_or_else(|| format!("an attribute without a value in <{tag}>"))?;
            let key = key.trim();
            let after = after.trim_start().strip_prefix('"').ok_or_else(|| format!("an unquoted value in <{tag}>"))?;
            let (value, next) = after.split_once('"').ok_or_else(|| format!("an unclosed value in <{tag}>"))?;
            if key.is_empty() || key.contains(char::is_whitespace) || seen.contains(&key) {
                return Err(format!("a bad or repeated attribute {key:?} in <{tag}>"));
            }
            if value.contains('<') {
                return Err(format!("a raw '<' in the value of {key} in <{tag}>"));
            }
            entities_ok(value)?;
            seen.push(key);
            attrs = next.trim_start();
        }
        if stack.is_empty() {
            roots += 1;
            if name != "svg" || !seen.contains(&"xmlns") {
                return Err(format!("the root is <{name}>, not <svg xmlns=...>"));
            }
        }
        if !self_closing {
            stack.push(name);
        }
    }
    match (roots, stack.is_empty()) {
        (1, true) => Ok(()),
        (1, false) => Err(format!("unclosed elements {stack:?}")),
        _ => Err(format!("{roots} root elements")),
    }
}
