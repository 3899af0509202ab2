//! Joint recordings for identification: a CSV with a `time` (or `t`) column and, for every
//! independent joint J of the URDF, `q.J` and `tau.J`; `qd.J` and `qdd.J` are optional
//! (central differences of q, then of q̇, when absent; the first and last rows then have no
//! estimate and are dropped). This is what `tasl run --record torques` writes to scene.csv.
use super::identify::Sample;
use crate::robot::RobotModel;
use crate::support::csv::Csv;
use thiserror::Error;

/// A recording that cannot be read.
#[derive(Debug, Error, PartialEq)]
pub enum RecordingError {
    /// The file is empty.
    #[error("{file}: empty (expected a header with time, q.JOINT and tau.JOINT columns)")]
    Empty {
        /// The file.
        file: String,
    },
    /// A required column is missing.
    #[error("{file}: no column `{column}` (a recording has `time`, and `q.J`, `tau.J` for every joint J of {urdf})")]
    MissingColumn {
        /// The file.
        file: String,
        /// The column.
        column: String,
        /// The URDF.
        urdf: String,
    },
    /// A row has the wrong number of fields.
    #[error("{file}: {source}")]
    Fields {
        /// The file.
        file: String,
        /// The row.
        #[source]
        source: crate::support::csv::FieldCount,
    },
    /// A cell is not a finite number.
    #[error(
        "{file}: row {row} (line {line}), column `{column}`: `{value}` is not a finite number"
    )]
    Value {
        /// The file.
        file: String,
        /// 1-based data row.
        row: usize,
        /// 1-based line.
        line: usize,
        /// The column.
        column: String,
        /// The text.
        value: String,
    },
    /// Time does not increase.
    #[error("{file}: row {row} (line {line}): time {t} s does not increase")]
    Time {
        /// The file.
        file: String,
        /// 1-based data row.
        row: usize,
        /// 1-based line.
        line: usize,
        /// The time.
        t: f64,
    },
    /// Too few rows to differentiate.
    #[error(
        "{file}: {rows} rows; without qd./qdd. columns at least 3 are needed to differentiate q"
    )]
    TooShort {
        /// The file.
        file: String,
        /// Rows read.
        rows: usize,
    },
}

/// One parsed row: time, q, q̇ and q̈ when recorded, τ.
type Row = (f64, Vec<f64>, Option<Vec<f64>>, Option<Vec<f64>>, Vec<f64>);

/// Reads a recording of `model`'s joints from CSV `text` (`file` names it in errors).
pub fn read_recording(
    model: &RobotModel,
    text: &str,
    file: &str,
) -> Result<Vec<Sample>, RecordingError> {
    let mut csv = Csv::new(text).ok_or_else(|| RecordingError::Empty { file: file.into() })?;
    let header: Vec<String> = csv.header().iter().map(|h| h.to_string()).collect();
    let find = |name: &str| header.iter().position(|h| h == name);
    let missing = |column: String| RecordingError::MissingColumn {
        file: file.into(),
        column,
        urdf: model.source().into(),
    };
    let time = find("time")
        .or_else(|| find("t"))
        .ok_or_else(|| missing("time".into()))?;
    let names: Vec<&str> = model
        .independent_joints()
        .iter()
        .map(|&j| model.joints()[j].name.as_str())
        .collect();
    let required = |prefix: &str| -> Result<Vec<usize>, RecordingError> {
        names
            .iter()
            .map(|j| {
                let c = format!("{prefix}.{j}");
                find(&c).ok_or_else(|| missing(c))
            })
            .collect()
    };
    let optional = |prefix: &str| -> Option<Vec<usize>> {
        names
            .iter()
            .map(|j| find(&format!("{prefix}.{j}")))
            .collect()
    };
    let (qc, tc) = (required("q")?, required("tau")?);
    let (qdc, qddc) = (optional("qd"), optional("qdd"));
    let mut rows: Vec<Row> = Vec::new();
    let mut fields = Vec::new();
    while let Some(at) = csv.next_row(&mut fields) {
        let at = at.map_err(|source| RecordingError::Fields {
            file: file.into(),
            source,
        })?;
        let num = |c: usize| -> Result<f64, RecordingError> {
            match fields[c].parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(RecordingError::Value {
                    file: file.into(),
                    row: at.row,
                    line: at.line,
                    column: header[c].clone(),
                    value: fields[c].to_string(),
                }),
            }
        };
        let t = num(time)?;
        if rows.last().is_some_and(|r| t <= r.0) {
            return Err(RecordingError::Time {
                file: file.into(),
                row: at.row,
                line: at.line,
                t,
            });
        }
        let all = |cols: &[usize]| cols.iter().map(|&c| num(c)).collect::<Result<Vec<_>, _>>();
        let qd = qdc.as_deref().map(all).transpose()?;
        let qdd = qddc.as_deref().map(all).transpose()?;
        rows.push((t, all(&qc)?, qd, qdd, all(&tc)?));
    }
    let n = names.len();
    let differentiate = qdc.is_none() || qddc.is_none();
    if differentiate && rows.len() < 3 {
        return Err(RecordingError::TooShort {
            file: file.into(),
            rows: rows.len(),
        });
    }
    // Central differences on a possibly uneven grid: f'(t_k) ≈ (f_{k+1} − f_{k−1})/(t_{k+1} − t_{k−1}).
    let central = |k: usize, f: &dyn Fn(usize) -> Vec<f64>| -> Vec<f64> {
        let (a, b) = (f(k - 1), f(k + 1));
        let dt = rows[k + 1].0 - rows[k - 1].0;
        (0..n).map(|j| (b[j] - a[j]) / dt).collect()
    };
    let qd_at = |k: usize| -> Vec<f64> {
        match &rows[k].2 {
            Some(v) => v.clone(),
            None => central(k, &|i| rows[i].1.clone()),
        }
    };
    // q̈ from recorded q̇ by a central difference, else from q by the three-point second
    // difference (exact for a quadratic q(t), on an uneven grid too).
    let qdd_at = |k: usize| -> Vec<f64> {
        match (&rows[k].3, &rows[k].2) {
            (Some(v), _) => v.clone(),
            (None, Some(_)) => central(k, &|i| rows[i].2.clone().unwrap_or_default()),
            (None, None) => {
                let (h1, h2) = (rows[k].0 - rows[k - 1].0, rows[k + 1].0 - rows[k].0);
                let (a, b, c) = (&rows[k - 1].1, &rows[k].1, &rows[k + 1].1);
                (0..n)
                    .map(|j| 2.0 * ((c[j] - b[j]) / h2 - (b[j] - a[j]) / h1) / (h1 + h2))
                    .collect()
            }
        }
    };
    let range = if differentiate {
        1..rows.len() - 1
    } else {
        0..rows.len()
    };
    let mut samples = Vec::with_capacity(range.len());
    for k in range {
        samples.push(Sample {
            t: rows[k].0,
            q: rows[k].1.clone(),
            qd: qd_at(k),
            qdd: qdd_at(k),
            tau: rows[k].4.clone(),
        });
    }
    Ok(samples)
}
