//! The I/O-free control step and its safety policy.
//!
//! A [`Stepper`] owns the [`Controller`] and, per step, takes the time, the measured joint
//! positions and whatever input samples arrived, and gives the joint velocity command. The
//! policy it enforces, for every robot and every input source:
//!
//! * any failure commands exactly zero velocity, never NaN and never the previous command;
//! * a non-finite time is a failure of its own ([`FailureReason::NonFiniteTime`]), checked
//!   before the controller runs;
//! * each input channel has a watchdog: a non-finite sample is a dropout, and a channel with a
//!   timeout whose newest sample is older than the timeout is stale; both fail the tick naming
//!   the channel, until a fresh finite sample arrives;
//! * after `max_consecutive_failures` failed ticks in a row the step asks to stop;
//! * exit monitors ask to stop, event monitors are counted.

use super::failure::{Failure, FailureReason, StopReason};
use super::robot::InputSink;
use crate::control::Controller;
use crate::expr::{AnyExpr, InputId, Value, VarId, VarKind};
use crate::solver::{DefaultQp, QpBackend};
use std::collections::BTreeMap;
use std::time::{Duration, Instant};
use thiserror::Error;

/// Event name written on a tick that failed (kept from the first trace format).
pub const FAILURE_EVENT: &str = "solver_failure";

/// An input sample whose largest entry exceeds this in magnitude is out of range: when the tick
/// then fails in the solver, the failure names the input ([`FailureReason::InputOutOfRange`]).
/// It is far above any pose (m), wrench (N, N·m) or other physical signal a task reads, and
/// below where a QP's numbers (squared in its objective) lose every digit.
pub(crate) const INPUT_OUT_OF_RANGE: f64 = 1e6;

/// The largest magnitude in a value, or `None` when an entry is not finite (a dropout): one
/// pass over the sample serves both checks.
fn finite_magnitude(value: &Value) -> Option<f64> {
    value
        .to_flat()
        .iter()
        .try_fold(0.0_f64, |m, x| x.is_finite().then(|| m.max(x.abs())))
}

/// Settings of the safety policy.
#[derive(Debug, Clone, PartialEq)]
pub struct StepperSettings {
    /// Stop after this many consecutive failed ticks (0: never stop for failures).
    pub max_consecutive_failures: u64,
}

impl Default for StepperSettings {
    fn default() -> Self {
        StepperSettings {
            max_consecutive_failures: 10,
        }
    }
}

/// Errors in how the stepper is used (a driver bug, not a tick failure).
#[derive(Debug, Error, PartialEq)]
pub enum StepError {
    /// The measured state does not have one entry per joint.
    #[error("the stepper has {expected} joints but {got} {what} were given")]
    WrongLength {
        /// Joints of the stepper.
        expected: usize,
        /// Values given.
        got: usize,
        /// `positions` or `velocities`.
        what: &'static str,
    },
    /// A joint of the robot is not a joint variable of the task.
    #[error("`{0}` is not a joint variable of the task")]
    NotAJoint(String),
    /// No input channel of that name.
    #[error("the task has no input `{0}`")]
    UnknownInput(String),
    /// A watchdog timeout that is not positive and finite.
    #[error("input `{input}`: timeout must be positive and finite, got {timeout}")]
    BadTimeout {
        /// The input.
        input: String,
        /// The timeout given.
        timeout: f64,
    },
}

/// The measured state of the robot's joints, in the stepper's joint order.
#[derive(Debug, Clone, Copy)]
pub struct JointState<'a> {
    /// Joint positions (rad or m).
    pub positions: &'a [f64],
    /// Joint velocities, if the robot measures them (kept for observers; the controller does
    /// not use them yet).
    pub velocities: Option<&'a [f64]>,
}

impl<'a> JointState<'a> {
    /// Positions only.
    pub fn positions(positions: &'a [f64]) -> Self {
        JointState {
            positions,
            velocities: None,
        }
    }
}

/// What one step did.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// Time of the step (s).
    pub time: f64,
    /// Why the tick failed, if it did (the command is then zero).
    pub failure: Option<Failure>,
    /// Set when the run should stop after this step.
    pub stop: Option<StopReason>,
    /// Wall-clock time of `Controller::tick`; `None` if the controller did not run.
    pub tick_time: Option<Duration>,
}

/// Counters over all steps so far.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tally {
    /// Steps taken.
    pub ticks: u64,
    /// Failed steps.
    pub failures: u64,
    /// Failed steps by [`FailureReason::code`].
    pub failures_by_reason: BTreeMap<String, u64>,
    /// The first failure.
    pub first_failure: Option<Failure>,
    /// Steps on which each event fired, by event name ([`FAILURE_EVENT`] included).
    pub events: BTreeMap<String, u64>,
    /// Failed steps since the last successful one.
    pub consecutive_failures: u64,
    /// The phases entered so far, in order, with the time of the entering tick (empty for a
    /// task without phases).
    pub phases: Vec<super::summary::PhaseEntry>,
}

/// Watchdog state of one input channel.
#[derive(Debug, Clone)]
struct Channel {
    input: InputId,
    timeout: Option<f64>,
    /// Time stamp of the newest sample.
    sample_time: Option<f64>,
    /// A sample received since the last step, not yet given to the controller.
    pending: Option<Value>,
    /// The newest sample was not finite.
    dropout: bool,
    /// Where the source says the newest sample's non-finite value came from (a replay's file,
    /// column and recording time), for the failure message.
    dropout_note: Option<String>,
    /// The channel was stale at the last step.
    stale: bool,
    /// The largest magnitude in the newest finite sample (to name an input that is finite but
    /// out of range when the QP then fails).
    magnitude: f64,
    /// For an input declared `with velocity`: its velocity from successive samples.
    velocity: Option<VelocityEstimate>,
}

/// The velocity of an input channel from its two newest finite samples (a backward
/// difference, so it lags half a sample period), written into the time column of the input's
/// Jacobian: rows on the input then see its motion in their ∂/∂t, as they see a time
/// expression's. For a rotation or frame the angular part is ω = log(R_k R_{k−1}ᵀ)/Δt, in the
/// base frame, the evaluator's convention for rotation tangents.
#[derive(Debug, Clone)]
struct VelocityEstimate {
    /// The newest finite sample and its time.
    last: Option<(f64, Value)>,
    /// The input's Jacobian, `tangent_len × (variables + 1)`, only the time column non-zero.
    jacobian: Vec<f64>,
    /// Where the time column starts in `jacobian`.
    time_offset: usize,
}

impl VelocityEstimate {
    fn new(tangent_len: usize, columns: usize) -> VelocityEstimate {
        VelocityEstimate {
            last: None,
            jacobian: vec![0.0; tangent_len * columns],
            time_offset: tangent_len * (columns - 1),
        }
    }

    /// Takes a finite sample; returns whether the velocity changed. A sample at the same time
    /// as the previous one keeps the velocity.
    fn update(&mut self, t: f64, value: &Value) -> bool {
        let previous = self.last.replace((t, value.clone()));
        let Some((t0, v0)) = previous else {
            return false;
        };
        let dt = t - t0;
        if dt.is_nan() || dt <= 0.0 {
            return false;
        }
        let out = &mut self.jacobian[self.time_offset..];
        let angular = |r1: &nalgebra::Matrix3<f64>, r0: &nalgebra::Matrix3<f64>| {
            crate::expr::so3::log(&(r1 * r0.transpose())) / dt
        };
        match (value, &v0) {
            (Value::Scalar(a), Value::Scalar(b)) => out[0] = (a - b) / dt,
            (Value::Vector(a), Value::Vector(b)) => {
                out[..3].copy_from_slice(((a - b) / dt).as_slice())
            }
            (Value::Rotation(a), Value::Rotation(b)) => {
                out[..3].copy_from_slice(angular(a, b).as_slice())
            }
            (
                Value::Frame {
                    rotation: ra,
                    origin: pa,
                },
                Value::Frame {
                    rotation: rb,
                    origin: pb,
                },
            ) => {
                out[..3].copy_from_slice(((pa - pb) / dt).as_slice());
                out[3..6].copy_from_slice(angular(ra, rb).as_slice());
            }
            // The checker allows `with velocity` on these four types only.
            _ => return false,
        }
        out.iter().all(|x| x.is_finite())
    }
}

/// The control step: controller plus safety policy, no I/O.
///
/// Generic over the controller's QP backend, as [`Controller`] is: any [`QpBackend`] runs
/// under the same policy.
pub struct Stepper<B: QpBackend = DefaultQp> {
    ctrl: Controller<B>,
    joints: Vec<(String, VarId)>,
    features: Vec<VarId>,
    channels: Vec<Channel>,
    settings: StepperSettings,
    /// Joint velocity command, joint order.
    command: Vec<f64>,
    /// Velocity of every variable as commanded by the last step (zero after a failure).
    velocities: Vec<f64>,
    measured_velocities: Vec<f64>,
    /// Whether the controller ran in the last step (not when the time was not finite).
    ticked: bool,
    failed: bool,
    tally: Tally,
}

impl<B: QpBackend> Stepper<B> {
    /// A stepper for `ctrl` commanding `joints` (name and joint variable, in the robot's
    /// order; [`crate::lang::LoadedTask::joints`] gives them for a loaded task).
    pub fn new(
        ctrl: Controller<B>,
        joints: Vec<(String, VarId)>,
        settings: StepperSettings,
    ) -> Result<Stepper<B>, StepError> {
        let vars = ctrl.task().graph().variables();
        for (name, v) in &joints {
            if vars.get(v.index()).is_none_or(|i| i.kind != VarKind::Joint) {
                return Err(StepError::NotAJoint(name.clone()));
            }
        }
        let features = (0..vars.len())
            .filter(|&i| vars[i].kind == VarKind::Feature)
            .map(|i| VarId(i as u32))
            .collect();
        let columns = vars.len() + 1;
        let channels = ctrl
            .task()
            .graph()
            .inputs()
            .iter()
            .enumerate()
            .map(|(i, info)| Channel {
                input: InputId(i as u32),
                timeout: None,
                sample_time: None,
                pending: None,
                dropout: false,
                dropout_note: None,
                stale: false,
                magnitude: 0.0,
                velocity: info
                    .has_time_derivative
                    .then(|| VelocityEstimate::new(info.default.ty().tangent_len(), columns)),
            })
            .collect();
        let n = joints.len();
        Ok(Stepper {
            velocities: vec![0.0; vars.len()],
            ctrl,
            joints,
            features,
            channels,
            settings,
            command: vec![0.0; n],
            measured_velocities: vec![0.0; n],
            ticked: false,
            failed: false,
            tally: Tally::default(),
        })
    }

    /// The controller (task, positions, values of the last tick).
    pub fn controller(&self) -> &Controller<B> {
        &self.ctrl
    }

    /// Joint names and variables, in command order.
    pub fn joints(&self) -> &[(String, VarId)] {
        &self.joints
    }

    /// The input channel called `name`.
    pub fn input(&self, name: &str) -> Result<InputId, StepError> {
        self.ctrl
            .task()
            .graph()
            .inputs()
            .iter()
            .position(|i| i.name == name)
            .map(|i| InputId(i as u32))
            .ok_or_else(|| StepError::UnknownInput(name.to_string()))
    }

    /// Gives channel `input` a watchdog timeout (s): once it has had a sample, a step more
    /// than `timeout` after the newest one fails as stale. Without a timeout a channel holds
    /// its last sample indefinitely.
    pub fn set_timeout(&mut self, input: InputId, timeout: f64) -> Result<(), StepError> {
        let name = &self.ctrl.task().graph().inputs()[input.index()].name;
        if !(timeout.is_finite() && timeout > 0.0) {
            return Err(StepError::BadTimeout {
                input: name.clone(),
                timeout,
            });
        }
        self.channels[input.index()].timeout = Some(timeout);
        Ok(())
    }

    /// A sample of channel `input` taken at `sample_time`, applied at the next step
    /// ([`InputSink::set_input`]).
    pub fn set_input(&mut self, input: InputId, sample_time: f64, value: Value) {
        let ch = &mut self.channels[input.index()];
        ch.sample_time = Some(sample_time);
        ch.pending = Some(value);
        ch.dropout_note = None;
    }

    /// Where the non-finite sample just given for `input` came from
    /// ([`InputSink::note_input`]).
    pub(crate) fn note_input(&mut self, input: InputId, note: String) {
        self.channels[input.index()].dropout_note = Some(note);
    }

    /// The joint velocity command of the last step, in joint order (zero after a failure).
    pub fn command(&self) -> &[f64] {
        &self.command
    }

    /// Velocity of every variable (joint and feature) commanded by the last step.
    pub fn velocities(&self) -> &[f64] {
        &self.velocities
    }

    /// Measured joint velocities given to the last step (zero if none were given).
    pub fn measured_velocities(&self) -> &[f64] {
        &self.measured_velocities
    }

    /// Value of an expression at the last step.
    pub fn value(&self, e: AnyExpr) -> Value {
        self.ctrl.value(e)
    }

    /// Whether the last step evaluated the expressions (false when it failed before).
    pub fn evaluated(&self) -> bool {
        self.ticked && self.ctrl.report().evaluated
    }

    /// Names of the events of the last step, [`FAILURE_EVENT`] last if it failed.
    pub fn events(&self) -> impl Iterator<Item = &str> {
        let monitors: &[String] = if self.ticked {
            &self.ctrl.report().events
        } else {
            &[]
        };
        monitors
            .iter()
            .map(String::as_str)
            .chain(self.failed.then_some(FAILURE_EVENT))
    }

    /// Counters over all steps.
    pub fn tally(&self) -> &Tally {
        &self.tally
    }

    /// One control step at time `t` with the measured joint state.
    pub fn step(&mut self, t: f64, state: JointState<'_>) -> Result<Step, StepError> {
        let n = self.joints.len();
        if state.positions.len() != n {
            return Err(StepError::WrongLength {
                expected: n,
                got: state.positions.len(),
                what: "positions",
            });
        }
        match state.velocities {
            Some(v) if v.len() != n => {
                return Err(StepError::WrongLength {
                    expected: n,
                    got: v.len(),
                    what: "velocities",
                })
            }
            Some(v) => self.measured_velocities.copy_from_slice(v),
            None => self.measured_velocities.fill(0.0),
        }
        for ((_, v), &x) in self.joints.iter().zip(state.positions) {
            self.ctrl.set_position(*v, x);
        }
        let (result, tick_time) = if t.is_finite() {
            self.apply_inputs(t);
            let start = Instant::now();
            let r = self.ctrl.tick(t).map(|_| ());
            let elapsed = start.elapsed();
            self.ticked = true;
            (r.map_err(|e| self.classify(&e)), Some(elapsed))
        } else {
            self.ticked = false;
            let failure = Failure {
                reason: FailureReason::NonFiniteTime,
                message: format!("time {t} is not finite"),
            };
            (Err(failure), None)
        };
        let result = result.and_then(|()| self.take_command());
        if result.is_err() {
            self.command.fill(0.0);
            self.velocities.fill(0.0);
        }
        let failure = result.err();
        self.failed = failure.is_some();
        let stop = self.count(&failure);
        Ok(Step {
            time: t,
            failure,
            stop,
            tick_time,
        })
    }

    /// Advances the feature variables over one period with the last command (explicit
    /// Euler). Joints are not touched: they are measured at the next step.
    pub fn advance(&mut self, dt: f64) {
        for &v in &self.features {
            let x = self.ctrl.positions()[v.index()] + dt * self.velocities[v.index()];
            self.ctrl.set_position(v, x);
        }
    }

    /// Gives the controller the samples received since the last step, after the watchdog.
    fn apply_inputs(&mut self, t: f64) {
        // The slack absorbs k·dt rounding against recorded time stamps.
        let slack = 1e-9 * t.abs().max(1.0);
        for ch in &mut self.channels {
            ch.stale = false;
            if let (Some(limit), Some(at)) = (ch.timeout, ch.sample_time) {
                let age = t - at;
                if age > limit + slack {
                    ch.stale = true;
                    self.ctrl.invalidate_input(
                        ch.input,
                        format!(
                            "stale: the last sample (t = {at}) is {age:.3} s old, more than the {limit} s timeout"
                        ),
                    );
                    continue;
                }
            }
            if let Some(value) = ch.pending.take() {
                let magnitude = finite_magnitude(&value);
                ch.dropout = magnitude.is_none();
                ch.magnitude = magnitude.unwrap_or(0.0);
                if let (Some(est), Some(at), false) =
                    (ch.velocity.as_mut(), ch.sample_time, ch.dropout)
                {
                    if est.update(at, &value) {
                        // Finite by construction; a refusal would mark the input invalid.
                        let _ = self.ctrl.set_input_jacobian(ch.input, &est.jacobian);
                    }
                }
                // A refused value marks the input invalid inside the controller, with the
                // reason; the tick then fails, which is the point.
                let _ = self.ctrl.set_input(ch.input, value);
            }
        }
    }

    /// The failure for a controller error, refined by what the watchdog saw.
    fn classify(&self, e: &crate::control::TickError) -> Failure {
        let mut reason = FailureReason::of(e);
        if let FailureReason::InvalidInput { channel } = &reason {
            let inputs = self.ctrl.task().graph().inputs();
            if let Some(ch) = self
                .channels
                .iter()
                .find(|c| inputs[c.input.index()].name == *channel)
            {
                if ch.stale {
                    reason = FailureReason::StaleInput {
                        channel: channel.clone(),
                    };
                } else if ch.dropout {
                    reason = FailureReason::InputDropout {
                        channel: channel.clone(),
                    };
                    if let Some(note) = &ch.dropout_note {
                        return Failure {
                            reason,
                            message: format!("{e}: {note}"),
                        };
                    }
                }
            }
        }
        let mut message = e.to_string();
        if matches!(
            reason,
            FailureReason::SolverStatus
                | FailureReason::NonFiniteValue
                | FailureReason::InfeasibleHard
        ) {
            // A finite input far outside any physical range (a sensor glitch, a unit error)
            // makes the QP's numbers unsolvable; the solver's own status does not say why.
            let inputs = self.ctrl.task().graph().inputs();
            if let Some(ch) = self
                .channels
                .iter()
                .filter(|c| !c.dropout && c.magnitude > INPUT_OUT_OF_RANGE)
                .max_by(|a, b| a.magnitude.total_cmp(&b.magnitude))
            {
                let channel = inputs[ch.input.index()].name.clone();
                message = format!(
                    "input '{channel}' holds {:e}, out of range (more than {INPUT_OUT_OF_RANGE:e} \
                     in magnitude); {message}",
                    ch.magnitude
                );
                reason = FailureReason::InputOutOfRange { channel };
            }
        }
        Failure { reason, message }
    }

    /// Copies the controller's velocities into the command, refusing non-finite ones.
    fn take_command(&mut self) -> Result<(), Failure> {
        let vel = self.ctrl.velocities();
        if let Some(i) = vel.iter().position(|v| !v.is_finite()) {
            let name = &self.ctrl.task().graph().variables()[i].name;
            return Err(Failure {
                reason: FailureReason::NonFiniteCommand,
                message: format!(
                    "variable '{name}': commanded velocity {} is not finite",
                    vel[i]
                ),
            });
        }
        self.velocities.copy_from_slice(vel);
        for (c, (_, v)) in self.command.iter_mut().zip(&self.joints) {
            *c = vel[v.index()];
        }
        Ok(())
    }

    /// Updates the tally and decides whether to stop.
    fn count(&mut self, failure: &Option<Failure>) -> Option<StopReason> {
        let tally = &mut self.tally;
        tally.ticks += 1;
        let monitors: &[String] = if self.ticked {
            &self.ctrl.report().events
        } else {
            &[]
        };
        for name in monitors
            .iter()
            .map(String::as_str)
            .chain(failure.is_some().then_some(FAILURE_EVENT))
        {
            bump(&mut tally.events, name);
        }
        match failure {
            Some(f) => {
                tally.failures += 1;
                tally.consecutive_failures += 1;
                bump(&mut tally.failures_by_reason, f.reason.code());
                if tally.first_failure.is_none() {
                    tally.first_failure = Some(f.clone());
                }
                let max = self.settings.max_consecutive_failures;
                if max > 0 && tally.consecutive_failures >= max {
                    return Some(StopReason::Failures {
                        consecutive: tally.consecutive_failures,
                        last: f.clone(),
                    });
                }
            }
            None => tally.consecutive_failures = 0,
        }
        if self.ticked {
            // A phase entered on this tick (or the initial one, on the first).
            if let (Some(name), Some(entered)) =
                (self.ctrl.phase_name(), self.ctrl.phase_entered_at())
            {
                let new = tally
                    .phases
                    .last()
                    .is_none_or(|e| e.phase != name || e.time_s != entered);
                if new {
                    tally.phases.push(super::summary::PhaseEntry {
                        phase: name.to_string(),
                        time_s: entered,
                    });
                }
            }
            if let Some(m) = &self.ctrl.report().exit {
                return Some(StopReason::Monitor(m.clone()));
            }
        }
        None
    }
}

/// Adds one to `map[key]`, allocating the key only the first time.
impl<B: QpBackend> InputSink for Stepper<B> {
    fn set_input(&mut self, input: InputId, sample_time: f64, value: Value) {
        Stepper::set_input(self, input, sample_time, value);
    }

    fn note_input(&mut self, input: InputId, note: String) {
        Stepper::note_input(self, input, note);
    }

    fn seen(&self, input: InputId) -> Option<Value> {
        let info = self.ctrl.task().graph().inputs().get(input.index())?;
        self.evaluated().then(|| {
            self.ctrl
                .value(AnyExpr::from_id(info.default.ty(), info.node))
        })
    }

    fn input_id(&self, name: &str) -> Option<InputId> {
        self.input(name).ok()
    }
}

fn bump(map: &mut BTreeMap<String, u64>, key: &str) {
    match map.get_mut(key) {
        Some(n) => *n += 1,
        None => {
            map.insert(key.to_string(), 1);
        }
    }
}
