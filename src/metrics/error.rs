//! Errors of the metrics module: each names the file, and the row and column where it can.

use std::path::PathBuf;
use thiserror::Error;

/// Why a recording could not be read or a metric not computed.
#[derive(Debug, Error)]
pub enum MetricsError {
    /// The file could not be read.
    #[error("{}: {source}", file.display())]
    Io {
        /// The file.
        file: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file has no header line.
    #[error("{}: the file is empty", file.display())]
    Empty {
        /// The file.
        file: PathBuf,
    },
    /// A row has the wrong number of fields.
    #[error("{}: {source}", file.display())]
    FieldCount {
        /// The file.
        file: PathBuf,
        /// Row, line and counts.
        source: crate::support::csv::FieldCount,
    },
    /// A field of a numeric column is not a number.
    #[error("{}: row {row} (line {line}), column `{column}`: `{text}` is not a number", file.display())]
    NotANumber {
        /// The file.
        file: PathBuf,
        /// 1-based data row.
        row: usize,
        /// 1-based line.
        line: usize,
        /// The column's name.
        column: String,
        /// The field.
        text: String,
    },
    /// Two header fields have the same name.
    #[error("{}: column `{column}` appears twice in the header", file.display())]
    DuplicateColumn {
        /// The file.
        file: PathBuf,
        /// The name.
        column: String,
    },
    /// A named column is not in the file.
    #[error("{}: no column `{column}`{}", file.display(), hint.as_ref().map(|h| format!("; did you mean `{h}`?")).unwrap_or_default())]
    UnknownColumn {
        /// The file.
        file: PathBuf,
        /// The name asked for.
        column: String,
        /// The closest column name, if any is close.
        hint: Option<String>,
    },
    /// A named column holds text, not numbers.
    #[error("{}: column `{column}` is text, not numbers", file.display())]
    TextColumn {
        /// The file.
        file: PathBuf,
        /// The column.
        column: String,
    },
    /// No force signal could be found without `--column`.
    #[error("{}: no force columns (`fx`, `fy`, `fz`, or `NAME.fx`, `NAME.fy`, `NAME.fz` of one wrench output); name the signal's column{}", file.display(), if candidates.is_empty() { String::new() } else { format!(" (numeric columns: {})", candidates.join(", ")) })]
    NoForceColumns {
        /// The file.
        file: PathBuf,
        /// Numeric columns that could be named instead (at most a few).
        candidates: Vec<String>,
    },
    /// Several wrench outputs could be the force signal.
    #[error("{}: several wrench outputs ({}); name the signal's column", file.display(), prefixes.join(", "))]
    AmbiguousForce {
        /// The file.
        file: PathBuf,
        /// The wrench outputs' names.
        prefixes: Vec<String>,
    },
    /// An episode has no finite sample of the signal.
    #[error("{}: no finite value of `{signal}`", file.display())]
    EmptyEpisode {
        /// The file.
        file: PathBuf,
        /// The signal.
        signal: String,
    },
    /// A weighted sample was built from nothing, or from bad values or weights.
    #[error("a weighted sample needs at least one finite value with a finite weight > 0 ({0})")]
    BadSample(&'static str),
    /// No episodes were given.
    #[error("no {0} given")]
    NoEpisodes(&'static str),
    /// A bootstrap setting is out of range.
    #[error("bootstrap: {0}")]
    BadBootstrap(&'static str),
}
