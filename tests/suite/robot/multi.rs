//! Several robots in one task: each robot's link frames are its base composed with its own
//! URDF forward kinematics, the Jacobian of a pose relating two robots has both robots' columns
//! (checked by central differences), and two robots from one URDF get their own variables.
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::f64::consts::PI;
use std::path::Path;
use tasl::control::{Controller, ControllerSettings};
use tasl::expr::{AnyExpr, Evaluator, Value};
use tasl::lang::{load_source, LoadedTask};
use tasl::robot::RobotModel;
use tasl::support::random::SplitMix64 as Rng;

fn load(src: &str) -> LoadedTask {
    let dir = Path::new(env!("TASL_ROOT")).join("urdf");
    load_source(Path::new("two.task"), src, &dir, &[])
        .unwrap_or_else(|d| panic!("{}", d.render(false)))
}

fn output(t: &LoadedTask, name: &str) -> AnyExpr {
    t.task
        .outputs()
        .iter()
        .find(|o| o.name == name)
        .unwrap()
        .expr
}

fn frame(v: Value) -> Isometry3<f64> {
    let Value::Frame { rotation, origin } = v else {
        panic!("not a frame: {v:?}")
    };
    Isometry3::from_parts(
        Translation3::from(origin),
        UnitQuaternion::from_matrix(&rotation),
    )
}

/// A configuration of every joint of the task, uniform in its limits (±π without).
fn random_q(t: &LoadedTask, rng: &mut Rng) -> Vec<f64> {
    t.task
        .graph()
        .variables()
        .iter()
        .map(|v| {
            let (lo, hi) = v.position_limits.unwrap_or((-PI, PI));
            rng.range(lo.max(-PI), hi.min(PI))
        })
        .collect()
}

const TWO: &str = r#"
robot left = urdf("ur5e.urdf") base frame(rot_z(0.7) * rot_x(0.3), vector(0.1, -0.6, 0.2))
robot right = urdf("panda.urdf") base frame(rot_y(-0.4) * rot_z(2.5), vector(0.2, 0.5, -0.1))
let l = left.frame("tool0")
let r = right.frame("panda_hand")
output l = l
output r = r
output relative = inverse(l) * r
"#;

fn bases() -> [Isometry3<f64>; 2] {
    let iso = |r: UnitQuaternion<f64>, p: Vector3<f64>| Isometry3::from_parts(p.into(), r);
    let (x, y, z) = (Vector3::x_axis(), Vector3::y_axis(), Vector3::z_axis());
    [
        iso(
            UnitQuaternion::from_axis_angle(&z, 0.7) * UnitQuaternion::from_axis_angle(&x, 0.3),
            Vector3::new(0.1, -0.6, 0.2),
        ),
        iso(
            UnitQuaternion::from_axis_angle(&y, -0.4) * UnitQuaternion::from_axis_angle(&z, 2.5),
            Vector3::new(0.2, 0.5, -0.1),
        ),
    ]
}

#[test]
fn each_robot_frame_is_its_base_composed_with_its_own_urdf_fk() {
    let t = load(TWO);
    assert_eq!(t.robots.len(), 2);
    assert!(t.robot.is_none(), "`robot` is the only robot's model");
    let urdf = Path::new(env!("TASL_ROOT")).join("urdf");
    let models = [
        RobotModel::from_file(urdf.join("ur5e.urdf")).unwrap(),
        RobotModel::from_file(urdf.join("panda.urdf")).unwrap(),
    ];
    let links = ["tool0", "panda_hand"];
    let outputs = [output(&t, "l"), output(&t, "r")];
    let bases = bases();
    for (k, r) in t.robots.iter().enumerate() {
        // The base the checker reports is the one written.
        assert!(
            (r.base.to_homogeneous() - bases[k].to_homogeneous())
                .abs()
                .max()
                < 1e-15
        );
        assert_eq!(r.joints.len(), models[k].dof());
    }
    let graph = t.task.graph();
    let mut ev = Evaluator::for_all(graph);
    let mut rng = Rng::new(7);
    let (mut worst_p, mut worst_j) = (0.0f64, 0.0f64);
    for _ in 0..30 {
        let q = random_q(&t, &mut rng);
        ev.set_positions(&q);
        ev.evaluate(graph, 0.0);
        for k in 0..2 {
            let model = &models[k];
            let robot = &t.robots[k];
            let qk: Vec<f64> = robot.joints.iter().map(|(_, v)| q[v.index()]).collect();
            let link = model.link_index(links[k]).unwrap();
            let own = model.forward_kinematics(&qk).unwrap()[link];
            let want = bases[k] * own;
            let got = frame(ev.value(outputs[k]));
            worst_p = worst_p.max((got.to_homogeneous() - want.to_homogeneous()).abs().max());
            // Jacobian: the URDF's own (root axes), rotated into the world by the base; zero
            // in the other robot's columns.
            let jn = model.jacobian(&qk, link).unwrap();
            let jg = ev.jacobian(outputs[k]);
            let rb = bases[k].rotation.to_rotation_matrix().into_inner();
            for (c, v) in t.task.graph().variables().iter().enumerate() {
                let col = robot.joints.iter().position(|(_, var)| var.index() == c);
                let expect: [f64; 6] = match col {
                    Some(j) => {
                        let lin = rb * jn.fixed_view::<3, 1>(0, j);
                        let ang = rb * jn.fixed_view::<3, 1>(3, j);
                        [lin[0], lin[1], lin[2], ang[0], ang[1], ang[2]]
                    }
                    None => [0.0; 6],
                };
                for (row, e) in expect.iter().enumerate() {
                    let d = (jg[(row, c)] - e).abs();
                    assert!(
                        d < 1e-9,
                        "robot {k}, column {} ({}), row {row}: {d}",
                        c,
                        v.name
                    );
                    worst_j = worst_j.max(d);
                }
            }
        }
    }
    eprintln!("base ∘ FK: pose {worst_p:e}, jacobian {worst_j:e}");
    assert!(worst_p < 1e-12, "pose differs by {worst_p}");
}

#[test]
fn relative_pose_jacobian_of_two_robots_matches_central_differences() {
    let t = load(TWO);
    let rel = output(&t, "relative");
    let graph = t.task.graph();
    let mut ev = Evaluator::for_all(graph);
    let mut rng = Rng::new(11);
    let h = 1e-6;
    let mut worst = 0.0f64;
    for _ in 0..20 {
        let q = random_q(&t, &mut rng);
        ev.set_positions(&q);
        ev.evaluate(graph, 0.0);
        let jg = ev.jacobian(rel);
        assert_eq!(jg.ncols(), 13, "6 UR5e + 7 Panda joints");
        let mut at = |x: &[f64]| {
            ev.set_positions(x);
            ev.evaluate(graph, 0.0);
            frame(ev.value(rel))
        };
        for c in 0..q.len() {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[c] += h;
            qm[c] -= h;
            let (fp, fm) = (at(&qp), at(&qm));
            // Linear rows: d(origin)/dq; angular rows: ω with dR = [ω]× R, world axes.
            let v = (fp.translation.vector - fm.translation.vector) / (2.0 * h);
            let w = (fp.rotation * fm.rotation.inverse()).scaled_axis() / (2.0 * h);
            let fd = [v[0], v[1], v[2], w[0], w[1], w[2]];
            for (row, x) in fd.iter().enumerate() {
                let d = (jg[(row, c)] - x).abs();
                worst = worst.max(d);
                assert!(
                    d < 1e-6,
                    "column {c} row {row}: graph {} vs FD {x}",
                    jg[(row, c)]
                );
            }
        }
        // Both robots move the relative pose.
        assert!(jg.columns(0, 6).abs().max() > 1e-3 && jg.columns(6, 7).abs().max() > 1e-3);
    }
    eprintln!("relative pose Jacobian vs central differences: {worst:e}");
}

#[test]
fn two_robots_from_one_urdf_get_their_own_variables() {
    let t = load(
        r#"
robot left = urdf("ur5e.urdf") initial [0, -1.5708, 1.5708, -1.5708, -1.5708, 0]
robot right = urdf("ur5e.urdf") base frame(rot_z(pi), vector(1.2, 0, 0)) initial [0.1, -1.4, 1.5, -1.6, -1.5, 0.2]
let tcp = left.frame("tcp")
constraint reach: error tcp.origin = vector(-0.3, 0.2, 0.3) gain 2
"#,
    );
    let names: Vec<&str> = t.joints.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names.len(), 12);
    assert_eq!(names[0], "left.shoulder_pan_joint");
    assert_eq!(names[6], "right.shoulder_pan_joint");
    assert_eq!(names[11], "right.wrist_3_joint");
    let mut vars: Vec<usize> = t.joints.iter().map(|(_, v)| v.index()).collect();
    vars.dedup();
    assert_eq!(vars.len(), 12, "distinct variables");
    for (name, v) in &t.joints {
        assert_eq!(&t.task.graph().variables()[v.index()].name, name);
    }
    let right: Vec<usize> = t.robots[1].joints.iter().map(|(_, v)| v.index()).collect();
    let mut ctl = Controller::new(t.task, &ControllerSettings::default()).unwrap();
    let q_right0: Vec<f64> = right.iter().map(|&c| ctl.positions()[c]).collect();
    assert_eq!(q_right0, [0.1, -1.4, 1.5, -1.6, -1.5, 0.2]);
    let mut left_moved = 0.0f64;
    for n in 0..200 {
        ctl.tick(n as f64 * 1e-3).unwrap();
        let qd = ctl.velocities();
        // Only the regularization acts on the right arm: its velocities stay exactly zero.
        for &c in &right {
            assert_eq!(qd[c], 0.0, "tick {n}: right joint {c} moves at {}", qd[c]);
        }
        left_moved = left_moved.max(qd[..6].iter().fold(0.0f64, |m, x| m.max(x.abs())));
        ctl.integrate(1e-3);
    }
    assert!(left_moved > 0.05, "the left arm moves ({left_moved} rad/s)");
    let q_right: Vec<f64> = right.iter().map(|&c| ctl.positions()[c]).collect();
    assert_eq!(q_right, q_right0);
}

#[test]
fn self_distances_are_per_robot_and_cross_robot_distances_see_both_bases() {
    // The right arm's self-distances are its own links' (not the left arm's, which has the
    // same link names) and do not depend on its base: they equal a one-robot task's at the
    // same joint positions.
    let q = [0.4, -0.6, 0.3, -2.0, 0.2, 1.6, 0.5];
    let one = load(&format!(
        "robot arm = urdf(\"../tests/data/proximity/panda_spheres.urdf\") initial {q:?}\noutput d = self_distances(arm, 0.3)\n"
    ));
    let two = load(&format!(
        "robot left = urdf(\"../tests/data/proximity/panda_spheres.urdf\")\nrobot right = urdf(\"../tests/data/proximity/panda_spheres.urdf\") base frame(rot_z(2), vector(0.8, 0.3, 0.1)) initial {q:?}\n\
         output d = self_distances(right, 0.3)\n\
         output far = distance(left.link(\"panda_link7\"), right.link(\"panda_link7\"))\n\
         let a = left.frame(\"panda_link7\")\nlet b = right.frame(\"panda_link7\")\noutput gap = norm(a.origin - b.origin)\n"
    ));
    // Outputs at the initial joint positions (an array output is `d[0]`, `d[1]`, ...).
    let value = |t: &LoadedTask, name: &str| -> Vec<f64> {
        let graph = t.task.graph();
        let mut ev = Evaluator::for_all(graph);
        let q0: Vec<f64> = graph.variables().iter().map(|v| v.initial).collect();
        ev.set_positions(&q0);
        ev.evaluate(graph, 0.0);
        let prefix = format!("{name}[");
        let o: Vec<_> = t
            .task
            .outputs()
            .iter()
            .filter(|o| o.name == name || o.name.starts_with(&prefix))
            .collect();
        assert!(!o.is_empty(), "no output {name}");
        o.iter()
            .map(|o| match ev.value(o.expr) {
                Value::Scalar(x) => x,
                v => panic!("{v:?}"),
            })
            .collect()
    };
    let (d1, d2) = (value(&one, "d"), value(&two, "d"));
    assert!(!d1.is_empty());
    assert_eq!(d1.len(), d2.len());
    for (a, b) in d1.iter().zip(&d2) {
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }
    // The two wrists are apart by about their origins' distance less their radii.
    let (far, gap) = (value(&two, "far")[0], value(&two, "gap")[0]);
    assert!(gap > 0.3, "the wrists are apart ({gap} m)");
    assert!(
        far > 0.0 && far < gap,
        "distance {far} m, origins {gap} m apart"
    );
}
