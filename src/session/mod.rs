//! A whole run as a library object: what `tasl run` does, for any client.
//!
//! A [`Session`] is built from a [`LoadedTask`] and [`SessionParts`] by a [`SessionBuilder`]:
//! the robot ([`RobotChoice`]: the built-in kinematic arm, a network robot, MuJoCo, or the
//! caller's own [`Robot`]), the input sources (a replayed file, a policy's stream, a followed
//! joint trajectory, the robot's sensors, a simulated vision system, wrench inputs estimated
//! from joint torques), the recorders (trace, summary, scene record) and the gripper. The
//! builder refuses combinations that cannot work, with the messages `tasl run` prints. Then
//! the session runs to the end ([`Session::run`]) or one period at a time ([`Session::step`],
//! then [`Session::finish`]), and returns a [`RunReport`] with the typed
//! [`Summary`](crate::runtime::summary::Summary).
//!
//! The session prints nothing: what it has to say while it is built and run (a start
//! position outside the limits, the stream's address, the robot side's remarks) goes to a
//! [`Notice`] callback, and the run's warnings are in the summary.
//!
//! ```
//! use tasl::session::{Session, SessionParts, RobotChoice};
//!
//! let loaded = tasl::load_task(std::path::Path::new("tasks/move_to_pose.task"), &[])
//!     .map_err(|d| d.to_string())?;
//! let mut parts = SessionParts::default();
//! parts.run.duration = Some(0.5);
//! let session = Session::builder(loaded, parts).robot(RobotChoice::Kinematic).build()?;
//! let report = session.run(&mut [])?;
//! assert_eq!(report.summary.ticks, 501);
//! assert!(report.trace.is_some(), "without an output folder the trace is kept in memory");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod build;
mod feeds;
mod options;
mod record;

pub use build::SessionBuilder;
pub use options::{
    NetworkOptions, RobotChoice, RunOptions, SessionParts, TorqueEstimate, DEFAULT_DURATION,
    DEFAULT_MAX_FAILURES, DEFAULT_WATCHDOG_MS,
};
pub use record::RunReport;

use crate::backends::udp::{ConnectError, LinkSession};
use crate::control::CompileError;
use crate::lang::LoadedTask;
use crate::runtime::replay::{InputFileError, InputReplay};
use crate::runtime::trace::TraceError;
use crate::runtime::{
    Clock, InputSource, Observer, Periods, Robot, RobotError, Runner, RunnerError, StepError,
    Stepper, StopReason,
};
use crate::solver::{DefaultQp, QpBackend};
use crate::stream::joints::JointTrajectory;
use crate::stream::options::FieldMap;
use crate::stream::{StreamError, StreamSource};
use std::path::PathBuf;
use thiserror::Error;

/// Something a session says while it is built or runs, for the user.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Notice {
    /// Worth a warning: the run goes on, perhaps not as the user meant.
    Warning(String),
    /// What the user may need to act on (e.g. the stream's address to connect to).
    Status(String),
}

/// Why a session could not be built or run. Each message is in the user's words, naming
/// the option (by its `tasl run` name) or the file concerned.
#[derive(Debug, Error)]
pub enum SessionError {
    /// A start position names a joint the task's robots do not have.
    #[error("--q0: unknown joint `{name}`{}; joints: {}", suggestion.as_ref().map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default(), known.join(", "))]
    UnknownJoint {
        /// The name given.
        name: String,
        /// The closest joint name, if any.
        suggestion: Option<String>,
        /// All joint names.
        known: Vec<String>,
    },
    /// The run duration is not a positive finite number.
    #[error("run duration must be positive and finite, got {0}")]
    BadDuration(f64),
    /// Start positions given although the task has no robot joints.
    #[error("--q0 given but task `{0}` has no robot joints")]
    NoJoints(String),
    /// The period is longer than the duration.
    #[error("--dt ({dt} s) is longer than the run duration ({duration} s)")]
    DtLongerThanDuration {
        /// Control period.
        dt: f64,
        /// Run duration.
        duration: f64,
    },
    /// The controller could not be built from the task.
    #[error("compiling task `{path}`: {source}")]
    Compile {
        /// Task file.
        path: String,
        /// The compile error.
        source: CompileError,
    },
    /// A file or folder could not be written.
    #[error("{what} `{}`: {source}", path.display())]
    Io {
        /// What was being done.
        what: &'static str,
        /// The path concerned.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The trace could not be written.
    #[error("trace `{}`: {source}", path.display())]
    Trace {
        /// The trace file.
        path: PathBuf,
        /// The trace error.
        source: TraceError,
    },
    /// The simulated arm could not be set up.
    #[error("arm: {0}")]
    Arm(#[from] RobotError),
    /// The stepper could not be set up.
    #[error("run: {0}")]
    Step(#[from] StepError),
    /// The run loop failed.
    #[error("run: {0}")]
    Loop(RunnerError),
    /// The replayed inputs file is malformed or does not fit the task.
    #[error("--inputs: {0}")]
    Inputs(#[from] InputFileError),
    /// The network robot could not be reached or does not fit the task; nothing moved.
    #[error("{0}")]
    Connect(#[from] ConnectError),
    /// The MuJoCo world could not be set up.
    #[error("--robot mujoco: {0}")]
    Mujoco(String),
    /// The torque estimate does not fit the task or its robot.
    #[error("--wrench-from-torques {0}")]
    TorqueWrench(String),
    /// An option that needs the MuJoCo world was given for another robot.
    #[error("{0} needs --robot mujoco")]
    NeedsMujoco(&'static str),
    /// The gripper could not be set up.
    #[error("--gripper: {0}")]
    Gripper(#[from] crate::backends::gripper::GripperJointError),
    /// The reference stream could not be set up.
    #[error("stream: {0}")]
    Stream(#[from] StreamError),
    /// Two sources feed one input.
    #[error("input `{input}` is fed both by {first} and by {second}")]
    FedTwice {
        /// The input.
        input: String,
        /// One source.
        first: &'static str,
        /// The other.
        second: &'static str,
    },
}

/// The input sources polled before every step, besides the robot's own sensors.
#[derive(Default)]
struct Sources {
    replay: Option<InputReplay>,
    stream: Option<(StreamSource, FieldMap)>,
    follow: Option<JointTrajectory>,
}

impl Sources {
    fn all(&mut self) -> Vec<&mut dyn InputSource> {
        let mut sources: Vec<&mut dyn InputSource> = Vec::new();
        if let Some(r) = self.replay.as_mut() {
            sources.push(r);
        }
        if let Some((s, _)) = self.stream.as_mut() {
            sources.push(s);
        }
        if let Some(f) = self.follow.as_mut() {
            sources.push(f);
        }
        sources
    }
}

/// A run, built and ready ([`Session::builder`]); see the [module documentation](self).
pub struct Session<B: QpBackend = DefaultQp> {
    stepper: Stepper<B>,
    robot: Box<dyn Robot>,
    clock: Box<dyn Clock>,
    sources: Sources,
    link: Option<LinkSession>,
    records: record::Records,
    runner: Runner,
    periods: Option<Periods>,
    stop: Option<StopReason>,
    notices: Box<dyn FnMut(Notice)>,
}

impl Session {
    /// A builder for a run of `loaded` with `parts`, on the kinematic arm unless
    /// [`SessionBuilder::robot`] says otherwise.
    pub fn builder(loaded: LoadedTask, parts: SessionParts) -> SessionBuilder {
        SessionBuilder::new(loaded, parts)
    }
}

impl<B: QpBackend> Session<B> {
    /// The stepper: the task's values, commands and counters of the last period.
    pub fn stepper(&self) -> &Stepper<B> {
        &self.stepper
    }

    /// The period, in seconds.
    pub fn dt(&self) -> f64 {
        self.clock.period()
    }

    /// How many ticks the run has at most (its duration over its period).
    pub fn max_ticks(&self) -> u64 {
        self.records.ticks
    }

    /// Runs to the end and records: [`Session::step`] until a stop, then
    /// [`Session::finish`]. `observers` watch every step (e.g. a progress bar).
    pub fn run(
        mut self,
        observers: &mut [&mut dyn Observer<B>],
    ) -> Result<RunReport, SessionError> {
        loop {
            match self.step(observers) {
                Ok(Some(_)) => return self.finish(),
                Ok(None) => {}
                Err(e) => {
                    self.abort();
                    return Err(e);
                }
            }
        }
    }

    /// One period: sense, step, record, command. Returns the stop reason once the run has
    /// stopped (and again on every later call); then call [`Session::finish`].
    pub fn step(
        &mut self,
        observers: &mut [&mut dyn Observer<B>],
    ) -> Result<Option<StopReason>, SessionError> {
        if let Some(stop) = &self.stop {
            return Ok(Some(stop.clone()));
        }
        let periods = match self.periods.as_mut() {
            Some(p) => p,
            None => {
                let p = self
                    .runner
                    .start(&self.stepper, self.robot.as_ref(), self.clock.as_ref())
                    .map_err(SessionError::Loop)?;
                self.periods.insert(p)
            }
        };
        let mut sources = self.sources.all();
        let mut watchers = record::Watchers {
            records: &mut self.records,
            others: observers,
        };
        let result = periods.period(
            &mut self.stepper,
            self.robot.as_mut(),
            self.clock.as_mut(),
            &mut sources,
            &mut [&mut watchers],
        );
        drop(sources);
        let stop = result.map_err(|e| self.records.runner_error(e))?;
        self.stop.clone_from(&stop);
        Ok(stop)
    }

    /// Ends the run (at its stop, or now): commands zero velocity, closes the link, writes
    /// the records and the summary, and reports.
    pub fn finish(mut self) -> Result<RunReport, SessionError> {
        let stop = self.stop.take().unwrap_or(StopReason::Duration);
        let outcome = match self.periods.take() {
            Some(p) => p.finish(stop, &self.stepper, self.robot.as_mut()),
            None => self
                .runner
                .start(&self.stepper, self.robot.as_ref(), self.clock.as_ref())
                .and_then(|p| p.finish(stop, &self.stepper, self.robot.as_mut())),
        };
        let outcome = match outcome {
            Ok(o) => o,
            Err(e) => {
                self.abort();
                return Err(self.records.runner_error(e));
            }
        };
        self.close_link(outcome.stop.is_normal());
        let stream = self.sources.stream.as_mut().map(|(source, map)| {
            crate::stream::options::StreamRecord::finish(
                source,
                outcome.sim_time,
                &outcome.stop,
                map,
            )
        });
        if let Some(s) = &stream {
            (self.notices)(Notice::Status(s.line()));
        }
        self.records
            .finish(outcome, &self.stepper, self.link.as_ref(), stream)
    }

    /// After an error: close the link and keep what the gripper recorded.
    fn abort(&mut self) {
        self.close_link(false);
        self.records.keep_gripper_records();
    }

    fn close_link(&mut self, normal: bool) {
        if let Some(session) = &self.link {
            session.close(
                u16::from(!normal),
                if normal {
                    "run finished"
                } else {
                    "run stopped"
                },
            );
        }
    }
}
