//! The built-in kinematic arm in a task's compliant environment ([`crate::task::environment`]):
//! planes and boxes with a linear stiffness and Coulomb friction (the stiffness model of seed
//! 002, eq. 19), touched by a sphere on a robot link, measured by a force/torque sensor on
//! another link. The declaration is the task's; the forces and the sensor are simulated here.
//!
//! It is a [`Robot`] wrapper ([`CompliantArm`]) around [`KinematicArm`], not an
//! [`crate::runtime::InputSource`]: the contact wrench is a function of the robot's own state
//! (forward kinematics of the measured joints), which only the robot has, and the wrapper keeps
//! the sample in the same step as the joint reading, as a real sensor would.
//!
//! Sign convention (that of an ATI or JR3 sensor on the tool side): the reading is the wrench
//! the environment (and gravity, if the tool has mass) exerts on the tool, expressed in the
//! sensor frame's axes about its origin. Pressing down on a table reads +F along the table's
//! normal.

use crate::backends::KinematicArm;
use crate::robot::RobotModel;
use crate::runtime::{InputSink, Robot, RobotError};
use crate::task::environment::{
    ContactSetup, Environment, EnvironmentError, Obstacle, Shape, GRAVITY,
};
use nalgebra::{Isometry3, Vector3};
use thiserror::Error;

/// Errors building the simulation of an environment.
#[derive(Debug, Error)]
pub enum ContactError {
    /// A link the robot does not have.
    #[error("the robot has no link `{0}`")]
    UnknownLink(String),
    /// A joint of the arm is not a joint of the model (or the other way round).
    #[error("joint `{0}` of the model is not a joint of the arm")]
    UnknownJoint(String),
    /// A value of the declaration out of range.
    #[error(transparent)]
    Declaration(#[from] EnvironmentError),
}

/// Sliding speed (m/s) below which friction is scaled down linearly (regularised Coulomb),
/// so the force is continuous through zero velocity.
pub(crate) const FRICTION_VELOCITY_EPS: f64 = 1e-3;

/// Penetration depth and outward unit normal of a sphere (centre `c`, radius `r`) in
/// `obstacle`, if it touches.
pub fn penetration(obstacle: &Obstacle, c: &Vector3<f64>, r: f64) -> Option<(f64, Vector3<f64>)> {
    let (depth, n) = match &obstacle.shape {
        Shape::Plane { normal, offset } => (r + offset - normal.dot(c), *normal),
        Shape::Box { center, half } => {
            let local = c - center;
            let closest = local.zip_map(half, |x, h| x.clamp(-h, h));
            let gap = local - closest;
            let dist = gap.norm();
            if dist > 0.0 {
                (r - dist, gap / dist)
            } else {
                // Centre inside: leave through the nearest face.
                let depth_to = half - local.abs();
                let i = depth_to.imin();
                let mut n = Vector3::zeros();
                n[i] = if local[i] >= 0.0 { 1.0 } else { -1.0 };
                (r + depth_to[i], n)
            }
        }
    };
    (depth > 0.0).then_some((depth, n))
}

/// The force of `obstacle` on the sphere: k_e·δ·n, plus friction −μ k_e δ v_t/|v_t|
/// (regularised below [`FRICTION_VELOCITY_EPS`]) for the sphere's velocity `v`.
pub(crate) fn contact_force(
    obstacle: &Obstacle,
    c: &Vector3<f64>,
    r: f64,
    v: &Vector3<f64>,
) -> Vector3<f64> {
    let Some((depth, n)) = penetration(obstacle, c, r) else {
        return Vector3::zeros();
    };
    let f_n = obstacle.stiffness * depth;
    let v_t = v - n * n.dot(v);
    let speed = v_t.norm();
    let friction = if speed > 0.0 {
        -obstacle.friction * f_n * (speed / FRICTION_VELOCITY_EPS).min(1.0) * v_t / speed
    } else {
        Vector3::zeros()
    };
    n * f_n + friction
}

// Defined beside the simulation, so that the declaration (the task layer) knows nothing of it.
impl Environment {
    /// The kinematic arm `arm` of `model` in this environment (a bad link or joint is a
    /// [`RobotError::Driver`] carrying the [`ContactError`]).
    pub(crate) fn wrap(
        &self,
        arm: KinematicArm,
        model: RobotModel,
    ) -> Result<CompliantArm, RobotError> {
        CompliantArm::new(arm, model, self.obstacles.clone(), self.setup.clone())
            .map_err(|e| RobotError::Driver(Box::new(e)))
    }
}

/// The kinematic arm in a compliant environment: joints as [`KinematicArm`], and a
/// force/torque sensor reading the contact wrench of the obstacles.
#[derive(Debug, Clone)]
pub struct CompliantArm {
    arm: KinematicArm,
    model: RobotModel,
    obstacles: Vec<Obstacle>,
    setup: ContactSetup,
    touching: usize,
    sensor: usize,
    /// Model joint c takes arm joint `columns[c]`.
    columns: Vec<usize>,
    /// Sphere centre and time at the previous reading, for the sliding velocity.
    previous: Option<(f64, Vector3<f64>)>,
    last_wrench: (Vector3<f64>, Vector3<f64>),
}

impl CompliantArm {
    /// Wraps `arm` (whose joints are the model's independent joints, by name).
    pub fn new(
        arm: KinematicArm,
        model: RobotModel,
        obstacles: Vec<Obstacle>,
        setup: ContactSetup,
    ) -> Result<CompliantArm, ContactError> {
        let link = |n: &str| {
            model
                .link_index(n)
                .ok_or_else(|| ContactError::UnknownLink(n.to_string()))
        };
        let touching = link(&setup.touching_link)?;
        let sensor = link(&setup.sensor_link)?;
        setup.check()?;
        let columns = model
            .independent_joints()
            .iter()
            .map(|&j| {
                let name = &model.joints()[j].name;
                arm.joint_names()
                    .iter()
                    .position(|n| n == name)
                    .ok_or_else(|| ContactError::UnknownJoint(name.clone()))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(CompliantArm {
            arm,
            model,
            obstacles,
            setup,
            touching,
            sensor,
            columns,
            previous: None,
            last_wrench: (Vector3::zeros(), Vector3::zeros()),
        })
    }

    /// The wrapped arm.
    pub fn arm(&self) -> &KinematicArm {
        &self.arm
    }

    /// Moves the arm to `q` (at rest), as if it had been started there.
    pub fn set_positions(&mut self, q: &[f64]) -> Result<(), RobotError> {
        self.arm = KinematicArm::new(self.arm.joint_names().to_vec(), q.to_vec())?;
        self.previous = None;
        Ok(())
    }

    /// The last reading (force, torque), in the sensor frame about its origin.
    pub fn last_wrench(&self) -> (Vector3<f64>, Vector3<f64>) {
        self.last_wrench
    }

    /// Base-frame poses of the touching and sensor links at the arm's joint positions.
    pub fn poses(&self) -> Result<(Isometry3<f64>, Isometry3<f64>), RobotError> {
        let q = self.arm.positions();
        let qm: Vec<f64> = self.columns.iter().map(|&c| q[c]).collect();
        let poses = self
            .model
            .forward_kinematics(&qm)
            .map_err(|e| RobotError::Driver(Box::new(e)))?;
        Ok((poses[self.touching], poses[self.sensor]))
    }

    /// The sensor reading for the sphere centre `c` moving at `v` with the sensor at `sensor`.
    pub fn reading(
        &self,
        c: &Vector3<f64>,
        v: &Vector3<f64>,
        sensor: &Isometry3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let r = self.setup.radius;
        let mut force = Vector3::zeros();
        let mut torque = Vector3::zeros();
        for o in &self.obstacles {
            let f = contact_force(o, c, r, v);
            if let Some((_, n)) = penetration(o, c, r) {
                // The force acts at the contact point on the sphere's surface.
                let x = c - n * r;
                force += f;
                torque += (x - sensor.translation.vector).cross(&f);
            }
        }
        let r_s_inv = sensor.rotation.inverse();
        let mut f_s = r_s_inv * force;
        let mut m_s = r_s_inv * torque;
        if let Some((mass, com)) = self.setup.tool {
            let f_g = r_s_inv * Vector3::new(0.0, 0.0, -mass * GRAVITY);
            f_s += f_g;
            m_s += com.cross(&f_g);
        }
        (f_s, m_s)
    }
}

impl Robot for CompliantArm {
    fn joint_names(&self) -> &[String] {
        self.arm.joint_names()
    }
    fn read_positions(&mut self, q: &mut [f64]) -> Result<(), RobotError> {
        self.arm.read_positions(q)
    }
    fn read_velocities(&mut self, qdot: &mut [f64]) -> Result<bool, RobotError> {
        self.arm.read_velocities(qdot)
    }
    fn read_sensors(&mut self, t: f64, inputs: &mut dyn InputSink) -> Result<(), RobotError> {
        let (touch, sensor) = self.poses()?;
        let c = touch * nalgebra::Point3::from(self.setup.offset);
        let c = c.coords;
        let v = match self.previous {
            Some((t0, c0)) if t > t0 => (c - c0) / (t - t0),
            _ => Vector3::zeros(),
        };
        self.previous = Some((t, c));
        let (force, torque) = self.reading(&c, &v, &sensor);
        self.last_wrench = (force, torque);
        let id = inputs
            .input_id(&self.setup.channel)
            .ok_or_else(|| RobotError::UnknownInput(self.setup.channel.clone()))?;
        inputs.set_input(id, t, crate::expr::Value::Wrench { force, torque });
        Ok(())
    }
    fn write_command(&mut self, qdot: &[f64]) -> Result<(), RobotError> {
        self.arm.write_command(qdot)
    }
    fn advance(&mut self, dt: f64) -> Result<(), RobotError> {
        self.arm.advance(dt)
    }
}
