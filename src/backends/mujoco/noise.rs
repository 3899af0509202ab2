//! Seeded sensor noise and drift for simulated force/torque sensors.
use crate::support::random::Gaussian;
use nalgebra::Vector3;

/// Noise and drift of a simulated F/T sensor, added to MuJoCo's exact reading.
///
/// reading(t) = exact(t) + drift_rate · t + n(t), with n white Gaussian noise drawn once per
/// `step` (a new sample per tick, as a real sensor delivers) from a seeded generator, so runs
/// are reproducible.
#[derive(Clone, Debug, PartialEq)]
pub struct FtNoise {
    /// Standard deviation of the force noise on each axis, N.
    pub force_std: f64,
    /// Standard deviation of the torque noise on each axis, N·m.
    pub torque_std: f64,
    /// Linear drift of the force bias, N/s per axis (sensor frame).
    pub force_drift: Vector3<f64>,
    /// Linear drift of the torque bias, N·m/s per axis (sensor frame).
    pub torque_drift: Vector3<f64>,
    /// Seed of the noise generator.
    pub seed: u64,
}

impl Default for FtNoise {
    /// No noise, no drift.
    fn default() -> Self {
        FtNoise {
            force_std: 0.0,
            torque_std: 0.0,
            force_drift: Vector3::zeros(),
            torque_drift: Vector3::zeros(),
            seed: 0,
        }
    }
}

/// A point drawn uniformly from the ball of `radius` around the origin, from `seed`: the error
/// of a simulated vision system whose accuracy is "± radius" (seed 002's p*, ± 5 mm).
pub fn uniform_in_ball(radius: f64, seed: u64) -> Vector3<f64> {
    if radius <= 0.0 {
        return Vector3::zeros();
    }
    // A separate stream from the F/T noise of the same seed.
    let mut rng = Gaussian::new(seed ^ 0x5649_5349_4F4E_0001);
    let direction = loop {
        let v = rng.vector(1.0);
        if v.norm() > 1e-12 {
            break v.normalize();
        }
    };
    direction * radius * rng.uniform_nonzero().cbrt()
}
