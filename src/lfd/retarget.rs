//! Tool-trajectory retargeting (seed 000, eqs. 4–7): a tool pose trajectory seen by a camera
//! becomes a robot joint trajectory.
//!
//! The frame chain: T_tool^task = T_cam^task T_tool^cam; T_tool^base = T_task^base T_tool^task;
//! T_ee^base = T_tool^base (T_tool^ee)⁻¹. The joint trajectory then comes from tasl itself
//! (eq. 7's inverse kinematics done as replay): a task, built in code with the task builder,
//! whose end-effector frame tracks the target with an error constraint, the URDF's joint
//! position and velocity limits as hard rows and the controller's joint-velocity
//! regularization for smoothness, stepped at each sample from the previous sample's solution
//! until it converges. Samples it cannot reach, or where a
//! joint sits at a limit, are reported with their time.
use crate::control::{Controller, ControllerSettings};
use crate::expr::{Type, Value};
use crate::robot::RobotModel;
use crate::runtime::{JointState, Stepper, StepperSettings};
use crate::task::builder::{BuildError, RobotSpec, TaskBuilder};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use std::path::Path;
use thiserror::Error;

/// Why a trajectory cannot be retargeted.
#[derive(Debug, Error)]
pub enum RetargetError {
    /// A frame given as text is malformed.
    #[error("frame `{text}`: {why} (expected x,y,z,qx,qy,qz,qw: metres and a unit quaternion)")]
    Frame {
        /// The text.
        text: String,
        /// What is wrong.
        why: String,
    },
    /// The end-effector link is not in the URDF.
    #[error("link `{link}` is not in {urdf}{hint}")]
    UnknownLink {
        /// The link.
        link: String,
        /// The URDF.
        urdf: String,
        /// A did-you-mean, or empty.
        hint: String,
    },
    /// The tracking task could not be built.
    #[error("the tracking task: {0}")]
    Task(String),
    /// A tick of the tracking task failed.
    #[error("sample at t = {t} s: {message}")]
    Tick {
        /// The sample's time.
        t: f64,
        /// What failed.
        message: String,
    },
    /// Initial joint positions of the wrong length.
    #[error("the initial configuration has {got} values, the robot has {expected} joints")]
    InitialLength {
        /// Joints.
        expected: usize,
        /// Given.
        got: usize,
    },
}

/// Parses `x,y,z,qx,qy,qz,qw` (the quaternion normalized when within 1 % of unit length).
pub fn parse_frame(text: &str) -> Result<Isometry3<f64>, RetargetError> {
    let bad = |why: &str| RetargetError::Frame {
        text: text.to_string(),
        why: why.to_string(),
    };
    let v: Vec<f64> = text
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad("not seven numbers"))?;
    if v.len() != 7 {
        return Err(bad(&format!("{} numbers", v.len())));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(bad("a number is not finite"));
    }
    pose(v[0], v[1], v[2], v[3], v[4], v[5], v[6]).map_err(|why| bad(&why))
}

/// A pose from a position and a quaternion (x, y, z, w), which must be within 1 % of unit norm.
pub fn pose(
    x: f64,
    y: f64,
    z: f64,
    qx: f64,
    qy: f64,
    qz: f64,
    qw: f64,
) -> Result<Isometry3<f64>, String> {
    let q = Quaternion::new(qw, qx, qy, qz);
    let norm = q.norm();
    if (norm - 1.0).abs() > 0.01 {
        return Err(format!("the quaternion's norm is {norm}, not 1"));
    }
    Ok(Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_quaternion(q),
    ))
}

/// The fixed frames of the chain.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameChain {
    /// T_cam^task: the camera in the task frame.
    pub camera_in_task: Isometry3<f64>,
    /// T_task^base: the task frame in the robot's base.
    pub task_in_base: Isometry3<f64>,
    /// T_tool^ee: the tool in the end-effector frame.
    pub tool_in_ee: Isometry3<f64>,
}

impl FrameChain {
    /// T_ee^base for a tool pose T_tool^cam seen by the camera (eqs. 4–6).
    pub fn end_effector(&self, tool_in_camera: &Isometry3<f64>) -> Isometry3<f64> {
        let tool_in_task = self.camera_in_task * tool_in_camera;
        let tool_in_base = self.task_in_base * tool_in_task;
        tool_in_base * self.tool_in_ee.inverse()
    }
}

/// Settings of [`solve`].
#[derive(Clone, Debug, PartialEq)]
pub struct IkSettings {
    /// Iteration step of the tracking task (s); the error gain is its inverse, so each
    /// iteration is a full (damped, limited) Newton step.
    pub step: f64,
    /// Iterations at the first sample (from the initial configuration).
    pub first_iterations: usize,
    /// Iterations at each further sample (from the previous sample's solution).
    pub iterations: usize,
    /// A sample is reached when the position error is below this (m)…
    pub position_tolerance: f64,
    /// …and the orientation error below this (rad).
    pub rotation_tolerance: f64,
}

impl Default for IkSettings {
    fn default() -> Self {
        IkSettings {
            step: 0.01,
            first_iterations: 2000,
            iterations: 200,
            position_tolerance: 1e-5,
            rotation_tolerance: 1e-4,
        }
    }
}

/// One sample that could not be followed as asked.
#[derive(Clone, Debug, PartialEq)]
pub enum Problem {
    /// The end effector did not reach the target.
    Unreachable {
        /// The sample's time (s).
        t: f64,
        /// Position error left (m).
        position_error: f64,
        /// Orientation error left (rad).
        rotation_error: f64,
    },
    /// A joint sits at one of its position limits.
    AtLimit {
        /// The sample's time (s).
        t: f64,
        /// The joint.
        joint: String,
        /// Its position.
        position: f64,
    },
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Problem::Unreachable {
                t,
                position_error,
                rotation_error,
            } => write!(
                f,
                "t = {t} s: unreachable (position error {position_error:.3e} m, orientation error {rotation_error:.3e} rad)"
            ),
            Problem::AtLimit { t, joint, position } => {
                write!(f, "t = {t} s: joint `{joint}` at its limit ({position})")
            }
        }
    }
}

/// A retargeted joint trajectory.
#[derive(Clone, Debug, PartialEq)]
pub struct JointTrajectory {
    /// Joint names (URDF column order).
    pub joints: Vec<String>,
    /// Sample times (s).
    pub t: Vec<f64>,
    /// Joint positions per sample.
    pub q: Vec<Vec<f64>>,
    /// Samples not followed as asked.
    pub problems: Vec<Problem>,
}

impl JointTrajectory {
    /// As CSV: `time`, then `q.J` per joint.
    pub fn to_csv(&self) -> String {
        let mut out = String::from("time");
        for j in &self.joints {
            out += &format!(",q.{j}");
        }
        out.push('\n');
        for (t, q) in self.t.iter().zip(&self.q) {
            out += &format!("{t}");
            for v in q {
                out += &format!(",{v}");
            }
            out.push('\n');
        }
        out
    }
}

/// The joint trajectory of `model` whose link `ee` follows `targets` (time, T_ee^base), from
/// `q0` (URDF column order).
pub fn solve(
    urdf: &Path,
    model: &RobotModel,
    ee: &str,
    targets: &[(f64, Isometry3<f64>)],
    q0: &[f64],
    settings: &IkSettings,
) -> Result<JointTrajectory, RetargetError> {
    if model.link_index(ee).is_none() {
        return Err(RetargetError::UnknownLink {
            link: ee.to_string(),
            urdf: model.source().to_string(),
            hint: model
                .suggest_link(ee)
                .map(|s| format!("; did you mean `{s}`?"))
                .unwrap_or_default(),
        });
    }
    if q0.len() != model.dof() {
        return Err(RetargetError::InitialLength {
            expected: model.dof(),
            got: q0.len(),
        });
    }
    let gain = 1.0 / settings.step;
    let task_err = |e: BuildError| RetargetError::Task(e.to_string());
    // The tracking task: the end-effector frame follows the input `target` (an error
    // constraint, soft), the URDF's position and velocity limits as hard rows.
    let mut b = TaskBuilder::new();
    let spec = RobotSpec::new("arm", model.clone())
        .with_path(urdf.display().to_string())
        .with_initial(q0);
    let arm = b.robot(spec).map_err(task_err)?;
    let target = b
        .input("target", Value::zero(Type::Frame), false)
        .map_err(task_err)?;
    let ee_frame = b.link_frame(arm, ee).map_err(task_err)?;
    b.error("track", ee_frame, gain)
        .equal(target)
        .weight(1.0)
        .soft()
        .add()
        .map_err(task_err)?;
    let limits = b.limits_mut();
    (limits.position, limits.velocity, limits.gain) = (true, true, gain);
    let built = b.build().map_err(task_err)?;
    let joints = built.joints.clone();
    let names: Vec<String> = joints.iter().map(|(n, _)| n.clone()).collect();
    let ctrl = Controller::new(built.task, &ControllerSettings::default())
        .map_err(|e| RetargetError::Task(e.to_string()))?;
    let mut stepper = Stepper::new(ctrl, joints, StepperSettings::default())
        .map_err(|e| RetargetError::Task(e.to_string()))?;
    let target = stepper
        .input("target")
        .map_err(|e| RetargetError::Task(e.to_string()))?;
    let ee_index = model.link_index(ee).expect("checked above");
    let limits: Vec<(f64, f64)> = model
        .independent_joints()
        .iter()
        .map(|&j| {
            let l = &model.joints()[j].limits;
            (
                l.lower.unwrap_or(f64::NEG_INFINITY),
                l.upper.unwrap_or(f64::INFINITY),
            )
        })
        .collect();
    let mut q = q0.to_vec();
    let mut out = JointTrajectory {
        joints: names.clone(),
        t: Vec::with_capacity(targets.len()),
        q: Vec::with_capacity(targets.len()),
        problems: Vec::new(),
    };
    let mut clock = 0.0;
    for (k, (t, goal)) in targets.iter().enumerate() {
        let rotation = goal.rotation.to_rotation_matrix().into_inner();
        let origin = goal.translation.vector;
        let budget = if k == 0 {
            settings.first_iterations
        } else {
            settings.iterations
        };
        let error = |q: &[f64]| -> Result<(f64, f64), RetargetError> {
            let pose = model
                .forward_kinematics(q)
                .map_err(|e| RetargetError::Tick {
                    t: *t,
                    message: e.to_string(),
                })?[ee_index];
            Ok((
                (pose.translation.vector - origin).norm(),
                pose.rotation.angle_to(&goal.rotation),
            ))
        };
        for _ in 0..budget {
            let (pe, re) = error(&q)?;
            if pe < settings.position_tolerance * 0.1 && re < settings.rotation_tolerance * 0.1 {
                break;
            }
            stepper.set_input(target, clock, Value::Frame { rotation, origin });
            let step = stepper
                .step(clock, JointState::positions(&q))
                .map_err(|e| RetargetError::Tick {
                    t: *t,
                    message: e.to_string(),
                })?;
            if let Some(f) = step.failure {
                return Err(RetargetError::Tick {
                    t: *t,
                    message: f.message,
                });
            }
            for (qi, v) in q.iter_mut().zip(stepper.command()) {
                *qi += settings.step * v;
            }
            stepper.advance(settings.step);
            clock += settings.step;
        }
        let (pe, re) = error(&q)?;
        if pe > settings.position_tolerance || re > settings.rotation_tolerance {
            out.problems.push(Problem::Unreachable {
                t: *t,
                position_error: pe,
                rotation_error: re,
            });
        }
        for (c, &(lo, hi)) in limits.iter().enumerate() {
            // Within a millionth of the range (between 1e-9 and 1e-5) of a limit is at it.
            let eps = 1e-6 * (hi - lo).clamp(1e-3, 10.0);
            if q[c] <= lo + eps || q[c] >= hi - eps {
                out.problems.push(Problem::AtLimit {
                    t: *t,
                    joint: names[c].clone(),
                    position: q[c],
                });
            }
        }
        out.t.push(*t);
        out.q.push(q.clone());
    }
    Ok(out)
}
