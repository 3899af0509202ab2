//! Recorded input channels replayed into a run (`tasl run --inputs FILE.csv`).
//!
//! The file is read by [`crate::support::csv`] (comma, tab or semicolon separated, quotes allowed). It
//! has a `time` column and one column per component of each input it feeds, named as
//! the trace names values: a scalar `name`, a vector `name.x/.y/.z`, a rotation as its rotation
//! vector `name.rx/.ry/.rz`, a frame `name.x … name.rz`, a twist `name.vx … name.wz`, a wrench
//! `name.fx … name.tz`. Inputs the file does not name keep their declared defaults. A rotation
//! may instead be given as a quaternion `name.qx, name.qy, name.qz, name.qw` (normalized when
//! read; any order of the columns), and a frame as `name.x, name.y, name.z` and that quaternion.
//!
//! Replay is a zero-order hold: at tick time t every input takes the last row with
//! `time ≤ t`, stamped with that row's time; before the first row it keeps its default. A
//! sensor dropout is written as an empty cell, `nan` or an infinity. Dropouts and staleness are
//! judged by the [`super::Stepper`]'s watchdog, as for any live source: a dropout makes the tick
//! command zero velocity naming the input, and with a timeout on the channel a row older than
//! the timeout is stale, so a dead sensor stops the arm instead of holding its last value.

use super::robot::{InputSink, InputSource};
use super::trace::{value_columns, value_from_cells};
use crate::control::Controller;
use crate::expr::{InputId, InputInfo, Type};
use crate::solver::QpBackend;
use crate::support::csv::{Csv, Position};
use thiserror::Error;

/// Problems with an input file, each naming the file and, where it applies, the row.
#[derive(Debug, Error, PartialEq)]
pub enum InputFileError {
    /// The file has no header line.
    #[error("{file}: line 1: empty file, expected a header starting with `time`")]
    Empty {
        /// The file.
        file: String,
    },
    /// The first column is not `time`.
    #[error("{file}: line 1: the first column must be `time`, found `{found}`")]
    NoTime {
        /// The file.
        file: String,
        /// What the first column is called.
        found: String,
    },
    /// A column that is no component of any input of the task.
    #[error(
        "{file}: line 1: column `{column}` is not an input of the task{hint}; inputs: {known}"
    )]
    UnknownColumn {
        /// The file.
        file: String,
        /// The column.
        column: String,
        /// Empty, or a suggestion.
        hint: String,
        /// The task's input columns.
        known: String,
    },
    /// Some but not all components of an input are present.
    #[error(
        "{file}: line 1: input `{input}` ({ty}) needs the columns {needed}; missing {missing}"
    )]
    PartialInput {
        /// The file.
        file: String,
        /// The input.
        input: String,
        /// Its type.
        ty: String,
        /// All its columns.
        needed: String,
        /// Those absent.
        missing: String,
    },
    /// A rotation given both as a rotation vector and as a quaternion.
    #[error(
        "{file}: line 1: input `{input}` has both rotation vector and quaternion columns; give one"
    )]
    MixedRotation {
        /// The file.
        file: String,
        /// The input.
        input: String,
    },
    /// A column appears twice.
    #[error("{file}: line 1: column `{column}` appears more than once")]
    DuplicateColumn {
        /// The file.
        file: String,
        /// The column.
        column: String,
    },
    /// A row with the wrong number of fields.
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
    /// A cell that is not a number (and not a dropout).
    #[error("{file}: row {row} (line {line}), column `{column}`: `{text}` is not a number")]
    BadNumber {
        /// The file.
        file: String,
        /// 1-based data row.
        row: usize,
        /// 1-based line.
        line: usize,
        /// The column.
        column: String,
        /// The cell.
        text: String,
    },
    /// Time is missing, not finite or does not increase.
    #[error("{file}: row {row} (line {line}): time {t} must be finite and after the previous row's {previous}")]
    BadTime {
        /// The file.
        file: String,
        /// 1-based data row.
        row: usize,
        /// 1-based line.
        line: usize,
        /// This row's time.
        t: f64,
        /// The previous row's time (−inf for the first row).
        previous: f64,
    },
    /// Header only.
    #[error("{file}: no data rows")]
    NoRows {
        /// The file.
        file: String,
    },
    /// The file could not be read.
    #[error("{file}: {message}")]
    Io {
        /// The file.
        file: String,
        /// The I/O error.
        message: String,
    },
}

/// One input fed from the file.
#[derive(Debug, Clone)]
struct Channel {
    input: InputId,
    name: String,
    ty: Type,
    /// Where its components start in a stored row (they follow [`value_columns`]' order).
    offset: usize,
    /// How many components it has.
    len: usize,
    /// The file columns of its components, in [`value_columns`]' order; with `quaternion`,
    /// the origin's (for a frame) then the quaternion's x, y, z, w.
    source: Vec<usize>,
    /// The rotation is read from quaternion columns and stored as its rotation vector.
    quaternion: bool,
}

/// An input of the task: its index, type, columns, and quaternion columns if it has them.
type ExpectedInput = (usize, Type, Vec<String>, Option<Vec<String>>);

/// The quaternion columns of a rotation or frame input, the alternative to its rotation
/// vector columns (a frame keeps its origin columns).
fn quaternion_columns(name: &str, ty: Type) -> Option<Vec<String>> {
    let q = ["qx", "qy", "qz", "qw"].map(|c| format!("{name}.{c}"));
    match ty {
        Type::Rotation => Some(q.to_vec()),
        Type::Frame => {
            let mut cols: Vec<String> = ["x", "y", "z"].map(|c| format!("{name}.{c}")).to_vec();
            cols.extend(q);
            Some(cols)
        }
        _ => None,
    }
}

/// The rotation vector of the quaternion x i + y j + z k + w, normalized (the trace's log
/// map); NaN, a dropout, unless all four are finite and not all zero.
fn quaternion_rotvec(q: &[f64]) -> [f64; 3] {
    let q = nalgebra::Quaternion::new(q[3], q[0], q[1], q[2]);
    if !q.coords.iter().all(|c| c.is_finite()) || q.norm() == 0.0 {
        return [f64::NAN; 3];
    }
    let r = nalgebra::UnitQuaternion::from_quaternion(q).to_rotation_matrix();
    let phi = crate::expr::so3::log(r.matrix());
    [phi[0], phi[1], phi[2]]
}

/// A header names each column once.
fn no_duplicate_columns(file: &str, names: &[&str]) -> Result<(), InputFileError> {
    let f = || file.to_string();
    for (i, n) in names.iter().enumerate() {
        if names[..i].contains(n) {
            return Err(InputFileError::DuplicateColumn {
                file: f(),
                column: n.to_string(),
            });
        }
    }
    Ok(())
}

/// Every input of the task with its columns (and its quaternion columns, if it has them).
fn expected_inputs(inputs: &[InputInfo]) -> Vec<ExpectedInput> {
    inputs
        .iter()
        .enumerate()
        .map(|(i, info)| {
            let ty = info.default.ty();
            let quaternion = quaternion_columns(&info.name, ty);
            (i, ty, value_columns(&info.name, ty), quaternion)
        })
        .collect()
}

/// Every column after `time` is one of an input's.
fn no_unknown_columns(
    file: &str,
    names: &[&str],
    expected: &[ExpectedInput],
) -> Result<(), InputFileError> {
    let f = || file.to_string();
    let mut all: Vec<&str> = Vec::new();
    for (_, _, cols, quaternion) in expected {
        for c in cols.iter().chain(quaternion.iter().flatten()) {
            if !all.contains(&c.as_str()) {
                all.push(c);
            }
        }
    }
    for n in &names[1..] {
        if !all.contains(n) {
            let hint = crate::support::suggest::did_you_mean(n, all.iter().copied())
                .map(|s| format!(" (did you mean `{s}`?)"))
                .unwrap_or_default();
            return Err(InputFileError::UnknownColumn {
                file: f(),
                column: n.to_string(),
                hint,
                known: if all.is_empty() {
                    "none".into()
                } else {
                    all.join(", ")
                },
            });
        }
    }
    Ok(())
}

/// The channels the file has columns for, and a stored row's width: an input's columns all
/// present or all absent, its rotation as a rotation vector or a quaternion, not both.
fn channels_of(
    file: &str,
    names: &[&str],
    inputs: &[InputInfo],
    expected: &[ExpectedInput],
) -> Result<(Vec<Channel>, usize), InputFileError> {
    let f = || file.to_string();
    let mut channels = Vec::new();
    let mut width = 0;
    for (i, ty, rotvec_cols, quaternion_cols) in expected {
        let find = |cols: &[String]| -> Vec<Option<usize>> {
            cols.iter()
                .map(|c| names.iter().position(|n| n == c))
                .collect()
        };
        // Quaternion columns when the file names one of them and no rotation vector
        // column (`name.rx`…): the origin columns of a frame are shared by both.
        let rotvec_found = find(rotvec_cols);
        let shared = if *ty == Type::Frame { 3 } else { 0 };
        let named = |found: &[Option<usize>]| found[shared..].iter().any(Option::is_some);
        let q_named = quaternion_cols.as_ref().is_some_and(|q| named(&find(q)));
        if q_named && named(&rotvec_found) {
            return Err(InputFileError::MixedRotation {
                file: f(),
                input: inputs[*i].name.clone(),
            });
        }
        let quaternion = quaternion_cols.as_ref().filter(|_| q_named);
        let cols = quaternion.unwrap_or(rotvec_cols);
        let found = find(cols);
        if found.iter().all(Option::is_none) {
            continue;
        }
        if found.iter().any(Option::is_none) {
            let missing: Vec<&str> = cols
                .iter()
                .zip(&found)
                .filter(|(_, f)| f.is_none())
                .map(|(c, _)| c.as_str())
                .collect();
            return Err(InputFileError::PartialInput {
                file: f(),
                input: inputs[*i].name.clone(),
                ty: ty.to_string(),
                needed: cols.join(", "),
                missing: missing.join(", "),
            });
        }
        let len = rotvec_cols.len();
        channels.push(Channel {
            input: InputId(*i as u32),
            name: inputs[*i].name.clone(),
            ty: *ty,
            offset: width,
            len,
            source: found.into_iter().flatten().collect(),
            quaternion: quaternion.is_some(),
        });
        width += len;
    }
    Ok((channels, width))
}

/// The rows of a replay file as [`read_rows`] reads them.
struct Rows {
    times: Vec<f64>,
    lines: Vec<usize>,
    dropouts: Vec<(usize, usize, bool)>,
    cells: Vec<f64>,
}

/// Every row: its time (finite and increasing), its channels' cells, and where its
/// non-finite cells (dropouts) are.
fn read_rows(
    file: &str,
    csv: &mut Csv<'_>,
    names: &[&str],
    channels: &[Channel],
) -> Result<Rows, InputFileError> {
    let f = || file.to_string();
    let mut times = Vec::new();
    let mut lines = Vec::new();
    let mut dropouts = Vec::new();
    let mut cells = Vec::new();
    let mut parsed = vec![0.0; names.len()];
    let mut fields = Vec::with_capacity(names.len());
    while let Some(at) = csv.next_row(&mut fields) {
        let Position { row, line } = at.map_err(|e| InputFileError::FieldCount {
            file: f(),
            row: e.row,
            line: e.line,
            found: e.found,
            expected: e.expected,
        })?;
        for (c, text) in fields.iter().enumerate() {
            parsed[c] = if text.is_empty() && c > 0 {
                dropouts.push((times.len(), c, true));
                f64::NAN
            } else {
                text.parse::<f64>().map_err(|_| InputFileError::BadNumber {
                    file: f(),
                    row,
                    line,
                    column: names[c].to_string(),
                    text: text.to_string(),
                })?
            };
        }
        let t = parsed[0];
        let previous = times.last().copied().unwrap_or(f64::NEG_INFINITY);
        if !(t.is_finite() && t > previous) {
            return Err(InputFileError::BadTime {
                file: f(),
                row,
                line,
                t,
                previous,
            });
        }
        for (c, x) in parsed.iter().enumerate().skip(1) {
            if !x.is_finite() && !fields[c].is_empty() {
                dropouts.push((times.len(), c, false));
            }
        }
        times.push(t);
        lines.push(line);
        for ch in channels {
            let values = ch.source.iter().map(|&c| parsed[c]);
            if ch.quaternion {
                let v: Vec<f64> = values.collect();
                let origin = v.len() - 4;
                cells.extend_from_slice(&v[..origin]);
                cells.extend(quaternion_rotvec(&v[origin..]));
            } else {
                cells.extend(values);
            }
        }
    }
    Ok(Rows {
        times,
        lines,
        dropouts,
        cells,
    })
}

/// A recorded input file, ready to be replayed tick by tick.
#[derive(Debug, Clone)]
pub struct InputReplay {
    channels: Vec<Channel>,
    times: Vec<f64>,
    /// Row-major components, `width` per row, grouped by channel (see [`Channel::offset`]), so
    /// that replaying a row reads contiguous slices.
    cells: Vec<f64>,
    width: usize,
    /// The file, its header and each row's line, to say where a dropout was recorded.
    file: String,
    columns: Vec<String>,
    lines: Vec<usize>,
    /// The non-finite cells, (row index, file column, the cell was empty), in row order.
    dropouts: Vec<(usize, usize, bool)>,
}

impl InputReplay {
    /// Parses `text` (named `file` in errors) against the inputs of `ctrl`'s task.
    pub fn from_csv_str<B: QpBackend>(
        file: &str,
        text: &str,
        ctrl: &Controller<B>,
    ) -> Result<InputReplay, InputFileError> {
        let f = || file.to_string();
        let Some(mut csv) = Csv::new(text) else {
            return Err(InputFileError::Empty { file: f() });
        };
        let names: Vec<&str> = csv.header().to_vec();
        if names[0] != "time" {
            return Err(InputFileError::NoTime {
                file: f(),
                found: names[0].to_string(),
            });
        }
        no_duplicate_columns(file, &names)?;
        // Every input's columns, to map the header onto.
        let inputs = ctrl.task().graph().inputs();
        let expected = expected_inputs(inputs);
        no_unknown_columns(file, &names, &expected)?;
        let (channels, width) = channels_of(file, &names, inputs, &expected)?;
        let rows = read_rows(file, &mut csv, &names, &channels)?;
        if rows.times.is_empty() {
            return Err(InputFileError::NoRows { file: f() });
        }
        Ok(InputReplay {
            channels,
            times: rows.times,
            cells: rows.cells,
            width,
            file: f(),
            columns: names.iter().map(|n| n.to_string()).collect(),
            lines: rows.lines,
            dropouts: rows.dropouts,
        })
    }

    /// Reads and parses a file.
    pub fn from_file<B: QpBackend>(
        path: &std::path::Path,
        ctrl: &Controller<B>,
    ) -> Result<InputReplay, InputFileError> {
        let file = path.display().to_string();
        let text =
            crate::support::input_file::read_text(crate::support::input_file::FileKind::Csv, path)
                .map_err(|e| InputFileError::Io {
                    file: file.clone(),
                    message: e.to_string(),
                })?;
        Self::from_csv_str(&file, &text, ctrl)
    }

    /// Names of the inputs the file feeds.
    pub fn inputs(&self) -> Vec<&str> {
        self.channels.iter().map(|c| c.name.as_str()).collect()
    }

    /// The input channels the file feeds.
    pub fn channels(&self) -> impl Iterator<Item = InputId> + '_ {
        self.channels.iter().map(|c| c.input)
    }
}

impl InputSource for InputReplay {
    /// Gives every fed input the row in force at `t`, stamped with the row's time.
    fn poll(&mut self, t: f64, inputs: &mut dyn InputSink) {
        // The row in force: the last with time ≤ t; a tiny slack absorbs k·dt rounding
        // against recorded times.
        let slack = 1e-9 * t.abs().max(1.0);
        let after = self.times.partition_point(|&x| x <= t + slack);
        let Some(r) = after.checked_sub(1) else {
            return;
        };
        let row = &self.cells[r * self.width..(r + 1) * self.width];
        for ch in &self.channels {
            let c = &row[ch.offset..ch.offset + ch.len];
            inputs.set_input(ch.input, self.times[r], value_from_cells(ch.ty, c));
            if c.iter().any(|x| !x.is_finite()) {
                if let Some(note) = self.dropout_note(r, ch) {
                    inputs.note_input(ch.input, note);
                }
            }
        }
    }
}

impl InputReplay {
    /// Where a channel's non-finite sample of row `r` comes from, in the file's words.
    fn dropout_note(&self, r: usize, ch: &Channel) -> Option<String> {
        let first = self.dropouts.partition_point(|d| d.0 < r);
        let cells: Vec<String> = self.dropouts[first..]
            .iter()
            .take_while(|d| d.0 == r)
            .filter(|d| ch.source.contains(&d.1))
            .map(|&(_, c, empty)| {
                let what = if empty {
                    "empty".to_string()
                } else {
                    format!("`{}`", self.cell_text(r, c))
                };
                format!("column `{}` is {what}", self.columns[c])
            })
            .collect();
        (!cells.is_empty()).then(|| {
            format!(
                "{} at recording time {} s ({}, line {})",
                cells.join(", "),
                self.times[r],
                self.file,
                self.lines[r]
            )
        })
    }

    /// A non-finite cell as written: NaN or an infinity (the parse keeps only the value).
    fn cell_text(&self, r: usize, c: usize) -> &'static str {
        let ch = self.channels.iter().find(|ch| ch.source.contains(&c));
        let x = ch.and_then(|ch| {
            let k = ch.source.iter().position(|&s| s == c)?;
            // Quaternion channels store a rotation vector: the cell itself is not kept.
            (!ch.quaternion).then(|| self.cells[r * self.width + ch.offset + k])
        });
        match x {
            Some(x) if x == f64::INFINITY => "inf",
            Some(x) if x == f64::NEG_INFINITY => "-inf",
            Some(_) => "NaN",
            None => "not finite",
        }
    }
}
