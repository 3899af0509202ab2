//! Replaying a joint trajectory (the CSV `tasl retarget` writes: `time,q.J1,q.J2,…`) on a
//! robot: `tasl run TASK --follow Q.csv`.
//!
//! At each tick the trajectory is interpolated linearly in time and fed into scalar inputs of
//! the task: `q_ref_J` with the position of joint J and `qd_ref_J` with the trajectory's
//! velocity there (the slope of the segment), for the joints whose inputs the task declares.
//! A task follows it with one velocity constraint per joint,
//! `velocity q_J = qd_ref_J + k (q_ref_J − q_J)`: the velocity fed forward, the position error
//! decaying at rate k (tasks/follow_ur5e.task). Before the first row the trajectory holds its
//! first row, after the last row its last row at zero velocity.
use crate::expr::{InputId, InputInfo, Value};
use crate::runtime::{InputSink, InputSource};
use crate::support::csv::Csv;
use std::path::Path;
use thiserror::Error;

/// Problems with a joint trajectory file, naming the file and, where it applies, the row.
#[derive(Debug, Error, PartialEq)]
pub enum JointTrajectoryError {
    /// The file cannot be read.
    #[error("{file}: cannot read: {message}")]
    Io {
        /// The file.
        file: String,
        /// The I/O error.
        message: String,
    },
    /// No header, or its first column is not `time`.
    #[error("{file}: line 1: expected a header `time,q.JOINT,…`")]
    Header {
        /// The file.
        file: String,
    },
    /// A column that is not `q.JOINT`.
    #[error("{file}: line 1: column `{column}` is not `q.JOINT`")]
    Column {
        /// The file.
        file: String,
        /// The column.
        column: String,
    },
    /// No column feeds an input of the task.
    #[error("{file}: the task has none of the inputs q_ref_JOINT / qd_ref_JOINT for the file's joints ({joints})")]
    NoInputs {
        /// The file.
        file: String,
        /// The file's joints.
        joints: String,
    },
    /// An input of the wrong type.
    #[error("input `{0}` must be a scalar to take a joint trajectory")]
    NotScalar(String),
    /// A row that does not parse or whose time does not increase.
    #[error("{file}: row {row} (line {line}): {message}")]
    Row {
        /// The file.
        file: String,
        /// 1-based data row.
        row: usize,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// Fewer than one row.
    #[error("{file}: no data rows")]
    Empty {
        /// The file.
        file: String,
    },
}

/// A joint trajectory fed into `q_ref_J` / `qd_ref_J` inputs (see the module docs).
#[derive(Debug, Clone)]
pub(crate) struct JointTrajectory {
    joints: Vec<String>,
    t: Vec<f64>,
    q: Vec<Vec<f64>>,
    /// Per joint column: the position and velocity inputs, if the task has them.
    feeds: Vec<(Option<InputId>, Option<InputId>)>,
}

impl JointTrajectory {
    /// Reads `path` and matches its joints to the task's `inputs`
    /// ([`crate::expr::ExprGraph::inputs`]).
    pub fn from_file(
        path: &Path,
        inputs: &[InputInfo],
    ) -> Result<JointTrajectory, JointTrajectoryError> {
        let file = path.display().to_string();
        let text =
            crate::support::input_file::read_text(crate::support::input_file::FileKind::Csv, path)
                .map_err(|e| JointTrajectoryError::Io {
                    file: file.clone(),
                    message: e.to_string(),
                })?;
        JointTrajectory::from_text(&file, &text, inputs)
    }

    /// Parses the text of a trajectory file named `file`.
    pub fn from_text(
        file: &str,
        text: &str,
        inputs: &[InputInfo],
    ) -> Result<JointTrajectory, JointTrajectoryError> {
        let header_error = || JointTrajectoryError::Header {
            file: file.to_string(),
        };
        let mut csv = Csv::new(text).ok_or_else(header_error)?;
        let header: Vec<&str> = csv.header().to_vec();
        if header.first() != Some(&"time") {
            return Err(header_error());
        }
        let mut joints = Vec::new();
        for c in &header[1..] {
            let j = c
                .strip_prefix("q.")
                .ok_or_else(|| JointTrajectoryError::Column {
                    file: file.to_string(),
                    column: c.to_string(),
                })?;
            joints.push(j.to_string());
        }
        let scalar = |name: String| -> Result<Option<InputId>, JointTrajectoryError> {
            match inputs.iter().position(|i| i.name == name) {
                None => Ok(None),
                Some(i) if inputs[i].default.as_scalar().is_some() => Ok(Some(InputId(i as u32))),
                Some(_) => Err(JointTrajectoryError::NotScalar(name)),
            }
        };
        let mut feeds = Vec::new();
        for j in &joints {
            feeds.push((
                scalar(format!("q_ref_{j}"))?,
                scalar(format!("qd_ref_{j}"))?,
            ));
        }
        if feeds.iter().all(|(p, v)| p.is_none() && v.is_none()) {
            return Err(JointTrajectoryError::NoInputs {
                file: file.to_string(),
                joints: joints.join(", "),
            });
        }
        let (mut t, mut q) = (Vec::new(), Vec::new());
        let mut fields = Vec::new();
        while let Some(at) = csv.next_row(&mut fields) {
            let row_error = |row: usize, line: usize, message: String| JointTrajectoryError::Row {
                file: file.to_string(),
                row,
                line,
                message,
            };
            let at = at.map_err(|e| {
                row_error(
                    e.row,
                    e.line,
                    format!("{} fields, expected {}", e.found, e.expected),
                )
            })?;
            let mut values = Vec::with_capacity(fields.len());
            for (c, f) in fields.iter().enumerate() {
                match f.parse::<f64>() {
                    Ok(v) if v.is_finite() => values.push(v),
                    _ => {
                        return Err(row_error(
                            at.row,
                            at.line,
                            format!("column `{}`: `{f}` is not a finite number", header[c]),
                        ))
                    }
                }
            }
            if let Some(&last) = t.last() {
                if values[0] <= last {
                    return Err(row_error(
                        at.row,
                        at.line,
                        format!("time {} is not after the previous row's {last}", values[0]),
                    ));
                }
            }
            t.push(values[0]);
            q.push(values[1..].to_vec());
        }
        if t.is_empty() {
            return Err(JointTrajectoryError::Empty {
                file: file.to_string(),
            });
        }
        Ok(JointTrajectory {
            joints,
            t,
            q,
            feeds,
        })
    }

    /// The task inputs the trajectory feeds (`q_ref_J`, `qd_ref_J`).
    pub fn inputs(&self) -> impl Iterator<Item = InputId> + '_ {
        self.feeds
            .iter()
            .flat_map(|(q, qd)| q.iter().chain(qd).copied())
    }

    /// The joints of the file, in its column order.
    pub fn joints(&self) -> &[String] {
        &self.joints
    }

    /// The first row's positions (the start of the trajectory).
    pub fn start(&self) -> &[f64] {
        &self.q[0]
    }

    /// Position and velocity of joint column `j` at time `t`.
    pub fn at(&self, j: usize, t: f64) -> (f64, f64) {
        let i = self.t.partition_point(|&s| s <= t);
        if i == 0 {
            return (self.q[0][j], 0.0);
        }
        if i == self.t.len() {
            return (self.q[i - 1][j], 0.0);
        }
        let (t0, t1) = (self.t[i - 1], self.t[i]);
        let (q0, q1) = (self.q[i - 1][j], self.q[i][j]);
        let slope = (q1 - q0) / (t1 - t0);
        (q0 + slope * (t - t0), slope)
    }
}

impl InputSource for JointTrajectory {
    fn poll(&mut self, t: f64, inputs: &mut dyn InputSink) {
        for j in 0..self.joints.len() {
            let (q, qd) = self.at(j, t);
            let (p, v) = self.feeds[j];
            if let Some(p) = p {
                inputs.set_input(p, t, Value::Scalar(q));
            }
            if let Some(v) = v {
                inputs.set_input(v, t, Value::Scalar(qd));
            }
        }
    }
}
