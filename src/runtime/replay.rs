//! Recorded input channels replayed into a run (`tasl run --inputs FILE.csv`).
//!
//! The file is read by [`crate::csv`] (comma, tab or semicolon separated, quotes allowed). It
//! has a `time` column and one column per component of each input it feeds, named as
//! the trace names values: a scalar `name`, a vector `name.x/.y/.z`, a rotation as its rotation
//! vector `name.rx/.ry/.rz`, a frame `name.x … name.rz`, a twist `name.vx … name.wz`, a wrench
//! `name.fx … name.tz`. Inputs the file does not name keep their declared defaults.
//!
//! Replay is a zero-order hold: at tick time t every input takes the last row with
//! `time ≤ t`, stamped with that row's time; before the first row it keeps its default. A
//! sensor dropout is written as an empty cell, `nan` or an infinity. Dropouts and staleness are
//! judged by the [`Stepper`]'s watchdog, as for any live source: a dropout makes the tick
//! command zero velocity naming the input, and with a timeout on the channel a row older than
//! the timeout is stale, so a dead sensor stops the arm instead of holding its last value.

use super::robot::InputSource;
use super::stepper::Stepper;
use super::trace::{value_columns, value_from_cells};
use crate::control::Controller;
use crate::csv::{Csv, Position};
use crate::expr::{InputId, Type};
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
}

impl InputReplay {
    /// Parses `text` (named `file` in errors) against the inputs of `ctrl`'s task.
    pub fn from_csv_str(
        file: &str,
        text: &str,
        ctrl: &Controller,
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
        for (i, n) in names.iter().enumerate() {
            if names[..i].contains(n) {
                return Err(InputFileError::DuplicateColumn {
                    file: f(),
                    column: n.to_string(),
                });
            }
        }
        // Every input's columns, to map the header onto.
        let inputs = ctrl.task().graph().inputs();
        let expected: Vec<(usize, Type, Vec<String>)> = inputs
            .iter()
            .enumerate()
            .map(|(i, info)| {
                let ty = info.default.ty();
                (i, ty, value_columns(&info.name, ty))
            })
            .collect();
        let all: Vec<&str> = expected
            .iter()
            .flat_map(|(_, _, c)| c.iter().map(String::as_str))
            .collect();
        for n in &names[1..] {
            if !all.contains(n) {
                let hint = crate::suggest::did_you_mean(n, all.iter().copied())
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
        let mut channels = Vec::new();
        // File column of every stored component, channel by channel.
        let mut order = Vec::new();
        for (i, ty, cols) in &expected {
            let found: Vec<Option<usize>> = cols
                .iter()
                .map(|c| names.iter().position(|n| n == c))
                .collect();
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
            channels.push(Channel {
                input: InputId(*i as u32),
                name: inputs[*i].name.clone(),
                ty: *ty,
                offset: order.len(),
                len: cols.len(),
            });
            order.extend(found.into_iter().flatten());
        }
        let mut times = Vec::new();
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
            times.push(t);
            cells.extend(order.iter().map(|&c| parsed[c]));
        }
        if times.is_empty() {
            return Err(InputFileError::NoRows { file: f() });
        }
        Ok(InputReplay {
            channels,
            times,
            cells,
            width: order.len(),
        })
    }

    /// Reads and parses a file.
    pub fn from_file(
        path: &std::path::Path,
        ctrl: &Controller,
    ) -> Result<InputReplay, InputFileError> {
        let file = path.display().to_string();
        let text =
            crate::input_file::read_text(crate::input_file::FileKind::Csv, path).map_err(|e| {
                InputFileError::Io {
                    file: file.clone(),
                    message: e.to_string(),
                }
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
    fn poll(&mut self, t: f64, inputs: &mut Stepper) {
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
        }
    }
}
