//! `tasl run` on tasks/press.task and tasks/slide.task: the normal force is recomputed from the
//! trace's joint columns by the independent DH kinematics and the stiffness model
//! F = k_e · (surface + radius − z_tcp), not read from the run's own sensor.

use crate::run_common::*;

const JOINTS: [&str; 6] = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
];
/// The table of both tasks: plane z = 0.35 m, k_e = 5000 N/m, a 5 mm ball at the tcp.
const SURFACE: f64 = 0.35;
const RADIUS: f64 = 0.005;
const K_E: f64 = 5000.0;

fn run(name: &str) -> (Trace, serde_json::Value) {
    let dir = tempfile::tempdir().unwrap();
    let out = tasl_run(&root().join("tasks").join(name), dir.path(), &["-q"]);
    assert!(
        out.status.success(),
        "{name}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    (Trace::read(dir.path()), summary(dir.path()))
}

fn normal_force(t: &Trace, i: usize) -> f64 {
    let (_, p) = ur5e_tcp(&t.q(i, &JOINTS));
    K_E * (SURFACE + RADIUS - p.z).max(0.0)
}

#[test]
fn press_holds_ten_newtons() {
    let (t, s) = run("press.task");
    assert_eq!(s["stop_reason"], "monitor:held", "{s}");
    let last = t.rows.len() - 1;
    let f = normal_force(&t, last);
    eprintln!("press: {f:.4} N at the end (DH + stiffness model)");
    assert!((f - 10.0).abs() < 0.06, "normal force {f}");
}

#[test]
fn slide_keeps_the_normal_force_along_the_path() {
    let (t, s) = run("slide.task");
    assert_eq!(s["stop_reason"], "monitor:done", "{s}");
    let time = t.series("time");
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (i, &ti) in time.iter().enumerate() {
        if ti >= 3.0 {
            let f = normal_force(&t, i);
            lo = lo.min(f);
            hi = hi.max(f);
        }
    }
    let (_, p0) = ur5e_tcp(&t.q(0, &JOINTS));
    let (_, p1) = ur5e_tcp(&t.q(t.rows.len() - 1, &JOINTS));
    eprintln!(
        "slide: normal force in [{lo:.4}, {hi:.4}] N while sliding {:.4} m",
        p1.x - p0.x
    );
    assert!(
        lo > 9.5 && hi < 10.5,
        "normal force left [9.5, 10.5]: [{lo}, {hi}]"
    );
    assert!(p1.x - p0.x > 0.08 - 1e-3, "slid {}", p1.x - p0.x);
}

/// tasks/panda_press.task in the built-in world: the Panda presses the declared box through a
/// 0.5 kg tool the task compensates with `tool_weight`; free space reads zero and the goal
/// monitor (10 N within 0.05 N after 3 s) ends the run. The same task runs in MuJoCo
/// (tests/suite/mujoco_tasks.rs).
#[test]
fn panda_press_compensates_its_tool_and_reaches_ten_newtons() {
    let (t, s) = run("panda_press.task");
    assert_eq!(s["stop_reason"], "monitor:held", "{s}");
    let time = t.series("time");
    let f = t.series("f_normal");
    let free = time
        .iter()
        .zip(&f)
        .filter(|(t, _)| **t < 0.9)
        .fold(0.0f64, |m, (_, f)| m.max(f.abs()));
    assert!(free < 1e-9, "free-space compensated reading {free} N");
    assert!((f.last().unwrap() - 10.0).abs() < 0.05);
}
