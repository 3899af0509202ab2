//! Rigid-body dynamics of a URDF tree from its `<inertial>`s (seed 000, eqs. 8–9):
//! τ = M(q) q̈ + C(q, q̇) q̇ + G(q) + J(q)ᵀ F_ext.
//!
//! - [`rnea`]: the recursive Newton–Euler algorithm (Luh, Walker and Paul 1980) in root-frame
//!   coordinates ([`identify::rnea_linear`]): one outward pass for link velocities and
//!   accelerations, one inward pass for the wrenches the joints transmit. Gravity enters as an
//!   upward acceleration of the root.
//! - [`mass_matrix`]: M(q) = Σ_links m J_cᵀ J_c + J_ωᵀ I J_ω, from the kinetic energy and the
//!   links' geometric Jacobians, a second algorithm independent of the RNEA's recursion (so
//!   each checks the other: RNEA(q, 0, e_j) without gravity is M's column j).
//! - [`gravity_torques`] G(q) and [`bias_torques`] C(q, q̇) q̇ + G(q) are RNEA with q̈ = 0.
//! - [`external_wrench`]: eq. 9, F_ext = (Jᵀ)⁺ (τ − M q̈ − C q̇ − G), with a damped
//!   pseudo-inverse so that the estimate stays bounded near singularities.
//!
//! Vectors have one entry per independent joint (the column order of
//! [`RobotModel::independent_joints`]). A mimic joint moves with its leader, θ = a·q + b, so
//! θ̇ = a·q̇, θ̈ = a·q̈, and its torque counts `a ×` on the leader (virtual work). Fixed joints
//! weld their child to the parent. Links without `<inertial>` are massless.
//!
//! Written here rather than taken from a crate: the Rust rigid-body crates (rapier, k) either
//! do not read URDF trees with mimic joints or do not expose RNEA, M and G separately; the
//! algorithms are short and are checked against closed forms, MuJoCo and Pinocchio.
use crate::robot::{JointKind, KinematicsError, RobotModel};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, SVector, Vector3, Vector6};
use thiserror::Error;

pub mod identify;
mod inertials;
pub mod recording;
pub use inertials::{check_inertials, InertialProblem};

/// Standard gravity, m/s², along the root frame's −z (Pinocchio's and MuJoCo's default).
pub(crate) const STANDARD_GRAVITY: f64 = 9.81;

/// The root-frame gravity vector of [`STANDARD_GRAVITY`] along −z.
pub fn standard_gravity() -> Vector3<f64> {
    Vector3::new(0.0, 0.0, -STANDARD_GRAVITY)
}

/// Why a dynamics quantity cannot be computed.
#[derive(Debug, Error)]
pub enum DynamicsError {
    /// The joint positions are wrong (length, non-finite value, unsupported joint).
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    /// A velocity, acceleration or torque vector has the wrong length.
    #[error("{what} has {got} values, the robot has {expected} independent joints")]
    WrongLength {
        /// Which vector.
        what: &'static str,
        /// Joints of the robot.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// A velocity, acceleration or torque is NaN or infinite.
    #[error("{what} of joint '{joint}' is {value}, not a finite number")]
    NonFinite {
        /// Which vector.
        what: &'static str,
        /// The joint, as named in the URDF.
        joint: String,
        /// The value.
        value: f64,
    },
    /// The damping of the pseudo-inverse is negative or not finite.
    #[error("the pseudo-inverse damping must be a finite number >= 0, got {0}")]
    BadDamping(f64),
}

pub(crate) fn check(
    model: &RobotModel,
    what: &'static str,
    v: &[f64],
) -> Result<(), DynamicsError> {
    let n = model.dof();
    if v.len() != n {
        return Err(DynamicsError::WrongLength {
            what,
            expected: n,
            got: v.len(),
        });
    }
    for (c, &x) in v.iter().enumerate() {
        if !x.is_finite() {
            return Err(DynamicsError::NonFinite {
                what,
                joint: model.joints()[model.independent_joints()[c]].name.clone(),
                value: x,
            });
        }
    }
    Ok(())
}

/// Per joint (index of [`RobotModel::joints`]): the factor a and independent column of its
/// motion θ̇ = a·q̇_c, or `None` for a fixed joint.
pub(crate) fn drive(model: &RobotModel, joint: usize) -> Option<(usize, f64)> {
    let j = &model.joints()[joint];
    if j.kind == JointKind::Fixed {
        return None;
    }
    match &j.mimic {
        Some(m) => model.column(m.leader).map(|c| (c, m.multiplier)),
        None => model.column(joint).map(|c| (c, 1.0)),
    }
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Joint torques (forces for prismatic joints) τ = M q̈ + C q̇ + G for the motion (q, q̇, q̈)
/// under `gravity` (root frame, m/s²; [`standard_gravity`] or zero), from the URDF's
/// inertials: the RNEA of [`identify::rnea_linear`] with each link's parameters taken from its
/// `<inertial>`.
pub fn rnea(
    model: &RobotModel,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    gravity: &Vector3<f64>,
) -> Result<DVector<f64>, DynamicsError> {
    let params = identify::DynamicsParams::from_urdf(model);
    identify::rnea_linear(model, &params.params, &Motion { q, qd, qdd }, gravity)
}

/// The joint-space mass matrix M(q) (symmetric, positive semi-definite; definite when every
/// joint moves some mass).
pub fn mass_matrix(model: &RobotModel, q: &[f64]) -> Result<DMatrix<f64>, DynamicsError> {
    let poses = model.forward_kinematics(q)?;
    let n = model.dof();
    let mut m = DMatrix::zeros(n, n);
    for (i, link) in model.links().iter().enumerate() {
        let Some(inertial) = &link.inertial else {
            continue;
        };
        let jac = model.jacobian(q, i)?;
        let com_frame = poses[i] * inertial.origin;
        let rc = com_frame.translation.vector - poses[i].translation.vector;
        let rot = com_frame.rotation.to_rotation_matrix();
        let inertia = rot.matrix() * inertial.inertia * rot.matrix().transpose();
        let jv = jac.fixed_rows::<3>(0);
        let jw = jac.fixed_rows::<3>(3);
        // v_com = v_origin + ω × r_c = J_v q̇ − [r_c]× J_ω q̇.
        let jc = jv - skew(&rc) * jw;
        m += inertial.mass * jc.transpose() * &jc + jw.transpose() * inertia * jw;
    }
    // Symmetric by construction up to rounding; make it exactly so.
    Ok((&m + m.transpose()) * 0.5)
}

/// The gravity torques G(q).
pub fn gravity_torques(
    model: &RobotModel,
    q: &[f64],
    gravity: &Vector3<f64>,
) -> Result<DVector<f64>, DynamicsError> {
    let zero = vec![0.0; model.dof()];
    rnea(model, q, &zero, &zero, gravity)
}

/// The bias torques C(q, q̇) q̇ + G(q) (MuJoCo's `qfrc_bias`, Pinocchio's `nonLinearEffects`).
pub fn bias_torques(
    model: &RobotModel,
    q: &[f64],
    qd: &[f64],
    gravity: &Vector3<f64>,
) -> Result<DVector<f64>, DynamicsError> {
    let zero = vec![0.0; model.dof()];
    rnea(model, q, qd, &zero, gravity)
}

/// A joint-space motion: positions, velocities and accelerations, one per independent joint.
#[derive(Clone, Copy, Debug)]
pub struct Motion<'a> {
    /// Positions q (rad or m).
    pub q: &'a [f64],
    /// Velocities q̇.
    pub qd: &'a [f64],
    /// Accelerations q̈.
    pub qdd: &'a [f64],
}

/// The default damping λ of [`external_wrench`]'s pseudo-inverse: (J Jᵀ + λ² I)⁻¹ J. With
/// Jacobian entries of order 1 (metres, radians), 0.01 leaves the estimate within 1e-4
/// relative of the exact inverse wherever the smallest singular value of J exceeds 1 (most of
/// the workspace) and bounds the gain by 1/(2λ) = 50 near a singularity, where the wrench
/// along the lost direction is not observable from joint torques.
pub const DEFAULT_WRENCH_DAMPING: f64 = 0.01;

/// Eq. 9: the external wrench at link `link`'s origin, root-frame axes, forces first, from the
/// measured joint torques `tau` and the motion (q, q̇, q̈):
/// F_ext = (Jᵀ)⁺ (τ − M q̈ − C q̇ − G), with the damped pseudo-inverse
/// (Jᵀ)⁺ = (J Jᵀ + λ² I)⁻¹ J. Sign as in eq. 8 (τ = … + Jᵀ F_ext): the wrench the robot
/// exerts on its environment there, the opposite of the environment's wrench on the tool.
/// With fewer than six joints the estimate is the least-squares wrench (the components
/// outside the range of Jᵀ are not observable).
pub fn external_wrench(
    model: &RobotModel,
    link: usize,
    motion: &Motion<'_>,
    tau: &[f64],
    gravity: &Vector3<f64>,
    damping: f64,
) -> Result<Vector6<f64>, DynamicsError> {
    let Motion { q, qd, qdd } = *motion;
    if !(damping.is_finite() && damping >= 0.0) {
        return Err(DynamicsError::BadDamping(damping));
    }
    check(model, "torque", tau)?;
    let residual = DVector::from_column_slice(tau) - rnea(model, q, qd, qdd, gravity)?;
    wrench_from_residual(model, link, q, &residual, damping)
}

/// The wrench at link `link` (root axes, forces first) that explains the joint-torque
/// `residual` τ − τ_model at q: (Jᵀ)⁺ residual with the damped pseudo-inverse of
/// [`external_wrench`], for any model of τ_model (the URDF's, or identified parameters).
pub(crate) fn wrench_from_residual(
    model: &RobotModel,
    link: usize,
    q: &[f64],
    residual: &DVector<f64>,
    damping: f64,
) -> Result<Vector6<f64>, DynamicsError> {
    if !(damping.is_finite() && damping >= 0.0) {
        return Err(DynamicsError::BadDamping(damping));
    }
    let jac = model.jacobian(q, link)?;
    let jjt: Matrix6<f64> = &jac * jac.transpose() + Matrix6::identity() * (damping * damping);
    let rhs: SVector<f64, 6> = &jac * residual;
    // J Jᵀ + λ²I is symmetric positive definite for λ > 0; for λ = 0 a rank-deficient J falls
    // back to the SVD's least-squares solution.
    let wrench = match jjt.cholesky() {
        Some(ch) => ch.solve(&rhs),
        None => jjt
            .svd(true, true)
            .solve(&rhs, 1e-12)
            .unwrap_or_else(|_| Vector6::zeros()),
    };
    Ok(wrench)
}
