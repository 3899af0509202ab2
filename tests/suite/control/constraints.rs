//! One test per constraint behaviour of the controller, each against a closed-form prediction.

use nalgebra::Vector3;
use tasl::control::{Controller, ControllerSettings, TickError};
use tasl::expr::{AnyExpr, ExprGraph, Scalar, Value, VarId, VarInfo, VarKind, Vector};
use tasl::task::{
    Constraint, ConstraintKind, LimitSettings, Monitor, MonitorAction, Priority, Target, Task,
    TaskError, VelocityBound,
};

fn feature(g: &mut ExprGraph, name: &str, x0: f64) -> (VarId, Scalar) {
    g.add_variable(VarInfo::new(name, VarKind::Feature, x0))
}

fn joint(g: &mut ExprGraph, name: &str, q0: f64) -> (VarId, Scalar) {
    g.add_variable(VarInfo::new(name, VarKind::Joint, q0))
}

fn error(name: &str, e: AnyExpr, gain: f64, weight: Scalar, priority: Priority) -> Constraint {
    Constraint::new(
        name,
        ConstraintKind::Error { expr: e, gain },
        Target::Zero,
        priority,
        weight,
    )
    .unwrap()
}

/// Planar 2R arm (link lengths 1.0 and 0.8) tip position, as an expression.
fn planar_tip(g: &mut ExprGraph, q1: Scalar, q2: Scalar) -> Vector {
    let l1 = g.constant(1.0);
    let l2 = g.constant(0.8);
    let q12 = g.add(q1, q2);
    let (c1, s1, c12, s12) = (g.cos(q1), g.sin(q1), g.cos(q12), g.sin(q12));
    let (a, b) = (g.mul(l1, c1), g.mul(l2, c12));
    let x = g.add(a, b);
    let (a, b) = (g.mul(l1, s1), g.mul(l2, s12));
    let y = g.add(a, b);
    let z = g.constant(0.0);
    g.vector(x, y, z)
}

/// The default limits without the acceleration and braking rows.
fn no_acceleration_limits() -> LimitSettings {
    LimitSettings {
        acceleration: false,
        ..LimitSettings::default()
    }
}

fn run(ctl: &mut Controller, dt: f64, steps: usize, mut each: impl FnMut(&Controller, f64)) {
    for k in 0..steps {
        let t = k as f64 * dt;
        ctl.tick(t).expect("tick");
        each(ctl, t);
        ctl.integrate(dt);
    }
}

#[test]
fn error_constraint_decays_exponentially_in_task_space() {
    // (11): e = p(q) − p*, gain K: e(t) = e₀ exp(−K t) while J has full rank.
    let mut g = ExprGraph::new();
    let (_, q1) = joint(&mut g, "q1", 0.3);
    let (_, q2) = joint(&mut g, "q2", 1.2);
    let tip = planar_tip(&mut g, q1, q2);
    let goal = g.const_vector(Vector3::new(1.1, 0.9, 0.0));
    let e = g.vsub(tip, goal);
    let (ex, ey) = (g.coord_x(e), g.coord_y(e));
    let zero = g.constant(0.0);
    let e2 = g.vector(ex, ey, zero);
    let w = g.constant(1.0);
    let k = 2.0;
    // An exact exponential from rest: no acceleration limits (on by default).
    let mut task = Task::new(g, no_acceleration_limits()).unwrap();
    task.add_constraint(error("reach", e2.into(), k, w, Priority::Hard))
        .unwrap();
    let mut ctl = Controller::new(task, &ControllerSettings::default()).unwrap();
    let dt = 1e-4;
    let steps = (1.0 / k / dt).round() as usize;
    let mut e0 = None;
    let mut last = Vector3::zeros();
    run(&mut ctl, dt, steps + 1, |c, _| {
        let v = match c.value(e2.into()) {
            Value::Vector(v) => v,
            _ => unreachable!(),
        };
        e0.get_or_insert(v);
        last = v;
    });
    let predicted = e0.unwrap() * (-1.0f64).exp();
    let rel = (last - predicted).norm() / predicted.norm();
    assert!(rel < 0.01, "relative deviation {rel} at t = 1/K");
    // The direction is kept too: the decay is along a straight line in task space.
    assert!(last.normalize().dot(&e0.unwrap().normalize()) > 0.9999);
}

#[test]
fn velocity_constraint_tracks_commanded_velocity_including_time_dependence() {
    // (12): g = x − sin t with v = 0 means ẋ = cos t (the −∂g/∂t term); s follows ṡ = 0.3.
    let mut g = ExprGraph::new();
    let (vx, x) = feature(&mut g, "x", 0.0);
    let (vs, s) = feature(&mut g, "s", 0.0);
    let t = g.time();
    let sin_t = g.sin(t);
    let gx = g.sub(x, sin_t);
    let v = g.constant(0.3);
    let w = g.constant(1.0);
    let mut task = Task::new(g, LimitSettings::default()).unwrap();
    task.add_constraint(
        Constraint::new(
            "follow",
            ConstraintKind::Velocity { expr: gx.into() },
            Target::Zero,
            Priority::Hard,
            w,
        )
        .unwrap(),
    )
    .unwrap();
    task.add_constraint(
        Constraint::new(
            "advance",
            ConstraintKind::Velocity { expr: s.into() },
            Target::Equal(v.into()),
            Priority::Soft,
            w,
        )
        .unwrap(),
    )
    .unwrap();
    let mut ctl = Controller::new(task, &ControllerSettings::default()).unwrap();
    let dt = 1e-3;
    run(&mut ctl, dt, 2000, |c, t| {
        let xd = c.velocities()[vx.index()];
        assert!((xd - t.cos()).abs() < 1e-7, "ẋ = {xd} at t = {t}");
        // A soft row against the 1e-4 regularization: ṡ = 0.3 · w / (w + μ).
        let sd = c.velocities()[vs.index()];
        assert!((sd - 0.3 / (1.0 + 1e-4)).abs() < 1e-7, "ṡ = {sd}");
    });
    let x_end = ctl.positions()[vx.index()];
    assert!((x_end - 2.0f64.sin()).abs() < 2e-3, "x(2) = {x_end}");
}

#[test]
fn measurement_constraint_drives_simulated_measurement_to_target() {
    // (13): a laser measures the distance h from the 2R tip to the wall y = 1.6; the model is
    // m = −y(q) (distance shrinks as y grows). Target h* = 0.3, gain K.
    let mut g = ExprGraph::new();
    let (_, q1) = joint(&mut g, "q1", 0.2);
    let (_, q2) = joint(&mut g, "q2", 0.9);
    let tip = planar_tip(&mut g, q1, q2);
    let y = g.coord_y(tip);
    let model = g.neg(y);
    let (h_in, h) = g.input("laser", Value::Scalar(0.0));
    let target = g.constant(0.3);
    let w = g.constant(1.0);
    let k = 3.0;
    // An exact exponential from rest: no acceleration limits (on by default).
    let mut task = Task::new(g, no_acceleration_limits()).unwrap();
    task.add_constraint(
        Constraint::new(
            "distance",
            ConstraintKind::Measurement {
                model: model.into(),
                measurement: h,
                gain: k,
            },
            Target::Equal(target.into()),
            Priority::Hard,
            w,
        )
        .unwrap(),
    )
    .unwrap();
    let tip_y = y;
    let mut ctl = Controller::new(task, &ControllerSettings::default()).unwrap();
    let dt = 1e-4;
    let wall = 1.6;
    let sensor = |c: &Controller| {
        // Simulated sensor: forward kinematics outside the controller.
        let q = c.positions();
        let y = q[0].sin() + 0.8 * (q[0] + q[1]).sin();
        wall - y
    };
    let h0 = sensor(&ctl);
    let steps = (1.0 / k / dt).round() as usize;
    for n in 0..=steps {
        let m = sensor(&ctl);
        ctl.set_input(h_in, Value::Scalar(m)).unwrap();
        ctl.tick(n as f64 * dt).unwrap();
        // The controller's own kinematics agree with the sensor's.
        assert!((wall - ctl.scalar(tip_y) - m).abs() < 1e-12);
        ctl.integrate(dt);
    }
    let h_end = sensor(&ctl);
    let predicted = 0.3 + (h0 - 0.3) * (-1.0f64).exp();
    assert!(
        (h_end - predicted).abs() / (h0 - 0.3).abs() < 0.01,
        "h = {h_end}, predicted {predicted}"
    );
}

#[test]
fn inequality_band_leaves_variable_free_inside() {
    // x is pushed at ẋ = 0.5 by a soft velocity constraint; a hard band x ∈ [−1, 1] must not
    // interfere inside and must stop x at the upper end.
    let mut g = ExprGraph::new();
    let (vx, x) = feature(&mut g, "x", 0.0);
    let v = g.constant(0.5);
    let w = g.constant(1.0);
    let mut task = Task::new(g, LimitSettings::default()).unwrap();
    task.add_constraint(
        Constraint::new(
            "band",
            ConstraintKind::Error {
                expr: x.into(),
                gain: 5.0,
            },
            Target::Band {
                lower: vec![Some(-1.0)],
                upper: vec![Some(1.0)],
            },
            Priority::Hard,
            w,
        )
        .unwrap(),
    )
    .unwrap();
    task.add_constraint(
        Constraint::new(
            "push",
            ConstraintKind::Velocity { expr: x.into() },
            Target::Equal(v.into()),
            Priority::Soft,
            w,
        )
        .unwrap(),
    )
    .unwrap();
    let mut ctl = Controller::new(task, &ControllerSettings::default()).unwrap();
    let dt = 1e-3;
    let free = 0.5 / (1.0 + 1e-4);
    run(&mut ctl, dt, 4000, |c, _| {
        let xv = c.positions()[vx.index()];
        let xd = c.velocities()[vx.index()];
        if xv < 0.8 {
            // band inactive: K (1 − x) ≥ 1 > 0.5
            assert!((xd - free).abs() < 1e-7, "ẋ = {xd} at x = {xv}");
        }
        assert!(xv <= 1.0 + 1e-9, "x = {xv} crossed the band");
    });
    let x_end = ctl.positions()[vx.index()];
    assert!(
        (x_end - 1.0).abs() < 1e-3,
        "x settles at the band edge, got {x_end}"
    );
}

#[test]
fn band_with_no_other_constraint_commands_nothing_inside() {
    let mut g = ExprGraph::new();
    let (vx, x) = feature(&mut g, "x", 0.3);
    let w = g.constant(1.0);
    let mut task = Task::new(g, LimitSettings::default()).unwrap();
    task.add_constraint(
        Constraint::new(
            "band",
            ConstraintKind::Error {
                expr: x.into(),
                gain: 1.0,
            },
            Target::Band {
                lower: vec![Some(-1.0)],
                upper: vec![None],
            },
            Priority::Soft,
            w,
        )
        .unwrap(),
    )
    .unwrap();
    let mut ctl = Controller::new(task, &ControllerSettings::default()).unwrap();
    ctl.tick(0.0).unwrap();
    let inside = ctl.velocities()[vx.index()];
    // An interior-point solver stops at a small barrier parameter, so an inactive inequality
    // still pushes by ~μ/distance against the 1e-4 regularization: zero to the solver tolerance (1e-10 gap), not to machine precision.
    assert!(inside.abs() < 1e-7, "ẋ = {inside} inside the band");
    // Outside the band it is pulled back with gain K.
    ctl.set_position(vx, -2.0);
    ctl.tick(0.0).unwrap();
    let xd = ctl.velocities()[vx.index()];
    assert!((xd - 1.0 / (1.0 + 1e-4)).abs() < 1e-6, "ẋ = {xd}");
}

#[test]
fn hard_joint_limit_is_never_crossed() {
    let mut g = ExprGraph::new();
    let mut info = VarInfo::new("elbow", VarKind::Joint, 0.0);
    info.position_limits = Some((-1.0, 1.0));
    info.velocity_limit = Some(2.0);
    let (vq, q) = g.add_variable(info);
    let goal = g.constant(2.0);
    let e = g.sub(q, goal);
    let w = g.constant(1.0);
    let limits = LimitSettings {
        margin: 0.05,
        gain: 20.0,
        ..LimitSettings::default()
    };
    let mut task = Task::new(g, limits).unwrap();
    task.add_constraint(error("pull", e.into(), 10.0, w, Priority::Soft))
        .unwrap();
    let mut ctl = Controller::new(task, &ControllerSettings::default()).unwrap();
    let dt = 1e-3;
    let mut max_speed: f64 = 0.0;
    run(&mut ctl, dt, 3000, |c, _| {
        let qv = c.positions()[vq.index()];
        max_speed = max_speed.max(c.velocities()[vq.index()].abs());
        assert!(qv <= 0.95 + 1e-9, "q = {qv} crossed limit − margin");
    });
    let q_end = ctl.positions()[vq.index()];
    assert!((q_end - 0.95).abs() < 1e-3, "q ends at {q_end}");
    // The pull wanted 10 · 2 = 20 rad/s at the start; the velocity limit held it to 2.
    assert!(max_speed <= 2.0 + 1e-7, "max speed {max_speed}");
}

fn conflicting_task(w1: Scalar, w2: Scalar, g: ExprGraph, x: Scalar) -> Task {
    let mut g = g;
    let a = g.constant(1.0);
    let b = g.constant(-2.0);
    let e1 = g.sub(x, a);
    let e2 = g.sub(x, b);
    let mut task = Task::new(g, LimitSettings::default()).unwrap();
    task.add_constraint(error("to_a", e1.into(), 8.0, w1, Priority::Soft))
        .unwrap();
    task.add_constraint(error("to_b", e2.into(), 8.0, w2, Priority::Soft))
        .unwrap();
    task
}

#[test]
fn conflicting_soft_constraints_settle_at_weight_ratio() {
    // min w1 (ẋ + K(x − a))² + w2 (ẋ + K(x − b))² + μ ẋ²  ⇒ rest at x* = (w1 a + w2 b)/(w1 + w2).
    let mut g = ExprGraph::new();
    let (vx, x) = feature(&mut g, "x", 0.0);
    let (w1v, w2v) = (3.0, 1.0);
    let w1 = g.constant(w1v);
    let w2 = g.constant(w2v);
    let task = conflicting_task(w1, w2, g, x);
    let mut ctl = Controller::new(task, &ControllerSettings::default()).unwrap();
    run(&mut ctl, 1e-3, 3000, |_, _| {});
    let predicted = (w1v * 1.0 + w2v * -2.0) / (w1v + w2v);
    let x_end = ctl.positions()[vx.index()];
    assert!(
        (x_end - predicted).abs() < 1e-6,
        "x = {x_end}, predicted {predicted}"
    );
}

#[test]
fn time_varying_weight_moves_the_balance() {
    // w2 = t: the rest point (w1 a + w2(t) b)/(w1 + w2(t)) moves from a towards b.
    let mut g = ExprGraph::new();
    let (vx, x) = feature(&mut g, "x", 1.0);
    let w1 = g.constant(1.0);
    let w2 = g.time();
    let task = conflicting_task(w1, w2, g, x);
    let mut ctl = Controller::new(task, &ControllerSettings::default()).unwrap();
    let dt = 1e-3;
    let mut checked = 0;
    run(&mut ctl, dt, 4001, |c, t| {
        let k = (t / dt).round() as usize;
        if k > 0 && k.is_multiple_of(1000) {
            // ẋ = −K (x − x*(t)) with x* = (1 − 2t)/(1 + t): a first-order system tracking a
            // moving rest point lags by x* − ẋ*/K + ẍ*/K² − … (the series is checked to its
            // third term, ≤ 6·3!/(K³(1+t)⁴) ≈ 0.004 at t = 1).
            let k = 8.0;
            let x_star = (1.0 - 2.0 * t) / (1.0 + t);
            let xd_star = -3.0 / (1.0 + t).powi(2);
            let xdd_star = 6.0 / (1.0 + t).powi(3);
            let predicted = x_star - xd_star / k + xdd_star / (k * k);
            let xv = c.positions()[vx.index()];
            assert!(
                (xv - predicted).abs() < 0.01,
                "t = {t}: x = {xv}, predicted {predicted} (rest point {x_star})"
            );
            checked += 1;
        }
    });
    assert_eq!(checked, 4);
    let x_end = ctl.positions()[vx.index()];
    assert!(x_end < -1.0, "the balance moved towards b: x = {x_end}");
}

#[test]
fn qp_solution_satisfies_bounds_and_kkt_conditions() {
    // A small mixed problem: 2R arm, soft pose row, hard band, velocity bounds, joint limits.
    let mut g = ExprGraph::new();
    let mut i1 = VarInfo::new("q1", VarKind::Joint, 0.4);
    i1.position_limits = Some((-2.0, 2.0));
    i1.velocity_limit = Some(0.7);
    let (_, q1) = g.add_variable(i1);
    let (v2, q2) = joint(&mut g, "q2", 1.0);
    let (_, s) = feature(&mut g, "s", 0.0);
    let tip = planar_tip(&mut g, q1, q2);
    let tx = g.coord_x(tip);
    let ty = g.coord_y(tip);
    let (gx, gy) = (g.constant(0.2), g.constant(1.5));
    let ex = g.sub(tx, gx);
    let ey = g.sub(ty, s);
    let ey = g.sub(ey, gy);
    let w = g.constant(2.0);
    let w_small = g.constant(0.1);
    let mut task = Task::new(g, LimitSettings::default()).unwrap();
    task.add_constraint(error("x", ex.into(), 4.0, w, Priority::Soft))
        .unwrap();
    task.add_constraint(error("y", ey.into(), 4.0, w, Priority::Soft))
        .unwrap();
    task.add_constraint(
        Constraint::new(
            "s_band",
            ConstraintKind::Error {
                expr: s.into(),
                gain: 1.0,
            },
            Target::Band {
                lower: vec![Some(-0.05)],
                upper: vec![Some(0.05)],
            },
            Priority::Hard,
            w_small,
        )
        .unwrap(),
    )
    .unwrap();
    task.add_velocity_bound(VelocityBound {
        var: v2,
        lower: Some(-0.3),
        upper: Some(0.25),
    })
    .unwrap();
    let mut ctl = Controller::new(task, &ControllerSettings::default()).unwrap();
    for k in 0..50 {
        ctl.tick(k as f64 * 0.01).unwrap();
        let st = ctl.qp_structure().clone();
        let qp = ctl.qp_data();
        let (p, a, b, x, z) = (qp.p, qp.a, qp.b, qp.x, qp.z);
        let m = st.rows();
        let mut ax = vec![0.0; m];
        let mut atz = vec![0.0; st.nx];
        for c in 0..st.nx {
            for k in st.a_colptr[c]..st.a_colptr[c + 1] {
                ax[st.a_rowval[k]] += a[k] * x[c];
                atz[c] += a[k] * z[st.a_rowval[k]];
            }
        }
        let scale = 1.0 + b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for r in 0..st.n_eq {
            assert!((ax[r] - b[r]).abs() < 1e-6 * scale, "equality row {r}");
        }
        for r in st.n_eq..m {
            let slack = b[r] - ax[r];
            assert!(
                slack > -1e-6 * scale,
                "inequality row {r} violated by {slack}"
            );
            assert!(z[r] > -1e-8, "dual of row {r} negative: {}", z[r]);
            assert!(
                (slack * z[r]).abs() < 1e-6 * scale,
                "complementarity row {r}"
            );
        }
        for c in 0..st.nx {
            // stationarity of ½xᵀPx with Ax + s = b: P x + Aᵀ z = 0
            assert!(
                (p[c] * x[c] + atz[c]).abs() < 1e-6 * scale,
                "stationarity col {c}"
            );
        }
        ctl.integrate(0.01);
    }
}

#[test]
fn infeasible_hard_set_returns_error_and_zero_velocity() {
    let mut g = ExprGraph::new();
    let (vx, x) = feature(&mut g, "x", 0.0);
    let (v_in, v) = g.input("v", Value::Scalar(1.0));
    let one = g.constant(1.0);
    let w = g.constant(1.0);
    let mut task = Task::new(g, LimitSettings::default()).unwrap();
    for (name, target) in [("a", v), ("b", one.into())] {
        task.add_constraint(
            Constraint::new(
                name,
                ConstraintKind::Velocity { expr: x.into() },
                Target::Equal(target),
                Priority::Hard,
                w,
            )
            .unwrap(),
        )
        .unwrap();
    }
    let mut ctl = Controller::new(task, &ControllerSettings::default()).unwrap();
    ctl.tick(0.0).unwrap();
    assert!((ctl.velocities()[vx.index()] - 1.0).abs() < 1e-7);
    ctl.set_input(v_in, Value::Scalar(-1.0)).unwrap();
    let err = ctl.tick(0.001).unwrap_err();
    match &err {
        TickError::InfeasibleHard { constraints, .. } => {
            assert_eq!(constraints, &["a", "b"], "{err}")
        }
        other => panic!("expected the conflicting constraints named, got {other}"),
    }
    assert_eq!(err.code(), "infeasible_hard");
    assert!(err.to_string().contains("'a' and 'b'"), "{err}");
    assert!(err.is_solver_failure());
    assert_eq!(ctl.velocities(), &[0.0], "not the previous tick's command");
}

/// Of five hard constraints, three conflict (ẋ = v, ẋ = 1, and ẋ + ẏ = 1 with ẏ = 0 held
/// apart): the named set is irreducible. With v = −1, {a, b} conflict on their own, and so do
/// {a, sum, y0}; the deletion filter drops constraints in declaration order, so it keeps the
/// last conflict it cannot break: checked here against every subset by brute force.
#[test]
fn infeasible_hard_set_names_an_irreducible_subset() {
    let mut g = ExprGraph::new();
    let (_vx, x) = feature(&mut g, "x", 0.0);
    let (_vy, y) = feature(&mut g, "y", 0.0);
    let (_vz, z) = feature(&mut g, "z", 0.0);
    let minus_one = g.constant(-1.0);
    let one = g.constant(1.0);
    let zero = g.constant(0.0);
    let w = g.constant(1.0);
    let sum = g.add(x, y);
    let mut task = Task::new(g, LimitSettings::default()).unwrap();
    let specs: [(&str, Scalar, Scalar); 5] = [
        ("a", x, minus_one),
        ("z_free", z, one),
        ("b", x, one),
        ("sum", sum, one),
        ("y0", y, zero),
    ];
    for (name, expr, target) in specs {
        task.add_constraint(
            Constraint::new(
                name,
                ConstraintKind::Velocity { expr: expr.into() },
                Target::Equal(target.into()),
                Priority::Hard,
                w,
            )
            .unwrap(),
        )
        .unwrap();
    }
    let mut ctl = Controller::new(task, &ControllerSettings::default()).unwrap();
    let err = ctl.tick(0.0).unwrap_err();
    let TickError::InfeasibleHard { constraints, .. } = &err else {
        panic!("expected the conflicting constraints named, got {err}");
    };
    // Independent check: the named set is infeasible, and each proper subset is feasible.
    // Every constraint fixes a linear combination of (ẋ, ẏ, ż); a set is feasible iff its
    // rows' targets are consistent, decided here by hand for these rows.
    let feasible = |set: &[&str]| -> bool {
        let has = |n: &str| set.contains(&n);
        let x_values: Vec<f64> = [("a", -1.0), ("b", 1.0)]
            .iter()
            .filter(|(n, _)| has(n))
            .map(|(_, v)| *v)
            .collect();
        if x_values.windows(2).any(|p| p[0] != p[1]) {
            return false;
        }
        // ẋ + ẏ = 1 with ẏ = 0 forces ẋ = 1.
        if has("sum") && has("y0") && x_values.iter().any(|&v| v != 1.0) {
            return false;
        }
        true
    };
    let named: Vec<&str> = constraints.iter().map(String::as_str).collect();
    assert!(!feasible(&named), "{named:?} is not a conflict");
    for skip in 0..named.len() {
        let subset: Vec<&str> = named
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != skip)
            .map(|(_, n)| *n)
            .collect();
        assert!(
            feasible(&subset),
            "{named:?} is not irreducible: {subset:?} conflicts"
        );
    }
    assert!(!named.contains(&"z_free"), "{named:?}");
}

#[test]
fn non_finite_input_is_refused_and_commands_zero() {
    let mut g = ExprGraph::new();
    let (vx, x) = feature(&mut g, "x", 0.0);
    let (f_in, f) = g.input("force", Value::Scalar(0.0));
    let f = f.as_scalar().unwrap();
    let e = g.sub(x, f);
    let w = g.constant(1.0);
    let mut task = Task::new(g, LimitSettings::default()).unwrap();
    task.add_constraint(error("follow", e.into(), 2.0, w, Priority::Soft))
        .unwrap();
    task.add_monitor(Monitor {
        name: "far".into(),
        expr: x,
        lower: None,
        upper: Some(10.0),
        action: MonitorAction::Exit,
    })
    .unwrap();
    let mut ctl = Controller::new(task, &ControllerSettings::default()).unwrap();
    ctl.set_input(f_in, Value::Scalar(1.0)).unwrap();
    ctl.tick(0.0).unwrap();
    assert!(ctl.velocities()[vx.index()] > 1.0);
    assert!(ctl.set_input(f_in, Value::Scalar(f64::NAN)).is_err());
    let err = ctl.tick(0.001).unwrap_err();
    assert!(err.to_string().contains("force"), "{err}");
    assert_eq!(ctl.velocities(), &[0.0]);
    // A finite value again restores control.
    ctl.set_input(f_in, Value::Scalar(1.0)).unwrap();
    ctl.tick(0.002).unwrap();
    assert!(ctl.velocities()[vx.index()] > 1.0);
    assert!(ctl.report().evaluated);
    // A watchdog's invalidation (a stale sensor) acts the same, with its own reason, and the
    // report says the tick never evaluated (so its values are not this tick's).
    ctl.invalidate_input(f_in, "stale: last sample 0.3 s old");
    let err = ctl.tick(0.003).unwrap_err();
    assert!(
        err.to_string().contains("force") && err.to_string().contains("0.3 s old"),
        "{err}"
    );
    assert_eq!(ctl.velocities(), &[0.0]);
    assert!(!ctl.report().evaluated);
    ctl.set_input(f_in, Value::Scalar(1.0)).unwrap();
    ctl.tick(0.004).unwrap();
    assert!(ctl.velocities()[vx.index()] > 1.0);
}

#[test]
fn monitor_fires_once_when_leaving_band() {
    let mut g = ExprGraph::new();
    let (_, x) = feature(&mut g, "x", 0.0);
    let v = g.constant(1.0);
    let w = g.constant(1.0);
    let mut task = Task::new(g, LimitSettings::default()).unwrap();
    task.add_constraint(
        Constraint::new(
            "go",
            ConstraintKind::Velocity { expr: x.into() },
            Target::Equal(v.into()),
            Priority::Hard,
            w,
        )
        .unwrap(),
    )
    .unwrap();
    task.add_monitor(Monitor {
        name: "half".into(),
        expr: x,
        lower: None,
        upper: Some(0.5),
        action: MonitorAction::Event("passed_half".into()),
    })
    .unwrap();
    let mut ctl = Controller::new(task, &ControllerSettings::default()).unwrap();
    let mut fired = Vec::new();
    for k in 0..1000 {
        let t = k as f64 * 1e-3;
        let r = ctl.tick(t).unwrap();
        if !r.events.is_empty() {
            fired.push((t, r.events.clone()));
        }
        ctl.integrate(1e-3);
    }
    assert_eq!(fired.len(), 1, "{fired:?}");
    assert!((fired[0].0 - 0.501).abs() < 2e-3);
    assert_eq!(fired[0].1, vec!["passed_half".to_string()]);
}

#[test]
fn task_without_constraints_commands_zero() {
    let mut g = ExprGraph::new();
    let (vx, _) = feature(&mut g, "x", 0.5);
    let task = Task::new(g, LimitSettings::default()).unwrap();
    let mut ctl = Controller::new(task, &ControllerSettings::default()).unwrap();
    ctl.tick(0.0).unwrap();
    assert_eq!(ctl.velocities()[vx.index()], 0.0);
}

#[test]
fn constraint_construction_rejects_bad_gain_band_and_target() {
    let mut g = ExprGraph::new();
    let (_, x) = feature(&mut g, "x", 0.0);
    let v = g.vector(x, x, x);
    let w = g.constant(1.0);
    let build = |gain: f64, target: Target| {
        Constraint::error("c", x.into(), gain, target, Priority::Soft, w)
    };
    assert!(matches!(
        build(0.0, Target::Zero),
        Err(TaskError::BadGain { .. })
    ));
    assert!(matches!(
        build(f64::NAN, Target::Zero),
        Err(TaskError::BadGain { .. })
    ));
    assert!(matches!(
        build(f64::INFINITY, Target::Zero),
        Err(TaskError::BadGain { .. })
    ));
    let band = |lo, hi| Target::Band {
        lower: vec![Some(lo)],
        upper: vec![Some(hi)],
    };
    let err = build(1.0, band(1.0, -1.0)).unwrap_err();
    assert!(matches!(err, TaskError::EmptyBand { row: 0, .. }), "{err}");
    assert_eq!(err.code(), "empty_band");
    assert!(build(1.0, band(-1.0, 1.0)).is_ok());
    let err = build(1.0, band(f64::NAN, 1.0)).unwrap_err();
    assert!(matches!(err, TaskError::NanBand { .. }), "{err}");
    let err = build(
        1.0,
        Target::Band {
            lower: vec![Some(0.0), None],
            upper: vec![None, None],
        },
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            TaskError::BandShape {
                expected: 1,
                found: 2,
                ..
            }
        ),
        "{err}"
    );
    // A scalar error with a vector target; a velocity on a vector with a scalar velocity.
    let err = build(1.0, Target::Equal(v.into())).unwrap_err();
    assert!(matches!(err, TaskError::TargetType { .. }), "{err}");
    let err = Constraint::velocity("v", v.into(), Target::Equal(x.into()), Priority::Hard, w)
        .unwrap_err();
    assert!(matches!(err, TaskError::TargetType { .. }), "{err}");
    // A model of 3 rows for a measurement of 1.
    let err = Constraint::measurement(
        "m",
        v.into(),
        x.into(),
        1.0,
        Target::Zero,
        Priority::Hard,
        w,
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            TaskError::MeasurementShape {
                rows: 1,
                model_rows: 3,
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn task_construction_checks_graph_bounds_and_limits() {
    let mut g = ExprGraph::new();
    let mut info = VarInfo::new("elbow", VarKind::Joint, 0.0);
    info.position_limits = Some((-1.0, 1.0));
    info.velocity_limit = Some(2.0);
    let (vq, q) = g.add_variable(info);
    let (vx, _) = feature(&mut g, "x", 0.0);
    let w = g.constant(1.0);
    // An expression of another graph (its id is past this graph's end).
    let mut other = ExprGraph::new();
    for k in 0..100 {
        other.constant(k as f64);
    }
    let foreign = other.constant(-1.0);

    let limits = |margin: f64| LimitSettings {
        margin,
        ..LimitSettings::default()
    };
    let err = Task::new(g.clone(), limits(1.5)).unwrap_err();
    assert!(matches!(err, TaskError::NoRoomInLimits { .. }), "{err}");
    let err = Task::new(g.clone(), limits(-0.1)).unwrap_err();
    assert!(matches!(err, TaskError::BadLimitMargin { .. }), "{err}");
    // With position limits off, the margin does not matter.
    let off = LimitSettings {
        position: false,
        ..limits(1.5)
    };
    assert!(Task::new(g.clone(), off).is_ok());

    let mut task = Task::new(g, LimitSettings::default()).unwrap();
    let c = Constraint::error("far", foreign.into(), 1.0, Target::Zero, Priority::Soft, w);
    let err = task.add_constraint(c.unwrap()).unwrap_err();
    assert!(matches!(err, TaskError::ForeignExpression { .. }), "{err}");
    let c = Constraint::error("near", q.into(), 1.0, Target::Zero, Priority::Soft, w);
    task.add_constraint(c.unwrap()).unwrap();
    assert_eq!(task.constraints().len(), 1);

    let bound = |var, lower, upper| VelocityBound { var, lower, upper };
    // Above the URDF velocity limit of 2: empty.
    let err = task
        .add_velocity_bound(bound(vq, Some(2.5), None))
        .unwrap_err();
    assert!(
        matches!(err, TaskError::EmptyVelocityBounds { .. }),
        "{err}"
    );
    let err = task
        .add_velocity_bound(bound(vx, Some(f64::NAN), None))
        .unwrap_err();
    assert!(matches!(err, TaskError::NanVelocityBound { .. }), "{err}");
    let err = task
        .add_velocity_bound(bound(VarId(7), None, Some(1.0)))
        .unwrap_err();
    assert!(
        matches!(err, TaskError::UnknownVariable { index: 7 }),
        "{err}"
    );
    task.add_velocity_bound(bound(vq, Some(1.5), None)).unwrap();
    task.add_velocity_bound(bound(vx, Some(1.0), Some(f64::INFINITY)))
        .unwrap();
    assert_eq!(task.velocity_bounds().len(), 2);
    // A second bound on x that leaves nothing with the first.
    let err = task
        .add_velocity_bound(bound(vx, None, Some(0.5)))
        .unwrap_err();
    assert!(
        matches!(err, TaskError::EmptyVelocityBounds { .. }),
        "{err}"
    );
    // Refused settings leave the task as it was.
    let err = task.set_limits(limits(2.0)).unwrap_err();
    assert!(matches!(err, TaskError::NoRoomInLimits { .. }), "{err}");
    assert_eq!(task.limits(), &LimitSettings::default());

    let monitor = |lower, upper| Monitor {
        name: "m".into(),
        expr: q,
        lower,
        upper,
        action: MonitorAction::Exit,
    };
    let err = task.add_monitor(monitor(Some(1.0), Some(0.0))).unwrap_err();
    assert!(matches!(err, TaskError::MonitorBand { .. }), "{err}");
    task.add_monitor(monitor(Some(0.0), Some(1.0))).unwrap();
}

#[test]
fn non_finite_time_is_its_own_tick_error() {
    let mut g = ExprGraph::new();
    let (_, x) = feature(&mut g, "x", 1.0);
    let w = g.constant(1.0);
    let mut task = Task::new(g, LimitSettings::default()).unwrap();
    task.add_constraint(error("c", x.into(), 1.0, w, Priority::Soft))
        .unwrap();
    let mut ctl = Controller::new(task, &ControllerSettings::default()).unwrap();
    let err = ctl.tick(f64::NAN).unwrap_err();
    assert!(matches!(err, TickError::NonFiniteTime { .. }), "{err}");
    assert_eq!(err.code(), "non_finite_time");
    assert!(!err.is_solver_failure());
    assert!(!ctl.report().evaluated);
    ctl.tick(0.0).unwrap();
}

#[test]
fn rotation_error_decays_exponentially_along_the_geodesic() {
    // A free-floating orientation driven to a goal: R(t) = exp(e^{−Kt} φ₀) R*, exactly, because
    // the rows are the rotation vector of R R*ᵀ, differentiated through the SO(3) log map.
    let mut g = ExprGraph::new();
    let (_, a) = feature(&mut g, "a", 0.0);
    let (_, b) = feature(&mut g, "b", 0.0);
    let (_, c) = feature(&mut g, "c", 0.0);
    let phi = g.vector(a, b, c);
    let r = g.rot_from_rotvec(phi);
    let start = g.const_rotation(*nalgebra::Rotation3::from_euler_angles(0.9, -0.6, 1.4).matrix());
    let r = g.rot_compose(r, start);
    let goal_m = *nalgebra::Rotation3::from_euler_angles(-0.3, 0.2, 0.1).matrix();
    let goal = g.const_rotation(goal_m);
    let w = g.constant(1.0);
    let mut task = Task::new(g, LimitSettings::default()).unwrap();
    task.add_constraint(
        Constraint::new(
            "orient",
            ConstraintKind::Error {
                expr: r.into(),
                gain: 3.0,
            },
            Target::Equal(goal.into()),
            Priority::Hard,
            w,
        )
        .unwrap(),
    )
    .unwrap();
    let mut ctl = Controller::new(task, &ControllerSettings::default()).unwrap();
    let err_vec = |c: &Controller| match c.value(r.into()) {
        Value::Rotation(m) => tasl::expr::so3::log(&(m * goal_m.transpose())),
        _ => unreachable!(),
    };
    ctl.tick(0.0).unwrap();
    let e0 = err_vec(&ctl);
    let dt: f64 = 1e-4;
    let steps = (1.0f64 / 3.0 / dt).round() as usize;
    for k in 0..steps {
        ctl.tick(k as f64 * dt).unwrap();
        ctl.integrate(dt);
    }
    ctl.tick(steps as f64 * dt).unwrap();
    let e1 = err_vec(&ctl);
    let predicted = e0 * (-1.0f64).exp();
    assert!(
        (e1 - predicted).norm() / predicted.norm() < 0.01,
        "{e1:?} vs {predicted:?}"
    );
}

/// A backend that hands every solve to Clarabel and counts them.
#[derive(Debug)]
struct CountingBackend {
    inner: tasl::solver::ClarabelQp,
    solves: usize,
}

impl tasl::solver::QpBackend for CountingBackend {
    fn new(
        structure: &tasl::solver::QpStructure,
        settings: &tasl::solver::SolverSettings,
    ) -> Result<Self, tasl::solver::QpError> {
        Ok(CountingBackend {
            inner: tasl::solver::ClarabelQp::new(structure, settings)?,
            solves: 0,
        })
    }

    fn solve(&mut self, p: &[f64], a: &[f64], b: &[f64]) -> Result<&[f64], tasl::solver::QpError> {
        self.solves += 1;
        self.inner.solve(p, a, b)
    }

    fn duals(&self) -> &[f64] {
        self.inner.duals()
    }
}

fn pushed_feature(target_velocity: f64) -> (Task, VarId) {
    let mut g = ExprGraph::new();
    let (vx, x) = feature(&mut g, "x", 0.0);
    let v = g.constant(target_velocity);
    let w = g.constant(1.0);
    let mut task = Task::new(g, LimitSettings::default()).unwrap();
    let c = Constraint::velocity("push", x.into(), Target::Equal(v.into()), Priority::Soft, w);
    task.add_constraint(c.unwrap()).unwrap();
    (task, vx)
}

#[test]
fn another_backend_gives_the_same_command() {
    use tasl::solver::QpBackend;
    let (task, vx) = pushed_feature(0.5);
    let settings = ControllerSettings::default();
    let mut reference =
        Controller::<tasl::solver::ClarabelQp>::with_backend(task.clone(), &settings).unwrap();
    let mut ctl = Controller::<CountingBackend>::with_backend(task, &settings).unwrap();
    for k in 0..5 {
        let t = k as f64 * 0.01;
        reference.tick(t).unwrap();
        ctl.tick(t).unwrap();
        assert_eq!(ctl.velocities(), reference.velocities());
        assert_eq!(ctl.qp_data().z, reference.qp_data().z);
    }
    // ẋ = 0.5 w / (w + μ), the soft row against the regularization.
    assert!((ctl.velocities()[vx.index()] - 0.5 / (1.0 + 1e-4)).abs() < 1e-9);
    let solves = format!("{ctl:?}");
    assert!(solves.contains("solves: 5"), "{solves}");
    // Settings out of range are refused when the backend is made.
    let bad = tasl::solver::SolverSettings {
        tol_feas: 0.0,
        ..Default::default()
    };
    let structure = reference.qp_structure().clone();
    let err = CountingBackend::new(&structure, &bad).unwrap_err();
    assert_eq!(err.code(), "solver_settings");
}

#[test]
fn solver_iteration_limit_is_a_setting() {
    // Clarabel's limit (the fast path's, `active_set_max_iter`, is tested in `fast_path`).
    use tasl::solver::{QpError, QpStatus, SolverKind, SolverSettings};
    // With an inequality (a velocity bound) the interior-point method needs several iterations.
    let (mut task, vx) = pushed_feature(0.5);
    task.add_velocity_bound(VelocityBound {
        var: vx,
        lower: Some(-0.2),
        upper: Some(0.2),
    })
    .unwrap();
    Controller::new(task.clone(), &ControllerSettings::default())
        .unwrap()
        .tick(0.0)
        .unwrap();
    let mut settings = ControllerSettings {
        solver: SolverSettings {
            backend: SolverKind::Clarabel,
            max_iter: 1,
            ..SolverSettings::default()
        },
        ..ControllerSettings::default()
    };
    let mut ctl = Controller::new(task.clone(), &settings).unwrap();
    let err = ctl.tick(0.0).unwrap_err();
    assert_eq!(
        err,
        TickError::Qp(QpError::Status(QpStatus::IterationLimit)),
        "{err}"
    );
    assert_eq!(err.code(), "solver_status");
    settings.solver.max_iter = 0;
    let err = Controller::new(task, &settings).unwrap_err();
    assert_eq!(err.code(), "solver_settings");
}

/// Caps one variable's speed at `cap`.
#[derive(Debug)]
struct SpeedCap {
    var: VarId,
    cap: f64,
}

impl tasl::control::LimitSource for SpeedCap {
    fn declare(&self) -> Vec<tasl::control::BoxSides> {
        vec![tasl::control::BoxSides {
            var: self.var,
            lower: false,
            upper: true,
        }]
    }

    fn tighten(&self, _positions: &[f64], boxes: &mut tasl::control::VelocityBoxes) {
        boxes.at_most(self.var, self.cap);
    }
}

#[test]
fn an_extra_limit_source_adds_a_box_row() {
    let (task, vx) = pushed_feature(0.5);
    let settings = ControllerSettings::default();
    let rows_before = Controller::new(task.clone(), &settings)
        .unwrap()
        .qp_structure()
        .rows();
    let cap = Box::new(SpeedCap { var: vx, cap: 0.2 });
    let mut ctl =
        Controller::<tasl::solver::ClarabelQp>::with_limit_sources(task, &settings, vec![cap])
            .unwrap();
    assert_eq!(ctl.qp_structure().rows(), rows_before + 1);
    ctl.tick(0.0).unwrap();
    // The hard cap wins over the soft push of 0.5.
    assert!((ctl.velocities()[vx.index()] - 0.2).abs() < 1e-7);
}

/// The singularity-robust damping weighs the joints by the task error of the rows that move
/// them: a fast soft constraint on a feature variable alone (seed 002's ξ̇ = ξ̇_f) leaves the
/// joints' velocities exactly as they are without it, over a run towards an unreachable
/// target where the joints are damped.
#[test]
fn damping_ignores_rows_on_features_alone() {
    let urdf = std::path::Path::new(env!("TASL_ROOT")).join("urdf/ur5e.urdf");
    let base = format!(
        "robot arm = urdf({:?}) initial [0.1, -1.2, 1.3, -1.6, -1.5, 0.2]\n\
         limits acceleration off\n\
         constraint reach: error arm.frame(\"tool0\").origin = vector(1.2, 0.9, 0.6) gain 5 weight 1 soft\n",
        urdf.display().to_string()
    );
    let with_feature =
        format!("{base}feature s = 0\nconstraint fast: velocity s = 50 weight 2 soft\n");
    // Joint velocities over 400 ticks, and the largest damping reported.
    let run = |source: &str, settings: &ControllerSettings| -> (Vec<f64>, f64) {
        let loaded = tasl::lang::load_source(
            std::path::Path::new("t.task"),
            source,
            std::path::Path::new("."),
            &[],
        )
        .unwrap_or_else(|d| panic!("{}", d.render(false)));
        let joints: Vec<VarId> = loaded.joints.iter().map(|(_, v)| *v).collect();
        let mut ctl = Controller::new(loaded.task, settings).unwrap();
        let (mut qdot, mut damping) = (Vec::new(), 0.0f64);
        for k in 0..400 {
            ctl.tick(k as f64 * 1e-3).unwrap();
            damping = damping.max(ctl.report().damping);
            qdot.extend(joints.iter().map(|v| ctl.velocities()[v.index()]));
            ctl.integrate(1e-3);
        }
        (qdot, damping)
    };
    let defaults = ControllerSettings::default();
    let ((a, damping), (b, _)) = (run(&base, &defaults), run(&with_feature, &defaults));
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() < 1e-9 * (1.0 + x.abs()), "{x} vs {y}");
    }
    // The damping is on: without it the joints move otherwise.
    assert!(damping > 0.0);
    let undamped = ControllerSettings {
        damping: 0.0,
        ..ControllerSettings::default()
    };
    let (free, _) = run(&base, &undamped);
    let moved: f64 = a
        .iter()
        .zip(&free)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(moved > 1e-3, "the damping changes the command: {moved}");
}
