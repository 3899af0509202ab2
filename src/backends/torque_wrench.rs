//! [`TorqueWrench`]: a virtual force/torque sensor from joint torques (seed 000, eqs. 8–9).
//!
//! Wraps a robot that measures its joint torques and feeds task `wrench` inputs with the
//! external wrench those torques imply at a URDF link, F = (Jᵀ)⁺(τ − M q̈ − C q̇ − G) from the
//! URDF's inertials ([`crate::dynamics`]), q̈ from the difference of successive measured
//! velocities. The value has the convention of tasl's F/T channels: the wrench that what lies
//! beyond the link (tool, payload, the world it touches) applies to the link, about the link
//! origin, in the link frame, so the channel can stand in for a wrist sensor at that link.
//! It reads the tool's weight as a wrist sensor does, since the URDF does not know the tool.
use crate::dynamics::identify::{rnea_linear, DynamicsParams, IdentifiedDynamics, LinkParams};
use crate::dynamics::{wrench_from_residual, DynamicsError, Motion};
use crate::expr::{InputId, Value};
use crate::robot::RobotModel;
use crate::runtime::{InputSink, Robot, RobotError};
use nalgebra::DVector;
use nalgebra::Vector3;
use thiserror::Error;

/// Why the virtual sensor cannot be set up or read.
#[derive(Debug, Error)]
pub(crate) enum TorqueWrenchError {
    /// The link is not in the URDF.
    #[error("link `{link}` is not in {urdf}{hint}")]
    UnknownLink {
        /// The link named.
        link: String,
        /// The URDF.
        urdf: String,
        /// A did-you-mean, or empty.
        hint: String,
    },
    /// A robot joint is not an independent joint of the URDF.
    #[error("the robot's joint `{0}` is not a movable joint of the task's URDF")]
    UnknownJoint(String),
    /// A movable joint of the URDF is not one of the robot's.
    #[error("joint `{0}` of the task's URDF is not driven by the task; estimating a wrench from torques needs every joint")]
    UndrivenJoint(String),
    /// Identified parameters that belong to another robot.
    #[error("the dynamics parameters do not fit the task's URDF: {0}")]
    Parameters(String),
    /// The robot does not measure joint torques (or velocities).
    #[error("the robot does not report joint {0}; the wrench cannot be estimated from torques")]
    NotMeasured(&'static str),
    /// The dynamics could not be evaluated.
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
}

fn driver(e: TorqueWrenchError) -> RobotError {
    RobotError::Driver(Box::new(e))
}

/// One estimated channel.
#[derive(Debug, Clone)]
struct Channel {
    input: InputId,
    link: usize,
}

/// A robot whose `wrench` inputs come from its joint torques.
pub(crate) struct TorqueWrench {
    inner: Box<dyn Robot>,
    model: RobotModel,
    channels: Vec<Channel>,
    /// `column[k]`: the model column of the robot's joint `k`.
    column: Vec<usize>,
    damping: f64,
    gravity: Vector3<f64>,
    /// The URDF's inertials in the linear form, converted once rather than every tick.
    urdf_params: Vec<LinkParams>,
    /// Identified parameters replacing the URDF's inertials, if given.
    identified: Option<IdentifiedDynamics>,
    q: Vec<f64>,
    qd: Vec<f64>,
    qd_prev: Vec<f64>,
    tau: Vec<f64>,
    t_prev: Option<f64>,
    scratch: Vec<f64>,
    /// Whether the robot has ever reported torques (a robot that never does is an error; a
    /// later missing sample is a dropout, aged by the stepper's input watchdog).
    measured: bool,
}

impl std::fmt::Debug for TorqueWrench {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TorqueWrench")
            .field("channels", &self.channels)
            .field("damping", &self.damping)
            .finish_non_exhaustive()
    }
}

impl TorqueWrench {
    /// Wraps `inner`: each (input, link) of `channels` is fed the wrench at that URDF link of
    /// `model`, with the pseudo-inverse damping `damping` (see
    /// [`DEFAULT_WRENCH_DAMPING`](crate::dynamics::DEFAULT_WRENCH_DAMPING)).
    pub fn new(
        inner: Box<dyn Robot>,
        model: RobotModel,
        channels: &[(InputId, String)],
        damping: f64,
    ) -> Result<TorqueWrench, TorqueWrenchError> {
        let mut resolved = Vec::new();
        for (input, link) in channels {
            let Some(index) = model.link_index(link) else {
                return Err(TorqueWrenchError::UnknownLink {
                    link: link.clone(),
                    urdf: model.source().to_string(),
                    hint: model
                        .suggest_link(link)
                        .map(|s| format!("; did you mean `{s}`?"))
                        .unwrap_or_default(),
                });
            };
            resolved.push(Channel {
                input: *input,
                link: index,
            });
        }
        let mut column = Vec::new();
        for name in inner.joint_names() {
            let c = model
                .joint_index(name)
                .and_then(|j| model.column(j))
                .ok_or_else(|| TorqueWrenchError::UnknownJoint(name.clone()))?;
            column.push(c);
        }
        let n = model.dof();
        let m = column.len();
        if m != n {
            // The dynamics need every joint's motion: a task that drives only some joints
            // leaves the others unknown.
            let driven: Vec<usize> = column.clone();
            let missing = model
                .independent_joints()
                .iter()
                .enumerate()
                .find(|(c, _)| !driven.contains(c))
                .map(|(_, &j)| model.joints()[j].name.clone())
                .unwrap_or_default();
            return Err(TorqueWrenchError::UndrivenJoint(missing));
        }
        Ok(TorqueWrench {
            inner,
            channels: resolved,
            column,
            damping,
            gravity: crate::dynamics::standard_gravity(),
            urdf_params: DynamicsParams::from_urdf(&model).params,
            identified: None,
            q: vec![0.0; n],
            qd: vec![0.0; n],
            qd_prev: vec![0.0; n],
            tau: vec![0.0; n],
            t_prev: None,
            scratch: vec![0.0; m],
            measured: false,
            model,
        })
    }

    /// Uses identified parameters (`tasl identify`) instead of the URDF's inertials.
    pub(crate) fn with_identified(
        mut self,
        identified: IdentifiedDynamics,
    ) -> Result<TorqueWrench, TorqueWrenchError> {
        identified
            .fits(&self.model)
            .map_err(TorqueWrenchError::Parameters)?;
        self.identified = Some(identified);
        Ok(self)
    }

    fn estimate(&mut self, t: f64, inputs: &mut dyn InputSink) -> Result<(), RobotError> {
        self.inner.read_positions(&mut self.scratch)?;
        for (k, &c) in self.column.iter().enumerate() {
            self.q[c] = self.scratch[k];
        }
        if !self.inner.read_velocities(&mut self.scratch)? {
            return Err(driver(TorqueWrenchError::NotMeasured("velocities")));
        }
        for (k, &c) in self.column.iter().enumerate() {
            self.qd[c] = self.scratch[k];
        }
        if !self.inner.read_torques(&mut self.scratch)? {
            if self.measured {
                return Ok(());
            }
            return Err(driver(TorqueWrenchError::NotMeasured("torques")));
        }
        self.measured = true;
        for (k, &c) in self.column.iter().enumerate() {
            self.tau[c] = self.scratch[k];
        }
        // q̈ by the backward difference of the measured velocities (0 on the first tick).
        let qdd: Vec<f64> = match self.t_prev {
            Some(tp) if t > tp => self
                .qd
                .iter()
                .zip(&self.qd_prev)
                .map(|(a, b)| (a - b) / (t - tp))
                .collect(),
            _ => vec![0.0; self.qd.len()],
        };
        self.qd_prev.copy_from_slice(&self.qd);
        self.t_prev = Some(t);
        let poses = self
            .model
            .forward_kinematics(&self.q)
            .map_err(|e| driver(DynamicsError::from(e).into()))?;
        let motion = Motion {
            q: &self.q,
            qd: &self.qd,
            qdd: &qdd,
        };
        let model_tau = match &self.identified {
            Some(fit) => fit.torques(&self.model, &motion),
            None => rnea_linear(&self.model, &self.urdf_params, &motion, &self.gravity),
        }
        .map_err(|e| driver(e.into()))?;
        let residual = DVector::from_column_slice(&self.tau) - model_tau;
        for ch in &self.channels {
            let f = wrench_from_residual(&self.model, ch.link, &self.q, &residual, self.damping)
                .map_err(|e| driver(e.into()))?;
            // Eq. 9's F is what the robot exerts at the link; a wrist sensor reads what the
            // far side exerts on the link: the opposite, turned into the link's axes.
            let to_link = poses[ch.link].rotation.inverse();
            let force = to_link * -Vector3::new(f[0], f[1], f[2]);
            let torque = to_link * -Vector3::new(f[3], f[4], f[5]);
            inputs.set_input(ch.input, t, Value::Wrench { force, torque });
        }
        Ok(())
    }
}

impl Robot for TorqueWrench {
    fn joint_names(&self) -> &[String] {
        self.inner.joint_names()
    }
    fn read_positions(&mut self, q: &mut [f64]) -> Result<(), RobotError> {
        self.inner.read_positions(q)
    }
    fn read_velocities(&mut self, qdot: &mut [f64]) -> Result<bool, RobotError> {
        self.inner.read_velocities(qdot)
    }
    fn read_torques(&mut self, tau: &mut [f64]) -> Result<bool, RobotError> {
        self.inner.read_torques(tau)
    }
    fn read_sensors(&mut self, t: f64, inputs: &mut dyn InputSink) -> Result<(), RobotError> {
        self.inner.read_sensors(t, inputs)?;
        self.estimate(t, inputs)
    }
    fn write_command(&mut self, qdot: &[f64]) -> Result<(), RobotError> {
        self.inner.write_command(qdot)
    }
    fn advance(&mut self, dt: f64) -> Result<(), RobotError> {
        self.inner.advance(dt)
    }
}
/// The estimate a run asks for: `channels` (`(input, link)`) of the task whose inputs are
/// `inputs`, from `robot`'s torques, with `damping` and optionally the parameters identified
/// by `tasl identify` in `params`. Errors are in the user's words, after the option's name.
pub(crate) fn for_task(
    robot: Box<dyn Robot>,
    model: RobotModel,
    inputs: &[crate::expr::InputInfo],
    channels: &[(String, String)],
    damping: f64,
    params: Option<&std::path::Path>,
) -> Result<TorqueWrench, String> {
    let mut resolved = Vec::new();
    for (channel, link) in channels {
        let Some(i) = inputs.iter().position(|i| i.name == *channel) else {
            return Err(format!("{channel}=...: the task has no input `{channel}`"));
        };
        if inputs[i].default.ty() != crate::expr::Type::Wrench {
            return Err(format!("{channel}=...: input `{channel}` is not a wrench"));
        }
        resolved.push((InputId(i as u32), link.clone()));
    }
    let fail = |e: String| format!("(torques to wrench): {e}");
    let wrapped =
        TorqueWrench::new(robot, model, &resolved, damping).map_err(|e| fail(e.to_string()))?;
    let Some(path) = params else {
        return Ok(wrapped);
    };
    let file = path.display().to_string();
    let text =
        crate::support::input_file::read_text(crate::support::input_file::FileKind::Json, path)
            .map_err(|e| fail(format!("{file}: cannot read: {e}")))?;
    let fit: IdentifiedDynamics = serde_json::from_str(&text)
        .map_err(|e| fail(format!("{file}: not a `tasl identify` parameter file: {e}")))?;
    wrapped
        .with_identified(fit)
        .map_err(|e| fail(format!("{file}: {e}")))
}
