//! Generator expressions: graph values and Jacobians against the model and central finite
//! differences; and a controller driving χ with a (11) constraint to a held-out contact point.
use nalgebra::{Matrix3, Vector3};
use std::sync::Arc;
use tasl::control::{Controller, ControllerSettings};
use tasl::expr::so3;
use tasl::expr::{
    AnyExpr, Evaluator, ExprGraph, Scalar, ScalarFunction, Type, Value, VarInfo, VarKind,
};
use tasl::lfd::generator::{Generator, SignalFunction};
use tasl::lfd::model::SIGNALS;
use tasl::lfd::preprocess::preprocess;
use tasl::lfd::synth::{synthesize, SynthConfig};
use tasl::lfd::D;
use tasl::lfd::{learn, LatentChoice, LearnOptions, LearnedModel};
use tasl::task::{Constraint, ConstraintKind, LimitSettings, Priority, Target, Task};

fn model(n: usize, m: usize, seed: u64) -> Arc<LearnedModel> {
    let demos = synthesize(&SynthConfig {
        demos: n,
        seed,
        ..SynthConfig::default()
    });
    let o = LearnOptions {
        latent: LatentChoice::Fixed(m),
        ..LearnOptions::default()
    };
    Arc::new(learn(&demos, &o).unwrap().0)
}

fn rotation_of(v: Value) -> Matrix3<f64> {
    match v {
        Value::Rotation(r) => r,
        _ => panic!("not a rotation"),
    }
}

fn vector_of(v: Value) -> Vector3<f64> {
    match v {
        Value::Vector(r) => r,
        _ => panic!("not a vector"),
    }
}

#[test]
fn generator_values_and_gradients() {
    let model = model(5, 4, 21);
    let gen = Generator::new(model.clone(), "demo");
    let mut g = ExprGraph::new();
    let (_, xi) = g.add_variable(VarInfo::new("xi", VarKind::Feature, 0.7));
    let chi: Vec<_> = (0..4)
        .map(|k| {
            g.add_variable(VarInfo::new(
                format!("chi{k}"),
                VarKind::Feature,
                0.2 * k as f64 - 0.3,
            ))
            .1
        })
        .collect();
    let out = gen.generate(&mut g, xi, &chi).unwrap();
    assert!(gen.generate(&mut g, xi, &chi[..3]).is_err());
    let roots: Vec<_> = [
        AnyExpr::from(out.position),
        out.orientation.into(),
        out.wrench.into(),
        out.xidot.into(),
    ]
    .iter()
    .map(|e| e.id())
    .collect();
    let mut ev = Evaluator::new(&g, &roots);
    for &x in &[0.05, 0.5, 0.93, 1.2, 1.75] {
        let mut pos = vec![x, -0.3, -0.1, 0.1, 0.3];
        ev.set_positions(&pos);
        ev.evaluate(&g, 0.0);
        let want = model.generate(x, &pos[1..]);
        let p = vector_of(ev.value(out.position.into()));
        assert!((p - want.position).norm() < 1e-12);
        let r = rotation_of(ev.value(out.orientation.into()));
        assert!((r - want.orientation.to_rotation_matrix().into_inner()).norm() < 1e-12);
        assert!((ev.scalar(out.xidot) - want.xidot).abs() < 1e-12);
        let jp = ev.jacobian(out.position.into());
        let jr = ev.jacobian(out.orientation.into());
        let jx = ev.jacobian(out.xidot.into());
        let h = 1e-6;
        for col in 0..5 {
            let mut a = pos.clone();
            let mut b = pos.clone();
            a[col] += h;
            b[col] -= h;
            let (ga, gb) = (model.generate(a[0], &a[1..]), model.generate(b[0], &b[1..]));
            let dp = (ga.position - gb.position) / (2.0 * h);
            for i in 0..3 {
                assert!(
                    (jp[(i, col)] - dp[i]).abs() < 1e-5 * (1.0 + dp[i].abs()),
                    "p ξ={x} col {col}"
                );
            }
            // Angular velocity in the base frame: log(R(a) R(b)ᵀ) / 2h.
            let ra = ga.orientation.to_rotation_matrix().into_inner();
            let rb = gb.orientation.to_rotation_matrix().into_inner();
            let w = so3::log(&(ra * rb.transpose())) / (2.0 * h);
            for i in 0..3 {
                assert!(
                    (jr[(i, col)] - w[i]).abs() < 1e-5 * (1.0 + w[i].abs()),
                    "R ξ={x} col {col}: {} vs {}",
                    jr[(i, col)],
                    w[i]
                );
            }
            let dx = (ga.xidot - gb.xidot) / (2.0 * h);
            assert!(
                (jx[(0, col)] - dx).abs() < 1e-5 * (1.0 + dx.abs()),
                "xidot ξ={x} col {col}"
            );
        }
        pos[0] = 2.6; // beyond the range: clamped, zero ξ-derivative
        ev.set_positions(&pos);
        ev.evaluate(&g, 0.0);
        assert_eq!(ev.jacobian(out.position.into()).column(0).norm(), 0.0);
        let p = vector_of(ev.value(out.position.into()));
        assert!((p - model.generate(2.0, &pos[1..]).position).norm() < 1e-12);
    }
}

#[test]
fn controller_drives_latents_to_held_out_contact_point() {
    // Several seeds, so that the bounds are not tuned to one draw.
    for seed in [42, 13, 25] {
        // Constraint 1 of the paper: e1 = p_f(1, χ) − p*, a (11) constraint on the feature
        // variables χ; the result must agree with the offline MAP solution's contact point.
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
        let model = Arc::new(learn(train, &o).unwrap().0);
        let pre = preprocess(&held[0], &o.preprocess).unwrap();
        let t = o.preprocess.samples;
        let target = Vector3::new(
            pre.resampled[t - 1][0],
            pre.resampled[t - 1][1],
            pre.resampled[t - 1][2],
        );
        let gen = Generator::new(model.clone(), "m");
        let mut g = ExprGraph::new();
        let chi: Vec<_> = (0..5)
            .map(|k| {
                g.add_variable(VarInfo::new(format!("chi{k}"), VarKind::Feature, 0.0))
                    .1
            })
            .collect();
        let one = g.constant(1.0);
        let out = gen.generate(&mut g, one, &chi).unwrap();
        let goal = g.const_vector(target);
        let e = g.vsub(out.position, goal);
        let w = g.constant(1.0);
        let mut task = Task::new(g, LimitSettings::default()).unwrap();
        task.add_constraint(
            Constraint::new(
                "contact",
                ConstraintKind::Error {
                    expr: e.into(),
                    gain: 15.0,
                },
                Target::Zero,
                Priority::Soft,
                w,
            )
            .unwrap(),
        )
        .unwrap();
        let mut ctl = Controller::new(task, &ControllerSettings::default()).unwrap();
        let dt = 0.01;
        for k in 0..300 {
            ctl.tick(k as f64 * dt).unwrap();
            ctl.integrate(dt);
        }
        ctl.tick(3.0).unwrap();
        let reached = vector_of(ctl.value(out.position.into()));
        assert!(
            (reached - target).norm() < 1e-3,
            "seed {seed}: controller reached {reached:?}, target {target:?}"
        );
        // The approach path it generates stays within the held-out bound (see lfd_pipeline).
        let chi_v: Vec<f64> = ctl.positions().to_vec();
        let grid = tasl::lfd::preprocess::xi_grid(t, 2);
        let s: f64 = (0..t)
            .map(|j| {
                let p = model.generate(grid[j], &chi_v).position;
                let h = &pre.resampled[j];
                (p - Vector3::new(h[0], h[1], h[2])).norm_squared()
            })
            .sum();
        let rmse = (s / t as f64).sqrt();
        assert!(rmse < 0.015, "seed {seed}: approach RMSE {rmse} m");
    }
}

/// ξ values that reach every case of the spline lookup: before the range, the first knot,
/// inside each segment, the segment boundary and the knots around it, the last knot, beyond.
fn probe_xis(model: &LearnedModel) -> Vec<f64> {
    let grid = &model.data().xi;
    let (lo, hi) = model.xi_range();
    let mut xs = vec![lo - 0.3, lo, hi, hi + 0.4, 1.0, 0.999_999, 1.000_001];
    xs.extend(grid.iter().step_by(7));
    xs.extend((0..40).map(|k| lo + (hi - lo) * (k as f64 + 0.37) / 40.0));
    xs
}

/// All signals at once equal the per-signal evaluation, number for number.
#[test]
fn all_signals_at_once_equal_each_signal() {
    for (m, seed) in [(1, 5), (2, 3), (4, 21)] {
        let model = model(5, m, seed);
        let chi: Vec<f64> = (0..m).map(|k| 0.4 * k as f64 - 0.5).collect();
        let width = 1 + m;
        for xi in probe_xis(&model) {
            let mut values = [0.0; D];
            let mut jac = vec![0.0; D * width];
            model.signals_with_gradients(xi, &chi, &mut values, &mut jac);
            for d in 0..D {
                let mut grad = vec![0.0; width];
                let v = model.signal_with_gradient(d, xi, &chi, &mut grad);
                assert_eq!(values[d].to_bits(), v.to_bits(), "{} at ξ={xi}", SIGNALS[d]);
                assert_eq!(
                    &jac[d * width..(d + 1) * width],
                    &grad[..],
                    "∇{} at ξ={xi}",
                    SIGNALS[d]
                );
            }
        }
    }
}

/// The generator as one node gives the values and Jacobians (variables and ∂/∂t) of the
/// per-signal functions it replaces, to 1e-12, and adds one evaluation node per model call.
#[test]
fn generator_node_matches_per_signal_functions() {
    let m = 3;
    let model = model(5, m, 8);
    let gen = Generator::new(model.clone(), "demo");
    let mut g = ExprGraph::new();
    let (_, s) = g.add_variable(VarInfo::new("s", VarKind::Feature, 0.0));
    let chi: Vec<Scalar> = (0..m)
        .map(|k| {
            g.add_variable(VarInfo::new(format!("chi{k}"), VarKind::Feature, 0.0))
                .1
        })
        .collect();
    // ξ = s + 0.25 t, so the time column is exercised too.
    let (t, quarter) = (g.time(), g.constant(0.25));
    let qt = g.mul(quarter, t);
    let xi = g.add(s, qt);
    let before = g.len();
    let out = gen.generate(&mut g, xi, &chi).unwrap();
    // One evaluation, D projections, and the assembly of p, R, f, m, u.
    assert_eq!(g.len() - before, 1 + D + 5);
    let again = gen.generate(&mut g, xi, &chi).unwrap();
    assert_eq!(again.signals, out.signals);
    // The previous implementation: one scalar function per signal.
    let mut args = vec![xi];
    args.extend_from_slice(&chi);
    let old: Vec<Scalar> = (0..D)
        .map(|d| {
            let f = SignalFunction::new(model.clone(), d, format!("demo.{}", SIGNALS[d])).unwrap();
            assert_eq!(f.arity(), 1 + m);
            g.call(Arc::new(f), &args).unwrap()
        })
        .collect();
    let roots: Vec<_> = out.signals.iter().chain(&old).map(|e| e.id()).collect();
    let mut ev = Evaluator::new(&g, &roots);
    for (k, x) in probe_xis(&model).into_iter().enumerate() {
        let mut pos = vec![x];
        pos.extend((0..m).map(|j| 0.3 * j as f64 - 0.2 + 0.01 * k as f64));
        ev.set_positions(&pos);
        ev.evaluate(&g, 0.1 * (k % 3) as f64);
        for d in 0..D {
            let (new, old) = (out.signals[d], old[d]);
            assert!(
                (ev.scalar(new) - ev.scalar(old)).abs() <= 1e-12,
                "{} ξ={x}",
                SIGNALS[d]
            );
            assert_eq!(ev.dependencies(new.id()), ev.dependencies(old.id()));
            for col in 0..=ev.num_variables() {
                let (a, b) = (
                    ev.tangent(new.id(), Type::Scalar, col)[0],
                    ev.tangent(old.id(), Type::Scalar, col)[0],
                );
                assert!(
                    (a - b).abs() <= 1e-12,
                    "∂{}/∂col{col} at ξ={x}: {a} vs {b}",
                    SIGNALS[d]
                );
            }
        }
    }
    assert!(SignalFunction::new(model, D, "none").is_none());
}
