//! Small helpers that several layers share: the tool version recorded in every output, rounding
//! to significant digits for printing, the 1-based line of a TOML parse error, the UTC
//! time stamp of default folder names, the file-safe form of a name in a figure's file name,
//! the reader of fixed-length TOML arrays and the wording of a range of case ids in messages.

/// The tool name and version recorded in every output: `rideopt <version>`.
pub fn tool_version() -> String {
    format!("rideopt {}", env!("CARGO_PKG_VERSION"))
}

/// Case ids `ids` (half open, as the manifests and part names hold them) in words, both ends
/// included: "cases 100 to 199", "case 100", "no cases". Messages say it this way, so that
/// nobody has to know whether `100..200` holds case 200.
pub fn cases_text(ids: &std::ops::Range<u64>) -> String {
    match ids.end.saturating_sub(ids.start) {
        0 => "no cases".to_string(),
        1 => format!("case {}", ids.start),
        _ => format!("cases {} to {}", ids.start, ids.end - 1),
    }
}

/// `name` for a file name: every character but ASCII letters, digits, `-` and `.` made `_`
/// (track names in figure names, e.g. `psd-250kmh-german-high.svg`).
pub fn file_safe(name: &str) -> String {
    name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '.' { c } else { '_' }).collect()
}

/// Rounds to `digits` significant digits (to print a service speed of 300 km/h, not
/// 299.99999999999994).
pub fn round_sig(x: f64, digits: i32) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let p = 10f64.powi(digits - 1 - x.abs().log10().floor() as i32);
    let r = (x * p).round() / p;
    // Near the ends of the f64 range the scale overflows: the value is then returned as is.
    if r.is_finite() && p.is_finite() && p > 0.0 {
        r
    } else {
        x
    }
}

/// Reads an optional array of exactly `N` numbers (serde's fixed-size arrays would silently
/// ignore extra elements in TOML): `[20e3, 40e3, 80e3]` for a pair is refused with both
/// lengths, at the array's line.
pub fn exact_array<'de, D, const N: usize>(d: D) -> std::result::Result<Option<[f64; N]>, D::Error>
where
    D: serde::Deserializer<'de>,
{
    use serde::Deserialize;
    let v = Vec::<f64>::deserialize(d)?;
    let n = v.len();
    v.try_into().map(Some).map_err(|_| serde::de::Error::custom(format!("{n} values given, exactly {N} expected")))
}

/// The 1-based line in `text` of the byte offset where a TOML error starts (line 1 when the
/// error has no position).
pub fn toml_error_line(text: &str, err: &toml::de::Error) -> usize {
    err.span().map(|s| line_at(text, s.start)).unwrap_or(1)
}

/// The library error for a TOML text that serde refused: its 1-based line and message, the
/// message prefixed with the dotted key whose value is at fault (`bounds.c2z: 3 values given,
/// exactly 2 expected`) when the error points into a value.
pub fn toml_error(text: &str, source_name: &str, err: &toml::de::Error) -> crate::error::Error {
    let line = toml_error_line(text, err);
    let said = plain_words(err.message());
    // A key missing from the top level: the parser points at offset 0 of the document (an empty
    // span), whose first line has nothing to do with it. (In a table it points at the table.)
    if said.starts_with("missing field") && err.span().is_some_and(|s| s == (0..0)) {
        let key = said.trim_start_matches("missing field").trim();
        return crate::error::Error::parse(
            source_name,
            0,
            format!("missing key {key} at the top level (before any [table])"),
        );
    }
    // serde sees a TOML date-time as a map: say what was written.
    let value = err.span().and_then(|s| text.get(s)).map(str::trim).unwrap_or("");
    let said = if said.starts_with("invalid type: map") && value.parse::<toml::value::Datetime>().is_ok() {
        said.replacen("invalid type: map", &format!("invalid type: the date-time {value}"), 1)
    } else {
        said
    };
    let message = match err.span().and_then(|s| toml_key_at(text, s.start)) {
        Some(key) => format!("{key}: {said}"),
        // A key given twice: the parser names the line only, so the key is read from it; a
        // table given twice, its header.
        None if said == "duplicate key" => {
            let here = text.lines().nth(line - 1).unwrap_or("").trim();
            let key = here.split_once('=').map(|(k, _)| k.trim());
            match key {
                Some(k) if !k.is_empty() => format!("duplicate key '{k}': each key once per table"),
                _ if here.starts_with('[') => format!("table {here} given twice: each table once"),
                _ => said,
            }
        }
        None => said,
    };
    crate::error::Error::parse(source_name, line, message)
}

/// serde's type names in a TOML error said as a user reads them (`expected usize` → `expected a
/// whole number ≥ 0`, `floating point `5.0`` → `the number 5.0`).
fn plain_words(message: &str) -> String {
    let mut m = message.to_string();
    for (rust, words) in [
        ("expected usize", "expected a whole number ≥ 0"),
        ("expected u64", "expected a whole number ≥ 0"),
        ("expected u32", "expected a whole number ≥ 0"),
        ("expected i64", "expected a whole number"),
        ("expected f64", "expected a number"),
        ("invalid type: floating point", "invalid type: the number"),
        ("invalid type: integer", "invalid type: the whole number"),
        ("invalid value: integer", "invalid value:"),
    ] {
        m = m.replace(rust, words);
    }
    m
}

/// The dotted key (`vehicle.c2z`, `scenario.wavelength_m`) whose value holds byte `offset` of a
/// TOML text, the innermost one; `None` when the offset is in no value (a key, a comment) or
/// the text is not TOML.
pub fn toml_key_at(text: &str, offset: usize) -> Option<String> {
    use toml::de::{DeTable, DeValue};
    fn walk(table: &DeTable, offset: usize, path: &str) -> Option<String> {
        for (k, v) in table.iter() {
            let here = if path.is_empty() { k.get_ref().to_string() } else { format!("{path}.{}", k.get_ref()) };
            if let DeValue::Table(t) = v.get_ref() {
                if let Some(inner) = walk(t, offset, &here) {
                    return Some(inner);
                }
                continue;
            }
            if v.span().contains(&offset) {
                return Some(here);
            }
        }
        None
    }
    let doc = DeTable::parse(text).ok()?;
    walk(doc.get_ref(), offset, "")
}

/// The 1-based line of byte offset `offset` in `text`.
pub fn line_at(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// `YYYYmmdd-HHMMSS` (UTC) of `secs` seconds after the Unix epoch, by H. Hinnant's
/// civil-from-days algorithm.
pub fn utc_stamp(secs: u64) -> String {
    let days = secs / 86400;
    let rem = secs % 86400;
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = if m <= 2 { y + 1 } else { y };
    format!("{y:04}{m:02}{d:02}-{:02}{:02}{:02}", rem / 3600, (rem % 3600) / 60, rem % 60)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn case_ranges_read_with_both_ends_included() {
        assert_eq!(cases_text(&(100..200)), "cases 100 to 199");
        assert_eq!(cases_text(&(7..8)), "case 7");
        assert_eq!(cases_text(&(5..5)), "no cases");
        assert_eq!(cases_text(&(0..u64::MAX)), format!("cases 0 to {}", u64::MAX - 1));
    }

    #[test]
    fn round_sig_rounds_to_significant_digits() {
        assert_eq!(round_sig(299.99999999999994, 12).to_bits(), 300.0f64.to_bits());
        assert_eq!(round_sig(0.0012345, 2).to_bits(), 0.0012f64.to_bits());
        assert!(round_sig(f64::NAN, 3).is_nan());
        // The scale 10^311 of a tiny value overflows: the value itself, not NaN.
        assert_eq!(round_sig(1e-300, 12).to_bits(), 1e-300f64.to_bits());
        assert_eq!(round_sig(5e-324, 12).to_bits(), 5e-324f64.to_bits());
    }

    #[test]
    fn lines_count_from_one() {
        assert_eq!(line_at("a\nb\nc", 0), 1);
        assert_eq!(line_at("a\nb\nc", 2), 2);
        assert_eq!(line_at("a\nb\nc", 99), 3);
        let text = "x = 1\ny = \n";
        let err = toml::from_str::<toml::Table>(text).unwrap_err();
        assert_eq!(toml_error_line(text, &err), 2);
    }

    #[test]
    fn fixed_length_arrays_refuse_other_lengths_naming_the_key() {
        #[derive(serde::Deserialize, Debug)]
        struct T {
            #[serde(default, deserialize_with = "exact_array")]
            pair: Option<[f64; 2]>,
        }
        #[derive(serde::Deserialize, Debug)]
        struct Doc {
            t: T,
        }
        let ok: Doc = toml::from_str("[t]\npair = [1, 2]\n").unwrap();
        assert_eq!(ok.t.pair.map(|p| p.map(f64::to_bits)), Some([1f64.to_bits(), 2f64.to_bits()]));
        for (text, n) in [("[t]\npair = [1, 2, 3]\n", 3), ("[t]\npair = [1]\n", 1)] {
            let err = toml::from_str::<Doc>(text).unwrap_err();
            let e = toml_error(text, "x.toml", &err).to_string();
            assert_eq!(e, format!("x.toml, line 2: t.pair: {n} values given, exactly 2 expected"));
        }
        assert_eq!(toml_key_at("a = 1\n# c\n", 7), None);
        // serde's type names said in words; a key given twice named from its line.
        #[derive(serde::Deserialize, Debug)]
        #[allow(dead_code)]
        struct P {
            points: u64,
        }
        let said = |text: &str| toml_error(text, "p.toml", &toml::from_str::<P>(text).unwrap_err()).to_string();
        assert_eq!(said("points = -5\n"), "p.toml, line 1: points: invalid value: `-5`, expected a whole number ≥ 0");
        assert_eq!(
            said("points = 5.0\n"),
            "p.toml, line 1: points: invalid type: the number `5.0`, expected a whole number ≥ 0"
        );
        assert_eq!(said("points = 5\npoints = 6\n"), "p.toml, line 2: duplicate key 'points': each key once per table");
    }

    #[test]
    fn utc_stamps_of_known_instants() {
        // Epoch seconds from the proleptic Gregorian calendar (POSIX time, no leap seconds).
        assert_eq!(utc_stamp(0), "19700101-000000");
        assert_eq!(utc_stamp(951_868_799), "20000229-235959");
        assert_eq!(utc_stamp(946_598_400), "19991231-000000");
        assert_eq!(utc_stamp(1_797_367_167), "20261215-203927");
    }

    #[test]
    fn a_key_missing_from_the_top_level_names_no_line() {
        // It was reported at line 1, wherever that line pointed; a key missing from a table
        // keeps the table's line.
        #[derive(serde::Deserialize, Debug)]
        #[allow(dead_code)]
        struct Inner {
            max: f64,
        }
        #[derive(serde::Deserialize, Debug)]
        #[allow(dead_code)]
        struct Doc {
            name: String,
            points: u64,
            vars: Option<Inner>,
        }
        let text = "# a plan\nname = \"x\"\n";
        let e = toml::from_str::<Doc>(text).unwrap_err();
        assert_eq!(
            toml_error(text, "p.toml", &e).to_string(),
            "p.toml: missing key `points` at the top level (before any [table])"
        );
        let text = "name = \"x\"\npoints = 3\n[vars]\nmin = 1\n";
        let e = toml::from_str::<Doc>(text).unwrap_err();
        assert_eq!(toml_error(text, "p.toml", &e).to_string(), "p.toml, line 3: missing field `max`");
    }
}
