//! `spline("file.csv", s)` and `spline("file.csv", s, "column")`: a natural cubic spline
//! ([`CubicSpline`]) through a table read from a CSV file, as an expression of the scalar s.
//! The first column is the abscissa; the value is the named column, or the second one.

use super::*;
use crate::expr::spline::CubicSpline;
use crate::lang::resources::DataFile;
use std::sync::Arc;

const SIGNATURE: &str = "spline(\"file.csv\", s) or spline(\"file.csv\", s, \"column\")";

/// Why a spline's table cannot be read.
#[derive(Debug, thiserror::Error)]
enum TableError {
    #[error("cannot read it: {0}")]
    Io(#[from] std::io::Error),
    #[error("it has no header line")]
    Empty,
    #[error("it needs at least two columns, the abscissa and the value")]
    OneColumn,
    #[error("it has no column '{0}'")]
    NoColumn(String),
    #[error(transparent)]
    Row(#[from] crate::support::csv::FieldCount),
    #[error("row {row} (line {line}): '{field}' in column '{column}' is not a number")]
    NotANumber {
        row: usize,
        line: usize,
        column: String,
        field: String,
    },
    #[error("{source}{}", line.map(|l| format!(" (line {l})")).unwrap_or_default())]
    Spline {
        line: Option<usize>,
        source: crate::expr::spline::SplineError,
    },
}

/// The spline through the table `text` of `file`, its value in `column` (or the second
/// column).
fn read_spline(file: &str, text: &str, column: Option<&str>) -> Result<CubicSpline, TableError> {
    let mut csv = crate::support::csv::Csv::new(text).ok_or(TableError::Empty)?;
    let header: Vec<String> = csv.header().iter().map(|h| h.to_string()).collect();
    if header.len() < 2 {
        return Err(TableError::OneColumn);
    }
    let value_column = match column {
        None => 1,
        Some(c) => header
            .iter()
            .position(|h| h == c)
            .ok_or_else(|| TableError::NoColumn(c.to_string()))?,
    };
    let (mut x, mut y, mut lines) = (Vec::new(), Vec::new(), Vec::new());
    let mut fields = Vec::new();
    while let Some(at) = csv.next_row(&mut fields) {
        let at = at?;
        let number = |i: usize| -> Result<f64, TableError> {
            // An empty cell or "nan" is a number here; the spline names it as not finite.
            fields[i].parse().map_err(|_| TableError::NotANumber {
                row: at.row,
                line: at.line,
                column: header[i].clone(),
                field: fields[i].to_string(),
            })
        };
        x.push(number(0)?);
        y.push(number(value_column)?);
        lines.push(at.line);
    }
    CubicSpline::natural(file, x, y).map_err(|source| {
        let row = match &source {
            crate::expr::spline::SplineError::NotFinite { row, .. }
            | crate::expr::spline::SplineError::NotIncreasing { row, .. } => *row,
            crate::expr::spline::SplineError::TooFewPoints(_) => 0,
        };
        TableError::Spline {
            line: row.checked_sub(1).and_then(|i| lines.get(i)).copied(),
            source,
        }
    })
}

impl Checker<'_> {
    /// `spline("file.csv", s [, "column"])`.
    pub(super) fn spline_call(&mut self, span: Span, args: &[Expr]) -> R<Val> {
        if !(2..=3).contains(&args.len()) {
            self.err(Diagnostic::new(
                Code::Arity,
                format!("spline takes 2 or 3 arguments, found {}", args.len()),
                span,
                format!("expected {SIGNATURE}"),
            ));
            return Err(());
        }
        let string = |e: &Expr| match &e.kind {
            ExprKind::Str(s) => Some(s.clone()),
            _ => None,
        };
        let Some(path) = string(&args[0]) else {
            self.err(
                Diagnostic::new(
                    Code::TypeMismatch,
                    "expected the file name of the spline's table, as a string",
                    args[0].span,
                    "not a string",
                )
                .with_help(format!("write {SIGNATURE}")),
            );
            return Err(());
        };
        let column = match args.get(2) {
            None => None,
            Some(a) => match string(a) {
                Some(c) => Some(c),
                None => {
                    self.err(Diagnostic::new(
                        Code::TypeMismatch,
                        "expected the name of a column of the table, as a string",
                        a.span,
                        "not a string",
                    ));
                    return Err(());
                }
            },
        };
        let (s, k) = self.scalar(&args[1])?;
        let full = self.resources.source_name(&path);
        let table = self.resources.text(&path, DataFile::SplineTable);
        let spline = match table
            .map_err(TableError::Io)
            .and_then(|text| read_spline(&full, &text, column.as_deref()))
        {
            Ok(spline) => spline,
            Err(e) => {
                let mut d = Diagnostic::new(
                    Code::Resource,
                    format!("cannot make a spline of '{path}': {e}"),
                    args[0].span,
                    "this table",
                );
                if matches!(e, TableError::Io(_)) {
                    d = d.with_note(self.resources.path_note());
                }
                self.err(d);
                return Err(());
            }
        };
        let e = self.b.graph.call(Arc::new(spline), &[s]).ok_or(())?;
        Ok(with_konst(e.into(), k))
    }
}
