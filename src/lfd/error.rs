//! Errors of the learning-from-demonstration module.
//!
//! Row numbers: `row N` is the 1-based *data* row (the first line after the header is row 1);
//! `line N` is the 1-based line in the file (the header is line 1). CSV errors give both.

use thiserror::Error;

/// Everything that can go wrong reading demonstrations, learning, or loading a model.
#[derive(Debug, Error)]
pub enum LfdError {
    /// File could not be read or written.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The file has no header line.
    #[error(
        "{file}: line 1: empty file, expected a header `t,px,py,pz,qx,qy,qz,qw,fx,fy,fz,mx,my,mz`"
    )]
    EmptyFile {
        /// The file.
        file: String,
    },
    /// A required column is absent from the header.
    #[error("{file}: line 1: missing column `{column}` (header must contain t,px,py,pz,qx,qy,qz,qw,fx,fy,fz,mx,my,mz){hint}")]
    MissingColumn {
        /// The file.
        file: String,
        /// The column.
        column: String,
        /// Empty, or a suggestion naming an ignored column that looks like a misspelling.
        hint: String,
    },
    /// A column appears twice in the header.
    #[error("{file}: line 1: column `{column}` appears more than once")]
    DuplicateColumn {
        /// The file.
        file: String,
        /// The column.
        column: String,
    },
    /// A data row with the wrong number of fields.
    #[error("{file}: row {row} (line {line}): {found} fields, expected {expected}")]
    FieldCount {
        /// The file.
        file: String,
        /// 1-based data row.
        row: usize,
        /// 1-based line.
        line: usize,
        /// Fields found.
        found: usize,
        /// Fields expected.
        expected: usize,
    },
    /// A field that is not a number.
    #[error(
        "{file}: row {row} (line {line}): column `{column}`: cannot parse `{text}` as a number"
    )]
    BadNumber {
        /// The file.
        file: String,
        /// 1-based data row.
        row: usize,
        /// 1-based line.
        line: usize,
        /// The column.
        column: String,
        /// The offending text.
        text: String,
    },
    /// NaN or infinity in a field.
    #[error("{file}: row {row} (line {line}): column `{column}`: value `{text}` is not finite")]
    NonFinite {
        /// The file.
        file: String,
        /// 1-based data row.
        row: usize,
        /// 1-based line.
        line: usize,
        /// The column.
        column: String,
        /// The offending text.
        text: String,
    },
    /// Time does not strictly increase.
    #[error("{file}: row {row} (line {line}): time t = {t} does not increase (previous row has t = {previous})")]
    TimeNotIncreasing {
        /// The file.
        file: String,
        /// 1-based data row.
        row: usize,
        /// 1-based line.
        line: usize,
        /// The time on this row.
        t: f64,
        /// The time on the previous row.
        previous: f64,
    },
    /// A quaternion whose norm is further than the tolerance from 1.
    #[error("{file}: row {row} (line {line}): quaternion (qx,qy,qz,qw) has norm {norm:.6}, |norm - 1| exceeds {tolerance}")]
    QuaternionNorm {
        /// The file.
        file: String,
        /// 1-based data row.
        row: usize,
        /// 1-based line.
        line: usize,
        /// The norm found.
        norm: f64,
        /// The tolerance.
        tolerance: f64,
    },
    /// Not enough data rows.
    #[error("{file}: row {rows}: only {rows} data rows, at least {min} are needed")]
    TooFewSamples {
        /// The file.
        file: String,
        /// Rows found.
        rows: usize,
        /// Minimum.
        min: usize,
    },
    /// No contact found in a demonstration (two-segment mode).
    #[error("{file}: rows 1-{rows}: no contact detected: |f| never exceeded {force_threshold} N and |m| never exceeded {moment_threshold} Nm for {debounce} consecutive rows (largest |f| = {max_force:.4} N at row {max_force_row}, largest |m| = {max_moment:.5} Nm at row {max_moment_row}); lower the thresholds or use --segments 1")]
    NoContact {
        /// The file.
        file: String,
        /// Rows in the file.
        rows: usize,
        /// Force threshold used.
        force_threshold: f64,
        /// Moment threshold used.
        moment_threshold: f64,
        /// Debounce count used.
        debounce: usize,
        /// Largest force norm.
        max_force: f64,
        /// Its row.
        max_force_row: usize,
        /// Largest moment norm.
        max_moment: f64,
        /// Its row.
        max_moment_row: usize,
    },
    /// A segment with too few samples to interpolate (e.g. contact from the first row).
    #[error("{file}: rows {start_row}-{end_row}: {name} segment has {samples} distinct samples, at least {min} are needed{hint}")]
    SegmentTooShort {
        /// The file.
        file: String,
        /// Segment name ("approach", "contact", "whole").
        name: String,
        /// First data row (1-based).
        start_row: usize,
        /// Last data row (1-based).
        end_row: usize,
        /// Distinct-ξ samples in it.
        samples: usize,
        /// Minimum.
        min: usize,
        /// Extra explanation.
        hint: String,
    },
    /// Demonstrations whose number of segments differs from `--segments` (or from each other).
    #[error("the demonstrations must all have {expected} segment(s) (--segments {expected}), with the contact thresholds and debounce used: {}", format_counts(counts))]
    SegmentCount {
        /// Segments asked for.
        expected: usize,
        /// Every demonstration's file and segment count (0 when its segmentation failed).
        counts: Vec<(String, usize)>,
    },
    /// Fewer demonstrations than the model needs.
    #[error("{found} demonstration(s) given; a model with {latent} latent dimension(s) needs at least {needed} (M + 1)")]
    TooFewDemonstrations {
        /// Demonstrations given.
        found: usize,
        /// Latent dimension asked for.
        latent: usize,
        /// M + 1.
        needed: usize,
    },
    /// No input files (e.g. an empty directory).
    #[error("{what}: no demonstration files found")]
    NoDemonstrations {
        /// What was searched.
        what: String,
    },
    /// The demonstrations do not vary at all after resampling.
    #[error(
        "the demonstrations are identical after resampling (total variance 0); nothing to learn"
    )]
    NoVariability,
    /// An option value out of range.
    #[error("invalid option: {0}")]
    InvalidOption(String),
    /// The singular value decomposition did not converge.
    #[error("singular value decomposition did not converge")]
    Svd,
    /// Model JSON that does not parse.
    #[error("{file}: {source}")]
    Json {
        /// The file.
        file: String,
        /// The parse error.
        #[source]
        source: serde_json::Error,
    },
    /// A model whose content is inconsistent.
    #[error("{file}: key `{key}`: {message}")]
    Model {
        /// The file (or `<model>` when not loaded from a file).
        file: String,
        /// The JSON key at fault.
        key: String,
        /// What is wrong.
        message: String,
    },
}

fn format_counts(counts: &[(String, usize)]) -> String {
    counts
        .iter()
        .map(|(f, c)| format!("{f}: {c}"))
        .collect::<Vec<_>>()
        .join(", ")
}
