//! [`GripperJoint`]: the dual-mode gripper of seed 001 (section 4.4, [`super::controller`]) on a
//! joint of the robot, run at its own rate inside the run loop.
//!
//! It wraps the robot. The gripper is one joint of the task: a prismatic finger, or the leading
//! joint of a mimic pair (the width is then `width_per_position` times the joint position, e.g.
//! 2 for two fingers moving apart symmetrically). Every gripper period (25 Hz by default,
//! against a policy at 5–10 Hz and a control loop at 1 kHz) the controller takes
//!
//! * the target width g_d and target force f_d from two scalar inputs (by default `grip_width`
//!   and `grip_force`, which the reference stream feeds, docs/streaming.md),
//! * the measured grip force f̂ from a scalar input (a tactile or finger-force sensor; by default
//!   `grip_force_measured`),
//!
//! as the task saw them at the last tick, and gives a new width command. Between updates the
//! joint is servoed to the command as a first-order motor, `q̇ = (q_cmd − q) / τ` within the
//! joint's velocity limit; this replaces whatever the task's QP asked of that joint (its own
//! rows leave it alone: the task should not constrain the gripper joint). A zero command to
//! the arm (a failed tick, a stop) does not release the grip: the gripper holds its command.
//!
//! For a run without a real gripper, [`GraspedObject`] simulates a compliant object between the
//! fingers: a spring of stiffness k that the fingers compress once the width is below its
//! width, giving f̂ = −k (w_obj − w) (grip forces are negative, as in the seed); it writes the
//! measured-force input every tick.
use crate::backends::gripper::controller::{
    DualModeGripper, GripMode, GripperError, GripperSettings,
};
use crate::expr::{ExprGraph, InputId, Value, VarId};
use crate::runtime::{InputSink, Robot, RobotError};
use std::cell::RefCell;
use std::rc::Rc;
use thiserror::Error;

/// Why the gripper cannot be set up.
#[derive(Debug, Error)]
pub enum GripperJointError {
    /// The joint is not one of the robot's.
    #[error("the gripper joint `{joint}` is not a joint of the task (joints: {known})")]
    UnknownJoint {
        /// The joint asked for.
        joint: String,
        /// The robot's joints.
        known: String,
    },
    /// An input is missing or not a scalar.
    #[error("the gripper needs a scalar input `{0}` in the task")]
    Input(String),
    /// A bad setting.
    #[error(transparent)]
    Settings(#[from] GripperError),
    /// A bad servo or scale setting.
    #[error("gripper: {what} must be positive and finite, got {value}")]
    Setting {
        /// Which setting.
        what: &'static str,
        /// Its value.
        value: f64,
    },
}

/// A simulated compliant object held between the fingers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspedObject {
    /// Its width (m): the fingers touch it below this width.
    pub width: f64,
    /// Its stiffness (N/m).
    pub stiffness: f64,
}

impl GraspedObject {
    /// The grip force at gripper width `w` (N, negative when squeezed).
    pub fn force(&self, w: f64) -> f64 {
        -self.stiffness * (self.width - w).max(0.0)
    }
}

/// How the gripper is wired into the task.
#[derive(Debug, Clone)]
pub struct GripperConfig {
    /// The gripper joint (a joint of the task).
    pub joint: String,
    /// Width per unit of joint position (1 for one finger measuring the width, 2 for a
    /// symmetric mimic pair).
    pub width_per_position: f64,
    /// Scalar input of the target width g_d.
    pub width_input: String,
    /// Scalar input of the target force f_d.
    pub force_input: String,
    /// Scalar input of the measured force f̂.
    pub measured_input: String,
    /// The controller's settings (period, gains, threshold); the width range is the joint's
    /// position range times `width_per_position` when the joint has limits.
    pub settings: GripperSettings,
    /// Time constant of the finger servo (s).
    pub servo_time_constant: f64,
    /// A simulated object between the fingers, feeding the measured-force input.
    pub object: Option<GraspedObject>,
}

impl GripperConfig {
    /// The defaults for `joint`: inputs `grip_width`, `grip_force`, `grip_force_measured`,
    /// seed 001's controller at 25 Hz, a 20 ms servo, no simulated object.
    pub fn new(joint: &str) -> GripperConfig {
        GripperConfig {
            joint: joint.to_string(),
            width_per_position: 1.0,
            width_input: "grip_width".into(),
            force_input: "grip_force".into(),
            measured_input: "grip_force_measured".into(),
            settings: GripperSettings::default(),
            servo_time_constant: 0.02,
            object: None,
        }
    }
}

/// One gripper update, as recorded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperRecord {
    /// Time (s).
    pub time: f64,
    /// Mode after the update.
    pub mode: GripMode,
    /// Target width g_d (m).
    pub target_width: f64,
    /// Target force f_d (N).
    pub target_force: f64,
    /// Measured force f̂ (N).
    pub measured_force: f64,
    /// Width command (m).
    pub command: f64,
    /// Measured width (m).
    pub width: f64,
}

impl GripperRecord {
    /// `gripper.csv`: a header, then one row per controller update.
    pub fn csv(records: &[GripperRecord]) -> String {
        let mut text = String::from(
            "time,mode,target_width,target_force,measured_force,width_command,width\n",
        );
        for r in records {
            let mode = match r.mode {
                GripMode::Position => "position",
                GripMode::Force => "force",
            };
            text.push_str(&format!(
                "{},{mode},{},{},{},{},{}\n",
                r.time, r.target_width, r.target_force, r.measured_force, r.command, r.width
            ));
        }
        text
    }
}

/// A robot with a dual-mode gripper on one of its joints (see the module docs).
pub struct GripperJoint {
    inner: Box<dyn Robot>,
    joint: usize,
    scale: f64,
    inputs: [InputId; 3],
    measured_id: InputId,
    controller: DualModeGripper,
    period: f64,
    tau: f64,
    velocity_limit: f64,
    object: Option<GraspedObject>,
    next_update: f64,
    q: Vec<f64>,
    records: Rc<RefCell<Vec<GripperRecord>>>,
    last_error: Option<GripperError>,
}

impl GripperJoint {
    /// Wraps `inner`, whose joints are `joints` (the stepper's, in the robot's order) of the
    /// task whose expressions are `graph`.
    pub fn new(
        mut inner: Box<dyn Robot>,
        graph: &ExprGraph,
        joints: &[(String, VarId)],
        config: GripperConfig,
    ) -> Result<GripperJoint, GripperJointError> {
        let names = inner.joint_names().to_vec();
        let joint = names
            .iter()
            .position(|n| *n == config.joint)
            .ok_or_else(|| GripperJointError::UnknownJoint {
                joint: config.joint.clone(),
                known: names.join(", "),
            })?;
        for (what, value) in [
            ("width per position", config.width_per_position),
            ("servo time constant", config.servo_time_constant),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(GripperJointError::Setting { what, value });
            }
        }
        let scalar = |name: &str| {
            let i = graph
                .inputs()
                .iter()
                .position(|i| i.name == name)
                .ok_or_else(|| GripperJointError::Input(name.to_string()))?;
            let info = &graph.inputs()[i];
            let i = InputId(i as u32);
            if info.default.as_scalar().is_none() {
                return Err(GripperJointError::Input(name.to_string()));
            }
            Ok(i)
        };
        let width = scalar(&config.width_input)?;
        let force = scalar(&config.force_input)?;
        let measured_id = scalar(&config.measured_input)?;
        let var = &graph.variables()[joints[joint].1.index()];
        let mut settings = config.settings.clone();
        if let Some((lo, hi)) = var.position_limits {
            let (a, b) = (
                lo * config.width_per_position,
                hi * config.width_per_position,
            );
            settings.width_range = (a.min(b), a.max(b));
        }
        let velocity_limit = var.velocity_limit.unwrap_or(f64::INFINITY);
        let mut q = vec![0.0; names.len()];
        inner
            .read_positions(&mut q)
            .map_err(|_| GripperJointError::Setting {
                what: "initial gripper position",
                value: f64::NAN,
            })?;
        let period = settings.period;
        let controller = DualModeGripper::new(settings, q[joint] * config.width_per_position)?;
        Ok(GripperJoint {
            inner,
            joint,
            scale: config.width_per_position,
            inputs: [width, force, measured_id],
            measured_id,
            controller,
            period,
            tau: config.servo_time_constant,
            velocity_limit,
            object: config.object,
            next_update: f64::NEG_INFINITY,
            q,
            records: Rc::default(),
            last_error: None,
        })
    }

    /// The updates so far, shared: the handle stays readable after the robot is boxed.
    pub fn records(&self) -> Rc<RefCell<Vec<GripperRecord>>> {
        self.records.clone()
    }

    /// The controller.
    pub fn controller(&self) -> &DualModeGripper {
        &self.controller
    }

    /// The last update's error (a non-finite target or measurement holds the command).
    pub fn last_error(&self) -> Option<&GripperError> {
        self.last_error.as_ref()
    }

    /// The wrapped robot.
    pub fn inner(&self) -> &dyn Robot {
        self.inner.as_ref()
    }

    fn width(&self) -> f64 {
        self.q[self.joint] * self.scale
    }
}

impl Robot for GripperJoint {
    fn joint_names(&self) -> &[String] {
        self.inner.joint_names()
    }

    fn read_positions(&mut self, q: &mut [f64]) -> Result<(), RobotError> {
        self.inner.read_positions(q)?;
        if q.len() == self.q.len() {
            self.q.copy_from_slice(q);
        }
        Ok(())
    }

    fn read_velocities(&mut self, qdot: &mut [f64]) -> Result<bool, RobotError> {
        self.inner.read_velocities(qdot)
    }

    fn read_torques(&mut self, tau: &mut [f64]) -> Result<bool, RobotError> {
        self.inner.read_torques(tau)
    }

    fn read_sensors(&mut self, t: f64, inputs: &mut dyn InputSink) -> Result<(), RobotError> {
        self.inner.read_sensors(t, inputs)?;
        // The controller reads the inputs as the task saw them at the last tick.
        let seen = self.inputs.map(|i| inputs.seen(i));
        if t + 1e-9 >= self.next_update && seen.iter().all(Option::is_some) {
            let [gd, fd, fm] = seen.map(|v| v.and_then(|v| v.as_scalar()).unwrap_or(f64::NAN));
            match self.controller.update(gd, fd, fm) {
                Ok(_) => self.last_error = None,
                Err(e) => self.last_error = Some(e),
            }
            self.records.borrow_mut().push(GripperRecord {
                time: t,
                mode: self.controller.mode(),
                target_width: gd,
                target_force: fd,
                measured_force: fm,
                command: self.controller.command(),
                width: self.width(),
            });
            // Keep the grid of the first update, skipping missed ones.
            let start = if self.next_update.is_finite() {
                self.next_update
            } else {
                t
            };
            let missed = ((t - start) / self.period).floor().max(0.0);
            self.next_update = start + (missed + 1.0) * self.period;
        }
        if let Some(object) = self.object {
            inputs.set_input(
                self.measured_id,
                t,
                Value::Scalar(object.force(self.width())),
            );
        }
        Ok(())
    }

    fn write_command(&mut self, qdot: &[f64]) -> Result<(), RobotError> {
        if qdot.len() != self.q.len() {
            return self.inner.write_command(qdot);
        }
        let mut cmd = qdot.to_vec();
        // Also on a zero command (a failed tick, a stop): the gripper holds its last command
        // instead of letting go of what it holds.
        let target = self.controller.command() / self.scale;
        let v = (target - self.q[self.joint]) / self.tau;
        cmd[self.joint] = v.clamp(-self.velocity_limit, self.velocity_limit);
        self.inner.write_command(&cmd)
    }

    fn advance(&mut self, dt: f64) -> Result<(), RobotError> {
        self.inner.advance(dt)
    }
}
