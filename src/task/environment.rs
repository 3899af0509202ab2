//! A task's compliant environment as the task declares it (`environment plane|box …`): the
//! obstacles with their stiffness and friction, the sphere on a robot link that touches them,
//! the force/torque sensor that measures and the tool it carries.
//!
//! This is data only. The built-in arm simulates it (`backends/contact.rs`); MuJoCo
//! makes the declared tool physical (`backends::mujoco::contact_tool`).

use nalgebra::Vector3;
use thiserror::Error;

/// Standard gravity (m/s²), along −z of the robot's base frame (tool gravity compensation).
pub(crate) const GRAVITY: f64 = 9.81;

/// A value of a declaration out of range.
#[derive(Debug, Error)]
pub enum EnvironmentError {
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

impl Obstacle {
    /// A plane `normal·x = offset` (free space on the side `normal` points to).
    pub fn plane(
        normal: Vector3<f64>,
        offset: f64,
        stiffness: f64,
        friction: f64,
    ) -> Result<Obstacle, EnvironmentError> {
        let len = normal.norm();
        if !(len.is_finite() && len > 0.0) {
            return Err(EnvironmentError::ZeroNormal);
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
    ) -> Result<Obstacle, EnvironmentError> {
        for &h in half.iter() {
            positive("a box half extent", h)?;
        }
        for &c in center.iter() {
            finite("the box centre", c)?;
        }
        Obstacle::checked(Shape::Box { center, half }, stiffness, friction)
    }

    fn checked(shape: Shape, stiffness: f64, friction: f64) -> Result<Obstacle, EnvironmentError> {
        positive("the contact stiffness", stiffness)?;
        if !(friction.is_finite() && friction >= 0.0) {
            return Err(EnvironmentError::BadValue {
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
}

fn finite(what: &'static str, value: f64) -> Result<(), EnvironmentError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(EnvironmentError::BadValue {
            what,
            must: "finite",
            value,
        })
    }
}

fn positive(what: &'static str, value: f64) -> Result<(), EnvironmentError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(EnvironmentError::BadValue {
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

impl ContactSetup {
    /// Refuses a contact radius that is negative or not finite.
    pub fn check(&self) -> Result<(), EnvironmentError> {
        if self.radius.is_finite() && self.radius >= 0.0 {
            Ok(())
        } else {
            Err(EnvironmentError::BadValue {
                what: "the contact radius",
                must: "finite and not negative",
                value: self.radius,
            })
        }
    }
}

/// A task's compliant environment: the obstacles and what touches and measures them.
#[derive(Debug, Clone, PartialEq)]
pub struct Environment {
    /// The obstacles.
    pub obstacles: Vec<Obstacle>,
    /// The contact sphere and the sensor.
    pub setup: ContactSetup,
}
