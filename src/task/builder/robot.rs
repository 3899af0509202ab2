//! A robot in a task: its joint variables and link frames as expressions in the task's graph
//! ([`RobotExpressions`]), with the names the task (and the checker) resolves and suggests.

use crate::expr::{ExprGraph, Frame, Scalar, VarId};
use crate::robot::{RobotExpressions, RobotModel, UrdfError};

pub(crate) struct RobotBinding {
    model: RobotModel,
    /// One frame per link, in the model's link order, in the task's world frame.
    frames: Vec<Frame>,
    /// (URDF name, variable, expression) per independent joint, column order.
    vars: Vec<(String, VarId, Scalar)>,
    /// `robot.` before each joint's name where the user sees it (variables, trace, `--q0`),
    /// or empty when the task has one robot (its joints keep their URDF names).
    prefix: String,
}

impl RobotBinding {
    /// Binds `model`: adds its joint variables and link frames to `graph`. With `base` (a
    /// constant frame), every link frame is `base ∘ (the URDF's own FK)`; without, the URDF's
    /// frames are the world's, node for node as before bases existed. `prefix` goes before
    /// each joint variable's name. Refused for a model the kinematics does not handle.
    pub(crate) fn bind(
        model: RobotModel,
        graph: &mut ExprGraph,
        base: Option<Frame>,
        prefix: &str,
    ) -> Result<RobotBinding, UrdfError> {
        let robot = RobotExpressions::build(&model, graph)?;
        let mut vars = Vec::new();
        for (k, &(v, s)) in robot.joint_vars().iter().enumerate() {
            let joint = &model.joints()[model.independent_joints()[k]];
            // Start inside the limits when 0 is outside them.
            if let Some((lo, hi)) = graph.variables()[v.index()].position_limits {
                if !(lo..=hi).contains(&0.0) {
                    graph.variable_info_mut(v).initial = 0.5 * (lo + hi);
                }
            }
            if !prefix.is_empty() {
                graph.variable_info_mut(v).name = format!("{prefix}{}", joint.name);
            }
            vars.push((joint.name.clone(), v, s));
        }
        let frames = match base {
            None => robot.frames().to_vec(),
            Some(b) => robot
                .frames()
                .iter()
                .map(|&f| graph.frame_compose(b, f))
                .collect(),
        };
        Ok(RobotBinding {
            model,
            frames,
            vars,
            prefix: prefix.to_string(),
        })
    }

    /// Names the joint variables `prefix` + URDF name from now on, in `graph` too.
    pub(crate) fn set_prefix(&mut self, prefix: &str, graph: &mut ExprGraph) {
        self.prefix = prefix.to_string();
        for (name, v, _) in &self.vars {
            graph.variable_info_mut(*v).name = format!("{prefix}{name}");
        }
    }

    /// Joint variables in column order, with the names the user sees (see `prefix`).
    pub(crate) fn joints(&self) -> Vec<(String, VarId)> {
        self.vars
            .iter()
            .map(|(n, v, _)| (format!("{}{n}", self.prefix), *v))
            .collect()
    }

    /// The URDF names of the independent joints, column order.
    pub(crate) fn joint_names(&self) -> Vec<String> {
        self.vars.iter().map(|(n, _, _)| n.clone()).collect()
    }

    /// Joint variables and their scalar expressions, in column order.
    pub(crate) fn joint_scalars(&self) -> Vec<(VarId, Scalar)> {
        self.vars.iter().map(|(_, v, s)| (*v, *s)).collect()
    }

    /// The frame of link `name` in the world frame (the robot's base composed with its FK).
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

    pub(crate) fn into_model(self) -> RobotModel {
        self.model
    }
}
