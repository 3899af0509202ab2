//! The `summary.json` record of a run.

use super::stats::TimingStats;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt;

/// Why a run stopped.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StopReason {
    /// The requested duration elapsed.
    Duration,
    /// An exit monitor fired; holds the monitor name.
    Monitor(String),
    /// Too many consecutive tick failures; holds the last failure's message.
    SolverFailures(String),
}

impl StopReason {
    /// True for the stops that count as a normal end of the run (exit code 0).
    pub fn is_normal(&self) -> bool {
        !matches!(self, StopReason::SolverFailures(_))
    }
}

impl fmt::Display for StopReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StopReason::Duration => write!(f, "duration"),
            StopReason::Monitor(m) => write!(f, "monitor:{m}"),
            StopReason::SolverFailures(e) => write!(f, "error: {e}"),
        }
    }
}

/// Contents of `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// The task file that was run.
    pub task: String,
    /// Number of control ticks (= trace rows).
    pub ticks: u64,
    /// `"duration"`, `"monitor:<name>"` or `"error: <reason>"`.
    pub stop_reason: String,
    /// Time stamp of the last tick (s).
    pub sim_time_s: f64,
    /// Control period (s).
    pub dt: f64,
    /// Duration limit the run was given (s).
    pub duration_s: f64,
    /// Wall-clock time of `Controller::tick` (µs); `null` if no tick ran.
    pub tick_us: Option<TimingStats>,
    /// Ticks whose QP (or evaluation) failed; the controller commanded zero velocity there.
    pub solver_failures: u64,
    /// Message of the first tick failure, if any.
    pub first_failure: Option<String>,
    /// How many ticks each monitor event fired on, by event name.
    pub events: BTreeMap<String, u64>,
}

impl Summary {
    /// The summary as pretty-printed JSON. Every number in it is finite by construction
    /// (serde_json would write a non-finite f64 as `null`, never as `NaN`).
    pub fn to_json(&self) -> String {
        // Serializing plain structs of numbers, strings and maps cannot fail.
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stop_reason_strings() {
        assert_eq!(StopReason::Duration.to_string(), "duration");
        assert_eq!(
            StopReason::Monitor("done".into()).to_string(),
            "monitor:done"
        );
        assert_eq!(
            StopReason::SolverFailures("QP infeasible".into()).to_string(),
            "error: QP infeasible"
        );
        assert!(StopReason::Duration.is_normal());
        assert!(StopReason::Monitor("x".into()).is_normal());
        assert!(!StopReason::SolverFailures("x".into()).is_normal());
    }

    #[test]
    fn json_has_the_documented_keys() {
        let s = Summary {
            task: "a.task".into(),
            ticks: 3,
            stop_reason: StopReason::Monitor("m".into()).to_string(),
            sim_time_s: 0.002,
            dt: 0.001,
            duration_s: 10.0,
            tick_us: TimingStats::from_samples(&[1.0, 2.0, 3.0]),
            solver_failures: 0,
            first_failure: None,
            events: BTreeMap::from([("e".to_string(), 2)]),
        };
        let v: serde_json::Value = serde_json::from_str(&s.to_json()).unwrap();
        assert_eq!(v["ticks"], 3);
        assert_eq!(v["stop_reason"], "monitor:m");
        assert_eq!(v["sim_time_s"], 0.002);
        assert_eq!(v["tick_us"]["median"], 2.0);
        assert_eq!(v["tick_us"]["p99"], 3.0);
        assert_eq!(v["tick_us"]["max"], 3.0);
        assert_eq!(v["solver_failures"], 0);
        assert_eq!(v["events"]["e"], 2);
    }
}
