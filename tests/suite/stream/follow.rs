//! §2 replay: a camera-tracked tool trajectory retargeted by `tasl retarget` into a joint CSV,
//! replayed on the simulated UR5e by `tasl run tasks/follow_ur5e.task --follow`, puts the tool
//! back on the trajectory that made it.

use crate::run_common::{root, tasl_run, Trace};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::path::Path;
use tasl::robot::RobotModel;

const JOINTS: [&str; 6] = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
];

/// A smooth joint path over 2 s from rest (the source of the tool trajectory, not of the
/// replay).
fn path(t: f64) -> [f64; 6] {
    let base = [0.3, -1.4, 1.5, -1.6, -1.5, 0.2];
    let s = 0.5 * (1.0 - (std::f64::consts::PI * t).cos());
    let mut q = base;
    q[0] += 0.25 * s;
    q[1] += 0.15 * s;
    q[2] -= 0.2 * s;
    q[5] += 0.3 * s;
    q
}

#[test]
fn a_retargeted_trajectory_replayed_on_the_arm_follows_the_tool_trajectory() {
    let dir = tempfile::tempdir().unwrap();
    let model = RobotModel::from_file(root().join("urdf/ur5e.urdf")).unwrap();
    let tool0 = model.link_index("tool0").unwrap();
    // The camera sees the tool (10 cm beyond tool0) from a pose of its own.
    let camera_in_base = Isometry3::from_parts(
        Translation3::new(0.2, -0.4, 0.6),
        UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -0.2, 1.0)),
    );
    let tool_in_ee = Isometry3::translation(0.0, 0.0, 0.1);
    let fmt = |p: &Isometry3<f64>| {
        let (v, r) = (p.translation.vector, p.rotation.quaternion());
        format!("{},{},{},{},{},{},{}", v.x, v.y, v.z, r.i, r.j, r.k, r.w)
    };
    let h = 0.02;
    let n = 100;
    let mut tool_csv = String::from("t,px,py,pz,qx,qy,qz,qw\n");
    let mut tool_in_base = Vec::new();
    for k in 0..=n {
        let t = k as f64 * h;
        let ee = model.forward_kinematics(&path(t)).unwrap()[tool0];
        let tool = ee * tool_in_ee;
        tool_in_base.push(tool);
        tool_csv += &format!("{t},{}\n", fmt(&(camera_in_base.inverse() * tool)));
    }
    let tool_file = dir.path().join("tool.csv");
    std::fs::write(&tool_file, tool_csv).unwrap();
    let q_file = dir.path().join("robot.csv");
    let q0: Vec<String> = JOINTS
        .iter()
        .zip(path(0.0))
        .map(|(j, v)| format!("{j}={v}"))
        .collect();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tasl"))
        .current_dir(root())
        .arg("retarget")
        .arg(&tool_file)
        .arg("urdf/ur5e.urdf")
        .args(["--camera-in-task", &fmt(&camera_in_base)])
        .args(["--task-in-base", "0,0,0,0,0,0,1"])
        .args(["--tool-in-ee", &fmt(&tool_in_ee)])
        .args(["--q0", &q0.join(",")])
        .arg("-o")
        .arg(&q_file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    // Replay it from its first row.
    let text = std::fs::read_to_string(&q_file).unwrap();
    let first: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
    let start: Vec<String> = JOINTS
        .iter()
        .zip(&first[1..])
        .map(|(j, v)| format!("{j}={v}"))
        .collect();
    let run_dir = dir.path().join("run");
    let out = tasl_run(
        Path::new("tasks/follow_ur5e.task"),
        &run_dir,
        &[
            "--follow",
            q_file.to_str().unwrap(),
            "--q0",
            &start.join(","),
            "--duration",
            "2",
            "-q",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("warning: --follow"), "{stderr}");
    let trace = Trace::read(&run_dir);
    let time = trace.series("time");
    let cols: Vec<Vec<f64>> = ["tool0.x", "tool0.y", "tool0.z"]
        .iter()
        .map(|c| trace.series(c))
        .collect();
    let mut worst: f64 = 0.0;
    for (k, tool) in tool_in_base.iter().enumerate() {
        let t = k as f64 * h;
        let i = time.iter().position(|x| (x - t).abs() < 1e-9).unwrap();
        let ee = Vector3::new(cols[0][i], cols[1][i], cols[2][i]);
        let expect = (tool * tool_in_ee.inverse()).translation.vector;
        worst = worst.max((ee - expect).norm());
    }
    assert!(
        worst < 1e-4,
        "the replay is {worst} m off the tool trajectory"
    );
    eprintln!("replayed tool0 within {worst:.2e} m of the camera trajectory");
}

#[test]
fn follow_files_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.csv");
    for (text, says) in [
        ("t,q.elbow_joint\n0,1\n", "expected a header"),
        ("time,elbow\n0,1\n", "column `elbow`"),
        ("time,q.elbow_joint\n0,1\n0,2\n", "row 2 (line 3)"),
        ("time,q.elbow_joint\n0,x\n", "`x` is not a finite number"),
        ("time,q.knee\n0,1\n", "none of the inputs q_ref_JOINT"),
    ] {
        std::fs::write(&bad, text).unwrap();
        let out = tasl_run(
            Path::new("tasks/follow_ur5e.task"),
            dir.path(),
            &[
                "--follow",
                bad.to_str().unwrap(),
                "--duration",
                "0.01",
                "-q",
            ],
        );
        assert_eq!(out.status.code(), Some(1), "{text}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(says) && err.contains("bad.csv"),
            "{text}: {err}"
        );
    }
}
