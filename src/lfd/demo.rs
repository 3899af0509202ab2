//! Demonstration CSV files: parsing and validation.

use super::error::LfdError;
use crate::support::csv::{Csv, Position};
use crate::support::suggest::edit_distance;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::path::{Path, PathBuf};

/// The 14 CSV columns, in the canonical order.
pub(crate) const CSV_COLUMNS: [&str; 14] = [
    "t", "px", "py", "pz", "qx", "qy", "qz", "qw", "fx", "fy", "fz", "mx", "my", "mz",
];

/// Tolerance on `|‖q‖ − 1|`; within it the quaternion is normalized, beyond it it is an error.
pub const QUATERNION_NORM_TOLERANCE: f64 = 0.01;

/// Minimum number of data rows in a demonstration.
pub(crate) const MIN_SAMPLES: usize = 10;

/// One recorded demonstration: tool task-frame pose in the world frame and the wrench in the
/// task frame, SI units.
#[derive(Clone, Debug)]
pub struct Demonstration {
    /// Where it came from (file path as given, or a label).
    pub source: String,
    /// Time stamps, strictly increasing, seconds.
    pub t: Vec<f64>,
    /// Task-frame origin in the world frame, metres.
    pub position: Vec<Vector3<f64>>,
    /// Task-frame orientation in the world frame (normalized).
    pub orientation: Vec<UnitQuaternion<f64>>,
    /// Force in the task frame, newtons.
    pub force: Vec<Vector3<f64>>,
    /// Moment in the task frame, newton metres.
    pub moment: Vec<Vector3<f64>>,
    /// Header columns that are not among the 14 and were skipped.
    pub ignored_columns: Vec<String>,
}

impl Demonstration {
    /// A demonstration without samples, labelled `source`, to be filled sample by sample.
    pub fn empty(source: impl Into<String>) -> Demonstration {
        Demonstration {
            source: source.into(),
            t: Vec::new(),
            position: Vec::new(),
            orientation: Vec::new(),
            force: Vec::new(),
            moment: Vec::new(),
            ignored_columns: Vec::new(),
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True if there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Parse CSV text. `source` names the file in errors.
    ///
    /// Rules:
    /// - the first non-blank line is a header naming all 14 columns, in any order; names are
    ///   trimmed, may be double-quoted, and match case-insensitively (`Fx` is `fx`);
    /// - fields are separated by commas; a header without commas but with tabs or semicolons
    ///   selects that separator instead (spreadsheet and logger exports);
    /// - other columns (a sequence number, a frame id, joint angles) are ignored and listed in
    ///   [`ignored_columns`](Self::ignored_columns), so that the caller can warn; a misspelt
    ///   required name still fails, as that column is then missing, and the error names the
    ///   ignored column it most resembles;
    /// - blank lines are skipped (they still count for line numbers);
    /// - every required field must parse as a finite `f64`.
    pub fn from_csv_str(source: &str, text: &str) -> Result<Self, LfdError> {
        let file = source.to_string();
        let Some(mut csv) = Csv::new(text) else {
            return Err(LfdError::EmptyFile { file });
        };
        let names: Vec<&str> = csv.header().to_vec();
        let mut index = [usize::MAX; 14];
        let mut ignored = Vec::new();
        for (i, name) in names.iter().enumerate() {
            match CSV_COLUMNS
                .iter()
                .position(|c| c.eq_ignore_ascii_case(name))
            {
                None => ignored.push(name.to_string()),
                Some(k) if index[k] != usize::MAX => {
                    return Err(LfdError::DuplicateColumn {
                        file,
                        column: name.to_string(),
                    })
                }
                Some(k) => index[k] = i,
            }
        }
        if let Some(k) = index.iter().position(|&i| i == usize::MAX) {
            let column = CSV_COLUMNS[k];
            let hint = closest(column, &ignored)
                .map(|c| format!("; is `{c}` meant to be `{column}`?"))
                .unwrap_or_default();
            return Err(LfdError::MissingColumn {
                file,
                column: column.to_string(),
                hint,
            });
        }
        let mut demo = Demonstration {
            source: file.clone(),
            t: Vec::new(),
            position: Vec::new(),
            orientation: Vec::new(),
            force: Vec::new(),
            moment: Vec::new(),
            ignored_columns: ignored,
        };
        let mut fields: Vec<&str> = Vec::with_capacity(names.len());
        while let Some(at) = csv.next_row(&mut fields) {
            let Position { row, line } = at.map_err(|e| LfdError::FieldCount {
                file: file.clone(),
                row: e.row,
                line: e.line,
                found: e.found,
                expected: e.expected,
            })?;
            let mut v = [0.0f64; 14];
            for k in 0..14 {
                let text = fields[index[k]];
                let x: f64 = text.parse().map_err(|_| LfdError::BadNumber {
                    file: file.clone(),
                    row,
                    line,
                    column: CSV_COLUMNS[k].to_string(),
                    text: text.to_string(),
                })?;
                if !x.is_finite() {
                    return Err(LfdError::NonFinite {
                        file,
                        row,
                        line,
                        column: CSV_COLUMNS[k].to_string(),
                        text: text.to_string(),
                    });
                }
                v[k] = x;
            }
            if let Some(&previous) = demo.t.last() {
                if v[0] <= previous {
                    return Err(LfdError::TimeNotIncreasing {
                        file,
                        row,
                        line,
                        t: v[0],
                        previous,
                    });
                }
            }
            let q = Quaternion::new(v[7], v[4], v[5], v[6]);
            let norm = q.norm();
            if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
                return Err(LfdError::QuaternionNorm {
                    file,
                    row,
                    line,
                    norm,
                    tolerance: QUATERNION_NORM_TOLERANCE,
                });
            }
            demo.t.push(v[0]);
            demo.position.push(Vector3::new(v[1], v[2], v[3]));
            demo.orientation.push(UnitQuaternion::from_quaternion(q));
            demo.force.push(Vector3::new(v[8], v[9], v[10]));
            demo.moment.push(Vector3::new(v[11], v[12], v[13]));
        }
        if demo.len() < MIN_SAMPLES {
            return Err(LfdError::TooFewSamples {
                file,
                rows: demo.len(),
                min: MIN_SAMPLES,
            });
        }
        Ok(demo)
    }

    /// Read and parse one CSV file.
    pub fn from_csv_file(path: &Path) -> Result<Self, LfdError> {
        let file = path.display().to_string();
        let text =
            crate::support::input_file::read_text(crate::support::input_file::FileKind::Csv, path)
                .map_err(|source| LfdError::Io {
                    file: file.clone(),
                    source,
                })?;
        Self::from_csv_str(&file, &text)
    }

    /// Write the demonstration as CSV with the canonical column order. `digits` is the number of
    /// decimals for positions in metres (others get sensible fixed precisions).
    pub fn to_csv_string(&self, position_decimals: usize) -> String {
        use std::fmt::Write;
        let mut s = String::with_capacity(self.len() * 120);
        s.push_str(&CSV_COLUMNS.join(","));
        s.push('\n');
        for i in 0..self.len() {
            let p = self.position[i];
            let q = self.orientation[i].quaternion().coords; // [x, y, z, w]
            let f = self.force[i];
            let m = self.moment[i];
            let pd = position_decimals;
            let _ = writeln!(
                s,
                "{:.4},{:.pd$},{:.pd$},{:.pd$},{:.6},{:.6},{:.6},{:.6},{:.3},{:.3},{:.3},{:.4},{:.4},{:.4}",
                self.t[i], p.x, p.y, p.z, q[0], q[1], q[2], q[3], f.x, f.y, f.z, m.x, m.y, m.z
            );
        }
        s
    }
}

/// The ignored column most like the missing `column`: same name up to case, punctuation and
/// spacing (`f_x`, `F x`), or one edit away (`fxx`, `pz_`).
fn closest<'a>(column: &str, ignored: &'a [String]) -> Option<&'a str> {
    let norm = |s: &str| -> String {
        s.chars()
            .filter(|c| c.is_ascii_alphanumeric())
            .map(|c| c.to_ascii_lowercase())
            .collect()
    };
    let want = norm(column);
    ignored
        .iter()
        .map(|c| (c, edit_distance(&norm(c), &want)))
        .filter(|(_, d)| *d <= 1)
        .min_by_key(|(_, d)| *d)
        .map(|(c, _)| c.as_str())
}

/// Expand arguments into CSV files: files as given, directories to their `*.csv` entries sorted
/// by name.
pub(crate) fn expand_inputs(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, LfdError> {
    let mut out = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let rd = std::fs::read_dir(p).map_err(|source| LfdError::Io {
                file: p.display().to_string(),
                source,
            })?;
            let mut files: Vec<PathBuf> = rd
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| {
                    f.is_file() && f.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"))
                })
                .collect();
            files.sort();
            if files.is_empty() {
                return Err(LfdError::NoDemonstrations {
                    what: p.display().to_string(),
                });
            }
            out.extend(files);
        } else {
            out.push(p.clone());
        }
    }
    if out.is_empty() {
        return Err(LfdError::NoDemonstrations {
            what: "command line".into(),
        });
    }
    Ok(out)
}

/// Read every demonstration named by `inputs` (files or directories).
pub fn load_demonstrations(inputs: &[PathBuf]) -> Result<Vec<Demonstration>, LfdError> {
    expand_inputs(inputs)?
        .iter()
        .map(|p| Demonstration::from_csv_file(p))
        .collect()
}
