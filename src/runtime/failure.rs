//! Why a tick failed and why a run stopped, as types rather than strings.

use crate::control::TickError;
use crate::solver::QpError;
use std::fmt;

/// Why one tick commanded zero velocity.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FailureReason {
    /// The QP solver did not return a solution (set-up, update or status failure).
    SolverStatus,
    /// The solver reported success with non-finite numbers, or a row of the problem (value,
    /// Jacobian entry, time derivative) was not finite.
    NonFiniteValue,
    /// An input channel holds a value the controller refused (wrong type, marked invalid).
    InvalidInput {
        /// The input channel.
        channel: String,
    },
    /// An input channel's last sample is NaN or infinite (a sensor dropout).
    InputDropout {
        /// The input channel.
        channel: String,
    },
    /// An input channel had no fresh sample within its timeout.
    StaleInput {
        /// The input channel.
        channel: String,
    },
    /// The solver failed while an input channel held a finite value out of any physical
    /// range (see [`super::stepper::INPUT_OUT_OF_RANGE`]).
    InputOutOfRange {
        /// The input channel.
        channel: String,
    },
    /// A constraint weight evaluated negative or non-finite.
    BadWeight,
    /// Joint limits and velocity bounds of a variable contradict each other.
    InfeasibleBounds,
    /// The hard constraints cannot hold together; the message names them.
    InfeasibleHard,
    /// A measured or integrated position is NaN or infinite.
    NonFinitePosition,
    /// The clock gave a NaN or infinite time.
    NonFiniteTime,
    /// The solved command was not finite (guarded in the stepper as well as in the solver).
    NonFiniteCommand,
}

impl FailureReason {
    /// Classifies a controller tick error. The only place that maps [`TickError`] variants.
    pub fn of(e: &TickError) -> FailureReason {
        match e {
            TickError::NonFinite { .. } => FailureReason::NonFiniteValue,
            TickError::BadWeight { .. } => FailureReason::BadWeight,
            TickError::NonFinitePosition { .. } => FailureReason::NonFinitePosition,
            TickError::InvalidInput { input, .. } => FailureReason::InvalidInput {
                channel: input.clone(),
            },
            TickError::InfeasibleBounds { .. } => FailureReason::InfeasibleBounds,
            TickError::NonFiniteTime { .. } => FailureReason::NonFiniteTime,
            TickError::InfeasibleHard { .. } => FailureReason::InfeasibleHard,
            TickError::Qp(QpError::NonFinite) => FailureReason::NonFiniteValue,
            TickError::Qp(_) => FailureReason::SolverStatus,
        }
    }

    /// A short stable code, used as the key of `failures_by_reason` in `summary.json`.
    pub fn code(&self) -> &'static str {
        match self {
            FailureReason::SolverStatus => "solver_status",
            FailureReason::NonFiniteValue => "non_finite_value",
            FailureReason::InvalidInput { .. } => "invalid_input",
            FailureReason::InputDropout { .. } => "input_dropout",
            FailureReason::StaleInput { .. } => "stale_input",
            FailureReason::InputOutOfRange { .. } => "input_out_of_range",
            FailureReason::BadWeight => "bad_weight",
            FailureReason::InfeasibleBounds => "infeasible_bounds",
            FailureReason::InfeasibleHard => "infeasible_hard",
            FailureReason::NonFinitePosition => "non_finite_position",
            FailureReason::NonFiniteTime => "non_finite_time",
            FailureReason::NonFiniteCommand => "non_finite_command",
        }
    }

    /// The input channel the failure is about, if any.
    pub fn channel(&self) -> Option<&str> {
        match self {
            FailureReason::InvalidInput { channel }
            | FailureReason::InputDropout { channel }
            | FailureReason::StaleInput { channel }
            | FailureReason::InputOutOfRange { channel } => Some(channel),
            _ => None,
        }
    }
}

impl fmt::Display for FailureReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.channel() {
            Some(c) => write!(f, "{} ({c})", self.code()),
            None => f.write_str(self.code()),
        }
    }
}

/// One failed tick: the classified reason and the full message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Failure {
    /// What kind of failure.
    pub reason: FailureReason,
    /// The human-readable message (the controller's error text).
    pub message: String,
}

/// Why a run stopped.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StopReason {
    /// The requested duration elapsed.
    Duration,
    /// An exit monitor fired; holds the monitor name.
    Monitor(String),
    /// Too many consecutive tick failures.
    Failures {
        /// Consecutive failed ticks when the run stopped.
        consecutive: u64,
        /// The last failure.
        last: Failure,
    },
    /// The robot or the link to it failed (see [`super::RobotError::Link`]); the command was
    /// set to hold.
    Robot {
        /// The link's snake_case code (e.g. `robot_timeout`).
        code: String,
        /// What happened, in words.
        message: String,
    },
    /// An input source's watchdog stopped the run (e.g. a reference stream that stopped
    /// sending, see [`crate::stream`]); the robot was commanded zero velocity.
    Watchdog {
        /// A stable snake_case code (e.g. `stream_timeout`).
        code: String,
        /// What happened, in words.
        message: String,
    },
    /// The input stream said it has ended (a normal end).
    StreamEnd,
}

impl StopReason {
    /// True for the stops that count as a normal end of the run (exit code 0).
    pub fn is_normal(&self) -> bool {
        !matches!(
            self,
            StopReason::Failures { .. } | StopReason::Robot { .. } | StopReason::Watchdog { .. }
        )
    }
}

impl fmt::Display for StopReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StopReason::Duration => write!(f, "duration"),
            StopReason::Monitor(m) => write!(f, "monitor:{m}"),
            StopReason::Failures { consecutive, last } => write!(
                f,
                "error: {consecutive} consecutive tick failures, last: {}",
                last.message
            ),
            StopReason::Robot { code, .. } => write!(f, "robot:{code}"),
            StopReason::Watchdog { code, .. } => write!(f, "watchdog:{code}"),
            StopReason::StreamEnd => write!(f, "stream_end"),
        }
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
        let last = Failure {
            reason: FailureReason::SolverStatus,
            message: "QP not solved: x".into(),
        };
        let s = StopReason::Failures {
            consecutive: 3,
            last,
        };
        assert_eq!(
            s.to_string(),
            "error: 3 consecutive tick failures, last: QP not solved: x"
        );
        assert!(StopReason::Duration.is_normal());
        assert!(StopReason::Monitor("x".into()).is_normal());
        assert!(!s.is_normal());
    }

    #[test]
    fn tick_errors_are_classified() {
        let e = TickError::InvalidInput {
            input: "laser".into(),
            reason: "value is not finite".into(),
        };
        assert_eq!(
            FailureReason::of(&e),
            FailureReason::InvalidInput {
                channel: "laser".into()
            }
        );
        let e = TickError::BadWeight {
            constraint: "c".into(),
            weight: -1.0,
        };
        assert_eq!(FailureReason::of(&e).code(), "bad_weight");
        let e = TickError::Qp(QpError::Status(crate::solver::QpStatus::IterationLimit));
        assert_eq!(FailureReason::of(&e).code(), "solver_status");
        assert_eq!(
            FailureReason::of(&TickError::Qp(QpError::NonFinite)).code(),
            "non_finite_value"
        );
    }
}
