//! Conditioning with the learned random walk (`tasl generate --drift learned`, the default):
//! the estimate of its rate, the posterior it computes, and the paper's conditioning as its
//! zero-rate case.
use nalgebra::{DMatrix, DVector, UnitQuaternion, Vector3};
use tasl::lfd::model::{LearnedModel, PositionTarget};
use tasl::lfd::preprocess::preprocess;
use tasl::lfd::synth::{synthesize, SynthConfig};
use tasl::lfd::{learn, Demonstration, LatentChoice, LearnOptions, PreprocessOptions};
use tasl::support::random::SplitMix64 as Rng;

fn learned(demos: &[Demonstration], latent: LatentChoice) -> (LearnedModel, LearnOptions) {
    let o = LearnOptions {
        latent,
        ..LearnOptions::default()
    };
    (learn(demos, &o).unwrap().0, o)
}

/// The held-out demonstration's start (the origin) and end as targets.
fn start_and_end(
    model: &LearnedModel,
    held: &Demonstration,
    o: &LearnOptions,
) -> Vec<PositionTarget> {
    let pre = preprocess(held, &o.preprocess).unwrap();
    let end = pre.resampled.last().unwrap();
    vec![
        PositionTarget {
            xi: 0.0,
            position: Vector3::zeros(),
        },
        PositionTarget {
            xi: model.xi_range().1,
            position: Vector3::new(end[0], end[1], end[2]),
        },
    ]
}

/// The result is the posterior mean of the joint Gaussian over positions, computed here the
/// direct way: the covariance of p at any two ξ is `W_p(ξ) W_p(ξ')ᵀ + diag(β) min(ξ, ξ')`,
/// plus the noise at the targets, and the mean at the grid is
/// `b + C_gt (C_tt + noise I)⁻¹ (p_t − b_t)`. The library solves for χ in whitened latent
/// coordinates instead; both must agree.
#[test]
fn drift_conditioning_is_the_gaussian_posterior_mean() {
    for seed in [2, 7] {
        let all = synthesize(&SynthConfig {
            demos: 7,
            seed,
            ..SynthConfig::default()
        });
        let (train, held) = all.split_at(6);
        let (model, o) = learned(train, LatentChoice::Variance(0.95));
        let beta = model.position_drift();
        assert!(beta.iter().any(|b| *b > 0.0), "{beta:?}");
        let targets = start_and_end(&model, &held[0], &o);
        let noise = 1e-6;
        let c = model.condition_with_drift(&targets, noise, &beta, None);
        assert!(!c.bounded && c.drift.is_some());

        let m = model.latent_dim();
        let rows = |xi: f64| {
            let (w, b) = model.basis_at(xi);
            (w.rows(0, 3).into_owned(), b.rows(0, 3).into_owned())
        };
        let cov = |x: f64, y: f64| {
            let (wx, _) = rows(x);
            let (wy, _) = rows(y);
            let mut k = &wx * wy.transpose();
            for a in 0..3 {
                k[(a, a)] += beta[a] * x.min(y);
            }
            k
        };
        let kt = targets.len();
        let mut ctt = DMatrix::<f64>::zeros(3 * kt, 3 * kt);
        let mut r = DVector::<f64>::zeros(3 * kt);
        for (i, ti) in targets.iter().enumerate() {
            let (_, b) = rows(ti.xi);
            for a in 0..3 {
                r[3 * i + a] = ti.position[a] - b[a];
            }
            for (j, tj) in targets.iter().enumerate() {
                ctt.view_mut((3 * i, 3 * j), (3, 3))
                    .copy_from(&cov(ti.xi, tj.xi));
            }
        }
        ctt += DMatrix::<f64>::identity(3 * kt, 3 * kt) * noise;
        let alpha = ctt.lu().solve(&r).unwrap();
        let (lo, hi) = model.xi_range();
        let mut worst = 0.0f64;
        for k in 0..=40 {
            let xi = lo + (hi - lo) * k as f64 / 40.0;
            let (_, b) = rows(xi);
            let mut p = b;
            for (j, tj) in targets.iter().enumerate() {
                p += cov(xi, tj.xi) * alpha.rows(3 * j, 3);
            }
            let got = model.generate_conditioned(xi, &c).position;
            worst = worst.max((got - p).norm());
        }
        // Metres; the paths are centimetres long.
        assert!(
            worst < 1e-9,
            "seed {seed}: {worst:e} m from the direct posterior (M = {m})"
        );
    }
}

/// With a zero rate the drift conditioning is the paper's, bit for bit.
#[test]
fn zero_drift_is_the_papers_conditioning() {
    let all = synthesize(&SynthConfig {
        demos: 7,
        seed: 3,
        ..SynthConfig::default()
    });
    let (train, held) = all.split_at(6);
    let (model, o) = learned(train, LatentChoice::Variance(0.95));
    let targets = start_and_end(&model, &held[0], &o);
    for noise in [0.0, model.position_noise()] {
        let paper = model.condition(&targets, noise, None);
        let zero = model.condition_with_drift(&targets, noise, &[0.0; 3], None);
        assert_eq!(paper, zero);
        assert!(zero.drift.is_none());
        for xi in [0.0, 0.3, 1.0, 1.7, 2.0] {
            assert_eq!(
                model.generate_conditioned(xi, &zero),
                model.generate(xi, &paper.chi)
            );
        }
    }
}

/// Demonstrations built from one known component in x (the stroke's length) plus a random
/// walk of known rate in y and z: the leave-one-out estimate recovers the rate, and finds
/// none in x. (The component is kept out of y and z because a smooth component absorbs much of
/// a random walk, whose first Karhunen–Loève function carries 81 % of its variance; what the
/// estimate measures is the part that the components leave. A second component in x, e.g. a
/// speed profile, would vanish in the arc-length parameterization.)
#[test]
fn learned_drift_rate_recovers_a_known_random_walk() {
    let beta = 4e-6; // m² per unit ξ: a 2 mm standard deviation at the end.
    let mut rng = Rng::new(11);
    let n = 40;
    let samples = 801;
    let demos: Vec<Demonstration> = (0..n)
        .map(|k| {
            let c1 = rng.normal();
            let mut d = Demonstration::empty(format!("walk-{k}"));
            let mut walk = Vector3::zeros();
            let step = (beta / (samples - 1) as f64).sqrt();
            for i in 0..samples {
                let s = i as f64 / (samples - 1) as f64;
                if i > 0 {
                    walk.y += step * rng.normal();
                    walk.z += step * rng.normal();
                }
                // A 10 cm stroke along x whose length is the component.
                let shape = Vector3::new(0.1 * s * (1.0 + 0.1 * c1), 0.0, 0.0);
                d.t.push(s * 2.0);
                d.position.push(shape + walk);
                d.orientation.push(UnitQuaternion::identity());
                d.force.push(Vector3::zeros());
                d.moment.push(Vector3::zeros());
            }
            d
        })
        .collect();
    let o = LearnOptions {
        latent: LatentChoice::Fixed(1),
        preprocess: PreprocessOptions {
            segments: 1,
            ..PreprocessOptions::default()
        },
        // ξ̇ carries only the walk's effect on the arc length; keep it out of the components.
        group_weights: [1.0, 1.0, 1.0, 1.0, 0.01],
        ..LearnOptions::default()
    };
    let (model, _) = learn(&demos, &o).unwrap();
    let b = model.position_drift();
    for (a, est) in b.iter().enumerate().skip(1) {
        assert!(
            (est / beta - 1.0).abs() < 0.25,
            "axis {a}: estimated {est:e}, true {beta:e}"
        );
    }
    assert!(b[0] < 0.1 * beta, "x has no walk: {:e}", b[0]);
}

/// The M = N − 1 case at ξ = 0 of tests/suite/lfd/conditioning.rs with the learned drift: the
/// walk is zero at ξ = 0, so nothing can be gained there, and nothing may blow up.
#[test]
fn drift_at_xi_0_stays_bounded() {
    let demos = synthesize(&SynthConfig::default());
    let (model, _) = learned(&demos, LatentChoice::Fixed(4));
    let beta = model.position_drift();
    let target = [PositionTarget {
        xi: 0.0,
        position: Vector3::new(0.01, 0.0, 0.0),
    }];
    for noise in [0.0, model.position_noise()] {
        let c = model.condition_with_drift(&target, noise, &beta, None);
        assert!(c.latent_norm < 1.0, "{c:?}");
        assert!((c.misses[0] - 0.01).abs() < 1e-6, "{c:?}");
        assert!(c
            .warnings(&target)
            .iter()
            .any(|w| w.contains("cannot be met")));
        for k in 0..=20 {
            let xi = 2.0 * k as f64 / 20.0;
            let p = model.generate_conditioned(xi, &c).position;
            let mean = model.generate(xi, &vec![0.0; model.latent_dim()]).position;
            assert!((p - mean).norm() < 0.05, "xi {xi}: {p:?} vs mean {mean:?}");
        }
    }
}

/// On the synthetic demonstrations the drift conditioning meets start and end exactly without
/// noise, and with `tasl generate`'s default noise it generalizes better than the paper's
/// conditioning on held-out demonstrations.
#[test]
fn drift_meets_the_targets_and_beats_the_papers_conditioning_on_held_out_data() {
    let (mut paper, mut drift) = (0.0, 0.0);
    for seed in [1, 5, 11] {
        let all = synthesize(&SynthConfig {
            demos: 7,
            seed,
            ..SynthConfig::default()
        });
        for h in 0..all.len() {
            let train: Vec<Demonstration> = all
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != h)
                .map(|(_, d)| d.clone())
                .collect();
            let (model, o) = learned(&train, LatentChoice::Variance(0.95));
            let targets = start_and_end(&model, &all[h], &o);
            let truth = preprocess(&all[h], &o.preprocess).unwrap();
            let noise = model.position_noise();
            let cp = model.condition(&targets, noise, None);
            let cd = model.condition_with_drift(&targets, noise, &model.position_drift(), None);
            let exact = model.condition_with_drift(&targets, 0.0, &model.position_drift(), None);
            for (t, miss) in targets.iter().zip(&exact.misses) {
                assert!(*miss < 1e-9, "seed {seed}: xi {} missed by {miss}", t.xi);
            }
            for (j, &xi) in model.data().xi.iter().enumerate() {
                let r = &truth.resampled[j];
                let r = Vector3::new(r[0], r[1], r[2]);
                paper += (model.generate(xi, &cp.chi).position - r).norm();
                drift += (model.generate_conditioned(xi, &cd).position - r).norm();
            }
        }
    }
    assert!(drift < paper, "drift {drift} against the paper's {paper}");
}

/// A model file whose rate is negative or not finite is refused, naming the key.
#[test]
fn a_bad_drift_in_a_model_file_is_refused() {
    let demos = synthesize(&SynthConfig::default());
    let (model, _) = learned(&demos, LatentChoice::Fixed(2));
    let mut json: serde_json::Value = serde_json::from_str(&model.to_json()).unwrap();
    assert!(json["position_drift"].is_array());
    json["position_drift"] = serde_json::json!([1e-6, -1e-6, 0.0]);
    let err = LearnedModel::from_json_str("m.json", &json.to_string()).unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("m.json") && text.contains("position_drift"),
        "{text}"
    );
    // A wrong length is a JSON shape error, with the file and place.
    json["position_drift"] = serde_json::json!([1e-6, 0.0]);
    let err = LearnedModel::from_json_str("m.json", &json.to_string()).unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("m.json") && text.contains("length 3"),
        "{text}"
    );
    // Files written before the rate existed load, and condition as the paper does.
    json.as_object_mut().unwrap().remove("position_drift");
    let old = LearnedModel::from_json_str("m.json", &json.to_string()).unwrap();
    assert_eq!(old.position_drift(), [0.0; 3]);
}
