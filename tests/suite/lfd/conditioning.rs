//! Conditioning: bounded at M = N − 1 where the model carries no variance, and on several
//! points at once (start and end).
use nalgebra::{DMatrix, DVector, Vector3};
use tasl::lfd::model::{LearnedModel, PositionTarget};
use tasl::lfd::preprocess::{preprocess, xi_grid};
use tasl::lfd::synth::{synthesize, SynthConfig};
use tasl::lfd::{learn, LatentChoice, LearnOptions};

fn model(demos: &[tasl::lfd::Demonstration], m: usize) -> (LearnedModel, LearnOptions) {
    let o = LearnOptions {
        latent: LatentChoice::Fixed(m),
        ..LearnOptions::default()
    };
    (learn(demos, &o).unwrap().0, o)
}

/// Per grid point and axis, `[min, max]` of the training demonstrations' resampled positions.
fn envelope(demos: &[tasl::lfd::Demonstration], o: &LearnOptions) -> Vec<[[f64; 2]; 3]> {
    let pre: Vec<_> = demos
        .iter()
        .map(|d| preprocess(d, &o.preprocess).unwrap())
        .collect();
    (0..pre[0].resampled.len())
        .map(|j| {
            let mut e = [[f64::INFINITY, f64::NEG_INFINITY]; 3];
            for p in &pre {
                for (a, ea) in e.iter_mut().enumerate() {
                    ea[0] = ea[0].min(p.resampled[j][a]);
                    ea[1] = ea[1].max(p.resampled[j][a]);
                }
            }
            e
        })
        .collect()
}

/// The paper's own choice M = N − 1 = 4, conditioned at ξ = 0 where every demonstration sits at
/// its own origin: the position rows of W are rounding noise and σ² ≈ 1e-30. The request
/// cannot be met, so χ must stay put (it was ~1e13 when the cut-off was relative to W_p(0)),
/// the generated path must stay in the demonstrated range, and the result must say so.
#[test]
fn m_equals_n_minus_1_at_xi_0_stays_bounded() {
    let demos = synthesize(&SynthConfig::default());
    let (model, o) = model(&demos, 4);
    assert!(
        model.data().sigma2 < 1e-20,
        "sigma2 {}",
        model.data().sigma2
    );
    let target = [PositionTarget {
        xi: 0.0,
        position: Vector3::new(0.01, 0.0, 0.0),
    }];
    for noise in [0.0, model.position_noise()] {
        let c = model.condition(&target, noise, None);
        assert!(c.latent_norm <= c.latent_bound, "{c:?}");
        assert!(c.latent_norm < 1.0, "{c:?}");
        // The miss is the whole request: 1 cm.
        assert!((c.misses[0] - 0.01).abs() < 1e-6, "{c:?}");
        let w = c.warnings(&target);
        assert!(
            w.iter().any(|w| w.contains("cannot be met")),
            "no warning: {w:?}"
        );
        let env = envelope(&demos, &o);
        let grid = xi_grid(o.preprocess.samples, 2);
        for (j, &xi) in grid.iter().enumerate() {
            let p = model.generate(xi, &c.chi).position;
            for a in 0..3 {
                let [lo, hi] = env[j][a];
                let margin = 0.5 * (hi - lo) + 1e-3;
                assert!(
                    p[a] >= lo - margin && p[a] <= hi + margin,
                    "xi {xi} axis {a}: {} outside [{lo}, {hi}]",
                    p[a]
                );
            }
        }
    }
    // Just off ξ = 0 a request far outside the demonstrations is shrunk onto the bound.
    let far = [PositionTarget {
        xi: 1e-4,
        position: Vector3::new(0.05, 0.05, 0.05),
    }];
    let c = model.condition(&far, 0.0, None);
    assert!(c.bounded && (c.latent_norm - c.latent_bound).abs() < 1e-6 * c.latent_bound);
    assert!(!c.warnings(&far).is_empty());
}

/// Conditioning on start and end of a held-out demonstration: with zero noise both are met
/// exactly (3 equations at the end, the start is the origin of every demonstration), with the
/// default noise the result equals the normal equations solved directly, and the rest of the
/// path stays inside the spread of the training demonstrations.
#[test]
fn start_and_end_are_met_and_the_path_stays_in_the_spread() {
    for seed in [1, 5, 11] {
        let all = synthesize(&SynthConfig {
            demos: 7,
            seed,
            ..SynthConfig::default()
        });
        let (train, held) = all.split_at(6);
        let (model, o) = model(train, 4);
        let pre = preprocess(&held[0], &o.preprocess).unwrap();
        let end = pre.resampled.last().unwrap();
        let targets = [
            PositionTarget {
                xi: 0.0,
                position: Vector3::zeros(),
            },
            PositionTarget {
                xi: 2.0,
                position: Vector3::new(end[0], end[1], end[2]),
            },
        ];
        let c = model.condition(&targets, 0.0, None);
        assert!(!c.bounded);
        for (t, miss) in targets.iter().zip(&c.misses) {
            assert!(*miss < 1e-9, "seed {seed}: xi {} missed by {miss}", t.xi);
        }
        assert!(
            c.warnings(&targets).is_empty(),
            "{:?}",
            c.warnings(&targets)
        );
        let env = envelope(train, &o);
        let grid = xi_grid(o.preprocess.samples, 2);
        for (j, &xi) in grid.iter().enumerate() {
            let p = model.generate(xi, &c.chi).position;
            for a in 0..3 {
                let [lo, hi] = env[j][a];
                let margin = 0.25 * (hi - lo) + 2e-3;
                assert!(
                    p[a] >= lo - margin && p[a] <= hi + margin,
                    "seed {seed} xi {xi} axis {a}: {} outside [{lo}, {hi}]",
                    p[a]
                );
            }
        }
        // With noise: the MAP estimate from the normal equations, solved independently.
        let noise = 1e-6;
        let mut wp = DMatrix::<f64>::zeros(6, 4);
        let mut r = DVector::<f64>::zeros(6);
        for (i, t) in targets.iter().enumerate() {
            let (w, b) = model.basis_at(t.xi);
            for a in 0..3 {
                r[3 * i + a] = t.position[a] - b[a];
                for m in 0..4 {
                    wp[(3 * i + a, m)] = w[(a, m)];
                }
            }
        }
        let lhs = wp.transpose() * &wp + DMatrix::<f64>::identity(4, 4) * noise;
        let direct = lhs.lu().solve(&(wp.transpose() * r)).unwrap();
        let c = model.condition(&targets, noise, None);
        for m in 0..4 {
            assert!(
                (c.chi[m] - direct[m]).abs() < 1e-8 * (1.0 + direct[m].abs()),
                "{} vs {}",
                c.chi[m],
                direct[m]
            );
        }
    }
}

/// Inside a task graph the model node reports evaluations that generate values far outside the
/// demonstrated range (the run's summary collects [`Node::warnings`]), and nothing for latent
/// vectors the demonstrations support.
#[test]
fn generator_far_outside_the_demonstrations_warns() {
    use tasl::expr::{AnyExpr, Evaluator, ExprGraph, VarInfo, VarKind};
    use tasl::lfd::generator::Generator;
    let demos = synthesize(&SynthConfig::default());
    let (model, _) = model(&demos, 4);
    let model = std::sync::Arc::new(model);
    let gen = Generator::new(model.clone(), "demo");
    let mut g = ExprGraph::new();
    let (_, xi) = g.add_variable(VarInfo::new("xi", VarKind::Feature, 0.5));
    let chi: Vec<_> = (0..4)
        .map(|k| {
            g.add_variable(VarInfo::new(format!("chi{k}"), VarKind::Feature, 0.0))
                .1
        })
        .collect();
    let out = gen.generate(&mut g, xi, &chi).unwrap();
    let roots = [AnyExpr::from(out.position).id()];
    let mut ev = Evaluator::new(&g, &roots);
    let warnings = |g: &ExprGraph| -> Vec<String> {
        g.user_node_objects()
            .iter()
            .flat_map(|n| n.warnings())
            .collect()
    };
    let training = model.data().training_latent.clone();
    for x in [0.0, 0.3, 1.0, 1.7, 2.0] {
        for chi in &training {
            let mut pos = vec![x];
            pos.extend(chi);
            ev.set_positions(&pos);
            ev.evaluate(&g, 0.0);
        }
    }
    assert!(warnings(&g).is_empty(), "{:?}", warnings(&g));
    // Ten prior standard deviations along the first component: metres away.
    ev.set_positions(&[1.0, 10.0 * training.len() as f64, 0.0, 0.0, 0.0]);
    ev.evaluate(&g, 0.0);
    let w = warnings(&g);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].contains("1 of 26 evaluations") && w[0].contains("far outside"),
        "{w:?}"
    );
}
