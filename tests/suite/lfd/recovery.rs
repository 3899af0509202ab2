//! Recovering a known linear model, and exact reproduction at full rank.
use nalgebra::DMatrix;
use tasl::lfd::preprocess::{preprocess, XiMode};
use tasl::lfd::spline::CubicSpline;
use tasl::lfd::synth::{synthesize, synthesize_linear, LinearSynthConfig, SynthConfig};
use tasl::lfd::{learn, LatentChoice, LearnOptions, PreprocessOptions, D};

/// Largest principal angle (degrees) between the column spaces of `a` and `b`.
fn max_principal_angle_deg(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    let qa = a.clone().qr().q();
    let qb = b.clone().qr().q();
    let s = (qa.transpose() * qb).svd(false, false).singular_values;
    let cmin = s.iter().cloned().fold(f64::INFINITY, f64::min).min(1.0);
    cmin.acos().to_degrees()
}

#[test]
fn recovers_ground_truth_subspace_and_mean() {
    // Several ground truths, so that the bounds are not tuned to one draw (the largest angle
    // over seeds 1–15 was 1.4°).
    for seed in [7, 2, 12] {
        let cfg = LinearSynthConfig {
            seed,
            ..LinearSynthConfig::default()
        };
        let (demos, truth) = synthesize_linear(&cfg);
        let t = 50;
        let o = LearnOptions {
            latent: LatentChoice::Fixed(3),
            preprocess: PreprocessOptions {
                samples: t,
                ..PreprocessOptions::default()
            },
            ..LearnOptions::default()
        };
        let (model, report) = learn(&demos, &o).unwrap();
        for d in &report.demonstrations {
            // No rotation in these demonstrations: ξ from translation alone (weight 1).
            assert!(
                d.segments.iter().all(|s| s.xi_mode == XiMode::Translation),
                "{:?}",
                d.segments
            );
            assert_eq!(
                d.segments[1].start_index, cfg.samples_per_segment,
                "contact at the ξ = 1 sample"
            );
        }
        let data = model.data();
        let ta = 2 * t;
        let f = &data.scaling.factors;
        // Compare in the scaled space PPCA works in.
        let wl = DMatrix::from_fn(ta * D, 3, |r, m| data.basis[r % ta][r / ta][m] / f[r / ta]);
        let (wt, bt) = truth.on_grid(t);
        let wt = DMatrix::from_fn(ta * D, 3, |r, m| wt[(r, m)] / f[r / ta]);
        let angle = max_principal_angle_deg(&wl, &wt);
        assert!(
            angle < 2.0,
            "seed {seed}: principal subspace angle {angle}°"
        );

        // Mean: compare with the truth at the sample mean of the latent vectors.
        let n = demos.len() as f64;
        let chibar = truth
            .latent
            .iter()
            .fold(nalgebra::Vector3::zeros(), |a, c| a + c)
            / n;
        let (wt_phys, _) = truth.on_grid(t);
        let expected = &bt + &wt_phys * chibar;
        // Bounds: per-entry noise of the mean is σ/√N per sample plus the noise of the relative
        // origin (also σ/√N); the largest of ~150 entries stays below 2σ. ξ̇ noise comes from
        // differentiating ξ of noisy positions: the local-linear smoother's slope noise
        // σ·√(12/m³) (m = 21 samples) ≈ 3.6e-7 m over a contact step of ~2e-4 m is ~0.2% of
        // ξ̇ ≈ 0.45, i.e. ~1e-3 per demonstration, ~3e-4 for the mean of 12; 3e-3 bounds the
        // largest of 100 grid entries with margin.
        let bounds = [
            (0usize, 3usize, 2.0 * cfg.position_noise),
            (7, 10, 2.0 * cfg.force_noise),
            (10, 13, 2.0 * cfg.moment_noise),
            (13, 14, 3e-3),
        ];
        for (lo, hi, bound) in bounds {
            for d in lo..hi {
                for j in 0..ta {
                    let err = (data.mean[j][d] - expected[d * ta + j]).abs();
                    assert!(
                        err < bound,
                        "seed {seed}, signal {d} grid {j}: mean error {err} > {bound}"
                    );
                }
            }
        }
        // Orientation is constant identity in the relative frame.
        for j in 0..ta {
            assert!((data.mean[j][6] - 1.0).abs() < 1e-9 && data.mean[j][3].abs() < 1e-9);
        }
    }
}

#[test]
fn full_rank_reproduces_training_demonstrations() {
    let cfg = SynthConfig {
        demos: 5,
        position_noise: 0.0,
        orientation_noise: 0.0,
        force_noise: 0.0,
        moment_noise: 0.0,
        ..SynthConfig::default()
    };
    let demos = synthesize(&cfg);
    let o = LearnOptions {
        latent: LatentChoice::Fixed(4),
        ..LearnOptions::default()
    };
    let (model, report) = learn(&demos, &o).unwrap();
    assert!(report.rmse.position_m < 1e-9, "{:?}", report.rmse);
    assert!(
        report.rmse.force_n < 1e-8 && report.rmse.orientation_rad < 1e-8,
        "{:?}",
        report.rmse
    );
    let t = o.preprocess.samples;
    let grid = tasl::lfd::preprocess::xi_grid(t, 2);
    for (n, demo) in demos.iter().enumerate() {
        let pre = preprocess(demo, &o.preprocess).unwrap();
        let chi = &report.demonstrations[n].latent;
        // The reference: splines through this demonstration's own grid values, per segment.
        for a in 0..2 {
            let xs = &grid[a * t..(a + 1) * t];
            let seg = &pre.segments[a];
            for d in 0..D {
                let ys: Vec<f64> = (0..t).map(|j| pre.resampled[a * t + j][d]).collect();
                let reference = CubicSpline::new(xs, &ys).unwrap();
                for i in seg.start_index + 1..seg.end_index {
                    let xi = pre.xi[i];
                    let got = model.signal(d, xi, chi);
                    let want = reference.eval(xi);
                    assert!(
                        (got - want).abs() < 1e-8 * (1.0 + want.abs()),
                        "demo {n} seg {a} signal {d} ξ={xi}: {got} vs {want}"
                    );
                }
            }
            // And the spline model is close to the raw samples (interpolation accuracy of a
            // 50-point grid): positions within 1 mm.
            for i in seg.start_index..=seg.end_index {
                let p = model.generate(pre.xi[i].max(a as f64), chi).position;
                let s = &pre.signals[i];
                let err =
                    ((p.x - s[0]).powi(2) + (p.y - s[1]).powi(2) + (p.z - s[2]).powi(2)).sqrt();
                assert!(err < 1e-3, "demo {n} sample {i}: position off by {err} m");
            }
        }
    }
}
