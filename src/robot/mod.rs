//! Robot models from URDF: loading with validation, the kinematic tree, numeric forward
//! kinematics and geometric Jacobians, and (in [`RobotExpressions`]) the link frames as
//! expression-graph nodes.
//!
//! Conventions: link 0 is the root; joints are in topological order with
//! `joints()[k].child == k + 1`; joint values `q` and Jacobian columns follow
//! [`RobotModel::independent_joints`] (revolute, continuous and prismatic joints that are not
//! mimic joints). Jacobians are geometric, linear rows first, for the link frame origin,
//! expressed in the root frame.
//!
//! Mimic chains (a mimic of a mimic) are resolved to the first non-mimic joint by composing
//! the affine maps; mimic cycles are rejected.
mod error;
mod expressions;
mod kinematics;
mod model;
pub(crate) mod xml_checks;

pub use error::{KinematicsError, UrdfError};
pub use expressions::RobotExpressions;
pub use model::{
    rpy_rotation, Collision, Geometry, Inertial, Joint, JointKind, JointLimits, Link, Mimic,
    RobotModel,
};

/// The candidate `name` is plausibly a typo of: the crate's one policy,
/// [`crate::support::suggest::did_you_mean`].
pub fn suggest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    crate::support::suggest::did_you_mean(name, candidates)
}
