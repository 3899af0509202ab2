//! The run-time loop, the same for every robot.
//!
//! * [`Stepper`]: the I/O-free control step with the safety policy (zero command on any failure,
//!   per-channel input watchdog, consecutive-failure stop, monitors).
//! * [`Robot`], [`Clock`], [`InputSource`]: what the loop needs from the outside world;
//!   [`SimClock`] and [`WallClock`] are the two clocks, [`replay::InputReplay`] replays a file.
//! * [`Runner`]: the pull-style loop (the runner calls the robot every period). A driver whose
//!   own cycle calls back (push-style) calls [`Stepper::step`] and [`Stepper::advance`] itself.
//! * [`Observer`]: recorders ([`trace::TraceRecorder`], [`stats::TickTimes`]) and anything else
//!   that watches the run; [`summary::Summary`] is the `summary.json` record.

pub mod failure;
pub mod replay;
pub mod robot;
pub mod runner;
pub mod stats;
pub mod stepper;
pub mod summary;
pub mod trace;

pub use failure::{Failure, FailureReason, StopReason};
pub use robot::{Clock, InputSink, InputSource, Robot, RobotError, SimClock, WallClock};
pub use runner::{Observer, Outcome, Periods, RecordError, Runner, RunnerError, MAX_TICKS};
pub use stepper::{JointState, Step, StepError, Stepper, StepperSettings, Tally, FAILURE_EVENT};
