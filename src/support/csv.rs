//! The one CSV reader of the crate (demonstrations, replayed inputs).
//!
//! Rules, shared by every file the crate reads:
//! - the first non-blank line is the header; a leading byte-order mark is dropped;
//! - fields are separated by commas; a header without commas but with tabs or semicolons
//!   selects that separator instead (spreadsheet and logger exports);
//! - every field is trimmed and may be enclosed in one pair of double quotes;
//! - blank lines are skipped but still count for line numbers;
//! - every data row must have as many fields as the header.
//!
//! Errors carry the 1-based data row and line, so that callers can name the file too.

use thiserror::Error;

/// A malformed row.
#[derive(Debug, Error, PartialEq, Eq)]
#[error("row {row} (line {line}): {found} fields, expected {expected}")]
pub struct FieldCount {
    /// 1-based data row.
    pub row: usize,
    /// 1-based line.
    pub line: usize,
    /// Fields found.
    pub found: usize,
    /// Fields expected (the header's).
    pub expected: usize,
}

/// Where a data row is: 1-based data row (the first row after the header is 1) and line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Position {
    /// 1-based data row.
    pub row: usize,
    /// 1-based line in the file.
    pub line: usize,
}

/// A CSV text with its header read.
pub struct Csv<'a> {
    header: Vec<&'a str>,
    separator: char,
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
    row: usize,
}

impl<'a> Csv<'a> {
    /// Reads the header of `text`; `None` if the text has no non-blank line.
    pub fn new(text: &'a str) -> Option<Csv<'a>> {
        let mut lines = text.lines().enumerate();
        let header = loop {
            match lines.next() {
                None => return None,
                Some((_, l)) if l.trim().is_empty() => continue,
                Some((_, l)) => break l.trim_start_matches('\u{feff}'),
            }
        };
        let separator = if header.contains(',') {
            ','
        } else if header.contains('\t') {
            '\t'
        } else if header.contains(';') {
            ';'
        } else {
            ','
        };
        Some(Csv {
            header: header.split(separator).map(unquote).collect(),
            separator,
            lines,
            row: 0,
        })
    }

    /// The header's field names (trimmed, unquoted).
    pub fn header(&self) -> &[&'a str] {
        &self.header
    }

    /// The separator in use.
    pub fn separator(&self) -> char {
        self.separator
    }

    /// Reads the next data row's fields (trimmed, unquoted) into `fields`; `None` at the end.
    pub fn next_row(&mut self, fields: &mut Vec<&'a str>) -> Option<Result<Position, FieldCount>> {
        let (li, l) = self.lines.by_ref().find(|(_, l)| !l.trim().is_empty())?;
        self.row += 1;
        let at = Position {
            row: self.row,
            line: li + 1,
        };
        fields.clear();
        fields.extend(l.split(self.separator).map(unquote));
        if fields.len() != self.header.len() {
            return Some(Err(FieldCount {
                row: at.row,
                line: at.line,
                found: fields.len(),
                expected: self.header.len(),
            }));
        }
        Some(Ok(at))
    }
}

/// A field without surrounding whitespace and one pair of surrounding double quotes.
pub(crate) fn unquote(field: &str) -> &str {
    let f = field.trim();
    f.strip_prefix('"')
        .and_then(|f| f.strip_suffix('"'))
        .map_or(f, str::trim)
}

#[cfg(test)]
mod tests {
    use super::*;

    type Rows = Vec<Result<(Position, Vec<String>), FieldCount>>;

    fn all(text: &str) -> (Vec<String>, Rows) {
        let mut csv = Csv::new(text).unwrap();
        let header = csv.header().iter().map(|s| s.to_string()).collect();
        let mut rows = Vec::new();
        let mut fields = Vec::new();
        while let Some(r) = csv.next_row(&mut fields) {
            rows.push(r.map(|p| (p, fields.iter().map(|s| s.to_string()).collect())));
        }
        (header, rows)
    }

    #[test]
    fn separators_quotes_blank_lines_and_bom() {
        for text in [
            "\u{feff}a,b\n\n1, 2\n",
            "\"a\"\t\"b\"\n\n1\t\" 2 \"\n",
            "a;b\n\n1;2\n",
        ] {
            let (h, rows) = all(text);
            assert_eq!(h, ["a", "b"], "{text:?}");
            assert_eq!(
                rows,
                vec![Ok((
                    Position { row: 1, line: 3 },
                    vec!["1".into(), "2".into()]
                ))]
            );
        }
        assert!(Csv::new("\n  \n").is_none());
    }

    #[test]
    fn wrong_field_counts_name_row_and_line() {
        let (_, rows) = all("a,b\n1,2\n\n3\n");
        assert_eq!(
            rows[1],
            Err(FieldCount {
                row: 2,
                line: 4,
                found: 1,
                expected: 2
            })
        );
    }
}
