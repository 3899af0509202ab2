//! The task builder (`tasl::task::builder`): shipped tasks built in code run bit for bit as
//! their `.task` text (the checker builds through the same functions), and bad input to the
//! builder is a clear error.

use std::f64::consts::PI;
use tasl::control::ControllerSettings;
use tasl::expr::{AnyExpr, Type, Value};
use tasl::lang::{load_task, LoadedTask};
use tasl::robot::RobotModel;
use tasl::task::builder::{Arith, BuildError, RobotId, RobotSpec, TaskBuilder};
use tasl::task::MonitorAction;

fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("TASL_ROOT"))
}

fn model(urdf: &str) -> RobotModel {
    RobotModel::from_file(root().join("urdf").join(urdf)).unwrap()
}

// The shipped tasks write 1.5708, not π/2: the same numbers, for the same run.
#[allow(clippy::approx_constant)]
const UR5E_HOME: [f64; 6] = [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0];

/// A UR5e task as the shipped ones start: `robot arm = urdf("../urdf/ur5e.urdf") initial
/// [0, -1.5708, 1.5708, -1.5708, -1.5708, 0]`.
fn ur5e(b: &mut TaskBuilder) -> RobotId {
    let spec = RobotSpec::new("arm", model("ur5e.urdf"))
        .with_path("../urdf/ur5e.urdf")
        .with_initial(&UR5E_HOME);
    b.robot(spec).unwrap()
}

/// `rot_x(pi) * rot_z(-pi / 2)`: the tool pointing down.
fn down(b: &mut TaskBuilder) -> AnyExpr {
    let pi = b.constant(PI);
    let rx = b.call("rot_x", &[pi.into()]).unwrap();
    let minus_pi = b.neg(pi).unwrap();
    let two = b.constant(2.0);
    let half = b.binary(Arith::Div, minus_pi, two).unwrap();
    let rz = b.call("rot_z", &[half]).unwrap();
    b.binary(Arith::Mul, rx, rz).unwrap()
}

/// tasks/move_to_pose.task, in code.
fn move_to_pose() -> LoadedTask {
    let mut b = TaskBuilder::new();
    let arm = ur5e(&mut b);
    let px = b.param("px", -0.35).unwrap();
    let py = b.param("py", 0.15).unwrap();
    let pz = b.param("pz", 0.25).unwrap();
    let yaw = b.param("yaw", 0.5).unwrap();
    let k = 3.0;
    b.param("k", k).unwrap();
    let tcp = b.link_frame(arm, "tcp").unwrap();
    let down = down(&mut b);
    let r_yaw = b.call("rot_z", &[yaw.into()]).unwrap();
    let rotation = b.binary(Arith::Mul, r_yaw, down).unwrap();
    let p = b
        .call("vector", &[px.into(), py.into(), pz.into()])
        .unwrap();
    let goal = b.call("frame", &[rotation, p]).unwrap();
    b.error("reach", tcp, k)
        .equal(goal)
        .weight(1.0)
        .add()
        .unwrap();

    let tcp_origin = b.call("origin", &[tcp.into()]).unwrap();
    let goal_origin = b.call("origin", &[goal]).unwrap();
    let d = b.binary(Arith::Sub, tcp_origin, goal_origin).unwrap();
    let position_error = b.call("norm", &[d]).unwrap();
    let goal_rotation = b.call("rotation", &[goal]).unwrap();
    let inv = b.call("inverse", &[goal_rotation]).unwrap();
    let tcp_rotation = b.call("rotation", &[tcp.into()]).unwrap();
    let dr = b.binary(Arith::Mul, inv, tcp_rotation).unwrap();
    let rv = b.call("rotvec", &[dr]).unwrap();
    let orientation_error = b.call("norm", &[rv]).unwrap();

    b.output("tcp_pose", tcp);
    b.output("position_error", position_error);
    b.output("orientation_error", orientation_error);
    let worst = b.call("max", &[position_error, orientation_error]).unwrap();
    let worst = worst.as_scalar().unwrap();
    b.monitor("reached", worst, Some(1e-5), None, MonitorAction::Exit)
        .unwrap();
    b.duration(8.0).unwrap();
    LoadedTask::from_code(b.build().unwrap(), "move_to_pose (code)")
}

/// tasks/laser_band.task, in code: a hard band, `initial_value`, `time`.
fn laser_band() -> LoadedTask {
    let mut b = TaskBuilder::new();
    let arm = ur5e(&mut b);
    let h = b.param("h", 0.1).unwrap();
    let (lo, hi) = (0.2, 0.3);
    b.param("lo", lo).unwrap();
    b.param("hi", hi).unwrap();
    let amp = b.param("amp", 0.15).unwrap();
    let tilt = b.param("tilt", 0.25).unwrap();
    let c = |b: &mut TaskBuilder, x: f64| AnyExpr::from(b.constant(x));
    let field = |b: &mut TaskBuilder, f: &str, e: AnyExpr| b.call(f, &[e]).unwrap();

    let tcp: AnyExpr = b.link_frame(arm, "tcp").unwrap().into();
    let p = field(&mut b, "origin", tcp);
    let rotation = field(&mut b, "rotation", tcp);
    let (zero, one) = (c(&mut b, 0.0), c(&mut b, 1.0));
    let ez = b.call("vector", &[zero, zero, one]).unwrap();
    let beam = b.binary(Arith::Mul, rotation, ez).unwrap();
    let pz = field(&mut b, "coord_z", p);
    let above = b.binary(Arith::Sub, pz, h).unwrap();
    let beam_z = field(&mut b, "coord_z", beam);
    let down_z = b.neg(beam_z).unwrap();
    let distance = b.binary(Arith::Div, above, down_z).unwrap();
    let down = down(&mut b);
    let p0 = field(&mut b, "initial_value", p);

    b.error("band", distance, 20.0)
        .band(lo, hi)
        .hard()
        .add()
        .unwrap();
    // bob: p.z = p0.z - 0.05 + amp * sin(1.5 * time)
    let p0z = field(&mut b, "coord_z", p0);
    let offset = c(&mut b, 0.05);
    let start = b.binary(Arith::Sub, p0z, offset).unwrap();
    let rate = c(&mut b, 1.5);
    let time = b.time();
    let phase = b.binary(Arith::Mul, rate, time).unwrap();
    let wave = field(&mut b, "sin", phase);
    let swing = b.binary(Arith::Mul, amp, wave).unwrap();
    let height = b.binary(Arith::Add, start, swing).unwrap();
    b.error("bob", pz, 5.0)
        .equal(height)
        .weight(1.0)
        .add()
        .unwrap();
    // hold_xy: vector(p.x, p.y, 0) = vector(p0.x, p0.y, 0)
    let (px, py) = (field(&mut b, "coord_x", p), field(&mut b, "coord_y", p));
    let (p0x, p0y) = (field(&mut b, "coord_x", p0), field(&mut b, "coord_y", p0));
    let xy = b.call("vector", &[px, py, zero]).unwrap();
    let xy0 = b.call("vector", &[p0x, p0y, zero]).unwrap();
    b.error("hold_xy", xy, 5.0)
        .equal(xy0)
        .weight(1.0)
        .add()
        .unwrap();
    // rock: tcp.rotation = rot_y(tilt * sin(0.7 * time)) * down
    let rate = c(&mut b, 0.7);
    let phase = b.binary(Arith::Mul, rate, time).unwrap();
    let wave = field(&mut b, "sin", phase);
    let angle = b.binary(Arith::Mul, tilt, wave).unwrap();
    let ry = field(&mut b, "rot_y", angle);
    let rocked = b.binary(Arith::Mul, ry, down).unwrap();
    b.error("rock", rotation, 5.0)
        .equal(rocked)
        .weight(0.1)
        .add()
        .unwrap();

    b.output("distance", distance);
    b.output("tcp_position", p);
    b.duration(10.0).unwrap();
    LoadedTask::from_code(b.build().unwrap(), "laser_band (code)")
}

/// tasks/joint_limits.task, in code: the limits and joint variables.
fn joint_limits() -> LoadedTask {
    let mut b = TaskBuilder::new();
    let spec = RobotSpec::new("arm", model("panda.urdf"))
        .with_initial(&[0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]);
    let arm = b.robot(spec).unwrap();
    let k = 2.0;
    b.param("k", k).unwrap();
    let limits = b.limits_mut();
    limits.position = true;
    limits.velocity = true;
    limits.gain = 10.0;
    let (_, q4) = b.joint(arm, "panda_joint4").unwrap();
    let (_, q6) = b.joint(arm, "panda_joint6").unwrap();
    let half = b.constant(0.5);
    b.error("pull4", q4, k)
        .equal(half)
        .weight(1.0)
        .add()
        .unwrap();
    let six = b.constant(0.6);
    let minus_six = b.neg(six).unwrap();
    b.error("pull6", q6, k)
        .equal(minus_six)
        .weight(1.0)
        .add()
        .unwrap();
    b.output("q4", q4);
    b.output("q6", q6);
    b.duration(4.0).unwrap();
    LoadedTask::from_code(b.build().unwrap(), "joint_limits (code)")
}

/// The trace, ticks and stop reason of `loaded` run in-process as `tasl run` runs it.
fn run(loaded: LoadedTask) -> crate::run_common::InProcessRun {
    crate::run_common::run_in_process(loaded, &ControllerSettings::default())
}

fn same_run_as_text(name: &str, built: LoadedTask) {
    let text = load_task(&root().join("tasks").join(format!("{name}.task")), &[])
        .unwrap_or_else(|d| panic!("{d}"));
    assert_eq!(built.joints, text.joints, "{name}: joints");
    assert_eq!(built.params, text.params, "{name}: params");
    assert_eq!(built.duration, text.duration, "{name}: duration");
    assert_eq!(
        built.task.constraints().len(),
        text.task.constraints().len(),
        "{name}: constraints"
    );
    let (a, b) = (run(built), run(text));
    assert!(a.ticks > 100, "{name}: {} ticks", a.ticks);
    assert_eq!(a.ticks, b.ticks, "{name}: ticks");
    assert_eq!(a.stop, b.stop, "{name}: stop reason");
    // Bit for bit: every cell of every row, as printed with all its digits.
    assert_eq!(a.trace.lines().count(), b.trace.lines().count(), "{name}");
    for (k, (x, y)) in a.trace.lines().zip(b.trace.lines()).enumerate() {
        assert_eq!(x, y, "{name}: trace row {k}");
    }
}

#[test]
fn move_to_pose_in_code_runs_as_its_text() {
    same_run_as_text("move_to_pose", move_to_pose());
}

#[test]
fn laser_band_in_code_runs_as_its_text() {
    same_run_as_text("laser_band", laser_band());
}

#[test]
fn joint_limits_in_code_runs_as_its_text() {
    same_run_as_text("joint_limits", joint_limits());
}

/// `e`'s message, which must contain every one of `parts`.
fn says(e: BuildError, parts: &[&str]) {
    let text = e.to_string();
    for p in parts {
        assert!(text.contains(p), "`{p}` missing from: {text}");
    }
}

#[test]
fn unknown_links_and_joints_are_clear_errors() {
    let mut b = TaskBuilder::new();
    let arm = ur5e(&mut b);
    says(
        b.link_frame(arm, "tcpp").unwrap_err(),
        &["unknown link 'tcpp' in robot 'arm'", "did you mean 'tcp'?"],
    );
    says(
        b.joint(arm, "elbow").unwrap_err(),
        &[
            "unknown joint 'elbow' in robot 'arm'",
            "did you mean 'elbow_joint'?",
        ],
    );
    // A joint of the URDF without a variable of its own.
    let mut b = TaskBuilder::new();
    let panda = b.robot(RobotSpec::new("arm", model("panda.urdf"))).unwrap();
    says(
        b.joint(panda, "panda_joint8").unwrap_err(),
        &["unknown joint 'panda_joint8'", "fixed or mimic joint"],
    );
    // Initial positions that are not one per joint.
    let spec = RobotSpec::new("other", model("ur5e.urdf")).with_initial(&[0.0; 5]);
    says(
        TaskBuilder::new().robot(spec).unwrap_err(),
        &["robot 'other' has 6 joints, but 5 initial positions are given"],
    );
    let again = RobotSpec::new("arm", model("ur5e.urdf"));
    says(
        b.robot(again).unwrap_err(),
        &["robot 'arm' is declared twice"],
    );
}

#[test]
fn type_mismatches_are_clear_errors() {
    let mut b = TaskBuilder::new();
    let arm = ur5e(&mut b);
    let tcp = b.link_frame(arm, "tcp").unwrap();
    let v = b.vector(nalgebra::Vector3::new(1.0, 0.0, 0.0));
    says(
        b.call("rot_z", &[v.into()]).unwrap_err(),
        &[
            "argument 1 (angle) of rot_z(angle)",
            "expected a scalar, found a vector",
        ],
    );
    says(
        b.call("rot_q", &[v.into()]).unwrap_err(),
        &["unknown function 'rot_q'"],
    );
    says(
        b.call("dot", &[v.into()]).unwrap_err(),
        &["dot(a, b) takes 2 argument(s), found 1"],
    );
    says(
        b.binary(Arith::Add, tcp, v).unwrap_err(),
        &["`+` on a frame", "found a vector"],
    );
    says(b.neg(tcp).unwrap_err(), &["unary `-`", "found a frame"]);
    // A scalar constrained to a frame, and a velocity constraint's target of the wrong type.
    let origin = b.call("origin", &[tcp.into()]).unwrap();
    let z = b.call("coord_z", &[origin]).unwrap();
    says(
        b.error("z", z, 1.0).equal(tcp).add().unwrap_err(),
        &["'z'", "frame"],
    );
    says(
        b.input("f", Value::zero(Type::Wrench), true).unwrap_err(),
        &["input 'f'", "wrench"],
    );
}

#[test]
fn bad_constraint_clauses_are_clear_errors() {
    let mut b = TaskBuilder::new();
    let arm = ur5e(&mut b);
    let (v, q) = b.joint(arm, "elbow_joint").unwrap();
    says(b.error("g", q, -1.0).add().unwrap_err(), &["'g'", "gain"]);
    says(
        b.error("h", q, 1.0).hard().weight(2.0).add().unwrap_err(),
        &["hard constraint 'h' has a weight"],
    );
    says(
        b.error("e", q, 1.0).band(0.3, 0.2).add().unwrap_err(),
        &["'e'", "0.3", "0.2"],
    );
    let target = b.constant(0.1);
    says(
        b.error("both", q, 1.0)
            .equal(target)
            .band(0.0, 1.0)
            .add()
            .unwrap_err(),
        &["constraint 'both' has both an equality target and a band"],
    );
    b.error("ok", q, 1.0).add().unwrap();
    says(
        b.error("ok", q, 1.0).add().unwrap_err(),
        &["constraint 'ok' is declared twice"],
    );
    b.velocity_bound(v, -1.0, 0.5).unwrap();
    says(
        b.velocity_bound(v, 0.6, 2.0).unwrap_err(),
        &["'elbow_joint'", "[0.6, 2]", "[-1, 0.5] before"],
    );
    says(
        b.param("nan", f64::NAN).unwrap_err(),
        &["parameter 'nan'", "finite"],
    );
    says(b.duration(0.0).unwrap_err(), &["the duration", "positive"]);
}

#[test]
fn two_robots_name_their_joints_as_the_text_does() {
    let text =
        load_task(&root().join("tasks/two_arms.task"), &[]).unwrap_or_else(|d| panic!("{d}"));
    let mut b = TaskBuilder::new();
    for r in &text.robots {
        b.robot(RobotSpec::new(r.name.clone(), r.model.clone()).with_base(&r.base))
            .unwrap();
    }
    let built = b.build().unwrap();
    assert_eq!(built.joints.len(), text.joints.len());
    let names =
        |j: &[(String, tasl::expr::VarId)]| j.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
    assert_eq!(names(&built.joints), names(&text.joints));
    for (a, b) in built.robots.iter().zip(&text.robots) {
        assert!((a.base.to_homogeneous() - b.base.to_homogeneous()).amax() < 1e-12);
        assert_eq!(names(&a.joints), names(&b.joints));
    }
}
