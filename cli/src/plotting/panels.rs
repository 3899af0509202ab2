//! Choosing a trace's columns for the panels of a plot.

use super::PlotError;
use tasl::metrics::{MetricsError, Table};
use tasl::support::suggest::did_you_mean;

/// One panel: a title and the numeric columns drawn in it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Panel {
    /// The title, e.g. `position`.
    pub title: String,
    /// Column names, in header order.
    pub columns: Vec<String>,
}

/// A vertical marker at a time: a monitor event or a phase change.
#[derive(Clone, Debug, PartialEq)]
pub struct Marker {
    /// Time, s.
    pub time: f64,
    /// The event's name or the new phase.
    pub label: String,
    /// True for a phase change, false for an event.
    pub phase: bool,
}

/// The name of the time column: `time` (a trace) or `t` (a demonstration).
pub fn time_column(table: &Table) -> Result<&'static str, PlotError> {
    ["time", "t"]
        .into_iter()
        .find(|n| table.numbers(n).is_some())
        .ok_or_else(|| PlotError::NoTimeColumn {
            file: table.file().to_path_buf(),
        })
}

/// The panels of seed 002 Figs. 5–6 for `table`, in order: position, orientation, force,
/// moment, ξ, χ, then any other output. A column goes to the first panel whose rule it meets:
///
/// - position: `px`/`py`/`pz`, or a vector or frame output's `.x`/`.y`/`.z`;
/// - orientation: `qx`/`qy`/`qz`/`qw`, or a rotation or frame output's `.rx`/`.ry`/`.rz`;
/// - force: `fx`/`fy`/`fz`, a wrench output's `.fx`/`.fy`/`.fz`, or a name with `force`
///   or starting `f_`;
/// - moment: `mx`/`my`/`mz`, a wrench output's `.tx`/`.ty`/`.tz`, or a name with `moment`
///   or `torque`;
/// - ξ: `xi` (and `out.xi`); χ: `chi` and `chi[k]`;
/// - other: any other numeric column.
///
/// Time, joints (`q.*`, `qdot.*`), feature velocities (`*.dot`) and `phase` are left out.
/// Empty panels are dropped.
pub fn default_panels(table: &Table) -> Result<Vec<Panel>, PlotError> {
    let time = time_column(table)?;
    const TITLES: [&str; 7] = [
        "position",
        "orientation",
        "force",
        "moment",
        "ξ",
        "χ",
        "other",
    ];
    let mut columns: Vec<Vec<String>> = vec![Vec::new(); TITLES.len()];
    for name in table.numeric_names() {
        let lower = name.to_ascii_lowercase();
        if name == time
            || name.starts_with("q.")
            || name.starts_with("qdot.")
            || name.ends_with(".dot")
            || lower == "phase"
        {
            continue;
        }
        let suffix = lower.rsplit_once('.').map(|(_, s)| s);
        let base = lower.strip_prefix("out.").unwrap_or(&lower);
        let panel = if matches!(base, "px" | "py" | "pz") || matches!(suffix, Some("x" | "y" | "z"))
        {
            0
        } else if matches!(base, "qx" | "qy" | "qz" | "qw")
            || matches!(suffix, Some("rx" | "ry" | "rz"))
        {
            1
        } else if matches!(base, "fx" | "fy" | "fz")
            || matches!(suffix, Some("fx" | "fy" | "fz"))
            || base.contains("force")
            || base.starts_with("f_")
        {
            2
        } else if matches!(base, "mx" | "my" | "mz")
            || matches!(suffix, Some("tx" | "ty" | "tz"))
            || base.contains("moment")
            || base.contains("torque")
        {
            3
        } else if base == "xi" {
            4
        } else if base == "chi" || base.starts_with("chi[") {
            5
        } else {
            6
        };
        columns[panel].push(name.to_string());
    }
    let panels: Vec<Panel> = TITLES
        .iter()
        .zip(columns)
        .filter(|(_, c)| !c.is_empty())
        .map(|(t, c)| Panel {
            title: t.to_string(),
            columns: c,
        })
        .collect();
    if panels.is_empty() {
        return Err(PlotError::NothingToPlot {
            file: table.file().to_path_buf(),
        });
    }
    Ok(panels)
}

/// Panels from `--columns` arguments: each argument is one panel, a comma-separated list of
/// column names or patterns with `*` (any characters), e.g. `tcp_position.*,xi`.
pub fn panels_from_patterns(table: &Table, patterns: &[String]) -> Result<Vec<Panel>, PlotError> {
    time_column(table)?;
    let mut panels = Vec::new();
    for arg in patterns {
        let mut columns: Vec<String> = Vec::new();
        for pattern in arg.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let matched: Vec<&String> = table
                .names()
                .iter()
                .filter(|n| glob_match(pattern, n))
                .collect();
            if matched.is_empty() {
                let hint = if pattern.contains('*') {
                    None
                } else {
                    did_you_mean(pattern, table.names().iter().map(String::as_str))
                };
                return Err(MetricsError::UnknownColumn {
                    file: table.file().to_path_buf(),
                    column: pattern.to_string(),
                    hint: hint.map(str::to_string),
                }
                .into());
            }
            for name in matched {
                if table.numbers(name).is_none() {
                    // A pattern may sweep over `event`; a column named alone must have numbers.
                    if pattern.contains('*') {
                        continue;
                    }
                    let file = table.file().to_path_buf();
                    return Err(if table.text(name).is_some() {
                        MetricsError::TextColumn {
                            file,
                            column: name.clone(),
                        }
                    } else {
                        MetricsError::EmptyEpisode {
                            file,
                            signal: name.clone(),
                        }
                    }
                    .into());
                }
                if !columns.contains(name) {
                    columns.push(name.clone());
                }
            }
        }
        if !columns.is_empty() {
            panels.push(Panel {
                title: arg.clone(),
                columns,
            });
        }
    }
    if panels.is_empty() {
        return Err(PlotError::NothingToPlot {
            file: table.file().to_path_buf(),
        });
    }
    Ok(panels)
}

/// Whether `name` matches `pattern`, where `*` matches any run of characters.
fn glob_match(pattern: &str, name: &str) -> bool {
    let parts: Vec<&str> = pattern.split('*').collect();
    if parts.len() == 1 {
        return pattern == name;
    }
    let (first, last) = (parts[0], parts[parts.len() - 1]);
    if !name.starts_with(first) || name.len() < first.len() + last.len() {
        return false;
    }
    let mut rest = &name[first.len()..name.len() - last.len()];
    if !name.ends_with(last) {
        return false;
    }
    for part in &parts[1..parts.len() - 1] {
        match rest.find(part) {
            Some(i) => rest = &rest[i + part.len()..],
            None => return false,
        }
    }
    true
}

/// The markers of `table`: each tick's events (the `event` column, names separated by `;`)
/// and each change of a `phase` column (numbers or text) after its first row.
pub fn markers(table: &Table) -> Result<Vec<Marker>, PlotError> {
    let time = table.numbers(time_column(table)?).expect("time is numeric");
    let mut out = Vec::new();
    if let Some(events) = table.text("event") {
        for (t, e) in time.iter().zip(events) {
            for name in e.split(';').map(str::trim).filter(|n| !n.is_empty()) {
                out.push(Marker {
                    time: *t,
                    label: name.to_string(),
                    phase: false,
                });
            }
        }
    }
    let phase: Option<Vec<String>> = table
        .names()
        .iter()
        .find(|n| n.eq_ignore_ascii_case("phase"))
        .and_then(|n| {
            table.text(n).map(|t| t.to_vec()).or_else(|| {
                table
                    .numbers(n)
                    .map(|x| x.iter().map(|v| format!("{v}")).collect())
            })
        });
    if let Some(phase) = phase {
        for k in 1..phase.len() {
            if phase[k] != phase[k - 1] {
                out.push(Marker {
                    time: time[k],
                    label: phase[k].clone(),
                    phase: true,
                });
            }
        }
    }
    out.retain(|m| m.time.is_finite());
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn globs() {
        assert!(glob_match("chi*", "chi[0]"));
        assert!(glob_match("*.x", "tcp.x"));
        assert!(glob_match("a*b*c", "aXbYc"));
        assert!(!glob_match("a*b*c", "aXc"));
        assert!(!glob_match("ab*ba", "aba"));
        assert!(glob_match("xi", "xi"));
    }

    #[test]
    fn default_panels_follow_the_figures() {
        let t = Table::parse(
            Path::new("x.csv"),
            "time,q.a,qdot.a,xi,chi[0],xi.dot,p.x,p.y,p.z,w.fx,w.fy,w.fz,w.tx,w.ty,w.tz,err,event\n\
             0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,\n",
        )
        .unwrap();
        let p = default_panels(&t).unwrap();
        let titles: Vec<&str> = p.iter().map(|p| p.title.as_str()).collect();
        assert_eq!(titles, ["position", "force", "moment", "ξ", "χ", "other"]);
        assert_eq!(p[0].columns, ["p.x", "p.y", "p.z"]);
        assert_eq!(p[5].columns, ["err"]);
    }

    #[test]
    fn markers_from_events_and_phases() {
        let t = Table::parse(
            Path::new("x.csv"),
            "time,phase,event\n0,approach,\n1,approach,a;b\n2,contact,\n",
        )
        .unwrap();
        let m = markers(&t).unwrap();
        let got: Vec<(f64, &str, bool)> = m
            .iter()
            .map(|m| (m.time, m.label.as_str(), m.phase))
            .collect();
        assert_eq!(
            got,
            [(1.0, "a", false), (1.0, "b", false), (2.0, "contact", true)]
        );
    }
}
