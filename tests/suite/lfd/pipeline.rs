//! End-to-end behaviour: held-out generalization, conditioning, output sanity, JSON round trip.
use nalgebra::{DVector, Vector3};
use tasl::lfd::model::LearnedModel;
use tasl::lfd::preprocess::{preprocess, relative_pose, XiMode};
use tasl::lfd::synth::{synthesize, SynthConfig};
use tasl::lfd::{learn, LatentChoice, LearnOptions, PreprocessOptions};

fn trained(
    n: usize,
    m: usize,
    seed: u64,
) -> (
    Vec<tasl::lfd::Demonstration>,
    LearnedModel,
    tasl::lfd::LearnReport,
) {
    let demos = synthesize(&SynthConfig {
        demos: n,
        seed,
        ..SynthConfig::default()
    });
    let o = LearnOptions {
        latent: LatentChoice::Fixed(m),
        ..LearnOptions::default()
    };
    let (model, report) = learn(&demos, &o).unwrap();
    (demos, model, report)
}

/// Held-out generalization, on several seeds so that no bound is tuned to one draw. Learn
/// from N − 1 = 7 demonstrations (M = 5); condition χ so that p_f(1, χ) meets the held-out
/// contact point, as constraint 1 does in closed loop (the limit of zero observation noise:
/// the minimum-norm exact solution); compare the generated approach with the held-out one.
/// The MAP estimate under the PPCA noise (what `tasl generate --at` does) trades the contact
/// point against the prior, missing it by a few mm; its approach must still be within bound.
#[test]
fn held_out_generalization() {
    for seed in [42, 1, 3, 9, 13, 25] {
        let all = synthesize(&SynthConfig {
            demos: 8,
            seed,
            ..SynthConfig::default()
        });
        let (train, held) = all.split_at(7);
        let o = LearnOptions {
            latent: LatentChoice::Fixed(5),
            ..LearnOptions::default()
        };
        let (model, _) = learn(train, &o).unwrap();
        let pre = preprocess(&held[0], &o.preprocess).unwrap();
        let t = o.preprocess.samples;
        let target = Vector3::new(
            pre.resampled[t - 1][0],
            pre.resampled[t - 1][1],
            pre.resampled[t - 1][2],
        );
        let grid = tasl::lfd::preprocess::xi_grid(t, 2);
        let rmse = |chi: &[f64]| {
            let s: f64 = (0..t)
                .map(|j| {
                    let p = model.generate(grid[j], chi).position;
                    let h = &pre.resampled[j];
                    (p - Vector3::new(h[0], h[1], h[2])).norm_squared()
                })
                .sum();
            (s / t as f64).sqrt()
        };
        let mean_only = rmse(&vec![0.0; model.latent_dim()]);
        let exact = model.condition_on_position(1.0, &target, 0.0);
        let miss = (model.generate(1.0, &exact).position - target).norm();
        assert!(miss < 1e-9, "seed {seed}: contact point missed by {miss} m");
        let map = model.condition_on_position(1.0, &target, model.position_noise());
        // Bound: what the contact point cannot explain is the arc height (uniform over 2 cm,
        // std 5.8 mm, RMS of sin(πs) 0.71: ~4 mm) and the tilt of the arc plane from the
        // ±0.05 rad initial-orientation spread (~3 mm); 15 mm is ~3× their combined ~5 mm.
        for (what, chi) in [("exact", &exact), ("MAP", &map)] {
            let conditioned = rmse(chi);
            assert!(
                conditioned < 0.015,
                "seed {seed}, {what}: approach RMSE {conditioned} m (mean path: {mean_only} m)"
            );
            assert!(
                conditioned < mean_only,
                "seed {seed}, {what}: conditioning must help: {conditioned} vs {mean_only}"
            );
        }
    }
}

#[test]
fn map_matches_direct_minimization_of_the_posterior() {
    let (_, model, _) = trained(6, 4, 3);
    let p = Vector3::new(0.05, 0.12, -0.28);
    for (xi, noise) in [(1.0, 1e-4), (0.6, 4e-4), (1.4, 2e-4)] {
        let chi = model.condition_on_position(xi, &p, noise);
        // Negative log posterior through `signal` (not the basis matrices), minimized by
        // gradient descent with central-difference gradients.
        let m = model.latent_dim();
        let nlp = |c: &[f64]| {
            let r: f64 = (0..3)
                .map(|d| (model.signal(d, xi, c) - p[d]).powi(2))
                .sum();
            r / (2.0 * noise) + c.iter().map(|v| v * v).sum::<f64>() / 2.0
        };
        let mut c = vec![0.0; m];
        let step = 0.2 * noise / (noise + 0.01);
        for _ in 0..20000 {
            let mut g = vec![0.0; m];
            for k in 0..m {
                let mut a = c.clone();
                let mut b = c.clone();
                a[k] += 1e-6;
                b[k] -= 1e-6;
                g[k] = (nlp(&a) - nlp(&b)) / 2e-6;
            }
            for k in 0..m {
                c[k] -= step * g[k];
            }
        }
        let diff = (DVector::from_vec(c.clone()) - DVector::from_vec(chi.clone())).norm();
        assert!(
            diff < 1e-4 * (1.0 + DVector::from_vec(chi.clone()).norm()),
            "ξ={xi}: {c:?} vs {chi:?}"
        );
        assert!(nlp(&chi) <= nlp(&c) + 1e-9);
    }
}

#[test]
fn generated_outputs_are_sane() {
    let (_, model, report) = trained(5, 4, 8);
    let mut latents: Vec<Vec<f64>> = report
        .demonstrations
        .iter()
        .map(|d| d.latent.clone())
        .collect();
    latents.push(vec![0.0; 4]);
    for chi in &latents {
        for k in 0..=400 {
            let xi = 2.0 * k as f64 / 400.0;
            let g = model.generate(xi, chi);
            assert!((g.orientation.quaternion().norm() - 1.0).abs() < 1e-12);
            assert!(g.xidot > 0.0, "ξ̇_f({xi}) = {} for χ = {chi:?}", g.xidot);
        }
    }
}

#[test]
fn model_json_round_trips() {
    let (_, model, _) = trained(5, 3, 12);
    let text = model.to_json();
    let back = LearnedModel::from_json_str("m.json", &text).unwrap();
    assert_eq!(back.data(), model.data());
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for key in [
        "signals",
        "xi",
        "mean",
        "basis",
        "latent_dim",
        "sigma2",
        "eigenvalues",
        "variance_explained",
        "thresholds",
        "scaling",
        "units",
        "sources",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    assert_eq!(v["xi"].as_array().unwrap().len(), 100);
    assert_eq!(v["basis"][0][0].as_array().unwrap().len(), 3);
    let chi = [0.3, -0.2, 0.1];
    for k in 0..50 {
        let xi = k as f64 * 0.04;
        assert_eq!(back.raw(xi, &chi), model.raw(xi, &chi));
    }
}

#[test]
fn signal_gradient_matches_finite_differences_and_clamps() {
    let (_, model, _) = trained(5, 4, 5);
    let chi = [0.4, -0.3, 0.2, 0.1];
    for d in 0..14 {
        for &xi in &[0.1, 0.55, 0.97, 1.3, 1.8] {
            let mut g = [0.0; 5];
            let v = model.signal_with_gradient(d, xi, &chi, &mut g);
            assert!((v - model.signal(d, xi, &chi)).abs() < 1e-12);
            let h = 1e-6;
            let fd = (model.signal(d, xi + h, &chi) - model.signal(d, xi - h, &chi)) / (2.0 * h);
            assert!(
                (fd - g[0]).abs() < 1e-4 * (1.0 + g[0].abs()),
                "d={d} ξ={xi}: {} vs {fd}",
                g[0]
            );
            for m in 0..4 {
                let mut c = chi;
                c[m] += 1.0;
                let exact = model.signal(d, xi, &c) - v; // linear in χ
                assert!((exact - g[1 + m]).abs() < 1e-10 * (1.0 + exact.abs()));
            }
        }
        let mut g = [0.0; 5];
        let v = model.signal_with_gradient(d, 2.5, &chi, &mut g);
        assert_eq!(g[0], 0.0);
        assert!((v - model.signal(d, 2.0, &chi)).abs() < 1e-12 * (1.0 + v.abs()));
    }
}

#[test]
fn quaternion_hemispheres_are_aligned() {
    let demos = synthesize(&SynthConfig {
        demos: 2,
        flip_quaternion_signs: true,
        ..SynthConfig::default()
    });
    let flips = demos[0]
        .orientation
        .windows(2)
        .filter(|w| w[0].quaternion().coords.dot(&w[1].quaternion().coords) < 0.0)
        .count();
    assert!(flips > 10, "the input must contain sign flips");
    for d in &demos {
        let (_, q) = relative_pose(d);
        assert!(q[0][3] > 0.999999);
        for w in q.windows(2) {
            let dot: f64 = (0..4).map(|i| w[0][i] * w[1][i]).sum();
            assert!(
                dot > 0.9,
                "consecutive relative quaternions must be in one hemisphere"
            );
        }
    }
}

#[test]
fn degenerate_segments_use_the_remaining_term() {
    // A demonstration that only rotates (no translation), then one that does neither.
    let mut demos = synthesize(&SynthConfig {
        demos: 1,
        position_noise: 0.0,
        ..SynthConfig::default()
    });
    let d = &mut demos[0];
    let p0 = d.position[0];
    d.position.iter_mut().for_each(|p| *p = p0);
    let o = PreprocessOptions {
        segments: 1,
        ..PreprocessOptions::default()
    };
    let pre = preprocess(d, &o).unwrap();
    assert_eq!(pre.segments[0].xi_mode, XiMode::Rotation);
    assert!(pre.xi.windows(2).all(|w| w[1] >= w[0]) && (pre.xi[d.len() - 1] - 1.0).abs() < 1e-12);
    let q0 = d.orientation[0];
    d.orientation.iter_mut().for_each(|q| *q = q0);
    let pre = preprocess(d, &o).unwrap();
    assert_eq!(pre.segments[0].xi_mode, XiMode::Time);
    let n = d.len();
    let mid = n / 2;
    let expect = (d.t[mid] - d.t[0]) / (d.t[n - 1] - d.t[0]);
    assert!((pre.xi[mid] - expect).abs() < 1e-12);
}

/// `tare_window`: a constant wrench offset (an unbalanced F/T sensor) makes every sample look
/// like contact; subtracting the mean of a free-space window restores the segmentation of the
/// balanced recording, and the subtracted offset is the added one to within the noise of the
/// window mean.
#[test]
fn tare_removes_an_unbalanced_sensor_offset() {
    let cfg = SynthConfig {
        demos: 4,
        seed: 11,
        ..SynthConfig::default()
    };
    let clean = synthesize(&cfg);
    let (f0, m0) = (Vector3::new(0.4, -1.1, 1.6), Vector3::new(0.03, 0.0, -0.02));
    let biased: Vec<_> = clean
        .iter()
        .map(|d| {
            let mut d = d.clone();
            d.force.iter_mut().for_each(|f| *f += f0);
            d.moment.iter_mut().for_each(|m| *m += m0);
            d
        })
        .collect();
    let window = 0.25;
    let plain = PreprocessOptions::default();
    let tare = PreprocessOptions {
        tare_window: window,
        ..PreprocessOptions::default()
    };
    for (c, b) in clean.iter().zip(&biased) {
        let reference = preprocess(c, &plain).unwrap();
        let err = preprocess(b, &plain).expect_err("offset looks like contact from the start");
        assert!(err.to_string().contains("start of the recording"), "{err}");
        let tared = preprocess(b, &tare).unwrap();
        let (rs, ts) = (&reference.segments[1], &tared.segments[1]);
        assert!(
            rs.start_index.abs_diff(ts.start_index) <= 2,
            "contact starts at {} balanced, {} tared",
            rs.start_index,
            ts.start_index
        );
        // Window mean of n samples of noise σ: 5σ/√n bounds it with overwhelming probability.
        let n = c.t.iter().take_while(|&&t| t - c.t[0] <= window).count() as f64;
        let off = tared.wrench_offset.unwrap();
        for k in 0..3 {
            let fb = 5.0 * cfg.force_noise / n.sqrt();
            let mb = 5.0 * cfg.moment_noise / n.sqrt();
            assert!(
                (off[k] - f0[k]).abs() < fb,
                "force {k}: {} vs {}",
                off[k],
                f0[k]
            );
            assert!(
                (off[3 + k] - m0[k]).abs() < mb,
                "moment {k}: {} vs {}",
                off[3 + k],
                m0[k]
            );
        }
    }
    let bad = PreprocessOptions {
        tare_window: -1.0,
        ..PreprocessOptions::default()
    };
    let e = preprocess(&clean[0], &bad).unwrap_err().to_string();
    assert!(e.contains("--tare"), "{e}");
}

/// Group weights: a heavier group is reconstructed better by the same M components, and
/// weighting every group by the same factor changes nothing (PPCA is equivariant under a
/// common scale, which the model undoes).
#[test]
fn group_weights_trade_reconstruction_between_groups() {
    let demos = synthesize(&SynthConfig {
        demos: 5,
        seed: 4,
        ..SynthConfig::default()
    });
    let fit = |weights: [f64; 5]| {
        let o = LearnOptions {
            latent: LatentChoice::Fixed(2),
            group_weights: weights,
            ..LearnOptions::default()
        };
        learn(&demos, &o).unwrap()
    };
    let rmse: Vec<f64> = [0.1, 1.0, 10.0]
        .iter()
        .map(|&w| fit([w, 1.0, 1.0, 1.0, 1.0]).1.rmse.position_m)
        .collect();
    assert!(
        rmse[0] > rmse[1] && rmse[1] > rmse[2],
        "position RMSE for weights 0.1, 1, 10: {rmse:?}"
    );
    let (base, _) = fit([1.0; 5]);
    let (scaled, _) = fit([3.0; 5]);
    let (b, s) = (base.data(), scaled.data());
    for (rb, rs) in b.mean.iter().zip(&s.mean) {
        for (x, y) in rb.iter().zip(rs) {
            assert!((x - y).abs() <= 1e-9 * (1.0 + x.abs()), "mean {x} vs {y}");
        }
    }
    let (wb, ws) = (
        base.generate(0.7, &[0.4, -0.3]),
        scaled.generate(0.7, &[0.4, -0.3]),
    );
    assert!((wb.position - ws.position).norm() < 1e-9);
    assert!((wb.force - ws.force).norm() < 1e-9);
    assert_eq!(s.scaling.group_weights, [3.0; 5]);
    let bad = LearnOptions {
        group_weights: [1.0, 1.0, 0.0, 1.0, 1.0],
        ..LearnOptions::default()
    };
    let e = learn(&demos, &bad).unwrap_err().to_string();
    assert!(e.contains("force weight"), "{e}");
}
