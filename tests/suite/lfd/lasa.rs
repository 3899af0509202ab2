//! Leave-one-out generalization on the LASA handwriting dataset (opt-in: the dataset is not in
//! the repository). Convert it with `scripts/lasa_to_csv.py`, then
//! `TASL_LASA_CSV=/tmp/lasa_csv cargo test --test suite lasa -- --ignored --nocapture`.
//!
//! Protocol, as an outside user of `tasl learn --segments 1` / `tasl generate` would run it:
//! for every shape and every demonstration, learn from the other six, condition on the held-out
//! demonstration's start (ξ = 0, the origin of the relative pose: the model's mean path) or end
//! (ξ = 1, its end relative to its start), generate 201 equally spaced ξ (the `tasl generate`
//! default), and compare with the held-out demonstration at the same ξ of its own degree of
//! advancement (arc length). The error is the mean Euclidean distance, in mm. A second,
//! alignment-free figure is the mean distance from each held-out sample to the generated
//! polyline.
use nalgebra::Vector3;
use std::path::PathBuf;
use tasl::lfd::model::PositionTarget;
use tasl::lfd::preprocess::preprocess;
use tasl::lfd::{
    learn, load_demonstrations, Demonstration, LatentChoice, LearnOptions, LearnedModel,
    PreprocessOptions,
};

/// Conditioning noise of one lever.
#[derive(Clone, Copy, Debug)]
enum Noise {
    /// `tasl generate`'s default (the model's σ² in position units).
    Default,
    /// This multiple of the model's σ² in position units.
    Sigma2(f64),
    /// This multiple of the training reconstruction's position MSE (`--noise residual`).
    Residual(f64),
}

struct Lever {
    name: String,
    latent: LatentChoice,
    smooth: f64,
    noise: Noise,
    /// Group weights (position, orientation, force, moment, ξ̇), `tasl learn --weights`.
    weights: [f64; 5],
    /// Condition with the model's learned random walk (`tasl generate --drift learned`).
    drift: bool,
}

/// Mean errors (mm) of one fold set: [ξ-aligned start, ξ-aligned end, polyline start,
/// polyline end].
type Errors = [f64; 4];

fn shapes() -> Vec<(String, Vec<Demonstration>)> {
    let dir = std::env::var("TASL_LASA_CSV")
        .expect("set TASL_LASA_CSV to the output folder of scripts/lasa_to_csv.py");
    let mut names: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .collect();
    names.sort();
    names
        .into_iter()
        .map(|p| {
            let demos = load_demonstrations(std::slice::from_ref(&p)).unwrap();
            (p.file_name().unwrap().to_string_lossy().into_owned(), demos)
        })
        .collect()
}

/// The held-out position (relative) at ξ, interpolated linearly between its samples.
fn at_xi(xi: &[f64], p: &[Vector3<f64>], x: f64) -> Vector3<f64> {
    let j = xi.partition_point(|&v| v < x);
    if j == 0 {
        return p[0];
    }
    if j >= xi.len() {
        return *p.last().unwrap();
    }
    let (a, b) = (xi[j - 1], xi[j]);
    let s = if b > a { (x - a) / (b - a) } else { 1.0 };
    p[j - 1] + (p[j] - p[j - 1]) * s
}

/// Distance from `q` to the polyline `path`.
fn to_polyline(path: &[Vector3<f64>], q: &Vector3<f64>) -> f64 {
    path.windows(2)
        .map(|w| {
            let d = w[1] - w[0];
            let l2 = d.norm_squared();
            let s = if l2 > 0.0 {
                ((q - w[0]).dot(&d) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (w[0] + d * s - q).norm()
        })
        .fold(f64::INFINITY, f64::min)
}

fn noise_of(model: &LearnedModel, n: Noise) -> f64 {
    match n {
        Noise::Default => model.position_noise(),
        Noise::Sigma2(f) => f * model.position_noise(),
        Noise::Residual(f) => f * model.position_residual(),
    }
}

/// Per-shape errors of one lever.
fn evaluate(lever: &Lever, data: &[(String, Vec<Demonstration>)]) -> Vec<Errors> {
    let options = LearnOptions {
        latent: lever.latent,
        preprocess: PreprocessOptions {
            segments: 1,
            smooth_window: lever.smooth,
            ..PreprocessOptions::default()
        },
        group_weights: lever.weights,
        ..LearnOptions::default()
    };
    let samples = 201;
    data.iter()
        .map(|(_, demos)| {
            let mut e = [0.0; 4];
            for held in 0..demos.len() {
                let train: Vec<Demonstration> = demos
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| *i != held)
                    .map(|(_, d)| d.clone())
                    .collect();
                let (model, _) = learn(&train, &options).unwrap();
                let truth = preprocess(&demos[held], &options.preprocess).unwrap();
                let tp: Vec<Vector3<f64>> = truth
                    .signals
                    .iter()
                    .map(|s| Vector3::new(s[0], s[1], s[2]))
                    .collect();
                let end = *tp.last().unwrap();
                let noise = noise_of(&model, lever.noise);
                for (c, target) in [(0, (0.0, Vector3::zeros())), (1, (1.0, end))] {
                    let t = [PositionTarget {
                        xi: target.0,
                        position: target.1,
                    }];
                    let drift = if lever.drift {
                        model.position_drift()
                    } else {
                        [0.0; 3]
                    };
                    let cond = model.condition_with_drift(&t, noise, &drift, None);
                    let path: Vec<Vector3<f64>> = (0..samples)
                        .map(|k| {
                            let xi = k as f64 / (samples - 1) as f64;
                            model.generate_conditioned(xi, &cond).position
                        })
                        .collect();
                    let aligned: f64 = path
                        .iter()
                        .enumerate()
                        .map(|(k, p)| {
                            let xi = k as f64 / (samples - 1) as f64;
                            (p - at_xi(&truth.xi, &tp, xi)).norm()
                        })
                        .sum::<f64>()
                        / samples as f64;
                    let poly: f64 =
                        tp.iter().map(|q| to_polyline(&path, q)).sum::<f64>() / tp.len() as f64;
                    e[c] += aligned * 1e3 / demos.len() as f64;
                    e[2 + c] += poly * 1e3 / demos.len() as f64;
                }
            }
            e
        })
        .collect()
}

fn mean_over(errors: &[Errors], pick: impl Fn(usize) -> bool) -> Errors {
    let mut m = [0.0; 4];
    let mut n = 0.0;
    for (_, e) in errors.iter().enumerate().filter(|(i, _)| pick(*i)) {
        for k in 0..4 {
            m[k] += e[k];
        }
        n += 1.0;
    }
    m.map(|v| v / n)
}

/// The levers: the default only, or with `TASL_LASA_LEVERS` set the table of
/// docs/learning-quality.md, or with `TASL_LASA_SPEC` the given ones.
fn levers() -> Vec<Lever> {
    let mut v = Vec::new();
    let l = |name: &str, latent, smooth, noise| Lever {
        name: name.to_string(),
        latent,
        smooth,
        noise,
        weights: [1.0; 5],
        drift: false,
    };
    let mut default = l("default", LatentChoice::Variance(0.95), 0.2, Noise::Default);
    default.drift = true;
    v.push(default);
    v.push(l(
        "paper (--drift none)",
        LatentChoice::Variance(0.95),
        0.2,
        Noise::Default,
    ));
    if let Ok(spec) = std::env::var("TASL_LASA_SPEC") {
        // `name:latent:noise:smooth:xidot_weight[:drift];...`, latent `auto`, `vF` or M; noise `d`,
        // `sF` (F σ²) or `rF` (F residual).
        for item in spec.split(';').filter(|s| !s.is_empty()) {
            let f: Vec<&str> = item.split(':').collect();
            let latent = match f[1] {
                "auto" => LatentChoice::HeldOut,
                t if t.starts_with('v') => LatentChoice::Variance(t[1..].parse().unwrap()),
                t => LatentChoice::Fixed(t.parse().unwrap()),
            };
            let noise = match f[2] {
                "d" => Noise::Default,
                t if t.starts_with('s') => Noise::Sigma2(t[1..].parse().unwrap()),
                t => Noise::Residual(t[1..].parse().unwrap()),
            };
            let mut lever = l(f[0], latent, f[3].parse().unwrap(), noise);
            lever.weights[4] = f[4].parse().unwrap();
            lever.drift = f.get(5) == Some(&"drift");
            v.push(lever);
        }
        return v;
    }
    if std::env::var("TASL_LASA_LEVERS").is_err() {
        return v;
    }
    v.push(l("auto", LatentChoice::HeldOut, 0.2, Noise::Default));
    v.push(l(
        "auto residual",
        LatentChoice::HeldOut,
        0.2,
        Noise::Residual(1.0),
    ));
    v.push(l(
        "0.95 residual",
        LatentChoice::Variance(0.95),
        0.2,
        Noise::Residual(1.0),
    ));
    for m in 1..=5 {
        v.push(l(
            &format!("M={m}"),
            LatentChoice::Fixed(m),
            0.2,
            Noise::Default,
        ));
        v.push(l(
            &format!("M={m} residual"),
            LatentChoice::Fixed(m),
            0.2,
            Noise::Residual(1.0),
        ));
    }
    for f in [0.0, 4.0, 16.0, 64.0] {
        v.push(l(
            &format!("auto {f} sigma2"),
            LatentChoice::HeldOut,
            0.2,
            Noise::Sigma2(f),
        ));
    }
    for s in [0.0, 0.1, 0.4] {
        v.push(l(
            &format!("auto smooth {s}"),
            LatentChoice::HeldOut,
            s,
            Noise::Default,
        ));
    }
    for w in [0.01, 0.5, 2.0, 4.0] {
        let mut lever = l(
            &format!("xidot weight {w}"),
            LatentChoice::Variance(0.95),
            0.2,
            Noise::Default,
        );
        lever.weights[4] = w;
        v.push(lever);
    }
    v
}

#[test]
#[ignore = "needs the LASA dataset: set TASL_LASA_CSV (scripts/lasa_to_csv.py)"]
fn lasa_leave_one_out() {
    let data = shapes();
    assert!(!data.is_empty(), "no shape folders in TASL_LASA_CSV");
    println!(
        "{:<24} {:>7} {:>7} {:>7} {:>7} | {:>7} {:>7} {:>7} {:>7}",
        "lever (mm)", "start", "end", "end/ev", "end/odd", "pstart", "pend", "pend/ev", "pend/od"
    );
    println!("(aligned on ξ | to the polyline; ev/odd: the even/odd half of the shapes)");
    let mut default_end = [f64::NAN; 2];
    for (k, lever) in levers().into_iter().enumerate() {
        let per = evaluate(&lever, &data);
        let all = mean_over(&per, |_| true);
        let even = mean_over(&per, |i| i % 2 == 0);
        let odd = mean_over(&per, |i| i % 2 == 1);
        println!(
            "{:<24} {:7.3} {:7.3} {:7.3} {:7.3} | {:7.3} {:7.3} {:7.3} {:7.3}",
            lever.name, all[0], all[1], even[1], odd[1], all[2], all[3], even[3], odd[3]
        );
        if k == 0 {
            // The default lever: conditioning on the end must beat the mean path (the start
            // conditioning carries no information in the relative frame), on both measures.
            assert!(all[1] < all[0] && all[3] < all[2], "{all:?}");
            default_end = [all[1], all[3]];
        }
        if k == 1 {
            // The learned random walk must beat the paper's conditioning on both measures.
            assert!(
                default_end[0] < all[1] && default_end[1] < all[3],
                "default {default_end:?} against the paper's {all:?}"
            );
        }
        if std::env::var("TASL_LASA_SHAPES").is_ok() {
            for ((name, _), e) in data.iter().zip(&per) {
                println!(
                    "    {name:<20} {:8.3} {:8.3} {:8.3} {:8.3}",
                    e[0], e[1], e[2], e[3]
                );
            }
        }
    }
}

/// The two error measures' helpers against closed forms (this part runs without the dataset).
#[test]
fn lasa_measures_closed_forms() {
    let xi = [0.0, 0.5, 0.5, 1.0];
    let p = [
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(1.0, 2.0, 0.0),
    ];
    assert!((at_xi(&xi, &p, 0.25) - Vector3::new(0.5, 0.0, 0.0)).norm() < 1e-15);
    assert!((at_xi(&xi, &p, 0.75) - Vector3::new(1.0, 1.0, 0.0)).norm() < 1e-15);
    assert_eq!(at_xi(&xi, &p, -1.0), p[0]);
    assert_eq!(at_xi(&xi, &p, 2.0), p[3]);
    // Distance to an L-shaped polyline: perpendicular foot, and a corner.
    let path = [p[0], p[1], p[3]];
    assert!((to_polyline(&path, &Vector3::new(0.5, 0.3, 0.0)) - 0.3).abs() < 1e-15);
    assert!((to_polyline(&path, &Vector3::new(2.0, 1.0, 0.0)) - 1.0).abs() < 1e-15);
    assert!((to_polyline(&path, &Vector3::new(-3.0, -4.0, 0.0)) - 5.0).abs() < 1e-15);
}
