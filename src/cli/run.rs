//! `tasl run`: run a task on the built-in simulated arm and record a trace.
//!
//! The loop, per tick at `t = k·dt` (k = 0, 1, …):
//! 1. read the arm's joint positions into the controller,
//! 2. `Controller::tick(t)` (timed with the wall clock),
//! 3. write one trace row (positions the tick saw, velocities it commanded, outputs, events),
//! 4. stop if an exit monitor fired, the duration is reached, or too many ticks failed in a row,
//! 5. otherwise command the joint velocities to the arm for `dt` and `Controller::integrate(dt)`
//!    (which advances the feature variables; joints are re-read from the arm next tick).

use clap::Args;
use std::path::PathBuf;
use thiserror::Error;

/// Default run length when neither `--duration` nor the task declares one (s).
pub const DEFAULT_DURATION: f64 = 10.0;
/// Default for `--max-failures`.
pub const DEFAULT_MAX_FAILURES: u64 = 10;
/// Exit code of a run stopped by consecutive solver failures.
pub const EXIT_SOLVER_FAILURES: u8 = 2;

/// Arguments of `tasl run`.
#[derive(Debug, Clone, Args)]
pub struct RunArgs {
    /// The task file to run.
    pub file: PathBuf,
    /// Control period in seconds.
    #[arg(long, default_value_t = 0.001, value_parser = parse_positive)]
    pub dt: f64,
    /// Stop after this many seconds of simulated time [default: the task's declared
    /// duration, else 10].
    #[arg(long, value_parser = parse_positive)]
    pub duration: Option<f64>,
    /// Override a task parameter (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_assignment)]
    pub set: Vec<(String, f64)>,
    /// Initial joint positions by joint name (comma-separated, repeatable); other joints
    /// start at the task's initial values.
    #[arg(long, value_name = "NAME=VALUE,...", value_delimiter = ',', value_parser = parse_assignment)]
    pub q0: Vec<(String, f64)>,
    /// Output directory for trace.csv and summary.json (created if missing).
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Stop the run after this many consecutive failed ticks (0 = never stop for failures).
    #[arg(long, default_value_t = DEFAULT_MAX_FAILURES)]
    pub max_failures: u64,
    /// No progress bar even on a terminal.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Parse a positive finite number (for `--dt`, `--duration`).
pub fn parse_positive(s: &str) -> Result<f64, String> {
    let x: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number"))?;
    if !x.is_finite() || x <= 0.0 {
        return Err(format!("must be a positive finite number, got `{s}`"));
    }
    Ok(x)
}

/// Parse `NAME=VALUE` with a finite numeric value.
pub fn parse_assignment(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| format!("expected NAME=VALUE, got `{s}`"))?;
    let name = name.trim();
    if name.is_empty() {
        return Err(format!("missing name before `=` in `{s}`"));
    }
    let x: f64 = value
        .trim()
        .parse()
        .map_err(|_| format!("`{}` is not a number (in `{s}`)", value.trim()))?;
    if !x.is_finite() {
        return Err(format!(
            "value of `{name}` must be finite, got `{}`",
            value.trim()
        ));
    }
    Ok((name.to_string(), x))
}

/// The closest of `candidates` to `name`, if any is plausibly what was meant.
pub fn did_you_mean<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    let lower = name.to_lowercase();
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        let cl = c.to_lowercase();
        // A prefix or containment match ("elbow" for "elbow_joint") counts as close.
        let d = if cl == lower {
            0
        } else if !lower.is_empty() && (cl.contains(&lower) || lower.contains(&cl)) {
            1
        } else {
            levenshtein(&lower, &cl)
        };
        if best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    let limit = (name.chars().count() / 3).max(2);
    best.filter(|&(d, _)| d <= limit).map(|(_, c)| c)
}

fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        cur[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// Errors of `tasl run` (all reported on stderr with exit code 1).
#[derive(Debug, Error)]
pub enum RunError {
    /// The task file did not load; holds the rendered diagnostics.
    #[error("{0}")]
    Task(String),
    /// `--q0` names a joint the task's robot does not have.
    #[error("--q0: unknown joint `{name}`{}; joints: {}", suggestion.as_ref().map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default(), known.join(", "))]
    UnknownJoint {
        /// The name given.
        name: String,
        /// The closest joint name, if any.
        suggestion: Option<String>,
        /// All joint names.
        known: Vec<String>,
    },
    /// `--q0` given although the task has no robot joints.
    #[error("--q0 given but task `{0}` has no robot joints")]
    NoJoints(String),
    /// `--dt` is larger than the duration.
    #[error("--dt ({dt} s) is longer than the run duration ({duration} s)")]
    DtLongerThanDuration {
        /// Control period.
        dt: f64,
        /// Run duration.
        duration: f64,
    },
    /// The controller could not be built from the task.
    #[error("compiling task `{path}`: {message}")]
    Compile {
        /// Task file.
        path: String,
        /// The compile error.
        message: String,
    },
    /// A file or directory could not be written.
    #[error("{what} `{path}`: {source}")]
    Io {
        /// What was being done.
        what: &'static str,
        /// The path concerned.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The trace could not be written.
    #[error("trace `{path}`: {source}")]
    Trace {
        /// The trace file.
        path: PathBuf,
        /// The trace error.
        source: crate::sim::trace::TraceError,
    },
    /// The arm rejected a command.
    #[error("arm: {0}")]
    Arm(#[from] crate::sim::ArmError),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assignments() {
        assert_eq!(parse_assignment("k=2.5"), Ok(("k".to_string(), 2.5)));
        assert_eq!(
            parse_assignment(" k = -1e-3 "),
            Ok(("k".to_string(), -1e-3))
        );
        assert!(parse_assignment("k").unwrap_err().contains("NAME=VALUE"));
        assert!(parse_assignment("=1").unwrap_err().contains("missing name"));
        assert!(parse_assignment("k=abc")
            .unwrap_err()
            .contains("`abc` is not a number"));
        assert!(parse_assignment("k=NaN").unwrap_err().contains("finite"));
        assert!(parse_assignment("k=inf").unwrap_err().contains("finite"));
    }

    #[test]
    fn positive_numbers() {
        assert_eq!(parse_positive("0.001"), Ok(0.001));
        assert!(parse_positive("0").is_err());
        assert!(parse_positive("-1").is_err());
        assert!(parse_positive("nan").is_err());
        assert!(parse_positive("x").is_err());
    }

    #[test]
    fn suggestions() {
        let joints = [
            "shoulder_pan_joint",
            "shoulder_lift_joint",
            "elbow_joint",
            "wrist_1_joint",
        ];
        assert_eq!(did_you_mean("elbow_jiont", joints), Some("elbow_joint"));
        assert_eq!(did_you_mean("elbow", joints), Some("elbow_joint"));
        assert_eq!(did_you_mean("Wrist_1_Joint", joints), Some("wrist_1_joint"));
        assert_eq!(
            did_you_mean("shoulder_lft_joint", joints),
            Some("shoulder_lift_joint")
        );
        assert_eq!(did_you_mean("gripper", joints), None);
        assert_eq!(levenshtein("kitten", "sitting"), 3);
        assert_eq!(levenshtein("", "abc"), 3);
    }

    #[test]
    fn args_parse_through_clap() {
        use clap::Parser;
        #[derive(Parser)]
        struct T {
            #[command(flatten)]
            run: RunArgs,
        }
        let t = T::try_parse_from([
            "x",
            "a.task",
            "--dt",
            "0.002",
            "--set",
            "k=3",
            "--set",
            "w=0.5",
            "--q0",
            "j1=0.1,j2=-0.2",
            "--q0",
            "j3=1",
        ])
        .unwrap();
        assert_eq!(t.run.dt, 0.002);
        assert_eq!(t.run.set, vec![("k".into(), 3.0), ("w".into(), 0.5)]);
        assert_eq!(
            t.run.q0,
            vec![("j1".into(), 0.1), ("j2".into(), -0.2), ("j3".into(), 1.0)]
        );
        assert_eq!(t.run.out, PathBuf::from("out"));
        assert_eq!(t.run.duration, None);
        assert_eq!(t.run.max_failures, DEFAULT_MAX_FAILURES);
        assert!(T::try_parse_from(["x", "a.task", "--dt", "-1"]).is_err());
        assert!(T::try_parse_from(["x", "a.task", "--q0", "j1"]).is_err());
    }
}
