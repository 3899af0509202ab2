//! Numeric forward kinematics and geometric Jacobians on a [`RobotModel`].
use super::error::KinematicsError;
use super::model::{JointKind, RobotModel};
use nalgebra::{Isometry3, Matrix6xX, Translation3, Unit, UnitQuaternion, Vector3};

impl RobotModel {
    /// Fails if the model has a joint the kinematics cannot handle (floating, planar).
    pub(crate) fn check_kinematics(&self) -> Result<(), KinematicsError> {
        match self
            .joints
            .iter()
            .find(|j| matches!(j.kind, JointKind::Floating | JointKind::Planar))
        {
            Some(j) => Err(KinematicsError::Unsupported {
                joint: j.name.clone(),
                kind: j.kind.to_string(),
            }),
            None => Ok(()),
        }
    }

    /// Position of every joint (index as [`joints`](Self::joints)) from the independent
    /// values `q`: mimic joints get `multiplier·q_leader + offset`, fixed joints 0.
    pub fn joint_positions(&self, q: &[f64]) -> Result<Vec<f64>, KinematicsError> {
        self.check_kinematics()?;
        if q.len() != self.independent.len() {
            return Err(KinematicsError::WrongLength {
                expected: self.independent.len(),
                got: q.len(),
            });
        }
        for (c, &v) in q.iter().enumerate() {
            if !v.is_finite() {
                return Err(KinematicsError::NonFinite {
                    joint: self.joints[self.independent[c]].name.clone(),
                    value: v,
                });
            }
        }
        Ok(self
            .joints
            .iter()
            .enumerate()
            .map(|(k, j)| match (&j.mimic, self.column[k]) {
                (Some(m), _) => {
                    let c = self.column[m.leader].expect("mimic leaders are independent");
                    m.multiplier * q[c] + m.offset
                }
                (None, Some(c)) => q[c],
                (None, None) => 0.0,
            })
            .collect())
    }

    /// Motion of joint `joint` at position `theta` (rotation about / translation along its axis).
    pub(crate) fn joint_motion(&self, joint: usize, theta: f64) -> Isometry3<f64> {
        let j = &self.joints[joint];
        match j.kind {
            JointKind::Revolute | JointKind::Continuous => Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&Unit::new_unchecked(j.axis), theta),
            ),
            JointKind::Prismatic => Isometry3::from_parts(
                Translation3::from(j.axis * theta),
                UnitQuaternion::identity(),
            ),
            _ => Isometry3::identity(),
        }
    }

    /// Pose of every link (index as [`links`](Self::links)) in the root frame; `q` has one
    /// value per independent joint.
    pub fn forward_kinematics(&self, q: &[f64]) -> Result<Vec<Isometry3<f64>>, KinematicsError> {
        let theta = self.joint_positions(q)?;
        Ok(self.poses(&theta))
    }

    /// Link poses from all joint positions (tree order makes one pass enough).
    fn poses(&self, theta: &[f64]) -> Vec<Isometry3<f64>> {
        let mut pose = vec![Isometry3::identity(); self.links.len()];
        for (k, j) in self.joints.iter().enumerate() {
            pose[j.child] = pose[j.parent] * j.origin * self.joint_motion(k, theta[k]);
        }
        pose
    }

    /// Geometric Jacobian of link `link`: 6 × dof, linear rows first, for the link frame
    /// origin, in root-frame axes (Pinocchio's LOCAL_WORLD_ALIGNED). Column `c` belongs to
    /// `independent_joints()[c]`; a mimic joint adds `multiplier ×` its own column to its
    /// leader's column.
    pub fn jacobian(&self, q: &[f64], link: usize) -> Result<Matrix6xX<f64>, KinematicsError> {
        if link >= self.links.len() {
            return Err(KinematicsError::LinkOutOfRange {
                index: link,
                count: self.links.len(),
            });
        }
        let theta = self.joint_positions(q)?;
        let pose = self.poses(&theta);
        let p = pose[link].translation.vector;
        let mut jac = Matrix6xX::zeros(self.independent.len());
        let mut l = link;
        while let Some(k) = self.parent_joint(l) {
            let j = &self.joints[k];
            l = j.parent;
            let (c, factor) = match (&j.mimic, self.column[k]) {
                (Some(m), _) => (self.column[m.leader], m.multiplier),
                (None, c) => (c, 1.0),
            };
            let Some(c) = c else { continue };
            // The axis does not move under its own joint's motion, so the frame before the
            // motion gives its world direction and a point on it.
            let frame = pose[j.parent] * j.origin;
            let axis: Vector3<f64> = frame.rotation * j.axis;
            let (lin, ang) = if j.kind.is_rotational() {
                (axis.cross(&(p - frame.translation.vector)), axis)
            } else {
                (axis, Vector3::zeros())
            };
            for r in 0..3 {
                jac[(r, c)] += factor * lin[r];
                jac[(r + 3, c)] += factor * ang[r];
            }
        }
        Ok(jac)
    }
}
