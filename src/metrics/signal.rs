//! The signal of one episode: a named column, or the force norm.

use super::table::Column;
use super::{MetricsError, Table};
use std::path::{Path, PathBuf};

/// Which signal to take from a recording.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SignalChoice {
    /// The norm of the force: columns `fx`, `fy`, `fz` (a demonstration, any case), or
    /// `NAME.fx`, `NAME.fy`, `NAME.fz` of the one wrench output of a trace.
    ForceNorm,
    /// A column by name; if there is none, the norm of `NAME.x`, `NAME.y`, `NAME.z` (a vector
    /// output) or of `NAME.fx`, `NAME.fy`, `NAME.fz` (a wrench output's force).
    Column(String),
}

/// One recording's signal.
#[derive(Clone, Debug, PartialEq)]
pub struct Episode {
    /// The file.
    pub source: PathBuf,
    /// What was taken, e.g. `‖(fx, fy, fz)‖` or `f_normal`.
    pub signal: String,
    /// The finite values, in row order (rows with an empty or non-finite value are left out).
    pub values: Vec<f64>,
    /// Rows left out.
    pub skipped: usize,
}

impl Episode {
    /// Reads `path` and takes `choice` from it.
    pub fn load(path: &Path, choice: &SignalChoice) -> Result<Episode, MetricsError> {
        episode_signal(&Table::load(path)?, choice)
    }
}

/// Takes the signal `choice` out of `table`.
pub fn episode_signal(table: &Table, choice: &SignalChoice) -> Result<Episode, MetricsError> {
    let (signal, columns) = match choice {
        SignalChoice::ForceNorm => force_columns(table)?,
        SignalChoice::Column(name) => named_columns(table, name)?,
    };
    let cols: Vec<&[f64]> = columns
        .iter()
        .map(|c| table.numbers(c).expect("chosen columns are numeric"))
        .collect();
    let mut values = Vec::with_capacity(table.rows());
    let mut skipped = 0;
    for r in 0..table.rows() {
        let v = if cols.len() == 1 {
            cols[0][r]
        } else {
            cols.iter().map(|c| c[r] * c[r]).sum::<f64>().sqrt()
        };
        if v.is_finite() {
            values.push(v);
        } else {
            skipped += 1;
        }
    }
    if values.is_empty() {
        return Err(MetricsError::EmptyEpisode {
            file: table.file().to_path_buf(),
            signal,
        });
    }
    Ok(Episode {
        source: table.file().to_path_buf(),
        signal,
        values,
        skipped,
    })
}

fn is_numeric(table: &Table, name: &str) -> bool {
    table.numbers(name).is_some()
}

fn norm_name(columns: &[String]) -> String {
    format!("‖({})‖", columns.join(", "))
}

/// The three columns `prefix` + each suffix, if all are numeric.
fn triple(table: &Table, prefix: &str, suffixes: [&str; 3]) -> Option<Vec<String>> {
    let cols: Vec<String> = suffixes.iter().map(|s| format!("{prefix}{s}")).collect();
    cols.iter().all(|c| is_numeric(table, c)).then_some(cols)
}

fn force_columns(table: &Table) -> Result<(String, Vec<String>), MetricsError> {
    // A demonstration's fx, fy, fz, in any case.
    let find = |want: &str| {
        table
            .numeric_names()
            .find(|n| n.eq_ignore_ascii_case(want))
            .map(str::to_string)
    };
    if let (Some(x), Some(y), Some(z)) = (find("fx"), find("fy"), find("fz")) {
        let cols = vec![x, y, z];
        return Ok((norm_name(&cols), cols));
    }
    // A trace's wrench outputs: NAME.fx, NAME.fy, NAME.fz.
    let prefixes: Vec<&str> = table
        .numeric_names()
        .filter_map(|n| n.strip_suffix(".fx"))
        .filter(|p| triple(table, &format!("{p}."), ["fx", "fy", "fz"]).is_some())
        .collect();
    match prefixes.as_slice() {
        [p] => {
            let cols = triple(table, &format!("{p}."), ["fx", "fy", "fz"]).expect("checked");
            Ok((norm_name(&cols), cols))
        }
        [] => Err(MetricsError::NoForceColumns {
            file: table.file().to_path_buf(),
            candidates: table
                .numeric_names()
                .filter(|n| !n.starts_with("q.") && !n.starts_with("qdot."))
                .filter(|n| *n != "time" && *n != "t")
                .take(8)
                .map(str::to_string)
                .collect(),
        }),
        _ => Err(MetricsError::AmbiguousForce {
            file: table.file().to_path_buf(),
            prefixes: prefixes.iter().map(|p| p.to_string()).collect(),
        }),
    }
}

fn named_columns(table: &Table, name: &str) -> Result<(String, Vec<String>), MetricsError> {
    if is_numeric(table, name) {
        return Ok((name.to_string(), vec![name.to_string()]));
    }
    for suffixes in [[".x", ".y", ".z"], [".fx", ".fy", ".fz"]] {
        if let Some(cols) = triple(table, name, suffixes) {
            return Ok((format!("‖{name}‖"), cols));
        }
    }
    match table.column(name) {
        Some(Column::Text(_)) => Err(MetricsError::TextColumn {
            file: table.file().to_path_buf(),
            column: name.to_string(),
        }),
        Some(_) => Err(MetricsError::EmptyEpisode {
            file: table.file().to_path_buf(),
            signal: name.to_string(),
        }),
        None => Err(table.unknown_column(name)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> Table {
        Table::parse(Path::new("x.csv"), text).unwrap()
    }

    #[test]
    fn force_norm_of_a_demonstration_and_of_a_wrench_output() {
        let e = episode_signal(&table("t,Fx,fy,fz\n0,3,4,0\n"), &SignalChoice::ForceNorm);
        assert_eq!(e.unwrap().values, [5.0]);
        let t = table("time,w.fx,w.fy,w.fz,w.tx,w.ty,w.tz,event\n0,0,3,4,1,1,1,\n1,,,,,,,\n");
        let e = episode_signal(&t, &SignalChoice::ForceNorm).unwrap();
        assert_eq!((e.values, e.skipped), (vec![5.0], 1));
        let e = episode_signal(&t, &SignalChoice::Column("w".into())).unwrap();
        assert_eq!(e.values, [5.0]);
    }

    #[test]
    fn unknown_and_missing_columns_are_errors() {
        let t = table("time,f_normal,event\n0,1,\n1,2,hit\n");
        let e = episode_signal(&t, &SignalChoice::Column("f_norml".into())).unwrap_err();
        assert!(e.to_string().contains("did you mean `f_normal`"), "{e}");
        let e = episode_signal(&t, &SignalChoice::ForceNorm).unwrap_err();
        assert!(e.to_string().contains("f_normal"), "{e}");
        let e = episode_signal(&t, &SignalChoice::Column("event".into())).unwrap_err();
        assert!(e.to_string().contains("`event` is text"), "{e}");
    }
}
