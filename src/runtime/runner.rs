//! The pull-style loop: every period the runner reads the robot, steps, records and commands.

use super::failure::{Failure, StopReason};
use super::robot::{Clock, InputSource, Robot, RobotError};
use super::stepper::{JointState, Step, StepError, Stepper};
use super::trace::TraceError;
use crate::solver::{DefaultQp, QpBackend};
use std::collections::BTreeMap;
use thiserror::Error;

/// Largest number of ticks a run may have (guards against `--dt 1e-12`).
pub const MAX_TICKS: f64 = 1e9;

/// Errors of a recorder or observer.
#[derive(Debug, Error)]
pub enum RecordError {
    /// Writing the trace failed.
    #[error(transparent)]
    Trace(#[from] TraceError),
    /// Other I/O.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

/// Something that watches the run step by step: the trace, tick statistics, a progress bar.
pub trait Observer<B: QpBackend = DefaultQp> {
    /// Called after every step, before the command is sent.
    fn step(&mut self, stepper: &Stepper<B>, step: &Step) -> Result<(), RecordError>;
}

/// Errors that end a run early (as opposed to tick failures, which the policy handles).
#[derive(Debug, Error)]
pub enum RunnerError {
    /// The robot rejected a read or command.
    #[error("robot: {0}")]
    Robot(#[from] RobotError),
    /// The stepper was given the wrong state.
    #[error(transparent)]
    Step(#[from] StepError),
    /// An observer failed.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// duration / dt is absurdly large.
    #[error("duration / dt gives {0} ticks, more than the limit of 1e9")]
    TooManyTicks(f64),
    /// The clock's period is not positive and finite.
    #[error("the clock period must be positive and finite, got {0}")]
    BadPeriod(f64),
}

/// What happened in a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Why it stopped.
    pub stop: StopReason,
    /// Ticks run (= trace rows).
    pub ticks: u64,
    /// Time of the last tick (s).
    pub sim_time: f64,
    /// Failed ticks.
    pub failures: u64,
    /// Failed ticks by reason code.
    pub failures_by_reason: BTreeMap<String, u64>,
    /// The first failure.
    pub first_failure: Option<Failure>,
    /// Ticks on which each event fired.
    pub events: BTreeMap<String, u64>,
}

/// Drives a [`Stepper`] with a robot, a clock, input sources and observers.
///
/// Per period: read the robot's joints and sensors, poll the input sources, step, let the
/// observers record, stop if the step asks to or the duration is reached, otherwise command
/// the robot, wait for the clock, let the robot's time pass and advance the features. On a stop
/// the robot is commanded zero velocity. A [`RobotError::Link`] from the robot is a stop
/// ([`StopReason::Robot`]), not an error.
#[derive(Debug, Clone)]
pub struct Runner {
    /// Stop once this much time has passed (s): ticks run for `k = 0 ..= floor(duration/dt)`,
    /// so the last is at `duration` when `dt` divides it and just before it otherwise
    /// ([`Runner::end_time`]).
    pub duration: f64,
}

impl Runner {
    /// A runner for `duration` seconds.
    pub fn new(duration: f64) -> Runner {
        Runner { duration }
    }

    /// The number of ticks a run of this duration has with period `dt`, if it is sane.
    pub fn ticks(&self, dt: f64) -> Result<u64, RunnerError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(RunnerError::BadPeriod(dt));
        }
        // The last tick is the last one at or before `duration` (the slack absorbs the
        // rounding of a duration that is a whole number of periods).
        let steps = (self.duration / dt * (1.0 + 1e-12)).floor();
        if !(steps.is_finite() && steps <= MAX_TICKS) {
            return Err(RunnerError::TooManyTicks(steps));
        }
        Ok(steps as u64 + 1)
    }

    /// The time of the last tick with period `dt` when nothing stops the run earlier.
    pub fn end_time(&self, dt: f64) -> Result<f64, RunnerError> {
        Ok(super::robot::tick_time(self.ticks(dt)? - 1, dt))
    }

    /// Runs until a stop. `robot`'s joints must be the stepper's, in the same order.
    pub fn run<B: QpBackend>(
        &self,
        stepper: &mut Stepper<B>,
        robot: &mut dyn Robot,
        clock: &mut dyn Clock,
        inputs: &mut [&mut dyn InputSource],
        observers: &mut [&mut dyn Observer<B>],
    ) -> Result<Outcome, RunnerError> {
        let mut periods = self.start(stepper, robot, clock)?;
        loop {
            let stop = periods.period(stepper, robot, clock, inputs, observers)?;
            if let Some(stop) = stop {
                return periods.finish(stop, stepper, robot);
            }
        }
    }

    /// The loop of [`Runner::run`], one period at a time: checks the robot and the period,
    /// and gives the state that [`Periods::period`] advances.
    pub fn start<B: QpBackend>(
        &self,
        stepper: &Stepper<B>,
        robot: &dyn Robot,
        clock: &dyn Clock,
    ) -> Result<Periods, RunnerError> {
        let dt = clock.period();
        let last_k = self.ticks(dt)? - 1;
        let names: Vec<&str> = stepper.joints().iter().map(|(n, _)| n.as_str()).collect();
        if robot.joint_names() != names.as_slice() {
            return Err(RobotError::JointMismatch {
                robot: robot.joint_names().join(", "),
                task: names.join(", "),
            }
            .into());
        }
        let n = names.len();
        Ok(Periods {
            last_k,
            k: 0,
            t: 0.0,
            q: vec![0.0; n],
            qdot: vec![0.0; n],
        })
    }
}

/// A run in progress, one period at a time ([`Runner::start`]): what [`Runner::run`] loops
/// over, for callers that interleave their own work between periods.
#[derive(Debug, Clone)]
pub struct Periods {
    last_k: u64,
    k: u64,
    t: f64,
    q: Vec<f64>,
    qdot: Vec<f64>,
}

/// A link failure ends the run with a stop reason; other robot errors are errors.
fn link<T>(r: Result<T, RobotError>) -> Result<Result<T, StopReason>, RunnerError> {
    match r {
        Ok(x) => Ok(Ok(x)),
        Err(RobotError::Link { code, message }) => Ok(Err(StopReason::Robot {
            code: code.to_string(),
            message,
        })),
        Err(e) => Err(e.into()),
    }
}

/// Unwraps a link result inside [`Periods::period`], returning its stop.
macro_rules! or_stop {
    ($call:expr) => {
        match link($call)? {
            Ok(x) => x,
            Err(stop) => return Ok(Some(stop)),
        }
    };
}

impl Periods {
    /// Time of the last period's tick (s).
    pub fn time(&self) -> f64 {
        self.t
    }

    /// One period: read the robot's joints and sensors, poll the input sources, step, let the
    /// observers record; then, unless the run stops (returned), command the robot, wait for
    /// the clock, let the robot's time pass and advance the features (by the period, or by the
    /// time that really passed on a wall clock: [`Clock::elapsed`]).
    pub fn period<B: QpBackend>(
        &mut self,
        stepper: &mut Stepper<B>,
        robot: &mut dyn Robot,
        clock: &mut dyn Clock,
        inputs: &mut [&mut dyn InputSource],
        observers: &mut [&mut dyn Observer<B>],
    ) -> Result<Option<StopReason>, RunnerError> {
        self.t = clock.now();
        let t = self.t;
        or_stop!(robot.read_positions(&mut self.q));
        let measured = or_stop!(robot.read_velocities(&mut self.qdot));
        or_stop!(robot.read_sensors(t, stepper));
        for source in inputs.iter_mut() {
            source.poll(t, stepper);
        }
        if let Some(stop) = inputs.iter().find_map(|s| s.stop()) {
            return Ok(Some(stop));
        }
        let state = JointState {
            positions: &self.q,
            velocities: measured.then_some(self.qdot.as_slice()),
        };
        let step = stepper.step(t, state)?;
        for o in observers.iter_mut() {
            o.step(stepper, &step)?;
        }
        if let Some(stop) = step.stop {
            return Ok(Some(stop));
        }
        if self.k >= self.last_k {
            return Ok(Some(StopReason::Duration));
        }
        or_stop!(robot.write_command(stepper.command()));
        clock.wait_next();
        let h = clock.elapsed(t);
        or_stop!(robot.advance(h));
        stepper.advance(h);
        self.k += 1;
        Ok(None)
    }

    /// Ends the run on `stop`: commands zero velocity and says how it went.
    pub fn finish<B: QpBackend>(
        self,
        stop: StopReason,
        stepper: &Stepper<B>,
        robot: &mut dyn Robot,
    ) -> Result<Outcome, RunnerError> {
        match robot.write_command(&vec![0.0; self.q.len()]) {
            // The link is already down: the robot side's own watchdog holds.
            Ok(()) | Err(RobotError::Link { .. }) => {}
            Err(e) => return Err(e.into()),
        }
        let tally = stepper.tally();
        Ok(Outcome {
            stop,
            ticks: tally.ticks,
            sim_time: self.t,
            failures: tally.failures,
            failures_by_reason: tally.failures_by_reason.clone(),
            first_failure: tally.first_failure.clone(),
            events: tally.events.clone(),
        })
    }
}
