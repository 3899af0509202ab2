//! Arms for the damping tests, with a forward kinematics of their own: the URDF's joint
//! origins and axes composed with nalgebra (not tasl's expression graph), its Jacobian by
//! central differences, and a Levenberg–Marquardt inverse kinematics on it.

use nalgebra::{DMatrix, DVector, Isometry3, Translation3, UnitQuaternion, Vector3};
use std::path::{Path, PathBuf};
use tasl::robot::{JointKind, RobotModel};

fn root() -> PathBuf {
    PathBuf::from(env!("TASL_ROOT"))
}

/// A serial arm: its URDF (relative to the repository), the frame a task drives and a
/// well-conditioned start.
pub(super) struct Arm {
    pub(super) name: &'static str,
    pub(super) urdf: &'static str,
    pub(super) tcp: &'static str,
    pub(super) start: &'static [f64],
    model: RobotModel,
    /// The joints from the root to `tcp`, in order (indices into the model's joints).
    chain: Vec<usize>,
}

/// The arms of the tests: two six-joint UR arms (wrist singularity at q5 = 0) and two
/// seven-joint arms.
pub(super) fn arm(name: &str) -> Arm {
    let (urdf, tcp, start): (&'static str, &'static str, &'static [f64]) = match name {
        "ur5e" => ("urdf/ur5e.urdf", "tcp", &[0.3, -1.2, 1.4, -1.8, -1.3, 0.4]),
        "ur10e" => (
            "tests/data/arms/ur10e.urdf",
            "tcp",
            &[0.3, -1.2, 1.4, -1.8, -1.3, 0.4],
        ),
        "panda" => (
            "urdf/panda.urdf",
            "panda_hand",
            &[0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8],
        ),
        "iiwa14" => (
            "tests/data/arms/iiwa14.urdf",
            "iiwa_link_ee",
            &[0.3, 0.5, 0.4, -1.6, -0.5, -1.0, 0.3],
        ),
        _ => panic!("no arm {name}"),
    };
    let model = RobotModel::from_file(root().join(urdf)).unwrap();
    let mut chain = Vec::new();
    let mut link = model.link_index(tcp).unwrap();
    while let Some(j) = model.parent_joint(link) {
        chain.push(j);
        link = model.joints()[j].parent;
    }
    chain.reverse();
    let name = match name {
        "ur5e" => "ur5e",
        "ur10e" => "ur10e",
        "panda" => "panda",
        _ => "iiwa14",
    };
    Arm {
        name,
        urdf,
        tcp,
        start,
        model,
        chain,
    }
}

impl Arm {
    /// Number of joints.
    pub(super) fn dof(&self) -> usize {
        self.model.dof()
    }

    /// The URDF path as a task in tasks/ names it.
    pub(super) fn task_path(&self) -> String {
        format!("../{}", self.urdf)
    }

    /// The joint limits (lower, upper, velocity) in column order.
    pub(super) fn limits(&self) -> Vec<(f64, f64, f64)> {
        self.model
            .independent_joints()
            .iter()
            .map(|&j| {
                let l = &self.model.joints()[j].limits;
                (l.lower.unwrap(), l.upper.unwrap(), l.velocity.unwrap())
            })
            .collect()
    }

    /// The pose of `tcp` at `q` (one value per independent joint, in column order).
    pub(super) fn fk(&self, q: &[f64]) -> Isometry3<f64> {
        let mut pose = Isometry3::identity();
        for &j in &self.chain {
            let joint = &self.model.joints()[j];
            pose *= joint.origin;
            if let Some(c) = self.model.column(j) {
                match joint.kind {
                    JointKind::Revolute | JointKind::Continuous => {
                        let axis = nalgebra::Unit::new_normalize(joint.axis);
                        pose *= UnitQuaternion::from_axis_angle(&axis, q[c]);
                    }
                    JointKind::Prismatic => pose *= Translation3::from(joint.axis * q[c]),
                    other => panic!("joint kind {other:?}"),
                }
            }
        }
        pose
    }

    /// The 6 × n Jacobian of `(origin, rotation)` at `q` by central differences: linear
    /// velocity of the origin and angular velocity, both in the world frame.
    pub(super) fn jacobian(&self, q: &[f64]) -> DMatrix<f64> {
        let n = self.dof();
        let h = 1e-6;
        let mut j = DMatrix::zeros(6, n);
        for c in 0..n {
            let (mut a, mut b) = (q.to_vec(), q.to_vec());
            a[c] += h;
            b[c] -= h;
            let (fa, fb) = (self.fk(&a), self.fk(&b));
            let v = (fa.translation.vector - fb.translation.vector) / (2.0 * h);
            let w = (fa.rotation * fb.rotation.inverse()).scaled_axis() / (2.0 * h);
            for r in 0..3 {
                j[(r, c)] = v[r];
                j[(r + 3, c)] = w[r];
            }
        }
        j
    }

    /// A configuration near `seed` whose `tcp` is at `goal` (with joint `held`, if any, at
    /// its seed value), by Levenberg–Marquardt on [`Arm::jacobian`].
    pub(super) fn ik(&self, goal: &Isometry3<f64>, seed: &[f64], held: Option<usize>) -> Vec<f64> {
        let n = self.dof();
        let mut q = seed.to_vec();
        let mut err = self.held_rows(&q, goal, seed, held).1.norm();
        let mut mu = 1e-3;
        for _ in 0..500 {
            if err < 1e-13 {
                break;
            }
            let (j, e) = self.held_rows(&q, goal, seed, held);
            let step = (j.transpose() * &j + DMatrix::identity(n, n) * mu)
                .lu()
                .solve(&(j.transpose() * -e))
                .unwrap();
            let trial: Vec<f64> = q.iter().zip(step.iter()).map(|(q, s)| q + s).collect();
            let trial_err = self.held_rows(&trial, goal, seed, held).1.norm();
            if trial_err < err {
                (q, err, mu) = (trial, trial_err, (mu / 10.0).max(1e-12));
            } else {
                mu *= 10.0;
            }
        }
        assert!(err < 1e-10, "{} IK: error {err}", self.name);
        q
    }

    /// The Jacobian and error of the pose, with a row holding joint `held` at `seed`.
    fn held_rows(
        &self,
        q: &[f64],
        goal: &Isometry3<f64>,
        seed: &[f64],
        held: Option<usize>,
    ) -> (DMatrix<f64>, DVector<f64>) {
        let (mut j, mut e) = (self.jacobian(q), pose_error(&self.fk(q), goal));
        if let Some(h) = held {
            j = j.insert_row(6, 0.0);
            j[(6, h)] = 1.0;
            e = e.insert_row(6, q[h] - seed[h]);
        }
        (j, e)
    }
}

/// tasl's frame error `(p − p_goal, rotvec(R R_goalᵀ))`, both in the world frame.
pub(super) fn pose_error(pose: &Isometry3<f64>, goal: &Isometry3<f64>) -> DVector<f64> {
    let p = pose.translation.vector - goal.translation.vector;
    let r = (pose.rotation * goal.rotation.inverse()).scaled_axis();
    DVector::from_iterator(6, p.iter().chain(r.iter()).copied())
}

/// A task source's frame literal for `pose`.
pub(super) fn frame_literal(pose: &Isometry3<f64>) -> String {
    let q = pose.rotation.quaternion();
    let p = pose.translation.vector;
    format!(
        "frame(quaternion({:.17}, {:.17}, {:.17}, {:.17}), vector({:.17}, {:.17}, {:.17}))",
        q.i, q.j, q.k, q.w, p.x, p.y, p.z
    )
}

/// A task source's array literal.
pub(super) fn list(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.17}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A vector literal.
pub(super) fn vector_literal(v: &Vector3<f64>) -> String {
    format!("vector({:.17}, {:.17}, {:.17})", v.x, v.y, v.z)
}

/// Loads a task written for tasks/ (URDF paths relative to it).
pub(super) fn load(source: &str) -> tasl::lang::LoadedTask {
    tasl::lang::load_source(Path::new("test.task"), source, &root().join("tasks"), &[])
        .unwrap_or_else(|d| panic!("{d}\n{source}"))
}
