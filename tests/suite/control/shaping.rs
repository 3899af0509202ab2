//! When the acceleration limits shape the motion (issue 29, section 2): the controller reports
//! each tick on which an acceleration or braking row bound a joint's command, `tasl run` counts
//! them per joint with the first time in summary.json and says so in one line, and `tasl
//! check` prints the limits in force with their values.
//!
//! The expected ticks are computed in closed form from the task: a velocity target `v` from
//! rest under `|q̇ₖ − q̇ₖ₋₁| ≤ a·dt` is reached after `⌈v / (a·dt)⌉` ticks, all but the last
//! of which lie on the acceleration row.

use crate::run_common::{root, stderr_of, summary, tasl_run};
use std::path::Path;
use std::process::Command;
use tasl::control::{Controller, ControllerSettings};
use tasl::expr::VarId;

const DT: f64 = 1e-3;
/// The acceleration limit of the tasks below (rad/s²): `a·dt = 0.01` rad/s per tick.
const A: f64 = 10.0;
/// The velocity target of the first joint: reached by the acceleration row after 45 ticks
/// at 0.01 rad/s each, the 46th (0.45 → 0.455) inside the row.
const TARGET: f64 = 0.455;
const RAMP_TICKS: u64 = 45;

/// The task, its URDF named by absolute path (so the file may live anywhere).
fn task(acceleration: &str) -> String {
    let urdf = root().join("urdf/ur5e.urdf");
    format!(
        "robot arm = urdf({urdf:?}) initial [0.1, -1.2, 1.3, -1.6, -1.5, 0.2]\n\
         limits acceleration {acceleration}\n\
         constraint turn: velocity arm.joints()[0] = {TARGET} weight 1\n"
    )
}

fn load(source: &str) -> tasl::lang::LoadedTask {
    tasl::lang::load_source(Path::new("test.task"), source, &root().join("tasks"), &[])
        .unwrap_or_else(|d| panic!("{d}"))
}

/// The shaped variables of each of `ticks` ticks, and the first joint's commands.
fn shaped_ticks(source: &str, ticks: usize) -> (Vec<Vec<VarId>>, Vec<f64>, VarId) {
    let loaded = load(source);
    let first = loaded.joints[0].1;
    let settings = ControllerSettings {
        // The test compares with the task's own optimum, which the damping would move
        // (it is on while the ramp leaves the demand unmet).
        damping: 0.0,
        ..ControllerSettings::default()
    };
    let mut ctrl = Controller::new(loaded.task, &settings).unwrap();
    let (mut shaped, mut qd) = (Vec::new(), Vec::new());
    for k in 0..ticks {
        let report = ctrl.tick(k as f64 * DT).unwrap();
        shaped.push(report.acceleration_shaped.clone());
        qd.push(ctrl.velocities()[first.index()]);
        ctrl.integrate(DT);
    }
    (shaped, qd, first)
}

#[test]
fn the_ramp_to_a_velocity_target_is_reported_tick_by_tick() {
    let (shaped, qd, first) = shaped_ticks(&task(&format!("{A}")), 200);
    // The task's optimum without the acceleration rows: the row against the regularization
    // (weight 1e-4) of the joint.
    let optimum = TARGET / (1.0 + 1e-4);
    for (k, (s, v)) in shaped.iter().zip(&qd).enumerate() {
        let on_ramp = (k as u64) < RAMP_TICKS;
        let expected = if on_ramp { vec![first] } else { Vec::new() };
        assert_eq!(s.as_slice(), expected, "tick {k}");
        if on_ramp {
            let expected = (k + 1) as f64 * A * DT;
            assert!((v - expected).abs() < 1e-12, "tick {k}: {v} vs {expected}");
        } else {
            assert!((v - optimum).abs() < 1e-9, "tick {k}: {v} vs {optimum}");
        }
    }
    // Without acceleration limits nothing is shaped and the first tick is the optimum.
    let (shaped, qd, _) = shaped_ticks(&task("off"), 5);
    assert!(shaped.iter().all(Vec::is_empty), "{shaped:?}");
    assert!((qd[0] - optimum).abs() < 1e-9);
}

/// A joint driven towards its position limit: the braking row takes over before the limit,
/// and the report names the joint on exactly the ticks where its command differs from what the
/// task and the velocity and position rows alone give (the joint's row is decoupled from the
/// others, so that is the task's optimum clamped to those rows' interval).
#[test]
fn the_braking_row_is_reported_where_it_slows_the_joint() {
    let pi = std::f64::consts::PI;
    // The elbow (limits ±π, π rad/s) 0.3 rad from its upper limit, asked for 1 rad/s; limit
    // gain 100 1/s, so that the braking row (√(2 a d) ≈ 1 rad/s at d = 0.05 rad) binds before
    // the position row (100 d).
    let source = format!(
        "robot arm = urdf(\"../urdf/ur5e.urdf\") initial [0.1, -1.2, {:.17}, -1.6, -1.5, 0.2]\n\
         limits acceleration {A} gain 100\n\
         constraint push: velocity arm.joints()[2] = 1 weight 1\n",
        pi - 0.3
    );
    let loaded = load(&source);
    let elbow = loaded.joints[2].1;
    let settings = ControllerSettings {
        damping: 0.0,
        ..ControllerSettings::default()
    };
    let mut ctrl = Controller::new(loaded.task, &settings).unwrap();
    let optimum: f64 = 1.0 / (1.0 + 1e-4);
    let (mut braking, mut free) = (0, 0);
    let mut previous = 0.0;
    for k in 0..1500 {
        let q = ctrl.positions()[elbow.index()];
        let plain = ((100.0 * (-pi - q)).max(-pi), (100.0 * (pi - q)).min(pi));
        let unshaped = optimum.clamp(plain.0, plain.1);
        let report = ctrl.tick(k as f64 * DT).unwrap();
        let shaped = report.acceleration_shaped.contains(&elbow);
        let v = ctrl.velocities()[elbow.index()];
        assert_eq!(
            shaped,
            (v - unshaped).abs() > 1e-9,
            "tick {k}: command {v}, without the acceleration rows {unshaped}"
        );
        if shaped && v < previous && v > 0.05 {
            braking += 1;
        }
        if !shaped {
            free += 1;
        }
        previous = v;
        ctrl.integrate(DT);
    }
    // From 1 rad/s to 0.05 rad/s at a·dt per tick.
    assert!(braking >= 90, "braking ticks {braking}");
    assert!(free > 100, "free ticks {free}");
    let q = ctrl.positions()[elbow.index()];
    assert!(q <= pi, "the elbow crossed its limit: {q}");
}

#[test]
fn tasl_run_counts_the_shaped_ticks_and_says_so_in_one_line() {
    let dir = std::env::temp_dir().join(format!("tasl_shaped_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let task_path = dir.join("shaped.task");
    for (acceleration, expected) in [(format!("{A}"), true), ("off".to_string(), false)] {
        std::fs::write(&task_path, task(&acceleration)).unwrap();
        let out = tasl_run(&task_path, &dir, &["--duration", "0.2"]);
        let stderr = stderr_of(&out);
        assert!(out.status.success(), "{stderr}");
        let s = summary(&dir);
        let line = format!(
            "acceleration limits shaped {RAMP_TICKS} ticks (shoulder_pan_joint from 0.000 s); \
             `limits acceleration off` for eTaSL's instantaneous response"
        );
        if expected {
            assert!(stderr.contains(&line), "{stderr}");
            let shaped = &s["acceleration_shaped"];
            assert_eq!(shaped["ticks"], RAMP_TICKS, "{s}");
            let joint = &shaped["joints"]["shoulder_pan_joint"];
            assert_eq!(joint["ticks"], RAMP_TICKS, "{s}");
            assert_eq!(joint["first_s"], 0.0, "{s}");
            assert_eq!(shaped["joints"].as_object().unwrap().len(), 1, "{s}");
        } else {
            assert!(!stderr.contains("acceleration limits shaped"), "{stderr}");
            assert!(s.get("acceleration_shaped").is_none(), "{s}");
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn tasl_check_prints_the_limits_in_force_with_their_values() {
    let dir = std::env::temp_dir().join(format!("tasl_check_limits_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("limits.task");
    let urdf = format!("{:?}", root().join("urdf/ur5e.urdf"));
    let check = |source: &str| {
        std::fs::write(&path, source.replace("UR5E", &urdf)).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_tasl"))
            .arg("check")
            .arg(&path)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", stderr_of(&out));
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    // The defaults: the UR5e's URDF gives every joint π rad/s, so a = π / 0.25 s.
    let default = check(
        "robot arm = urdf(UR5E)\n\
         constraint hold: error arm.joints() = [0, -1.2, 1.3, -1.6, -1.5, 0.2] gain 2\n",
    );
    assert!(
        default.contains(
            "joint limits: position on (margin 0, gain 10 1/s), velocity on, acceleration on \
             (v_max / 0.25 s)"
        ),
        "{default}"
    );
    assert!(
        default.contains("  shoulder_pan_joint: position [-6.2832, 6.2832], velocity 3.1416, acceleration 12.566"),
        "{default}"
    );
    assert!(
        default.contains(
            "  elbow_joint: position [-3.1416, 3.1416], velocity 3.1416, acceleration 12.566"
        ),
        "{default}"
    );
    // Given per joint, and off.
    let given = check(
        "robot arm = urdf(UR5E)\n\
         limits acceleration [1, 2, 3, 4, 5, 6.5] margin 0.01\n\
         constraint hold: error arm.joints() = [0, -1.2, 1.3, -1.6, -1.5, 0.2] gain 2\n",
    );
    assert!(given.contains("acceleration on (given)"), "{given}");
    assert!(
        given.contains(
            "  wrist_3_joint: position [-6.2732, 6.2732], velocity 3.1416, acceleration 6.5"
        ),
        "{given}"
    );
    let off = check(
        "robot arm = urdf(UR5E)\n\
         limits acceleration off velocity off\n\
         constraint hold: error arm.joints() = [0, -1.2, 1.3, -1.6, -1.5, 0.2] gain 2\n",
    );
    assert!(off.contains("velocity off, acceleration off"), "{off}");
    assert!(
        off.contains(
            "  shoulder_pan_joint: position [-6.2832, 6.2832], velocity -, acceleration -"
        ),
        "{off}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
