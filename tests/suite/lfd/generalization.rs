//! Held-out generalization benchmark: handwriting-like strokes from a seeded generator,
//! leave-one-out, the model conditioned on the held-out stroke's end point (its start is the
//! origin of the relative pose), mean path error against the held-out stroke on the ξ grid.
//! `cargo test --release generalization -- --nocapture` prints the table that
//! docs/learning-quality.md reports.
use nalgebra::{UnitQuaternion, Vector3};
use std::f64::consts::PI;
use tasl::lfd::model::PositionTarget;
use tasl::lfd::preprocess::preprocess;
use tasl::lfd::{learn, Demonstration, LatentChoice, LearnOptions, PreprocessOptions};
use tasl::support::random::SplitMix64 as Rng;

/// One stroke: a cursive loop-and-tail (about 6 cm × 3 cm) written in 1.2–1.6 s at 100 Hz,
/// with per-writer variability: scale ±8 %, slant ±0.15, loop height and width, tail length,
/// three smooth random deformations of 1.5 mm, speed modulation, 0.1 mm tracker noise.
fn stroke(rng: &mut Rng, k: usize) -> Demonstration {
    let scale = 1.0 + rng.range(-0.08, 0.08);
    let slant = rng.range(-0.15, 0.15);
    let loop_h = 0.03 * (1.0 + rng.range(-0.15, 0.15));
    let loop_w = 0.012 * (1.0 + rng.range(-0.2, 0.2));
    let tail = 0.02 * (1.0 + rng.range(-0.25, 0.25));
    let deform: Vec<(f64, f64, f64)> = (0..3)
        .map(|_| {
            (
                rng.normal() * 0.0015,
                rng.normal() * 0.0015,
                rng.range(0.0, PI),
            )
        })
        .collect();
    let a = rng.range(0.1, 0.35);
    let duration = rng.range(1.2, 1.6);
    let origin = Vector3::new(rng.range(-0.2, 0.2), rng.range(-0.2, 0.2), 0.1);
    let n = (duration * 100.0) as usize + 1;
    let mut d = Demonstration::empty(format!("stroke-{k}"));
    for i in 0..n {
        let tau = i as f64 / (n - 1) as f64;
        let s = tau - a * (2.0 * PI * tau).sin() / (2.0 * PI);
        // Forward drift with one loop, then a tail.
        let th = 2.0 * PI * s;
        let mut x = 0.04 * s + loop_w * th.sin() + tail * s * s;
        let mut y = loop_h * 0.5 * (1.0 - th.cos()) - 0.01 * s;
        for (j, (dx, dy, ph)) in deform.iter().enumerate() {
            let b = ((j + 1) as f64 * PI * s + ph).sin();
            x += dx * b;
            y += dy * b;
        }
        x += slant * y;
        let p = origin + Vector3::new(x, y, 0.0) * scale + rng.normal3(1e-4);
        d.t.push(tau * duration);
        d.position.push(p);
        d.orientation.push(UnitQuaternion::identity());
        d.force.push(Vector3::zeros());
        d.moment.push(Vector3::zeros());
    }
    d
}

/// One configuration of the benchmark.
struct Lever {
    name: &'static str,
    latent: LatentChoice,
    smooth: f64,
    /// Conditioning noise as a multiple of the model's position noise; `None`: 0 (exact).
    noise_factor: Option<f64>,
    /// Weight of the ξ̇ group in the fit (`tasl learn --weights xidot=W`).
    xidot_weight: f64,
    /// Condition with the model's learned random walk (`tasl generate --drift learned`).
    drift: bool,
}

/// Mean path error (m) over leave-one-out folds of `demos` strokes, for several seeds.
fn loo_error(lever: &Lever, demos: usize) -> f64 {
    let mut total = 0.0;
    let mut count = 0usize;
    for seed in [1u64, 2, 3, 4] {
        let mut rng = Rng::new(seed);
        let all: Vec<Demonstration> = (0..demos).map(|k| stroke(&mut rng, k)).collect();
        let o = LearnOptions {
            latent: lever.latent,
            preprocess: PreprocessOptions {
                segments: 1,
                smooth_window: lever.smooth,
                ..PreprocessOptions::default()
            },
            group_weights: [1.0, 1.0, 1.0, 1.0, lever.xidot_weight],
            ..LearnOptions::default()
        };
        for held in 0..demos {
            let train: Vec<Demonstration> = all
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != held)
                .map(|(_, d)| d.clone())
                .collect();
            let (model, _) = learn(&train, &o).unwrap();
            let truth = preprocess(&all[held], &o.preprocess).unwrap();
            let end = truth.resampled.last().unwrap();
            let noise = match lever.noise_factor {
                // Negative: that multiple of the training reconstruction's position MSE.
                Some(f) if f < 0.0 => -f * model.position_residual(),
                Some(f) => f * model.position_noise(),
                None => 0.0,
            };
            let targets = [
                PositionTarget {
                    xi: 0.0,
                    position: Vector3::zeros(),
                },
                PositionTarget {
                    xi: 1.0,
                    position: Vector3::new(end[0], end[1], end[2]),
                },
            ];
            let drift = if lever.drift {
                model.position_drift()
            } else {
                [0.0; 3]
            };
            let mut c = model.condition_with_drift(&targets, noise, &drift, None);
            if lever.noise_factor == Some(f64::INFINITY) {
                // The mean path: no conditioning.
                c.chi.iter_mut().for_each(|v| *v = 0.0);
                c.drift = None;
            }
            for (j, &xi) in model.data().xi.iter().enumerate() {
                let p = model.generate_conditioned(xi, &c).position;
                let r = &truth.resampled[j];
                total += (p - Vector3::new(r[0], r[1], r[2])).norm();
                count += 1;
            }
        }
    }
    total / count as f64
}

fn levers() -> Vec<Lever> {
    let l = |name, latent, smooth, noise_factor| Lever {
        name,
        latent,
        smooth,
        noise_factor,
        xidot_weight: 1.0,
        drift: false,
    };
    let mut levers = vec![
        l(
            "mean path (no conditioning)",
            LatentChoice::Variance(0.95),
            0.2,
            Some(f64::INFINITY),
        ),
        l(
            "default (variance 0.95, MAP noise sigma2; --drift none)",
            LatentChoice::Variance(0.95),
            0.2,
            Some(1.0),
        ),
        l(
            "variance 0.95, exact (noise 0)",
            LatentChoice::Variance(0.95),
            0.2,
            None,
        ),
        l(
            "variance 0.99, MAP",
            LatentChoice::Variance(0.99),
            0.2,
            Some(1.0),
        ),
        l("M = 1, MAP", LatentChoice::Fixed(1), 0.2, Some(1.0)),
        l("M = 2, MAP", LatentChoice::Fixed(2), 0.2, Some(1.0)),
        l("M = 3, MAP", LatentChoice::Fixed(3), 0.2, Some(1.0)),
        l("M = 4, MAP", LatentChoice::Fixed(4), 0.2, Some(1.0)),
        l("M = 5 (N - 1), MAP", LatentChoice::Fixed(5), 0.2, Some(1.0)),
        l("M = 5 (N - 1), exact", LatentChoice::Fixed(5), 0.2, None),
        l(
            "latent auto (held-out likelihood), MAP",
            LatentChoice::HeldOut,
            0.2,
            Some(1.0),
        ),
        l(
            "latent auto, noise 4 sigma2",
            LatentChoice::HeldOut,
            0.2,
            Some(4.0),
        ),
        l(
            "latent auto, noise 0.25 sigma2",
            LatentChoice::HeldOut,
            0.2,
            Some(0.25),
        ),
        l(
            "latent auto, noise = training position MSE",
            LatentChoice::HeldOut,
            0.2,
            Some(-1.0),
        ),
        l(
            "variance 0.95, noise = training position MSE",
            LatentChoice::Variance(0.95),
            0.2,
            Some(-1.0),
        ),
        l(
            "M = 3, noise = training position MSE",
            LatentChoice::Fixed(3),
            0.2,
            Some(-1.0),
        ),
        l(
            "M = 5, noise = training position MSE",
            LatentChoice::Fixed(5),
            0.2,
            Some(-1.0),
        ),
        l(
            "latent auto, noise 16 sigma2",
            LatentChoice::HeldOut,
            0.2,
            Some(16.0),
        ),
        l(
            "latent auto, smoothing 0.1 s",
            LatentChoice::HeldOut,
            0.1,
            Some(1.0),
        ),
        l(
            "latent auto, smoothing 0.4 s",
            LatentChoice::HeldOut,
            0.4,
            Some(1.0),
        ),
    ];
    for (name, latent, noise) in [
        (
            "drift: variance 0.95, MAP",
            LatentChoice::Variance(0.95),
            Some(1.0),
        ),
        ("drift: latent auto, MAP", LatentChoice::HeldOut, Some(1.0)),
        (
            "drift: latent auto, noise = training position MSE",
            LatentChoice::HeldOut,
            Some(-1.0),
        ),
        ("drift: M = 3, MAP", LatentChoice::Fixed(3), Some(1.0)),
    ] {
        let mut lever = l(name, latent, 0.2, noise);
        lever.drift = true;
        levers.push(lever);
    }
    // The LASA benchmark's best-scoring group weight (tests/suite/lfd/lasa.rs).
    for w in [0.01, 4.0] {
        let mut lever = l(
            "variance 0.95, xidot weight",
            LatentChoice::Variance(0.95),
            0.2,
            Some(1.0),
        );
        lever.xidot_weight = w;
        levers.push(lever);
    }
    levers
}

#[test]
fn held_out_strokes_benchmark() {
    let demos = 7;
    let mut rows = Vec::new();
    for lever in levers() {
        let e = loo_error(&lever, demos);
        println!(
            "{:<45} {:8.3} mm",
            format!("{} ({})", lever.name, lever.xidot_weight),
            e * 1e3
        );
        rows.push((lever.name, e));
    }
    let get = |name: &str| rows.iter().find(|r| r.0.starts_with(name)).unwrap().1;
    let default = get("default");
    let auto = get("latent auto (held-out");
    let residual = get("latent auto, noise = training position MSE");
    // Each documented lever must improve on the paper's conditioning on held-out strokes.
    assert!(auto < default, "auto {auto} vs default {default}");
    assert!(residual < auto, "residual noise {residual} vs {auto}");
    // And the learned random walk (tasl generate's default) on each of them.
    let drift = get("drift: variance 0.95");
    let drift_auto = get("drift: latent auto, MAP");
    assert!(drift < residual, "drift {drift} vs {residual}");
    assert!(drift_auto < auto, "drift with auto {drift_auto} vs {auto}");
}
