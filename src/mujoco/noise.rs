//! Seeded sensor noise and drift for simulated force/torque sensors.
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

/// SplitMix64 with Box–Muller: small, seedable, and the same on every platform.
#[derive(Clone, Debug)]
pub(crate) struct Gaussian {
    state: u64,
    spare: Option<f64>,
}

impl Gaussian {
    pub(crate) fn new(seed: u64) -> Gaussian {
        Gaussian {
            state: seed,
            spare: None,
        }
    }

    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1].
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }

    /// A standard normal sample.
    pub(crate) fn sample(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let r = (-2.0 * self.uniform().ln()).sqrt();
        let phi = std::f64::consts::TAU * self.uniform();
        self.spare = Some(r * phi.sin());
        r * phi.cos()
    }

    pub(crate) fn vector(&mut self, std: f64) -> Vector3<f64> {
        if std == 0.0 {
            return Vector3::zeros();
        }
        Vector3::new(self.sample(), self.sample(), self.sample()) * std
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
    direction * radius * rng.uniform().cbrt()
}
