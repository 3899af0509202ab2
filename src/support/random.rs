//! The one seeded random source of the project: SplitMix64 (Steele, Lea & Flood 2014) with
//! Box–Muller normals.
//!
//! Written here rather than taken from `rand`: every seeded sequence the project ships (the
//! synthetic and taught demonstrations, the F/T sensor noise, the bootstrap's resamples, the
//! sweeps' trials) must stay bit for bit the same across versions and platforms, which `rand`
//! does not promise for its generators and distributions; SplitMix64 is a dozen lines.

use nalgebra::Vector3;
use std::f64::consts::TAU;

/// SplitMix64: small, fast, seedable, the same on every platform.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator whose first state is `seed`.
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1), on the grid of 2⁻⁵³.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in (0, 1], on the grid of 2⁻⁵³: never zero, so its logarithm is finite.
    pub(crate) fn uniform_nonzero(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// A standard normal: the cosine branch of Box–Muller on two fresh uniforms (the sine
    /// branch is dropped; [`Gaussian`] keeps it).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        box_muller(u1, u2).0
    }

    /// Three independent N(0, σ²).
    pub fn normal3(&mut self, sigma: f64) -> Vector3<f64> {
        Vector3::new(self.normal(), self.normal(), self.normal()) * sigma
    }
}

/// Standard normals in pairs: both branches of Box–Muller, the sine one kept for the next
/// sample (the sensor noise of simulated worlds and teachers).
#[derive(Clone, Debug)]
pub struct Gaussian {
    bits: SplitMix64,
    spare: Option<f64>,
}

impl Gaussian {
    /// A source whose generator starts at `seed`.
    pub fn new(seed: u64) -> Gaussian {
        Gaussian {
            bits: SplitMix64::new(seed),
            spare: None,
        }
    }

    /// A standard normal sample.
    pub fn sample(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let u1 = self.bits.uniform_nonzero();
        let u2 = self.bits.uniform_nonzero();
        let (cos, sin) = box_muller(u1, u2);
        self.spare = Some(sin);
        cos
    }

    /// Three independent N(0, σ²) (zero without drawing when σ = 0).
    pub fn vector(&mut self, std: f64) -> Vector3<f64> {
        if std == 0.0 {
            return Vector3::zeros();
        }
        Vector3::new(self.sample(), self.sample(), self.sample()) * std
    }

    /// A uniform in (0, 1] from the same generator.
    pub fn uniform_nonzero(&mut self) -> f64 {
        self.bits.uniform_nonzero()
    }
}

/// Box–Muller: two independent standard normals from two uniforms in (0, 1].
fn box_muller(u1: f64, u2: f64) -> (f64, f64) {
    let r = (-2.0 * u1.ln()).sqrt();
    let phi = TAU * u2;
    (r * phi.cos(), r * phi.sin())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The published SplitMix64 sequence for seed 0 (the reference C code of Vigna's
    /// xoshiro page), so the generator cannot drift.
    #[test]
    fn splitmix64_matches_the_reference_sequence() {
        let mut g = SplitMix64::new(0);
        assert_eq!(g.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(g.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        assert_eq!(g.next_u64(), 0x06C4_5D18_8009_454F);
    }

    #[test]
    fn normals_have_unit_variance() {
        let mut g = Gaussian::new(5);
        let mut s = SplitMix64::new(5);
        let n = 200_000;
        let (mut m1, mut v1, mut m2, mut v2) = (0.0, 0.0, 0.0, 0.0);
        for _ in 0..n {
            let (a, b) = (g.sample(), s.normal());
            m1 += a;
            v1 += a * a;
            m2 += b;
            v2 += b * b;
        }
        let n = n as f64;
        for (m, v) in [(m1 / n, v1 / n), (m2 / n, v2 / n)] {
            assert!(
                m.abs() < 0.01 && (v - 1.0).abs() < 0.01,
                "mean {m}, variance {v}"
            );
        }
    }
}
