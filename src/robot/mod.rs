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
mod xml_checks;

use crate::suggest::edit_distance;
pub use error::{KinematicsError, UrdfError};
pub use expressions::RobotExpressions;
pub use model::{
    rpy_rotation, Collision, Geometry, Inertial, Joint, JointKind, JointLimits, Link, Mimic,
    RobotModel,
};

/// The closest candidate to `name` by edit distance, if it is plausibly a typo
/// (distance ≤ max(2, len/3)).
pub fn suggest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let limit = (name.chars().count() / 3).max(2);
    candidates
        .into_iter()
        .map(|c| (edit_distance(name, c), c))
        .filter(|&(d, _)| d <= limit)
        .min()
        .map(|(_, c)| c)
}
