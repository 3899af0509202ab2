//! A CSV of numbers read by column name: a `tasl run` trace or a demonstration.
//!
//! Read with the crate's CSV reader ([`crate::support::csv`]). A column is numeric when its first
//! non-empty field is a number; every later field of it must then be a number or empty (an
//! empty field, which traces write for a non-finite value, reads as NaN). Other columns (a
//! trace's `event`, always, and a text `phase`) are kept as text; a column of empty fields
//! only is [`Column::Empty`].

use super::MetricsError;
use crate::support::csv::Csv;
use std::path::{Path, PathBuf};

/// A column of a [`Table`].
#[derive(Clone, Debug, PartialEq)]
pub enum Column {
    /// Numbers; NaN where the field was empty.
    Numbers(Vec<f64>),
    /// Text fields, as written.
    Text(Vec<String>),
    /// Only empty fields (an output that was never evaluated): neither numbers nor text.
    Empty,
}

/// The columns of a CSV file, by name.
#[derive(Clone, Debug)]
pub struct Table {
    file: PathBuf,
    names: Vec<String>,
    columns: Vec<Column>,
    rows: usize,
}

impl Table {
    /// Reads `path`.
    pub fn load(path: &Path) -> Result<Table, MetricsError> {
        let text =
            crate::support::input_file::read_text(crate::support::input_file::FileKind::Csv, path)
                .map_err(|source| MetricsError::Io {
                    file: path.to_path_buf(),
                    source,
                })?;
        Table::parse(path, &text)
    }

    /// Parses CSV `text`; `file` names it in errors.
    pub fn parse(file: &Path, text: &str) -> Result<Table, MetricsError> {
        let file = file.to_path_buf();
        let mut csv = Csv::new(text).ok_or_else(|| MetricsError::Empty { file: file.clone() })?;
        let names: Vec<String> = csv.header().iter().map(|s| s.to_string()).collect();
        for (i, n) in names.iter().enumerate() {
            if names[..i].contains(n) {
                return Err(MetricsError::DuplicateColumn {
                    file,
                    column: n.clone(),
                });
            }
        }
        // None until the column's first non-empty field decides its kind. A trace's `event`
        // column is text even if an event were called `inf` or `nan`.
        let mut numeric: Vec<Option<bool>> = names
            .iter()
            .map(|n| (n == "event").then_some(false))
            .collect();
        let mut raw: Vec<Vec<&str>> = vec![Vec::new(); names.len()];
        let mut numbers: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
        let mut fields = Vec::new();
        let mut rows = 0;
        while let Some(at) = csv.next_row(&mut fields) {
            let at = at.map_err(|source| MetricsError::FieldCount {
                file: file.clone(),
                source,
            })?;
            rows += 1;
            for (k, f) in fields.iter().enumerate() {
                // Text is kept only for columns that are not (yet) known to be numeric.
                if numeric[k] != Some(true) {
                    raw[k].push(f);
                }
                if f.is_empty() {
                    numbers[k].push(f64::NAN);
                    continue;
                }
                let parsed = f.parse::<f64>().ok();
                match (numeric[k], parsed) {
                    (None, p) => {
                        numeric[k] = Some(p.is_some());
                        numbers[k].push(p.unwrap_or(f64::NAN));
                        if p.is_some() {
                            raw[k] = Vec::new();
                        }
                    }
                    (Some(true), Some(x)) => numbers[k].push(x),
                    (Some(true), None) => {
                        return Err(MetricsError::NotANumber {
                            file,
                            row: at.row,
                            line: at.line,
                            column: names[k].clone(),
                            text: f.to_string(),
                        })
                    }
                    (Some(false), _) => {}
                }
            }
        }
        let columns = (0..names.len())
            .map(|k| match numeric[k] {
                Some(true) => Column::Numbers(std::mem::take(&mut numbers[k])),
                None => Column::Empty,
                Some(false) => Column::Text(raw[k].iter().map(|s| s.to_string()).collect()),
            })
            .collect();
        Ok(Table {
            file,
            names,
            columns,
            rows,
        })
    }

    /// The file it was read from.
    pub fn file(&self) -> &Path {
        &self.file
    }

    /// The header's names, in order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Number of data rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The column called `name`, if any.
    pub fn column(&self, name: &str) -> Option<&Column> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|k| &self.columns[k])
    }

    /// The numbers of column `name`, if it is a numeric column.
    pub fn numbers(&self, name: &str) -> Option<&[f64]> {
        match self.column(name)? {
            Column::Numbers(x) => Some(x),
            _ => None,
        }
    }

    /// The text of column `name`, if it is a text column.
    pub fn text(&self, name: &str) -> Option<&[String]> {
        match self.column(name)? {
            Column::Text(x) => Some(x),
            _ => None,
        }
    }

    /// Names of the numeric columns, in order.
    pub fn numeric_names(&self) -> impl Iterator<Item = &str> {
        self.names
            .iter()
            .zip(&self.columns)
            .filter(|(_, c)| matches!(c, Column::Numbers(_)))
            .map(|(n, _)| n.as_str())
    }

    /// The error for a column `name` that is not there, with the closest name as a hint.
    pub(crate) fn unknown_column(&self, name: &str) -> MetricsError {
        MetricsError::UnknownColumn {
            file: self.file.clone(),
            column: name.to_string(),
            hint: crate::support::suggest::did_you_mean(
                name,
                self.names.iter().map(String::as_str),
            )
            .map(str::to_string),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numeric_text_and_empty_columns() {
        let t = Table::parse(Path::new("a.csv"), "time,x,event,none\n0,1,,\n0.5,,hit,\n").unwrap();
        assert_eq!(t.rows(), 2);
        assert_eq!(t.numbers("time"), Some(&[0.0, 0.5][..]));
        assert!(t.numbers("x").unwrap()[1].is_nan());
        assert_eq!(t.text("event").unwrap(), ["", "hit"]);
        assert_eq!(t.numeric_names().collect::<Vec<_>>(), ["time", "x"]);
        assert_eq!(t.column("none"), Some(&Column::Empty));
        let t = Table::parse(Path::new("a.csv"), "time,event\n0,\n1,nan\n").unwrap();
        assert_eq!(t.text("event").unwrap(), ["", "nan"]);
    }

    #[test]
    fn bad_fields_name_row_and_column() {
        let e = Table::parse(Path::new("a.csv"), "t,x\n0,1\n1,abc\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "a.csv: row 2 (line 3), column `x`: `abc` is not a number"
        );
        let e = Table::parse(Path::new("a.csv"), "t,x\n0\n").unwrap_err();
        assert!(e.to_string().contains("row 1 (line 2)"), "{e}");
        assert!(Table::parse(Path::new("a.csv"), "\n").is_err());
        assert!(Table::parse(Path::new("a.csv"), "t,t\n0,1\n").is_err());
    }
}
