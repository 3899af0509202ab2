//! The `summary.json` record of a run.

use super::runner::{Observer, RecordError};
use super::stats::TimingStats;
use super::{Step, Stepper};
use crate::solver::QpBackend;
use serde::Serialize;
use std::collections::BTreeMap;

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
    /// Solves in which the active-set fast path failed and Clarabel solved instead.
    pub solver_fallbacks: u64,
    /// The largest distance the final projection onto the velocity bounds moved a command (how
    /// far the solver's answer was outside them; the commands meet them exactly).
    pub max_box_projection: f64,
    /// The ticks on which the acceleration or braking rows shaped the motion; absent when the
    /// task has no acceleration limits (`limits acceleration off`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub acceleration_shaped: Option<AccelerationSummary>,
    /// Failed ticks by reason code (see [`super::FailureReason::code`]); empty when none failed.
    pub failures_by_reason: BTreeMap<String, u64>,
    /// Message of the first tick failure, if any.
    pub first_failure: Option<String>,
    /// How many ticks each monitor event fired on, by event name.
    pub events: BTreeMap<String, u64>,
    /// The phases the run went through, in order, each with the time it was entered; absent
    /// for a task without phases.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub phases: Vec<PhaseEntry>,
    /// The link to a network robot (`--robot udp://…`); absent for the simulated arm.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub link: Option<LinkSummary>,
    /// Real-time pacing of a network run in real time; absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub realtime: Option<PacingSummary>,
    /// Quantities of the simulated scene recorded every step (`--record` with `--robot
    /// mujoco`), by object and quantity: success measured from the simulation, not from the
    /// task. Absent when nothing is recorded.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub scene: BTreeMap<String, BTreeMap<String, SeriesStats>>,
    /// Warnings raised while running (e.g. a learned model generating values far outside its
    /// demonstrations); absent when there are none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

/// One entry of the phase sequence of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PhaseEntry {
    /// The phase's name.
    pub phase: String,
    /// Time of the tick that entered it (s).
    pub time_s: f64,
}

/// First, last, smallest and largest value of a recorded series.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SeriesStats {
    /// The first value.
    pub initial: f64,
    /// The last value.
    #[serde(rename = "final")]
    pub last: f64,
    /// The smallest value.
    pub min: f64,
    /// The largest value.
    pub max: f64,
}

impl SeriesStats {
    /// The statistics of `values`; `None` if it is empty.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<SeriesStats> {
        let mut it = values.into_iter();
        let first = it.next()?;
        let mut s = SeriesStats {
            initial: first,
            last: first,
            min: first,
            max: first,
        };
        for v in it {
            s.last = v;
            s.min = s.min.min(v);
            s.max = s.max.max(v);
        }
        Some(s)
    }
}

/// Counters of the link to a network robot, for `summary.json`.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct LinkSummary {
    /// States used.
    pub received: u64,
    /// States discarded as late, duplicated or reordered.
    pub late_or_duplicate: u64,
    /// Datagrams that could not be decoded, or from another session or address.
    pub malformed: u64,
    /// States never seen (gaps in the robot's sequence).
    pub missing: u64,
    /// States superseded by a newer one before they were used.
    pub superseded: u64,
    /// Round trip COMMAND → STATE from the echoed time stamps (µs); `null` if none measured.
    pub round_trip_us: Option<TimingStats>,
}

/// Real-time pacing of a run, for `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PacingSummary {
    /// Ticks whose command left more than one period after their state arrived, or before
    /// which a robot cycle went unanswered (a state superseded before it was used).
    pub deadline_misses: u64,
    /// |interval between consecutive ticks − dt| (µs).
    pub period_error_us: Option<TimingStats>,
    /// Time from a state's arrival to the command answering it, i.e. the tick without the
    /// waiting (µs).
    pub compute_us: Option<TimingStats>,
}

/// How often the acceleration limits shaped a run's motion: the ticks on which an acceleration
/// or braking row bound a joint's command (it lay on an end of its velocity box those rows
/// moved inside what the velocity and position limits alone allow). On those ticks the motion
/// is not the instantaneous response the task's rows ask for (an eTaSL-style velocity target
/// or first-order decay is reached after a ramp).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct AccelerationSummary {
    /// Ticks on which any joint's command was shaped.
    pub ticks: u64,
    /// By joint, for the joints that were shaped at least once.
    pub joints: BTreeMap<String, ShapedJoint>,
}

/// How often the acceleration limits shaped one joint's command.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ShapedJoint {
    /// Ticks on which its command was shaped.
    pub ticks: u64,
    /// Time of the first of them (s).
    pub first_s: f64,
}

impl AccelerationSummary {
    /// The one line `tasl run` prints when the acceleration limits shaped the motion, e.g.
    /// "acceleration limits shaped 212 ticks (elbow_joint from 0.000 s); `limits acceleration
    /// off` for eTaSL's instantaneous response"; `None` when they never did. The joint named is
    /// the first shaped (the most often shaped among those first).
    pub fn message(&self) -> Option<String> {
        let (name, first) = self.joints.iter().min_by(|a, b| {
            a.1.first_s
                .total_cmp(&b.1.first_s)
                .then(b.1.ticks.cmp(&a.1.ticks))
        })?;
        let others = match self.joints.len() - 1 {
            0 => String::new(),
            1 => " and 1 other joint".to_string(),
            n => format!(" and {n} other joints"),
        };
        Some(format!(
            "acceleration limits shaped {} tick{} ({name} from {:.3} s{others}); `limits \
             acceleration off` for eTaSL's instantaneous response",
            self.ticks,
            if self.ticks == 1 { "" } else { "s" },
            first.first_s
        ))
    }
}

/// Observer counting, per joint, the ticks on which the acceleration or braking rows shaped
/// the command ([`TickReport::acceleration_shaped`](crate::control::TickReport)), for
/// [`Summary::acceleration_shaped`] and the line `tasl run` prints.
#[derive(Debug, Clone)]
pub struct AccelerationTally {
    /// The joint's name by variable index (`None` for other variables).
    names: Vec<Option<String>>,
    /// Ticks and first time by variable index.
    counts: Vec<(u64, f64)>,
    ticks: u64,
    /// Whether any joint has an acceleration limit.
    limited: bool,
}

impl AccelerationTally {
    /// A tally for the joints of `stepper` (named as in its trace).
    pub fn new<B: QpBackend>(stepper: &Stepper<B>) -> AccelerationTally {
        let task = stepper.controller().task();
        let vars = task.graph().variables();
        let mut names = vec![None; vars.len()];
        for (name, v) in stepper.joints() {
            names[v.index()] = Some(name.clone());
        }
        let limited = (0..vars.len()).any(|i| {
            task.limits()
                .acceleration_limit(crate::expr::VarId(i as u32), &vars[i])
                .is_some()
        });
        AccelerationTally {
            counts: vec![(0, 0.0); names.len()],
            names,
            ticks: 0,
            limited,
        }
    }

    /// What was counted; `None` when the task has no acceleration limits.
    pub fn summary(&self) -> Option<AccelerationSummary> {
        if !self.limited {
            return None;
        }
        let joints = self
            .names
            .iter()
            .zip(&self.counts)
            .filter(|(_, (ticks, _))| *ticks > 0)
            .filter_map(|(name, &(ticks, first_s))| {
                Some((name.clone()?, ShapedJoint { ticks, first_s }))
            })
            .collect();
        Some(AccelerationSummary {
            ticks: self.ticks,
            joints,
        })
    }
}

impl<B: QpBackend> Observer<B> for AccelerationTally {
    fn step(&mut self, stepper: &Stepper<B>, step: &Step) -> Result<(), RecordError> {
        // A failed tick commanded zero; what it shaped was not sent.
        if step.tick_time.is_none() || step.failure.is_some() {
            return Ok(());
        }
        let shaped = &stepper.controller().report().acceleration_shaped;
        if !shaped.is_empty() {
            self.ticks += 1;
        }
        for v in shaped {
            if let Some(c) = self.counts.get_mut(v.index()) {
                if c.0 == 0 {
                    c.1 = step.time;
                }
                c.0 += 1;
            }
        }
        Ok(())
    }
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
    use crate::runtime::StopReason;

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
            solver_fallbacks: 0,
            max_box_projection: 0.0,
            acceleration_shaped: Some(AccelerationSummary {
                ticks: 212,
                joints: BTreeMap::from([(
                    "elbow_joint".to_string(),
                    ShapedJoint {
                        ticks: 212,
                        first_s: 0.0,
                    },
                )]),
            }),
            failures_by_reason: BTreeMap::from([("stale_input".to_string(), 4)]),
            first_failure: None,
            events: BTreeMap::from([("e".to_string(), 2)]),
            phases: vec![PhaseEntry {
                phase: "approach".into(),
                time_s: 0.0,
            }],
            link: None,
            realtime: None,
            scene: BTreeMap::new(),
            warnings: Vec::new(),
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
        assert_eq!(v["failures_by_reason"]["stale_input"], 4);
        assert!(v.get("link").is_none() && v.get("realtime").is_none());
        assert_eq!(v["phases"][0]["phase"], "approach");
        assert_eq!(v["phases"][0]["time_s"], 0.0);
        assert_eq!(v["acceleration_shaped"]["ticks"], 212);
        assert_eq!(
            v["acceleration_shaped"]["joints"]["elbow_joint"]["first_s"],
            0.0
        );
        assert_eq!(
            s.acceleration_shaped.unwrap().message().unwrap(),
            "acceleration limits shaped 212 ticks (elbow_joint from 0.000 s); `limits \
             acceleration off` for eTaSL's instantaneous response"
        );
    }

    #[test]
    fn the_message_names_the_first_joint_shaped_and_counts_the_others() {
        let joint = |ticks, first_s| ShapedJoint { ticks, first_s };
        let s = AccelerationSummary {
            ticks: 30,
            joints: BTreeMap::from([
                ("a".to_string(), joint(5, 0.2)),
                ("b".to_string(), joint(30, 0.0)),
                ("c".to_string(), joint(1, 0.0)),
            ]),
        };
        assert_eq!(
            s.message().unwrap(),
            "acceleration limits shaped 30 ticks (b from 0.000 s and 2 other joints); `limits \
             acceleration off` for eTaSL's instantaneous response"
        );
        assert_eq!(AccelerationSummary::default().message(), None);
    }
}
