//! The checker's view of a robot: its joint variables and link frames in the task's graph.
//!
//! The robot model (URDF loading and kinematic expressions) lives in `tasl::robot`, which is
//! not part of this build yet; until it is, a `robot` declaration is reported as unsupported.

use crate::expr::{ExprGraph, Frame, Scalar, VarId};
use std::path::Path;

/// Placeholder for `tasl::robot::RobotModel` until that module is merged.
#[derive(Clone, Debug)]
pub struct RobotModel;

pub(crate) struct RobotBinding;

impl RobotBinding {
    /// Loads the URDF at `full` (written `path` in the task) and adds its kinematics to
    /// `graph`. The error is (message, label).
    pub(crate) fn load(
        _full: &Path,
        path: &str,
        _graph: &mut ExprGraph,
    ) -> Result<RobotBinding, (String, String)> {
        Err((
            format!("cannot load '{path}': robot models are not available in this build"),
            "URDF".into(),
        ))
    }
    pub(crate) fn joints(&self) -> Vec<(String, VarId)> {
        Vec::new()
    }
    pub(crate) fn link_frame(&self, _name: &str) -> Option<Frame> {
        None
    }
    pub(crate) fn joint_var(&self, _name: &str) -> Option<(VarId, Scalar)> {
        None
    }
    pub(crate) fn link_names(&self) -> Vec<String> {
        Vec::new()
    }
    pub(crate) fn has_passive_joint(&self, _name: &str) -> bool {
        false
    }
    pub(crate) fn into_model(self) -> Option<RobotModel> {
        None
    }
}
