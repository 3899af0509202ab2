//! The checker's view of a robot: its joint variables and link frames as expressions in the
//! task's graph, built from a [`RobotModel`] (URDF) by composing each joint's constant origin
//! with its motion along the tree.

use crate::expr::{ExprGraph, Frame, Scalar, VarId, VarInfo, VarKind};
use crate::robot::JointKind;
pub use crate::robot::RobotModel;
use nalgebra::Vector3;
use std::path::Path;

pub(crate) struct RobotBinding {
    model: RobotModel,
    /// One frame per link, in the model's link order.
    frames: Vec<Frame>,
    /// (name, variable, expression) per independent joint, column order.
    vars: Vec<(String, VarId, Scalar)>,
}

impl RobotBinding {
    /// Loads the URDF at `full` (written `path` in the task) and adds its joint variables and
    /// link frames to `graph`. The error is (message, label).
    pub(crate) fn load(
        full: &Path,
        path: &str,
        graph: &mut ExprGraph,
    ) -> Result<RobotBinding, (String, String)> {
        let model = RobotModel::from_file(full).map_err(|e| match e {
            crate::robot::UrdfError::Io { source, .. } => (
                format!("cannot read URDF '{path}': {source}"),
                "this file".to_string(),
            ),
            other => (
                format!("invalid URDF '{path}'"),
                strip_file(&other.to_string(), full),
            ),
        })?;
        model
            .check_kinematics()
            .map_err(|e| (format!("unsupported robot in '{path}'"), e.to_string()))?;
        let mut vars = Vec::new();
        let mut column_expr = Vec::new();
        for &j in model.independent_joints() {
            let joint = &model.joints()[j];
            let mut info = VarInfo::new(joint.name.clone(), VarKind::Joint, 0.0);
            if joint.kind != JointKind::Continuous {
                if let (Some(lo), Some(hi)) = (joint.limits.lower, joint.limits.upper) {
                    info.position_limits = Some((lo, hi));
                    // Start inside the limits when 0 is outside them.
                    if !(lo..=hi).contains(&0.0) {
                        info.initial = 0.5 * (lo + hi);
                    }
                }
            }
            info.velocity_limit = joint.limits.velocity;
            let (v, s) = graph.add_variable(info);
            vars.push((joint.name.clone(), v, s));
            column_expr.push(s);
        }
        let identity = graph.const_frame(&nalgebra::Isometry3::identity());
        let mut frames = vec![identity; model.links().len()];
        for (k, joint) in model.joints().iter().enumerate() {
            let parent = frames[joint.parent];
            let origin = graph.const_frame(&joint.origin);
            let placed = graph.frame_compose(parent, origin);
            // The joint's coordinate: its own column, or an affine function of its leader's.
            let q = match (&joint.mimic, model.column(k)) {
                (Some(m), _) => model.column(m.leader).map(|c| {
                    let a = graph.constant(m.multiplier);
                    let b = graph.constant(m.offset);
                    let aq = graph.mul(a, column_expr[c]);
                    graph.add(aq, b)
                }),
                (None, Some(c)) => Some(column_expr[c]),
                (None, None) => None,
            };
            let frame = match (joint.kind, q) {
                (JointKind::Revolute | JointKind::Continuous, Some(q)) => {
                    let r = graph.rot_axis_const(joint.axis, q);
                    let zero = graph.const_vector(Vector3::zeros());
                    let m = graph.frame(r, zero);
                    graph.frame_compose(placed, m)
                }
                (JointKind::Prismatic, Some(q)) => {
                    let axis = graph.const_vector(joint.axis);
                    let d = graph.vscale(q, axis);
                    let id = graph.const_rotation(nalgebra::Matrix3::identity());
                    let m = graph.frame(id, d);
                    graph.frame_compose(placed, m)
                }
                _ => placed,
            };
            frames[joint.child] = frame;
        }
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

    pub(crate) fn into_model(self) -> Option<RobotModel> {
        Some(self.model)
    }
}

/// URDF errors start with the file path; the diagnostic already names the file.
fn strip_file(msg: &str, full: &Path) -> String {
    let prefix = format!("{}: ", full.display());
    msg.strip_prefix(&prefix).unwrap_or(msg).to_string()
}
