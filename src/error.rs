//! The library's error type: bad input only. Outcomes (non-convergence, infeasible designs)
//! are statuses in the results, never errors (STYLE.md habit 6).

use thiserror::Error;

/// Everything the library can refuse. Every variant names what was wrong, the value and what
/// is allowed, so the binary can print one clear line.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum Error {
    /// A physical or numerical parameter outside its allowed range.
    #[error("{name} = {value} is not allowed: {allowed}")]
    InvalidParameter {
        /// Parameter name as the user wrote it (config key or flag).
        name: String,
        /// The offending value, formatted.
        value: String,
        /// What is allowed, in words (e.g. "a finite number > 0").
        allowed: String,
    },
    /// A name (train, track, objective, variable …) that is not known.
    #[error("unknown {kind} '{name}'; known: {known}")]
    UnknownName {
        /// What kind of thing was named ("train", "track", …).
        kind: String,
        /// The name given.
        name: String,
        /// The accepted names, comma separated.
        known: String,
    },
    /// An input (CSV, TOML, a Parquet part) that cannot be read, with its source and line
    /// ("file, line N: …", or "file: …" where no line applies).
    #[error("{source_name}{}: {message}", at_line(*.line))]
    Parse {
        /// File name or other description of the source.
        source_name: String,
        /// 1-based line number (0 when not applicable).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A request that is well-formed but cannot be carried out on this scenario.
    #[error("{0}")]
    Unsupported(String),
}

/// ", line N" for a 1-based line, nothing for 0 (no line applies, e.g. a binary file).
fn at_line(line: usize) -> String {
    if line == 0 {
        String::new()
    } else {
        format!(", line {line}")
    }
}

/// Result alias for the library.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// Shorthand for [`Error::InvalidParameter`].
    pub fn invalid(name: impl Into<String>, value: impl std::fmt::Display, allowed: impl Into<String>) -> Self {
        Error::InvalidParameter { name: name.into(), value: value.to_string(), allowed: allowed.into() }
    }
    /// Shorthand for [`Error::Parse`].
    pub fn parse(source_name: impl Into<String>, line: usize, message: impl Into<String>) -> Self {
        Error::Parse { source_name: source_name.into(), line, message: message.into() }
    }
}

/// Checks that `value` is finite and strictly positive.
pub fn require_positive(name: &str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(Error::invalid(name, value, "a finite number > 0"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_parse_error_names_its_line_only_when_there_is_one() {
        assert_eq!(Error::parse("a.csv", 3, "bad").to_string(), "a.csv, line 3: bad");
        assert_eq!(Error::parse("cases/part-1.parquet", 0, "corrupt").to_string(), "cases/part-1.parquet: corrupt");
    }
}
