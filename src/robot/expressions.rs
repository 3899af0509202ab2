//! A robot's link frames as expression-graph nodes, with one joint variable per independent
//! joint, so task expressions can use them and get Jacobians from the graph's AD.
use super::error::{KinematicsError, UrdfError};
use super::model::{JointKind, RobotModel};
use crate::expr::{AnyExpr, ExprGraph, Frame, Scalar, Value, VarId, VarInfo, VarKind};
use nalgebra::{Isometry3, Matrix3};

/// Joint variables and link-frame expressions of one robot in an [`ExprGraph`].
#[derive(Clone, Debug)]
pub struct RobotExpressions {
    link_names: Vec<String>,
    frames: Vec<Frame>,
    joint_names: Vec<String>,
    vars: Vec<(VarId, Scalar)>,
}

fn constant_frame(graph: &mut ExprGraph, iso: &Isometry3<f64>) -> Frame {
    let v = Value::Frame {
        rotation: iso.rotation.to_rotation_matrix().into_inner(),
        origin: iso.translation.vector,
    };
    match graph.constant_value(&v) {
        AnyExpr::Frame(f) => f,
        other => unreachable!("a frame constant has type {}", other.ty()),
    }
}

impl RobotExpressions {
    /// Adds one [`VarKind::Joint`] variable per independent joint (name = joint name, initial 0,
    /// position and velocity limits from the URDF) and builds every link's pose in the root
    /// frame: parent ∘ origin ∘ motion, with one `frame_rot_axis` node (the frame before the
    /// joint turned about its axis) for revolute/continuous joints, a translation along the
    /// axis for prismatic ones, and `multiplier·leader + offset` as the
    /// position of a mimic joint. Floating and planar joints are rejected.
    pub fn build(model: &RobotModel, graph: &mut ExprGraph) -> Result<RobotExpressions, UrdfError> {
        // The one rule of which joints the kinematics handles lives in `check_kinematics`.
        if let Err(KinematicsError::Unsupported { joint, kind }) = model.check_kinematics() {
            return Err(UrdfError::Unsupported { joint, kind });
        }
        let mut vars = Vec::with_capacity(model.dof());
        let mut joint_names = Vec::with_capacity(model.dof());
        for &k in model.independent_joints() {
            let j = &model.joints()[k];
            let mut info = VarInfo::new(j.name.clone(), VarKind::Joint, 0.0);
            info.position_limits = j.limits.lower.zip(j.limits.upper);
            info.velocity_limit = j.limits.velocity;
            vars.push(graph.add_variable(info));
            joint_names.push(j.name.clone());
        }

        let identity = Isometry3::identity();
        let root = constant_frame(graph, &identity);
        let mut frames = vec![root; model.links().len()];
        let AnyExpr::Rotation(identity_rotation) =
            graph.constant_value(&Value::Rotation(Matrix3::identity()))
        else {
            unreachable!("constants keep their types")
        };
        for (k, j) in model.joints().iter().enumerate() {
            let origin = constant_frame(graph, &j.origin);
            // Skip composing with the constant identity at the root.
            let before = if j.parent == model.root() {
                origin
            } else {
                graph.frame_compose(frames[j.parent], origin)
            };
            let theta = match (&j.mimic, model.column(k)) {
                (Some(m), _) => {
                    let leader = model
                        .column(m.leader)
                        .expect("mimic leaders are independent");
                    let mut s = vars[leader].1;
                    if m.multiplier != 1.0 {
                        let c = graph.constant(m.multiplier);
                        s = graph.mul(c, s);
                    }
                    if m.offset != 0.0 {
                        let c = graph.constant(m.offset);
                        s = graph.add(s, c);
                    }
                    Some(s)
                }
                (None, Some(c)) => Some(vars[c].1),
                (None, None) => None,
            };
            frames[j.child] = match (j.kind, theta) {
                (JointKind::Revolute | JointKind::Continuous, Some(t)) => {
                    graph.frame_rot_axis(before, j.axis, t)
                }
                (JointKind::Prismatic, Some(t)) => {
                    let axis = match graph.constant_value(&Value::Vector(j.axis)) {
                        AnyExpr::Vector(v) => v,
                        other => unreachable!("a vector constant has type {}", other.ty()),
                    };
                    let p = graph.vscale(t, axis);
                    let motion = graph.frame(identity_rotation, p);
                    graph.frame_compose(before, motion)
                }
                _ => before,
            };
        }
        Ok(RobotExpressions {
            link_names: model.links().iter().map(|l| l.name.clone()).collect(),
            frames,
            joint_names,
            vars,
        })
    }

    /// The pose of link `name` in the root frame.
    pub fn link_frame(&self, name: &str) -> Option<Frame> {
        self.link_names
            .iter()
            .position(|n| n == name)
            .map(|i| self.frames[i])
    }

    /// Link poses indexed like [`RobotModel::links`].
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    /// The variable and its scalar expression for the independent joint `name`.
    pub fn joint_var(&self, name: &str) -> Option<(VarId, Scalar)> {
        self.joint_names
            .iter()
            .position(|n| n == name)
            .map(|i| self.vars[i])
    }

    /// Joint variables in column order ([`RobotModel::independent_joints`]).
    pub fn joint_vars(&self) -> &[(VarId, Scalar)] {
        &self.vars
    }
}
