//! The checker's view of a robot: its joint variables and link frames as expressions in the
//! task's graph ([`RobotExpressions`]), with the names the checker resolves and suggests.

use crate::expr::{ExprGraph, Frame, Scalar, VarId};
pub use crate::robot::RobotModel;
use crate::robot::{RobotExpressions, UrdfError};

pub(crate) struct RobotBinding {
    model: RobotModel,
    /// One frame per link, in the model's link order.
    frames: Vec<Frame>,
    /// (name, variable, expression) per independent joint, column order.
    vars: Vec<(String, VarId, Scalar)>,
}

impl RobotBinding {
    /// Binds the robot `loaded` from the URDF written `path` in the task (named `source_name`
    /// in its own errors): adds its joint variables and link frames to `graph`. The error is
    /// (message, label).
    pub(crate) fn bind(
        loaded: Result<RobotModel, UrdfError>,
        path: &str,
        source_name: &str,
        graph: &mut ExprGraph,
    ) -> Result<RobotBinding, (String, String)> {
        let model = loaded.map_err(|e| match e {
            UrdfError::Io { source, .. } => (
                format!("cannot read URDF '{path}': {source}"),
                "this file".to_string(),
            ),
            other => (
                format!("invalid URDF '{path}'"),
                strip_file(&other.to_string(), source_name),
            ),
        })?;
        let robot = RobotExpressions::build(&model, graph).map_err(|e| {
            (
                format!("unsupported robot in '{path}'"),
                strip_file(&e.to_string(), source_name),
            )
        })?;
        let mut vars = Vec::new();
        for (k, &(v, s)) in robot.joint_vars().iter().enumerate() {
            let joint = &model.joints()[model.independent_joints()[k]];
            // Start inside the limits when 0 is outside them.
            if let Some((lo, hi)) = graph.variables()[v.index()].position_limits {
                if !(lo..=hi).contains(&0.0) {
                    graph.variable_info_mut(v).initial = 0.5 * (lo + hi);
                }
            }
            vars.push((joint.name.clone(), v, s));
        }
        let frames = robot.frames().to_vec();
        Ok(RobotBinding {
            model,
            frames,
            vars,
        })
    }

    /// Joint variables in column order.
    pub(crate) fn joints(&self) -> Vec<(String, VarId)> {
        self.vars.iter().map(|(n, v, _)| (n.clone(), *v)).collect()
    }

    /// Joint variables and their scalar expressions, in column order.
    pub(crate) fn joint_scalars(&self) -> Vec<(VarId, Scalar)> {
        self.vars.iter().map(|(_, v, s)| (*v, *s)).collect()
    }

    /// The frame of link `name` in the robot's root frame.
    pub(crate) fn link_frame(&self, name: &str) -> Option<Frame> {
        self.model.link_index(name).map(|i| self.frames[i])
    }

    /// The variable of an independent joint.
    pub(crate) fn joint_var(&self, name: &str) -> Option<(VarId, Scalar)> {
        self.vars
            .iter()
            .find(|(n, _, _)| n == name)
            .map(|(_, v, s)| (*v, *s))
    }

    /// All link names, for suggestions.
    pub(crate) fn link_names(&self) -> Vec<String> {
        self.model.links().iter().map(|l| l.name.clone()).collect()
    }

    /// True if `name` is a joint of the URDF without its own variable (fixed or mimic).
    pub(crate) fn has_passive_joint(&self, name: &str) -> bool {
        self.model.joint_index(name).is_some() && self.joint_var(name).is_none()
    }

    /// The robot model.
    pub(crate) fn model(&self) -> &RobotModel {
        &self.model
    }

    pub(crate) fn into_model(self) -> Option<RobotModel> {
        Some(self.model)
    }
}

/// URDF errors start with the file path; the diagnostic already names the file.
fn strip_file(msg: &str, source_name: &str) -> String {
    let prefix = format!("{source_name}: ");
    msg.strip_prefix(&prefix).unwrap_or(msg).to_string()
}
