//! `tasl run` on tasks with two robots, on the built-in arm: each arm reaches its own goal,
//! checked by each URDF's kinematics alone composed with its base; the shipped two-arm example's
//! relative error decays at its gain; joints are named per robot in the trace and for `--q0`;
//! the MuJoCo backend refuses several robots.

use crate::run_common::*;
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use tasl::robot::RobotModel;

/// The tasks' `1.5708`, written as they write it (it is not π/2).
#[allow(clippy::approx_constant)]
const RIGHT_ANGLE: f64 = 1.5708;

fn iso(r: UnitQuaternion<f64>, p: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), r)
}

fn dh_tcp(q: &[f64]) -> Isometry3<f64> {
    let (r, p) = ur5e_tcp(q);
    Isometry3::from_parts(Translation3::from(p), UnitQuaternion::from_matrix(&r))
}

/// `frame(rot_axis(axis, angle), vector(x, y, z))` for a pose, in the task language.
fn frame_literal(f: &Isometry3<f64>) -> String {
    let (axis, angle) = f
        .rotation
        .axis_angle()
        .map(|(a, t)| (a.into_inner(), t))
        .unwrap_or((Vector3::z(), 0.0));
    let p = f.translation.vector;
    format!(
        "frame(rot_axis(vector({}, {}, {}), {}), vector({}, {}, {}))",
        axis[0], axis[1], axis[2], angle, p[0], p[1], p[2]
    )
}

fn ur5e_joints(robot: &str) -> Vec<String> {
    UR5E_JOINTS.iter().map(|j| format!("{robot}.{j}")).collect()
}

fn q_of(t: &Trace, row: usize, robot: &str) -> Vec<f64> {
    let names = ur5e_joints(robot);
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    t.q(row, &refs)
}

#[test]
fn two_robots_reach_goals_checked_against_each_urdf_fk() {
    // Bases at distinct, non-trivial poses (the left one tilted), goals in the world frame
    // made from reachable configurations by the independent DH kinematics.
    let (z, x) = (Vector3::z_axis(), Vector3::x_axis());
    let base_l = iso(
        UnitQuaternion::from_axis_angle(&z, 0.6) * UnitQuaternion::from_axis_angle(&x, 0.25),
        [-0.6, 0.1, 0.05],
    );
    let base_r = iso(UnitQuaternion::from_axis_angle(&z, -2.4), [0.65, -0.1, 0.0]);
    let goal_l = base_l * dh_tcp(&[0.3, -1.2, 1.3, -1.7, -1.4, 0.4]);
    let goal_r = base_r * dh_tcp(&[-0.2, -1.8, 1.7, -1.4, -1.7, -0.3]);
    let urdf = root().join("urdf/ur5e.urdf");
    let src = format!(
        r#"
const home = [0, -1.5708, 1.5708, -1.5708, -1.5708, 0]
robot left = urdf("{urdf}") base {bl} initial home
robot right = urdf("{urdf}") base {br} initial home
let goal_l = {gl}
let goal_r = {gr}
let l = left.frame("tcp")
let r = right.frame("tcp")
constraint reach_l: error l = goal_l gain 3
constraint reach_r: error r = goal_r gain 3
let el = max(norm(l.origin - goal_l.origin), norm(rotvec(inverse(goal_l.rotation) * l.rotation)))
let er = max(norm(r.origin - goal_r.origin), norm(rotvec(inverse(goal_r.rotation) * r.rotation)))
monitor reached: max(el, er) < 1e-7 => exit
duration 15
"#,
        urdf = urdf.display(),
        bl = frame_literal(&base_l),
        br = frame_literal(&base_r),
        gl = frame_literal(&goal_l),
        gr = frame_literal(&goal_r),
    );
    let dir = tempfile::tempdir().unwrap();
    let task = dir.path().join("reach.task");
    std::fs::write(&task, src).unwrap();
    let out_dir = dir.path().join("out");
    let out = tasl_run(&task, &out_dir, &[]);
    assert!(out.status.success(), "{}", stderr_of(&out));
    assert_eq!(summary(&out_dir)["stop_reason"], "monitor:reached");
    let t = Trace::read(&out_dir);
    let last = t.rows.len() - 1;
    let model = RobotModel::from_file(&urdf).unwrap();
    let tcp = model.link_index("tcp").unwrap();
    for (robot, base, goal) in [("left", base_l, goal_l), ("right", base_r, goal_r)] {
        let q = q_of(&t, last, robot);
        // The robot's own URDF kinematics, then the independent DH kinematics, each composed
        // with the robot's base.
        let urdf_pose = base * model.forward_kinematics(&q).unwrap()[tcp];
        let dh_pose = base * dh_tcp(&q);
        for (what, pose) in [("URDF FK", urdf_pose), ("DH FK", dh_pose)] {
            let dp = (pose.translation.vector - goal.translation.vector).norm();
            let dr = pose.rotation.angle_to(&goal.rotation);
            assert!(
                dp < 1e-6 && dr < 1e-6,
                "{robot} by {what}: {dp} m, {dr} rad"
            );
        }
        // The arm moved: the goal is not the start.
        let q0 = q_of(&t, 0, robot);
        let moved = q
            .iter()
            .zip(&q0)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(moved > 0.1, "{robot} moved {moved} rad");
    }
}

#[test]
fn two_arm_example_hold_error_decays_at_its_gain() {
    let dir = tempfile::tempdir().unwrap();
    let task = root().join("tasks/two_arms.task");
    let out = tasl_run(&task, dir.path(), &[]);
    assert!(out.status.success(), "{}", stderr_of(&out));
    let s = summary(dir.path());
    assert_eq!(s["stop_reason"], "monitor:handed_over", "{s}");
    assert_eq!(s["solver_failures"], 0);
    let t = Trace::read(dir.path());
    let time = t.series("time");
    let e = t.series("hold_position_error");
    let dt = time[1] - time[0];
    let k = 4.0; // k_rel in the task
                 // The hold is a hard constraint: ė = −K e from the first tick the acceleration limits
                 // leave it alone (they shape the start from rest). With explicit Euler at dt the closed
                 // form is e_n = e_m (1 − K dt)^(n−m), which the continuous e^(−K t) approaches.
    let m = time.iter().position(|&x| x >= 0.2).unwrap();
    let end = time.iter().position(|&x| x >= 3.0).unwrap();
    assert!(e[m] > 0.1, "the hold error starts large: {}", e[m]);
    let mut worst = 0.0f64;
    for n in m..=end {
        let discrete = e[m] * (1.0 - k * dt).powi((n - m) as i32);
        let rel = (e[n] / discrete - 1.0).abs();
        worst = worst.max(rel);
        // Explicit Euler's own departure from e^(−K t) is K² dt t / 2 (2 % at 2.8 s).
        let continuous = e[m] * (-k * (time[n] - time[m])).exp();
        let euler = 0.5 * k * k * dt * (time[n] - time[m]);
        assert!(
            (e[n] / continuous - 1.0).abs() < euler + 1e-3,
            "t = {}: {} vs e^(-Kt) {continuous}",
            time[n],
            e[n]
        );
    }
    eprintln!("hold error vs (1 − K dt)^n over [0.2, 3] s: worst relative {worst:e}");
    assert!(worst < 1e-3, "relative deviation {worst}");
    // The right tool ends where the hold puts it: 10 cm along the left tool's z, facing it,
    // by the independent DH kinematics from the trace's joint columns.
    let last = t.rows.len() - 1;
    let z = Vector3::z_axis();
    let base_l = iso(
        UnitQuaternion::from_axis_angle(&z, std::f64::consts::PI),
        [-0.7, 0.0, 0.0],
    );
    let base_r = iso(UnitQuaternion::identity(), [0.7, 0.0, 0.0]);
    let l = base_l * dh_tcp(&q_of(&t, last, "left"));
    let r = base_r * dh_tcp(&q_of(&t, last, "right"));
    let rel = l.inverse() * r;
    assert!((rel.translation.vector - Vector3::new(0.0, 0.0, 0.1)).norm() < 1e-5);
    let flip = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::PI);
    assert!(rel.rotation.angle_to(&flip) < 1e-5);
    let m: Matrix3<f64> = l.rotation.to_rotation_matrix().into_inner();
    assert!(
        (m.column(2) - Vector3::x()).norm() < 1e-4,
        "left tool z towards the right arm"
    );
}

#[test]
fn joints_are_named_per_robot_in_the_trace_and_for_q0() {
    let dir = tempfile::tempdir().unwrap();
    let task = root().join("tasks/two_arms.task");
    let out = tasl_run(
        &task,
        dir.path(),
        &["--duration", "0.01", "--q0", "right.elbow_joint=1.4"],
    );
    assert!(out.status.success(), "{}", stderr_of(&out));
    let t = Trace::read(dir.path());
    let mut expected = vec!["time".to_string()];
    for prefix in ["q", "qdot"] {
        for robot in ["left", "right"] {
            expected.extend(ur5e_joints(robot).iter().map(|j| format!("{prefix}.{j}")));
        }
    }
    assert_eq!(t.header[..25], expected[..]);
    assert_eq!(t.series("q.right.elbow_joint")[0], 1.4);
    assert_eq!(t.series("q.left.elbow_joint")[0], RIGHT_ANGLE);
    // A bare URDF name is not a joint of a two-robot task; the error says what is.
    let out = tasl_run(&task, dir.path(), &["--q0", "elbow_joint=1.4"]);
    assert!(!out.status.success());
    let err = stderr_of(&out);
    assert!(err.contains("left.elbow_joint"), "{err}");
}

#[test]
fn mujoco_refuses_several_robots_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let task = root().join("tasks/two_arms.task");
    let out = tasl_run(&task, dir.path(), &["--robot", "mujoco"]);
    assert!(!out.status.success());
    let err = stderr_of(&out);
    assert!(
        err.contains("MuJoCo backend runs a task with one robot")
            && err.contains("2 robots (left, right)"),
        "{err}"
    );
}

#[test]
fn a_network_robot_serving_both_arms_runs_the_two_arm_task_in_lockstep() {
    // `tasl robot-sim left=FILE right=FILE` serves both arms' joints under the task's names;
    // in lock-step the run is the built-in arm's, tick for tick.
    let start = [0.0, -RIGHT_ANGLE, RIGHT_ANGLE, 0.0, RIGHT_ANGLE, 0.0];
    let q0: Vec<String> = ["left", "right"]
        .iter()
        .flat_map(|r| {
            ur5e_joints(r)
                .into_iter()
                .zip(start)
                .map(|(j, x)| format!("{j}={x}"))
        })
        .collect();
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_tasl"));
    cmd.args([
        "robot-sim",
        "--listen",
        "127.0.0.1:0",
        "left=urdf/ur5e.urdf",
        "right=urdf/ur5e.urdf",
        "--q0",
        &q0.join(","),
    ]);
    let served = super::network::Served::start(cmd);
    let dir = tempfile::tempdir().unwrap();
    let task = root().join("tasks/two_arms.task");
    let (net, sim) = (dir.path().join("net"), dir.path().join("sim"));
    let extra = ["--duration", "0.5"];
    let o = tasl_run(
        &task,
        &net,
        &[&extra[..], &["--robot", &served.url(), "--lockstep"]].concat(),
    );
    assert!(o.status.success(), "{}", stderr_of(&o));
    let o = tasl_run(&task, &sim, &extra);
    assert!(o.status.success(), "{}", stderr_of(&o));
    let (a, b) = (Trace::read(&net), Trace::read(&sim));
    assert_eq!(a.header, b.header);
    assert_eq!(a.rows.len(), b.rows.len());
    for robot in ["left", "right"] {
        for j in ur5e_joints(robot) {
            for col in [format!("q.{j}"), format!("qdot.{j}")] {
                let (x, y) = (a.series(&col), b.series(&col));
                for (k, (u, v)) in x.iter().zip(&y).enumerate() {
                    assert!((u - v).abs() <= 1e-12, "{col} tick {k}: {u} vs {v}");
                }
            }
        }
    }
    // The right arm moved over the network.
    let q = a.series("q.right.shoulder_pan_joint");
    assert!((q[q.len() - 1] - q[0]).abs() > 1e-3);
}

#[test]
fn check_lists_each_robot_with_its_joints() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tasl"))
        .args(["check", "tasks/two_arms.task"])
        .current_dir(root())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr_of(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("variables: 12 (12 joints, 0 features)"),
        "{text}"
    );
    for robot in ["left", "right"] {
        let line = format!(
            "  robot {robot} (../urdf/ur5e.urdf): {}\n",
            ur5e_joints(robot).join(", ")
        );
        assert!(text.contains(&line), "{line} in\n{text}");
    }
}
