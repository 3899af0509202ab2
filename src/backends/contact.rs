//! A compliant environment for the built-in kinematic arm: planes and boxes with a linear
//! stiffness and Coulomb friction (the stiffness model of seed 002, eq. 19), touched by a
//! sphere on a robot link, measured by a force/torque sensor on another link.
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
use nalgebra::{Isometry3, Vector3};
use thiserror::Error;

/// Errors building an environment.
#[derive(Debug, Error)]
pub enum ContactError {
    /// A link the robot does not have.
    #[error("the robot has no link `{0}`")]
    UnknownLink(String),
    /// A joint of the arm is not a joint of the model (or the other way round).
    #[error("joint `{0}` of the model is not a joint of the arm")]
    UnknownJoint(String),
    /// A stiffness, friction, radius or extent out of range.
    #[error("{what} must be {must}, found {value}")]
    BadValue {
        /// The quantity.
        what: &'static str,
        /// The condition it breaks.
        must: &'static str,
        /// The value given.
        value: f64,
    },
    /// A plane normal of zero length.
    #[error("a plane normal must not be zero")]
    ZeroNormal,
}

/// The shape of an obstacle, in the robot's base frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// The half-space `n·x ≤ offset` (n unit, pointing into free space).
    Plane {
        /// Unit outward normal.
        normal: Vector3<f64>,
        /// Position of the surface along the normal (m).
        offset: f64,
    },
    /// An axis-aligned box.
    Box {
        /// Centre (m).
        center: Vector3<f64>,
        /// Half extents along x, y, z (m).
        half: Vector3<f64>,
    },
}

/// An obstacle with a linear contact stiffness and Coulomb friction.
#[derive(Debug, Clone, PartialEq)]
pub struct Obstacle {
    /// Its shape.
    pub shape: Shape,
    /// Normal stiffness k_e (N/m): the normal force is k_e · penetration.
    pub stiffness: f64,
    /// Coulomb friction coefficient μ: tangential force μ·|F_n| against the sliding velocity.
    pub friction: f64,
}

/// Standard gravity (m/s²), along −z of the robot's base frame (tool gravity compensation).
pub const GRAVITY: f64 = 9.81;

/// Sliding speed (m/s) below which friction is scaled down linearly (regularised Coulomb),
/// so the force is continuous through zero velocity.
pub const FRICTION_VELOCITY_EPS: f64 = 1e-3;

impl Obstacle {
    /// A plane `normal·x = offset` (free space on the side `normal` points to).
    pub fn plane(
        normal: Vector3<f64>,
        offset: f64,
        stiffness: f64,
        friction: f64,
    ) -> Result<Obstacle, ContactError> {
        let len = normal.norm();
        if !(len.is_finite() && len > 0.0) {
            return Err(ContactError::ZeroNormal);
        }
        finite("the plane offset", offset)?;
        Obstacle::checked(
            Shape::Plane {
                normal: normal / len,
                offset,
            },
            stiffness,
            friction,
        )
    }

    /// An axis-aligned box with centre `center` and half extents `half`.
    pub fn cuboid(
        center: Vector3<f64>,
        half: Vector3<f64>,
        stiffness: f64,
        friction: f64,
    ) -> Result<Obstacle, ContactError> {
        for &h in half.iter() {
            positive("a box half extent", h)?;
        }
        for &c in center.iter() {
            finite("the box centre", c)?;
        }
        Obstacle::checked(Shape::Box { center, half }, stiffness, friction)
    }

    fn checked(shape: Shape, stiffness: f64, friction: f64) -> Result<Obstacle, ContactError> {
        positive("the contact stiffness", stiffness)?;
        if !(friction.is_finite() && friction >= 0.0) {
            return Err(ContactError::BadValue {
                what: "the friction coefficient",
                must: "finite and not negative",
                value: friction,
            });
        }
        Ok(Obstacle {
            shape,
            stiffness,
            friction,
        })
    }

    /// Penetration depth and outward unit normal of a sphere (centre `c`, radius `r`), if it
    /// touches.
    pub fn penetration(&self, c: &Vector3<f64>, r: f64) -> Option<(f64, Vector3<f64>)> {
        let (depth, n) = match &self.shape {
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

    /// The force on the sphere: k_e·δ·n, plus friction −μ k_e δ v_t/|v_t| (regularised below
    /// [`FRICTION_VELOCITY_EPS`]) for the sphere's velocity `v`.
    pub fn force(&self, c: &Vector3<f64>, r: f64, v: &Vector3<f64>) -> Vector3<f64> {
        let Some((depth, n)) = self.penetration(c, r) else {
            return Vector3::zeros();
        };
        let f_n = self.stiffness * depth;
        let v_t = v - n * n.dot(v);
        let speed = v_t.norm();
        let friction = if speed > 0.0 {
            -self.friction * f_n * (speed / FRICTION_VELOCITY_EPS).min(1.0) * v_t / speed
        } else {
            Vector3::zeros()
        };
        n * f_n + friction
    }
}

fn finite(what: &'static str, value: f64) -> Result<(), ContactError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ContactError::BadValue {
            what,
            must: "finite",
            value,
        })
    }
}

fn positive(what: &'static str, value: f64) -> Result<(), ContactError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ContactError::BadValue {
            what,
            must: "positive and finite",
            value,
        })
    }
}

/// What touches and what measures.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactSetup {
    /// The link carrying the contact sphere.
    pub touching_link: String,
    /// Sphere centre in that link's frame (m).
    pub offset: Vector3<f64>,
    /// Sphere radius (m); 0 for a point.
    pub radius: f64,
    /// The link whose frame the sensor reports in.
    pub sensor_link: String,
    /// The `wrench` input channel fed.
    pub channel: String,
    /// Tool mass (kg) and centre of mass in the sensor frame (m): gravity the sensor reads.
    pub tool: Option<(f64, Vector3<f64>)>,
}

/// A task's compliant environment: the obstacles and what touches and measures them.
#[derive(Debug, Clone, PartialEq)]
pub struct Environment {
    /// The obstacles.
    pub obstacles: Vec<Obstacle>,
    /// The contact sphere and the sensor.
    pub setup: ContactSetup,
}

impl Environment {
    /// The kinematic arm `arm` of `model` in this environment (a bad link or joint is a
    /// [`RobotError::Driver`] carrying the [`ContactError`]).
    pub fn wrap(&self, arm: KinematicArm, model: RobotModel) -> Result<CompliantArm, RobotError> {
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
        if !(setup.radius.is_finite() && setup.radius >= 0.0) {
            return Err(ContactError::BadValue {
                what: "the contact radius",
                must: "finite and not negative",
                value: setup.radius,
            });
        }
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
            let f = o.force(c, r, v);
            if let Some((_, n)) = o.penetration(c, r) {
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
