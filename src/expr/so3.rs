//! Rotation-group helpers: exponential and logarithm maps and their Jacobians.
//!
//! Written here rather than taken from nalgebra because the controller needs the left Jacobian
//! and its inverse (to differentiate the log map exactly), and a log map that stays accurate for
//! angles close to π, where `acos` of the trace loses precision.

use nalgebra::{Matrix3, Vector3};

/// The skew-symmetric matrix `[v]×` with `[v]× w = v × w`.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Rodrigues' formula: the rotation `exp([φ]×)`.
pub fn exp(phi: &Vector3<f64>) -> Matrix3<f64> {
    let theta2 = phi.norm_squared();
    let k = skew(phi);
    let (a, b) = if theta2 < 1e-12 {
        (1.0 - theta2 / 6.0, 0.5 - theta2 / 24.0)
    } else {
        let theta = theta2.sqrt();
        (theta.sin() / theta, (1.0 - theta.cos()) / theta2)
    };
    Matrix3::identity() + k * a + k * k * b
}

/// The rotation about a unit axis by an angle.
pub fn axis_angle(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let k = skew(axis);
    axis_angle_skew(&k, &(k * k), angle)
}

/// [`axis_angle`] from `k = [axis]×` and `kk = k k`, for an axis that does not change: a
/// caller that keeps them saves the product (the result is the same to the bit).
pub(crate) fn axis_angle_skew(k: &Matrix3<f64>, kk: &Matrix3<f64>, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    Matrix3::identity() + k * s + kk * (1.0 - c)
}

/// The rotation vector (equivalent axis times angle, angle in [0, π]) of a rotation matrix.
pub fn log(r: &Matrix3<f64>) -> Vector3<f64> {
    let w = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    );
    let cos = ((r.trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
    let sin = 0.5 * w.norm();
    let theta = sin.atan2(cos);
    if theta < 1e-4 {
        // θ/(2 sin θ) ≈ ½ (1 + θ²/6)
        return w * (0.5 * (1.0 + theta * theta / 6.0));
    }
    if theta < std::f64::consts::PI - 1e-3 {
        return w * (theta / (2.0 * sin));
    }
    // Near π the antisymmetric part vanishes; take the axis from the symmetric part,
    // (R + Rᵀ)/2 = cos θ I + (1 − cos θ) a aᵀ, and its sign from the antisymmetric part.
    let s = (r + r.transpose()) * 0.5 - Matrix3::identity() * cos;
    let k = (0..3)
        .max_by(|&i, &j| s[(i, i)].total_cmp(&s[(j, j)]))
        .unwrap_or(0);
    let mut axis: Vector3<f64> = s.column(k).into_owned();
    axis /= axis.norm().max(1e-300);
    if axis.dot(&w) < 0.0 {
        axis = -axis;
    }
    axis * theta
}

/// Left Jacobian of SO(3): `ω = J_l(φ) φ̇` for `R = exp(φ)` and `Ṙ = [ω]× R`.
pub(crate) fn left_jacobian(phi: &Vector3<f64>) -> Matrix3<f64> {
    let theta2 = phi.norm_squared();
    let k = skew(phi);
    let (a, b) = if theta2 < 1e-8 {
        (0.5 - theta2 / 24.0, 1.0 / 6.0 - theta2 / 120.0)
    } else {
        let theta = theta2.sqrt();
        (
            (1.0 - theta.cos()) / theta2,
            (theta - theta.sin()) / (theta2 * theta),
        )
    };
    Matrix3::identity() + k * a + k * k * b
}

/// Inverse of the left Jacobian: `φ̇ = J_l⁻¹(φ) ω`. Singular at |φ| = 2π; for rotation vectors
/// from [`log`] (|φ| ≤ π) it is finite except exactly at π.
pub(crate) fn left_jacobian_inverse(phi: &Vector3<f64>) -> Matrix3<f64> {
    let theta2 = phi.norm_squared();
    let k = skew(phi);
    let c = if theta2 < 1e-8 {
        1.0 / 12.0 + theta2 / 720.0
    } else {
        let theta = theta2.sqrt();
        1.0 / theta2 - (1.0 + theta.cos()) / (2.0 * theta * theta.sin())
    };
    Matrix3::identity() - k * 0.5 + k * k * c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_inverts_exp_including_near_pi() {
        for phi in [
            Vector3::new(0.1, -0.2, 0.3),
            Vector3::new(1e-9, 2e-9, -1e-9),
            Vector3::new(0.0, 0.0, std::f64::consts::PI - 1e-6),
            Vector3::new(1.0, 2.0, -2.0).normalize() * (std::f64::consts::PI - 1e-4),
            Vector3::new(2.0, 1.0, 0.5),
        ] {
            let back = log(&exp(&phi));
            assert!((back - phi).norm() < 1e-8, "{phi:?} -> {back:?}");
        }
    }

    #[test]
    fn log_agrees_with_nalgebra() {
        let r = nalgebra::Rotation3::from_euler_angles(0.3, -1.2, 2.5);
        let ours = log(r.matrix());
        assert!((ours - r.scaled_axis()).norm() < 1e-12);
    }

    #[test]
    fn left_jacobian_matches_finite_differences() {
        let phi = Vector3::new(0.7, -0.4, 1.1);
        let jl = left_jacobian(&phi);
        let h = 1e-6;
        for i in 0..3 {
            let mut d = Vector3::zeros();
            d[i] = h;
            // Ṙ Rᵀ = [ω]×
            let rd = (exp(&(phi + d)) - exp(&(phi - d))) / (2.0 * h) * exp(&phi).transpose();
            let w = Vector3::new(rd[(2, 1)], rd[(0, 2)], rd[(1, 0)]);
            assert!((w - jl.column(i)).norm() < 1e-8);
        }
        let prod = left_jacobian_inverse(&phi) * jl;
        assert!((prod - Matrix3::identity()).norm() < 1e-12);
    }
}
