//! Seeded synthetic demonstrations (approach followed by contact), and demonstrations drawn
//! from a known linear model for recovery tests.

use super::demo::Demonstration;
use super::preprocess::xi_grid;
use super::D;
use crate::support::random::SplitMix64 as Rng;
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, UnitQuaternion, Vector3};
use std::f64::consts::PI;

/// Settings of the approach-and-contact synthesizer.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthConfig {
    /// Seed.
    pub seed: u64,
    /// Number of demonstrations.
    pub demos: usize,
    /// Sampling rate (Hz); ignored when `target_samples` is set.
    pub rate_hz: f64,
    /// If set, each demonstration gets about this many samples.
    pub target_samples: Option<usize>,
    /// Half-width of the uniform spread of the start position (m).
    pub start_spread: f64,
    /// Half-width of the uniform spread of the contact point in x and y (m).
    pub contact_spread: f64,
    /// Approach duration range (s).
    pub approach_duration: (f64, f64),
    /// Contact duration range (s).
    pub contact_duration: (f64, f64),
    /// Height of the arc over the straight line to the contact (m), range.
    pub arc_height: (f64, f64),
    /// Speed modulation a ∈ range: path speed ∝ 1 − a cos(2πτ).
    pub speed_modulation: (f64, f64),
    /// Tracker position noise, standard deviation per axis (m).
    pub position_noise: f64,
    /// Tracker orientation noise, standard deviation per axis (rad).
    pub orientation_noise: f64,
    /// F/T force noise per axis (N).
    pub force_noise: f64,
    /// F/T moment noise per axis (Nm).
    pub moment_noise: f64,
    /// Contact force plateau range (N).
    pub force_plateau: (f64, f64),
    /// Contact moment plateau range (Nm).
    pub moment_plateau: (f64, f64),
    /// Randomly negate quaternions (q and −q are one rotation), as some trackers do.
    pub flip_quaternion_signs: bool,
    /// If set, a retract phase of this duration range (s) follows the contact: the tool lifts
    /// off (3–5 cm up, sideways drift) in free space, so the demonstration has three segments.
    pub retract_duration: Option<(f64, f64)>,
}

impl Default for SynthConfig {
    fn default() -> Self {
        SynthConfig {
            seed: 1,
            demos: 5,
            rate_hz: 120.0,
            target_samples: None,
            start_spread: 0.05,
            contact_spread: 0.06,
            approach_duration: (3.5, 5.0),
            contact_duration: (2.0, 3.0),
            arc_height: (0.05, 0.07),
            speed_modulation: (0.3, 0.5),
            position_noise: 0.0002,
            orientation_noise: 0.001,
            force_noise: 0.05,
            moment_noise: 0.002,
            force_plateau: (8.0, 12.0),
            moment_plateau: (0.2, 0.35),
            flip_quaternion_signs: true,
            retract_duration: None,
        }
    }
}

/// Path parameter s(τ) with speed ∝ 1 − a cos(2πτ): s(0) = 0, s(1) = 1, never at rest.
fn profile(tau: f64, a: f64) -> f64 {
    tau - a * (2.0 * PI * tau).sin() / (2.0 * PI)
}

/// Approach-and-contact demonstrations: an arc from a varying start to a varying contact point
/// while the tool yaws and tilts, then a slide along the surface while pressing (force ramping
/// to a plateau, friction, a prying moment) and tilting. Tracker and F/T noise added.
pub fn synthesize(cfg: &SynthConfig) -> Vec<Demonstration> {
    let mut rng = Rng::new(cfg.seed);
    (0..cfg.demos)
        .map(|k| {
            let start = Vector3::new(0.40, 0.00, 0.35)
                + Vector3::new(
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                ) * cfg.start_spread;
            let contact = Vector3::new(
                0.55 + rng.range(-1.0, 1.0) * cfg.contact_spread,
                0.15 + rng.range(-1.0, 1.0) * cfg.contact_spread,
                0.05 + rng.range(-0.2, 0.2) * cfg.contact_spread,
            );
            let r0 = Rotation3::from_axis_angle(&Vector3::x_axis(), PI)
                * Rotation3::from_euler_angles(
                    rng.range(-0.05, 0.05),
                    rng.range(-0.05, 0.05),
                    rng.range(-0.17, 0.17),
                );
            let yaw = rng.range(0.35, 0.7);
            let tilt = rng.range(0.08, 0.25);
            let pry = rng.range(0.25, 0.45);
            let h = rng.range(cfg.arc_height.0, cfg.arc_height.1);
            let a_app = rng.range(cfg.speed_modulation.0, cfg.speed_modulation.1);
            let a_con = rng.range(cfg.speed_modulation.0, cfg.speed_modulation.1);
            let t_app = rng.range(cfg.approach_duration.0, cfg.approach_duration.1);
            let t_con = rng.range(cfg.contact_duration.0, cfg.contact_duration.1);
            let slide_dir = Vector3::new(1.0, rng.range(-0.3, 0.3), 0.0).normalize();
            let slide_len = rng.range(0.03, 0.05);
            let f_plateau = rng.range(cfg.force_plateau.0, cfg.force_plateau.1);
            let m_plateau = rng.range(cfg.moment_plateau.0, cfg.moment_plateau.1);
            // Drawn last and only when asked for, so the other demonstrations do not change.
            let retract = cfg.retract_duration.map(|(lo, hi)| {
                (
                    rng.range(lo, hi),
                    rng.range(0.03, 0.05),
                    rng.range(-0.02, 0.02),
                    rng.range(0.3, 0.5),
                )
            });
            let t_ret = retract.map_or(0.0, |r| r.0);
            let total = t_app + t_con + t_ret;
            let rate = cfg
                .target_samples
                .map_or(cfg.rate_hz, |n| (n.max(2) - 1) as f64 / total);
            let n = (total * rate).floor() as usize + 1;
            let r_app_end = r0
                * Rotation3::from_axis_angle(&Vector3::z_axis(), yaw)
                * Rotation3::from_axis_angle(&Vector3::y_axis(), tilt);
            let mut demo = Demonstration {
                source: format!("synthetic-{k}"),
                t: Vec::with_capacity(n),
                position: Vec::with_capacity(n),
                orientation: Vec::with_capacity(n),
                force: Vec::with_capacity(n),
                moment: Vec::with_capacity(n),
                ignored_columns: Vec::new(),
            };
            for i in 0..n {
                let t = i as f64 / rate;
                let (p, r, f, m) = if t <= t_app {
                    let s = profile(t / t_app, a_app);
                    let p = start + (contact - start) * s + Vector3::z() * (h * (PI * s).sin());
                    let r = r0
                        * Rotation3::from_axis_angle(&Vector3::z_axis(), yaw * s)
                        * Rotation3::from_axis_angle(&Vector3::y_axis(), tilt * s);
                    (p, r, Vector3::zeros(), Vector3::zeros())
                } else if let Some((t_r, lift, drift, a_ret)) =
                    retract.filter(|_| t > t_app + t_con)
                {
                    let s = profile(((t - t_app - t_con) / t_r).min(1.0), a_ret);
                    let p_end = contact + slide_dir * slide_len - Vector3::z() * 0.001;
                    let p = p_end + Vector3::new(drift * s, 0.0, lift * s);
                    let r = r_app_end
                        * Rotation3::from_axis_angle(&Vector3::y_axis(), pry * (1.0 - 0.5 * s));
                    (p, r, Vector3::zeros(), Vector3::zeros())
                } else {
                    let tc = t - t_app;
                    let s = profile(tc / t_con, a_con);
                    let ramp = 1.0 - (-tc / 0.12).exp();
                    let p = contact + slide_dir * (slide_len * s) - Vector3::z() * (0.001 * ramp);
                    let r = r_app_end * Rotation3::from_axis_angle(&Vector3::y_axis(), pry * s);
                    let fz = f_plateau * ramp;
                    let f = Vector3::new(-0.3 * fz, 0.05 * fz, fz);
                    let m = Vector3::new(
                        0.1 * m_plateau * ramp,
                        m_plateau * ramp * (0.6 + 0.4 * s),
                        0.0,
                    );
                    (p, r, f, m)
                };
                let noise_rot = Rotation3::new(rng.normal3(cfg.orientation_noise));
                let mut q = UnitQuaternion::from_rotation_matrix(&(r * noise_rot));
                if cfg.flip_quaternion_signs && rng.uniform() < 0.5 {
                    q = UnitQuaternion::new_unchecked(-q.into_inner());
                }
                demo.t.push(t);
                demo.position.push(p + rng.normal3(cfg.position_noise));
                demo.orientation.push(q);
                demo.force.push(f + rng.normal3(cfg.force_noise));
                demo.moment.push(m + rng.normal3(cfg.moment_noise));
            }
            demo
        })
        .collect()
}

/// A linear ground-truth model with M = 3 latent variables, piecewise linear in ξ:
/// approach `p = ξ (c0 + C χ)`, force/moment 0; contact `p = c0 + Cχ + (ξ−1)(e0 + Eχ)`,
/// `f = g0 + Gχ + (ξ−1)(h0 + Hχ)`, `m = k0 + Kχ`; constant orientation; ξ̇ constant per segment
/// (`ra0 + raᵀχ`, `rc0 + rcᵀχ`). Demonstrations sample ξ uniformly in each segment, so the
/// pipeline's ξ (translation only: there is no rotation) reproduces the model's ξ.
#[derive(Clone, Debug)]
pub struct GroundTruth {
    c0: Vector3<f64>,
    c: Matrix3<f64>,
    e0: Vector3<f64>,
    e: Matrix3<f64>,
    g0: Vector3<f64>,
    g: Matrix3<f64>,
    h0: Vector3<f64>,
    h: Matrix3<f64>,
    k0: Vector3<f64>,
    k: Matrix3<f64>,
    ra: (f64, Vector3<f64>),
    rc: (f64, Vector3<f64>),
    /// The latent vector of every synthesized demonstration.
    pub latent: Vec<Vector3<f64>>,
}

impl GroundTruth {
    /// Affine map at ξ for segment `seg` (0 approach, 1 contact): returns (W: D × 3, b: D).
    pub(crate) fn affine(&self, seg: usize, xi: f64) -> (DMatrix<f64>, DVector<f64>) {
        let mut w = DMatrix::zeros(D, 3);
        let mut b = DVector::zeros(D);
        b[6] = 1.0;
        let mut put = |row: usize, m: &Matrix3<f64>, v: &Vector3<f64>| {
            for i in 0..3 {
                b[row + i] = v[i];
                for j in 0..3 {
                    w[(row + i, j)] = m[(i, j)];
                }
            }
        };
        if seg == 0 {
            put(0, &(self.c * xi), &(self.c0 * xi));
            // At ξ = 1 the last approach sample is the first contact sample.
            if xi >= 1.0 {
                put(7, &self.g, &self.g0);
                put(10, &self.k, &self.k0);
            }
        } else {
            let u = xi - 1.0;
            put(0, &(self.c + self.e * u), &(self.c0 + self.e0 * u));
            put(7, &(self.g + self.h * u), &(self.g0 + self.h0 * u));
            put(10, &self.k, &self.k0);
        }
        let (r0, r) = if seg == 0 { self.ra } else { self.rc };
        b[13] = r0;
        for j in 0..3 {
            w[(13, j)] = r[j];
        }
        (w, b)
    }

    /// W and b on the model grid in the F̄ layout (column `T·A·d + j`): (d × 3, d).
    pub fn on_grid(&self, samples: usize) -> (DMatrix<f64>, DVector<f64>) {
        let grid = xi_grid(samples, 2);
        let ta = grid.len();
        let mut w = DMatrix::zeros(ta * D, 3);
        let mut b = DVector::zeros(ta * D);
        for (j, &x) in grid.iter().enumerate() {
            let (wj, bj) = self.affine(j / samples, x);
            for d in 0..D {
                b[d * ta + j] = bj[d];
                for m in 0..3 {
                    w[(d * ta + j, m)] = wj[(d, m)];
                }
            }
        }
        (w, b)
    }
}

/// Settings for [`synthesize_linear`].
#[derive(Clone, Debug, PartialEq)]
pub struct LinearSynthConfig {
    /// Seed.
    pub seed: u64,
    /// Number of demonstrations.
    pub demos: usize,
    /// Samples per segment.
    pub samples_per_segment: usize,
    /// Position noise per axis (m).
    pub position_noise: f64,
    /// Force noise per axis (N).
    pub force_noise: f64,
    /// Moment noise per axis (Nm).
    pub moment_noise: f64,
}

impl Default for LinearSynthConfig {
    fn default() -> Self {
        LinearSynthConfig {
            seed: 7,
            demos: 12,
            samples_per_segment: 400,
            position_noise: 1e-5,
            force_noise: 0.01,
            moment_noise: 0.0005,
        }
    }
}

/// Demonstrations drawn from a random [`GroundTruth`] with χ ~ N(0, I), placed at a random
/// world pose (so the relative-pose step is exercised).
pub fn synthesize_linear(cfg: &LinearSynthConfig) -> (Vec<Demonstration>, GroundTruth) {
    let mut rng = Rng::new(cfg.seed);
    let rand_m = |rng: &mut Rng, s: f64| Matrix3::from_fn(|_, _| rng.normal() * s);
    let c = Matrix3::from_diagonal(&Vector3::new(0.04, 0.035, 0.03)) + rand_m(&mut rng, 0.008);
    let truth = GroundTruth {
        c0: Vector3::new(0.12, 0.2, -0.25),
        c,
        e0: Vector3::new(0.08, 0.01, -0.004),
        e: rand_m(&mut rng, 0.004),
        g0: Vector3::new(-1.5, 0.3, 6.0),
        g: rand_m(&mut rng, 0.5),
        h0: Vector3::new(-0.5, 0.0, 3.0),
        h: rand_m(&mut rng, 0.3),
        k0: Vector3::new(0.02, 0.25, 0.0),
        k: rand_m(&mut rng, 0.02),
        ra: (0.3, Vector3::new(0.02, -0.016, 0.01)),
        rc: (0.45, Vector3::new(-0.02, 0.012, 0.024)),
        latent: Vec::new(),
    };
    let mut truth = truth;
    let ns = cfg.samples_per_segment;
    let demos = (0..cfg.demos)
        .map(|k| {
            let chi = Vector3::new(rng.normal(), rng.normal(), rng.normal());
            truth.latent.push(chi);
            let p0 = Vector3::new(
                rng.range(-0.5, 0.5),
                rng.range(-0.5, 0.5),
                rng.range(0.0, 0.5),
            );
            let r0 = UnitQuaternion::from_euler_angles(
                rng.range(-PI, PI),
                rng.range(-1.0, 1.0),
                rng.range(-PI, PI),
            );
            let mut demo = Demonstration::empty(format!("linear-{k}"));
            let mut t = 0.0;
            for seg in 0..2 {
                let (w, b) = truth.affine(seg, seg as f64);
                let rate = b[13] + (w.row(13) * chi)[0];
                let dt = 1.0 / (rate * ns as f64);
                let first = if seg == 0 { 0 } else { 1 };
                for i in first..=ns {
                    let xi = seg as f64 + i as f64 / ns as f64;
                    let (w, b) = truth.affine(seg, xi);
                    let f = &w * DVector::from_column_slice(chi.as_slice()) + b;
                    if !(seg == 0 && i == 0) {
                        t += dt;
                    }
                    let p = Vector3::new(f[0], f[1], f[2]) + rng.normal3(cfg.position_noise);
                    demo.t.push(t);
                    demo.position.push(p0 + r0 * p);
                    demo.orientation.push(r0);
                    demo.force
                        .push(Vector3::new(f[7], f[8], f[9]) + rng.normal3(cfg.force_noise));
                    demo.moment
                        .push(Vector3::new(f[10], f[11], f[12]) + rng.normal3(cfg.moment_noise));
                }
            }
            demo
        })
        .collect();
    (demos, truth)
}
