//! The command line's value parsers: the one `NAME=VALUE` parser (`--set`, `--q0`, `--q`,
//! `--weights`) and the number checks shared by the subcommands' options.

use thiserror::Error;

/// Why a `NAME=VALUE` item was refused.
#[derive(Debug, Error, PartialEq)]
pub enum AssignmentError {
    /// No `=`.
    #[error("expected NAME=VALUE, got `{0}`")]
    NoEquals(String),
    /// Nothing before the `=`.
    #[error("missing name before `=` in `{0}`")]
    MissingName(String),
    /// The value does not parse as a number.
    #[error("`{value}` is not a number (in `{item}`)")]
    NotANumber {
        /// The value text.
        value: String,
        /// The whole item.
        item: String,
    },
    /// The value is NaN or infinite.
    #[error("value of `{name}` is not finite (`{value}`)")]
    NotFinite {
        /// The name.
        name: String,
        /// The value text.
        value: String,
    },
}

/// Parses `NAME=VALUE` (both trimmed) with a finite number as the value.
pub fn parse_assignment(item: &str) -> Result<(&str, f64), AssignmentError> {
    let (name, value) = item
        .split_once('=')
        .ok_or_else(|| AssignmentError::NoEquals(item.to_string()))?;
    let (name, value) = (name.trim(), value.trim());
    if name.is_empty() {
        return Err(AssignmentError::MissingName(item.to_string()));
    }
    let x: f64 = value.parse().map_err(|_| AssignmentError::NotANumber {
        value: value.to_string(),
        item: item.to_string(),
    })?;
    if !x.is_finite() {
        return Err(AssignmentError::NotFinite {
            name: name.to_string(),
            value: value.to_string(),
        });
    }
    Ok((name, x))
}

/// Parses a comma-separated list of `NAME=VALUE` items (empty items are skipped).
pub fn parse_assignments(list: &str) -> Result<Vec<(&str, f64)>, AssignmentError> {
    list.split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(parse_assignment)
        .collect()
}

/// `parse_assignment` with an owned name, as clap value parsers need.
pub fn parse_owned(item: &str) -> Result<(String, f64), String> {
    parse_assignment(item)
        .map(|(n, x)| (n.to_string(), x))
        .map_err(|e| e.to_string())
}

/// Parses a positive finite number (for `--dt`, `--duration` and other times and rates).
pub fn parse_positive(s: &str) -> Result<f64, String> {
    let x: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number"))?;
    if !x.is_finite() || x <= 0.0 {
        return Err(format!("must be a positive finite number, got `{s}`"));
    }
    Ok(x)
}

/// Parses a finite number >= 0.
pub fn parse_nonnegative(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!("expected a finite number >= 0, got `{s}`")),
    }
}

/// Parses a finite number.
pub fn parse_finite(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!("expected a finite number, got `{s}`")),
    }
}

/// Parses comma-separated finite numbers, `what` naming them in the error.
pub fn parse_numbers(s: &str, what: &str) -> Result<Vec<f64>, String> {
    s.split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("{what}: `{}` is not a finite number", x.trim()))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assignments() {
        assert_eq!(parse_assignment("k=2.5"), Ok(("k", 2.5)));
        assert_eq!(parse_assignment(" k = -1e-3 "), Ok(("k", -1e-3)));
        assert!(matches!(
            parse_assignment("k"),
            Err(AssignmentError::NoEquals(_))
        ));
        assert!(matches!(
            parse_assignment("=1"),
            Err(AssignmentError::MissingName(_))
        ));
        assert!(parse_assignment("k=abc")
            .unwrap_err()
            .to_string()
            .contains("`abc` is not a number"));
        assert!(parse_assignment("k=NaN")
            .unwrap_err()
            .to_string()
            .contains("not finite"));
        assert!(matches!(
            parse_assignment("k=inf"),
            Err(AssignmentError::NotFinite { .. })
        ));
        assert_eq!(
            parse_assignments("a=1, ,b=2,"),
            Ok(vec![("a", 1.0), ("b", 2.0)])
        );
        assert!(parse_assignments("a=1,b").is_err());
    }
}
