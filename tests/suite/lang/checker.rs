//! The checker's elaborated tasks evaluate to the right values: outputs against hand-computed
//! numbers, robot frames and Jacobians against the robot model's own numeric kinematics, and
//! the litmus task of seed 002 run in closed loop.

use super::{load_fixture as load, output};
use nalgebra::Vector3;
use std::path::Path;
use tasl::control::{Controller, ControllerSettings};
use tasl::expr::{AnyExpr, Evaluator, Value};
use tasl::lang::{load_source, load_task, LoadedTask};
use tasl::task::{ConstraintKind, Priority, Target};

fn eval_outputs(t: &LoadedTask, time: f64) -> Evaluator {
    let mut ev = Evaluator::for_all(t.task.graph());
    ev.evaluate(t.task.graph(), time);
    ev
}

fn scalar(ev: &Evaluator, e: AnyExpr) -> f64 {
    match ev.value(e) {
        Value::Scalar(x) => x,
        v => panic!("not a scalar: {v:?}"),
    }
}

#[test]
fn scalar_arithmetic_follows_precedence() {
    let t = load(
        "param k = 3\n\
         output a = 1 + 2 * -3 ^ 2\n\
         output b = (1 + 2) * k / 4 - 1\n\
         output c = 2 ^ 3 ^ 2\n\
         output d = atan2(1, 1) * 4 - pi\n\
         output e = saturate(5, -1, 2) + min(3, -4) + max(1, 2) + abs(-0.5)\n\
         output f = conditional(-1, 10, 20) + conditional(0, 1, 2)\n",
    );
    let ev = eval_outputs(&t, 0.0);
    assert_eq!(scalar(&ev, output(&t, "a")), 1.0 + 2.0 * -(9.0));
    assert!((scalar(&ev, output(&t, "b")) - (3.0 * 3.0 / 4.0 - 1.0)).abs() < 1e-15);
    assert_eq!(scalar(&ev, output(&t, "c")), 512.0); // right associative: 2^(3^2)
    assert!(scalar(&ev, output(&t, "d")).abs() < 1e-15);
    assert_eq!(scalar(&ev, output(&t, "e")), 2.0 - 4.0 + 2.0 + 0.5);
    assert_eq!(scalar(&ev, output(&t, "f")), 20.0 + 1.0);
}

#[test]
fn geometric_operators_match_hand_values() {
    let t = load(
        "const v = vector(1, 2, 3)\n\
         output dotcross = dot(v, cross(vector(0, 1, 0), vector(0, 0, 1)))\n\
         output rotated = rot_z(pi / 2) * vector(1, 0, 0)\n\
         let f = frame(rot_x(pi / 2), vector(1, 0, 0))\n\
         output moved = f * vector(0, 1, 0)\n\
         output back = inverse(f) * (f * v)\n\
         output composed = origin(f * f)\n\
         output rv = rotvec(rot_axis(vector(0, 0, 2), 0.3))\n\
         output quat = quaternion(0, 0, sin(0.25), cos(0.25)) * vector(1, 0, 0)\n\
         output roundtrip = rotvec(from_rotvec(vector(0.1, -0.2, 0.3)))\n\
         output scaled = v / 2 - 2 * v + v.z * vector(1, 1, 1)\n\
         output tw = ref_point(twist(vector(0, 0, 0), vector(0, 0, 1)), vector(1, 0, 0)).linear\n\
         output wr = ref_point(wrench(vector(0, 0, 1), vector(0, 0, 0)), vector(1, 0, 0)).torque\n",
    );
    let ev = eval_outputs(&t, 0.0);
    let vec = |n: &str| match ev.value(output(&t, n)) {
        Value::Vector(v) => v,
        v => panic!("{n} is not a vector: {v:?}"),
    };
    let close = |a: Vector3<f64>, b: Vector3<f64>| (a - b).norm() < 1e-12;
    // (0,1,0) x (0,0,1) = (1,0,0); dot with v = 1.
    assert!((scalar(&ev, output(&t, "dotcross")) - 1.0).abs() < 1e-15);
    assert!(close(vec("rotated"), Vector3::new(0.0, 1.0, 0.0)));
    // rot_x(90°) maps y to z, then translate by (1,0,0).
    assert!(close(vec("moved"), Vector3::new(1.0, 0.0, 1.0)));
    assert!(close(vec("back"), Vector3::new(1.0, 2.0, 3.0)));
    // f*f origin: p + R p = (1,0,0) + (1,0,0).
    assert!(close(vec("composed"), Vector3::new(2.0, 0.0, 0.0)));
    assert!(close(vec("rv"), Vector3::new(0.0, 0.0, 0.3)));
    assert!(close(
        vec("quat"),
        Vector3::new(0.5f64.cos(), 0.5f64.sin(), 0.0)
    ));
    assert!(close(vec("roundtrip"), Vector3::new(0.1, -0.2, 0.3)));
    assert!(close(
        vec("scaled"),
        Vector3::new(0.5 - 2.0 + 3.0, 1.0 - 4.0 + 3.0, 1.5 - 6.0 + 3.0)
    ));
    // v' = v + w x d = (0,0,1) x (1,0,0) = (0,1,0).
    assert!(close(vec("tw"), Vector3::new(0.0, 1.0, 0.0)));
    // m' = m + f x d = (0,0,1) x (1,0,0) = (0,1,0).
    assert!(close(vec("wr"), Vector3::new(0.0, 1.0, 0.0)));
}

#[test]
fn features_arrays_time_and_overrides() {
    let src = "param k = 2\n\
               feature chi[3] = [0.5, -1, 2] weight 0.01\n\
               feature s = 0.25\n\
               output sum = chi[0] + chi[1] * chi[2] + s * k + time\n\
               output arr = chi\n";
    let t = load_source(
        Path::new("t.task"),
        src,
        Path::new("."),
        &[("k".into(), 10.0)],
    )
    .unwrap();
    let names: Vec<&str> = t.features.iter().map(|f| f.0.as_str()).collect();
    assert_eq!(names, ["chi[0]", "chi[1]", "chi[2]", "s"]);
    let vars = t.task.graph().variables();
    assert_eq!(vars[t.features[1].1.index()].initial, -1.0);
    assert_eq!(vars[t.features[0].1.index()].weight, Some(0.01));
    assert_eq!(vars[t.features[3].1.index()].weight, None);
    assert_eq!(t.params, [("k".to_string(), 10.0)]);
    let mut ev = Evaluator::for_all(t.task.graph());
    for (_, v) in &t.features {
        ev.set_position(*v, vars[v.index()].initial);
    }
    ev.evaluate(t.task.graph(), 1.5);
    assert_eq!(
        scalar(&ev, output(&t, "sum")),
        0.5 - 2.0 + 0.25 * 10.0 + 1.5
    );
    // An array output becomes one column per element.
    assert_eq!(scalar(&ev, output(&t, "arr[2]")), 2.0);
}

#[test]
fn constraints_elaborate_kind_target_gain_priority() {
    let t = load(
        "feature s = 0\nfeature chi[3] = 0\n\
         input h: vector = vector(1, 2, 3)\n\
         constraint a: error vector(chi[0], chi[1], chi[2]) target_lower -1 target_upper [1, inf, 2] gain 3 hard\n\
         constraint b: velocity s = 0.2 weight 2 * s + 1\n\
         constraint c: model vector(s, s, s) measured h = vector(0, 0, 1) gain 4 weight 0.5\n\
         constraint d: error s gain 1\n",
    );
    let c = t.task.constraints();
    assert_eq!(c.len(), 4);
    assert!(matches!(c[0].kind(), ConstraintKind::Error { gain, .. } if *gain == 3.0));
    assert_eq!(c[0].priority(), Priority::Hard);
    assert_eq!(
        *c[0].target(),
        Target::Band {
            lower: vec![Some(-1.0); 3],
            upper: vec![Some(1.0), None, Some(2.0)]
        }
    );
    assert!(matches!(c[1].kind(), ConstraintKind::Velocity { .. }));
    assert_eq!(c[1].priority(), Priority::Soft);
    assert!(matches!(*c[1].target(), Target::Equal(AnyExpr::Scalar(_))));
    assert!(matches!(c[2].kind(), ConstraintKind::Measurement { gain, .. } if *gain == 4.0));
    assert_eq!(t.task.rows(&c[2]), 3);
    assert_eq!(*c[3].target(), Target::Zero);
    // The weight expression of b is evaluated: 2 s + 1 at s = 0.5.
    let mut ev = Evaluator::for_all(t.task.graph());
    ev.set_position(t.features[0].1, 0.5);
    ev.evaluate(t.task.graph(), 0.0);
    assert_eq!(ev.scalar(c[1].weight()), 2.0);
    assert_eq!(ev.scalar(c[3].weight()), 1.0);
}

#[test]
fn robot_frames_and_jacobians_match_the_model_kinematics() {
    let t = load("robot arm = urdf(\"../../urdf/ur5e.urdf\")\nlet tcp = arm.frame(\"tcp\")\noutput tcp = tcp\noutput q2 = arm.joint(\"shoulder_lift_joint\")\n");
    let model = t.robot.as_ref().unwrap();
    assert_eq!(t.joints.len(), 6);
    let tcp = model.link_index("tcp").unwrap();
    for trial in 0..5 {
        let q: Vec<f64> = (0..6)
            .map(|i| 0.3 * (i as f64 + 1.0) * (trial as f64 - 2.0) + 0.1)
            .collect();
        let mut ev = Evaluator::for_all(t.task.graph());
        for ((_, v), x) in t.joints.iter().zip(&q) {
            ev.set_position(*v, *x);
        }
        ev.evaluate(t.task.graph(), 0.0);
        let fk = &model.forward_kinematics(&q).unwrap()[tcp];
        let Value::Frame { rotation, origin } = ev.value(output(&t, "tcp")) else {
            panic!()
        };
        assert!(
            (origin - fk.translation.vector).norm() < 1e-12,
            "trial {trial}"
        );
        assert!((rotation - fk.rotation.to_rotation_matrix().matrix()).norm() < 1e-12);
        assert_eq!(scalar(&ev, output(&t, "q2")), q[1]);
        let jac = ev.jacobian(output(&t, "tcp"));
        let mj = model.jacobian(&q, tcp).unwrap();
        let cols: Vec<usize> = t.joints.iter().map(|(_, v)| v.index()).collect();
        for r in 0..6 {
            for (c, &col) in cols.iter().enumerate() {
                assert!(
                    (jac[(r, col)] - mj[(r, c)]).abs() < 1e-10,
                    "J[{r},{c}] trial {trial}"
                );
            }
        }
    }
}

#[test]
fn joint_limits_come_from_the_urdf() {
    let t = load("robot arm = urdf(\"../../urdf/ur5e.urdf\") initial [0.1, -1, 1, 0, 0, 0]\n");
    let vars = t.task.graph().variables();
    let elbow = &vars[t.joints[2].1.index()];
    assert_eq!(elbow.name, "elbow_joint");
    assert_eq!(elbow.initial, 1.0);
    let (lo, hi) = elbow.position_limits.unwrap();
    assert!((lo + std::f64::consts::PI).abs() < 1e-6 && (hi - std::f64::consts::PI).abs() < 1e-6);
    assert!((elbow.velocity_limit.unwrap() - std::f64::consts::PI).abs() < 1e-6);
}

/// Seed 002 section IV, constraints 1-3 and 5, in closed loop on the simulated (integrated)
/// joints: constraint 1 (K = 15) drives the contact error down, xi advances.
#[test]
fn litmus_task_runs_in_closed_loop() {
    let t =
        load_task(Path::new("tasks/litmus_seed002.task"), &[]).unwrap_or_else(|d| panic!("{d}"));
    let contact = output(&t, "contact_error");
    let xi = output(&t, "xi");
    let mut ctl = Controller::new(t.task, &ControllerSettings::default()).unwrap();
    let dt = 0.01;
    ctl.tick(0.0).unwrap();
    let e0 = match ctl.value(contact) {
        Value::Scalar(x) => x,
        _ => unreachable!(),
    };
    let mut last_xi = 0.0;
    for k in 1..=100 {
        ctl.integrate(dt);
        ctl.tick(k as f64 * dt).unwrap();
        let x = match ctl.value(xi) {
            Value::Scalar(x) => x,
            _ => unreachable!(),
        };
        assert!(x >= last_xi - 1e-9, "xi went back at tick {k}");
        last_xi = x;
    }
    let e1 = match ctl.value(contact) {
        Value::Scalar(x) => x,
        _ => unreachable!(),
    };
    assert!(e0 > 0.05, "the stand-in starts away from p*: {e0}");
    // First-order decay with K = 15 over 1 s would leave e^-15 of it; allow for the soft
    // trade-off with the other constraints and the chi speed bound.
    assert!(e1 < 0.2 * e0, "contact error {e0} -> {e1}");
    assert!(last_xi > 0.1, "xi advanced only to {last_xi}");
}

/// A constraint on an array of scalars is one scalar constraint per element, `name[i]`, with
/// the shared gain, weight and priority, per-element targets (an array, or one scalar for all)
/// and per-element bands.
#[test]
fn array_constraints_expand_per_element() {
    let t = load(
        "feature chi[3] = [0.1, 0.2, 0.3]\n\
         feature m[3] = 0\n\
         constraint pin: error chi = [1, 2, 3] gain 2 weight 0.5\n\
         constraint all: error chi = 4 gain 3 hard\n\
         constraint band: error chi target_lower [0, -inf, 1] target_upper 2 gain 1\n\
         constraint meas: model m measured chi = [7, 8, 9] gain 5\n\
         constraint go: velocity chi = [0.1, 0.2, 0.3]\n",
    );
    let ev = eval_outputs(&t, 0.0);
    let named = |prefix: &str| -> Vec<&tasl::task::Constraint> {
        t.task
            .constraints()
            .iter()
            .filter(|c| c.name().starts_with(&format!("{prefix}[")))
            .collect()
    };
    for prefix in ["pin", "all", "band", "meas", "go"] {
        let cs = named(prefix);
        let names: Vec<&str> = cs.iter().map(|c| c.name()).collect();
        assert_eq!(
            names,
            [0, 1, 2].map(|i| format!("{prefix}[{i}]")),
            "{prefix}"
        );
    }
    for (i, c) in named("pin").iter().enumerate() {
        let ConstraintKind::Error { expr, gain } = c.kind() else {
            panic!("pin is an error constraint")
        };
        assert_eq!(*gain, 2.0);
        assert_eq!(scalar(&ev, *expr), [0.1, 0.2, 0.3][i]);
        let Target::Equal(target) = c.target() else {
            panic!("equality target")
        };
        assert_eq!(scalar(&ev, *target), (i + 1) as f64);
        assert_eq!(scalar(&ev, c.weight().into()), 0.5);
        assert_eq!(c.priority(), Priority::Soft);
    }
    for c in named("all") {
        let Target::Equal(target) = c.target() else {
            panic!("equality target")
        };
        assert_eq!(scalar(&ev, *target), 4.0);
        assert_eq!(c.priority(), Priority::Hard);
    }
    let bands: Vec<_> = named("band")
        .iter()
        .map(|c| match c.target() {
            Target::Band { lower, upper } => (lower.clone(), upper.clone()),
            other => panic!("band expected, got {other:?}"),
        })
        .collect();
    assert_eq!(
        bands,
        [
            (vec![Some(0.0)], vec![Some(2.0)]),
            (vec![None], vec![Some(2.0)]),
            (vec![Some(1.0)], vec![Some(2.0)]),
        ]
    );
    for (i, c) in named("meas").iter().enumerate() {
        let ConstraintKind::Measurement {
            model,
            measurement,
            gain,
        } = c.kind()
        else {
            panic!("meas is a measurement constraint")
        };
        assert_eq!(*gain, 5.0);
        assert_eq!(scalar(&ev, *model), 0.0);
        assert_eq!(scalar(&ev, *measurement), [0.1, 0.2, 0.3][i]);
    }
    assert!(named("go")
        .iter()
        .all(|c| matches!(c.kind(), ConstraintKind::Velocity { .. })));
}

/// `arm.joints()` with array constraints, in closed loop on the Panda: a posture for every
/// joint (weight 1, K = 4), and for the last joint a conflicting lower band (weight 10, K = 2).
/// At rest the velocity QP balances 1·(q̇ + 4(q − 0.5)) + 10·(q̇ + 2(q − 0.6)) = 0 at q̇ = 0,
/// so q₇ → (4·0.5 + 20·0.6)/24 = 7/12, while every other joint reaches its posture.
#[test]
fn joint_array_posture_settles_where_the_weights_predict() {
    let t = load(
        "robot arm = urdf(\"../../urdf/panda.urdf\") initial [0, 0, 0, -1.5, 0, 1.5, 0.7]\n\
         let q = arm.joints()\n\
         constraint posture: error q = [0.1, -0.2, 0.3, -1.2, 0.2, 1.3, 0.5] gain 4\n\
         constraint wrist: error q[6] target_lower 0.6 gain 2 weight 10\n\
         bound velocity q in [-0.5, 0.5]\n",
    );
    let goal = [0.1, -0.2, 0.3, -1.2, 0.2, 1.3, 7.0 / 12.0];
    let mut ctl = Controller::new(t.task, &ControllerSettings::default()).unwrap();
    let dt = 0.002;
    for k in 0..4000 {
        ctl.tick(k as f64 * dt).unwrap();
        assert!(ctl.velocities().iter().all(|v| v.abs() <= 0.5 + 1e-9));
        ctl.integrate(dt);
    }
    // The regularization (1e-4 per joint) shifts the balance by about 1e-4 relative.
    for (i, (q, g)) in ctl.positions().iter().zip(goal).enumerate() {
        assert!((q - g).abs() < 1e-3, "joint {}: {q} vs {g}", i + 1);
    }
    assert!(
        (ctl.positions()[6] - 0.5).abs() > 0.05,
        "the band must pull q7 off 0.5"
    );
}

/// User functions are expanded at each call with their parameters bound to the arguments: one
/// definition serves scalars and vectors, calls nest, and a parameter shadows a global of the
/// same name only inside the body. `rpy` follows URDF (nalgebra's Euler angles are the same
/// convention, an independent implementation), `unit_x/y/z` are the columns of R.
#[test]
fn user_functions_rpy_and_unit_axes() {
    let t = load(
        "feature s = 0.25\n\
         let u = 100\n\
         let lerp(a, b, u) = a + u * (b - a)\n\
         let sq(x) = x * x\n\
         let dist2(p, q) = sq(norm(p - q))\n\
         output ls = lerp(1, 3, s)\n\
         output lv = lerp(vector(0, 0, 0), vector(4, -8, 2), s)\n\
         output d2 = dist2(vector(1, 2, 3), vector(0, 0, 0))\n\
         output g = u\n\
         let R = rpy(0.3, -0.4, 1.1)\n\
         output R = R\n\
         output ux = unit_x(R)\n\
         output uy = unit_y(R)\n\
         output uz = unit_z(R)\n",
    );
    let ev = eval_outputs(&t, 0.0);
    let vec = |n: &str| match ev.value(output(&t, n)) {
        Value::Vector(v) => v,
        v => panic!("{n} is not a vector: {v:?}"),
    };
    assert_eq!(scalar(&ev, output(&t, "ls")), 1.5);
    assert_eq!(vec("lv"), Vector3::new(1.0, -2.0, 0.5));
    assert!((scalar(&ev, output(&t, "d2")) - 14.0).abs() < 1e-12);
    // The global `u` is untouched by the parameter `u` of lerp.
    assert_eq!(scalar(&ev, output(&t, "g")), 100.0);
    let r = match ev.value(output(&t, "R")) {
        Value::Rotation(m) => m,
        v => panic!("not a rotation: {v:?}"),
    };
    let want = nalgebra::Rotation3::from_euler_angles(0.3, -0.4, 1.1).into_inner();
    assert!((r - want).norm() < 1e-14, "{r} vs {want}");
    for (i, n) in ["ux", "uy", "uz"].iter().enumerate() {
        assert!((vec(n) - want.column(i)).norm() < 1e-14, "{n}");
    }
    // The feature's derivative flows through the expansion: d lerp(1, 3, s)/ds = 2.
    let j = ev.jacobian(output(&t, "ls"));
    assert!((j[(0, 0)] - 2.0).abs() < 1e-14, "{j}");
}

/// The reference table of built-ins in docs/language.md is the checker's own table.
#[test]
fn docs_list_every_builtin() {
    let docs = std::fs::read_to_string(concat!(env!("TASL_ROOT"), "/docs/language.md"))
        .expect("docs/language.md");
    let table = tasl::lang::builtins_markdown();
    assert!(
        docs.contains(&table),
        "docs/language.md must contain the table of built-ins verbatim:\n{table}"
    );
}

/// A robot served from memory elaborates to the same task as the same URDF read from disk,
/// and a path the memory does not hold is a diagnostic that lists what it does hold.
#[test]
fn robots_come_from_memory_resources() {
    use tasl::lang::{load_source_with, MemoryResources};
    let src = "robot arm = urdf(\"arm.urdf\") initial [0.1, -1, 1, 0, 0, 0]\nlet tcp = arm.frame(\"tcp\")\noutput p = origin(tcp)\n";
    let urdf = std::fs::read_to_string(concat!(env!("TASL_ROOT"), "/urdf/ur5e.urdf"))
        .expect("urdf/ur5e.urdf");
    let memory = MemoryResources::new().with_robot("arm.urdf", &urdf);
    let from_memory =
        load_source_with(Path::new("t.task"), src, &memory, &[]).unwrap_or_else(|d| panic!("{d}"));
    let from_disk = load("robot arm = urdf(\"../../urdf/ur5e.urdf\") initial [0.1, -1, 1, 0, 0, 0]\nlet tcp = arm.frame(\"tcp\")\noutput p = origin(tcp)\n");
    assert_eq!(from_memory.joints, from_disk.joints);
    let (a, b) = (
        eval_outputs(&from_memory, 0.0),
        eval_outputs(&from_disk, 0.0),
    );
    assert_eq!(
        a.value(output(&from_memory, "p")),
        b.value(output(&from_disk, "p"))
    );

    let missing = load_source_with(
        Path::new("t.task"),
        "robot arm = urdf(\"other.urdf\")\n",
        &memory,
        &[],
    )
    .expect_err("other.urdf is not in memory");
    let text = missing.to_string();
    assert!(text.contains("cannot read URDF 'other.urdf'"), "{text}");
    assert!(
        text.contains("the resources in memory are: arm.urdf"),
        "{text}"
    );
}

/// Every diagnostic code is documented in docs/language.md.
#[test]
fn docs_list_every_diagnostic_code() {
    let docs = std::fs::read_to_string(concat!(env!("TASL_ROOT"), "/docs/language.md"))
        .expect("docs/language.md");
    for code in tasl::lang::Code::ALL {
        assert!(
            docs.contains(&format!("| `{code}` |")),
            "docs/language.md does not list {code}"
        );
    }
}
