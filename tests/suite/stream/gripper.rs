//! The dual-mode gripper in the run loop (`tasl run --gripper`): its targets streamed, its
//! force from an input channel (a simulated compliant object, or a replayed sensor), at 25 Hz
//! inside a 1 kHz loop; the switch into force control and back.

use crate::run_common::{root, tasl_run, Trace};
use std::path::Path;

/// gripper.csv as rows of (time, mode, target width, target force, measured force, command,
/// width).
fn records(dir: &Path) -> Vec<(f64, String, [f64; 5])> {
    let text = std::fs::read_to_string(dir.join("gripper.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "time,mode,target_width,target_force,measured_force,width_command,width"
    );
    lines
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            let n = |i: usize| c[i].parse::<f64>().unwrap();
            (n(0), c[1].to_string(), [n(2), n(3), n(4), n(5), n(6)])
        })
        .collect()
}

const STREAM: &str = "tasks/streams/grip.jsonl";

fn run(dir: &Path, extra: &[&str]) -> Vec<(f64, String, [f64; 5])> {
    let mut args = vec![
        "--gripper",
        "left_finger_joint",
        "--gripper-scale",
        "2",
        "--stream-file",
        STREAM,
        "--stream-timeout",
        "10",
        "-q",
    ];
    args.extend_from_slice(extra);
    let out = tasl_run(&root().join("tasks/grip.task"), dir, &args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    records(dir)
}

#[test]
fn the_gripper_closes_on_a_compliant_object_switches_to_force_control_and_releases() {
    let dir = tempfile::tempdir().unwrap();
    let (w_obj, k) = (0.03, 2000.0);
    let r = run(dir.path(), &["--grip-object", "0.03,2000"]);
    // 25 Hz inside the 1 kHz loop: one update every 40 ms over the 4 s run.
    for pair in r.windows(2) {
        assert!(
            (pair[1].0 - pair[0].0 - 0.04).abs() < 1e-9,
            "update at {}",
            pair[1].0
        );
    }
    assert!((r.len() as f64 - 100.0).abs() <= 1.0, "{} updates", r.len());
    // The measured force is the object's spring at the width measured one tick before (the
    // controller reads the channel as the task saw it at the last tick).
    let trace = Trace::read(dir.path());
    let (time, width) = (trace.series("time"), trace.series("width"));
    for (t, _, v) in &r {
        let i = time
            .iter()
            .position(|x| (x - (t - 0.001)).abs() < 1e-9)
            .unwrap();
        let expect = -k * (w_obj - width[i]).max(0.0);
        assert!(
            (v[2] - expect).abs() < 1e-9 * k,
            "t = {t}: {} vs {expect}",
            v[2]
        );
    }
    // The command never jumps, across both switches: at most max_speed · period per update.
    let step = 0.05 * 0.04;
    let worst = r
        .windows(2)
        .map(|p| (p[1].2[3] - p[0].2[3]).abs())
        .fold(0.0, f64::max);
    assert!(worst <= step + 1e-12, "command step {worst} > {step}");
    // Into force control once target and measured force are both below -0.5 N.
    let switch = r
        .iter()
        .position(|x| x.1 == "force")
        .expect("force control");
    let (t_switch, _, v) = &r[switch];
    assert!(v[1] < -0.5 && v[2] < -0.5, "at the switch: {v:?}");
    assert!(
        r[switch - 1].2[2] >= -0.5,
        "the previous update had no contact"
    );
    // Within 0.5 s of the switch the force is within 5 % of -5 N and stays there until the
    // release at 2.5 s; the overshoot is below 5 %.
    let held: Vec<f64> = r
        .iter()
        .filter(|x| x.0 > t_switch + 0.5 && x.0 < 2.5)
        .map(|x| x.2[2])
        .collect();
    assert!(held.len() > 20);
    assert!(held.iter().all(|f| (f + 5.0).abs() < 0.25), "{held:?}");
    let peak = r
        .iter()
        .filter(|x| x.0 < 2.5)
        .map(|x| x.2[2])
        .fold(0.0, f64::min);
    assert!(peak > -5.25, "overshoot to {peak} N");
    // Released: back to position control, opening to 6 cm.
    let last = r.last().unwrap();
    assert_eq!(last.1, "position");
    assert!((last.2[4] - 0.06).abs() < 1e-6, "width {}", last.2[4]);
    assert!(r.iter().filter(|x| x.0 > 2.55).all(|x| x.1 == "position"));
    // The trace's width (the mimic pair's joint) agrees with the gripper's record.
    assert!((trace.last("width") - last.2[4]).abs() < 1e-3);
    eprintln!(
        "switch at {t_switch:.3} s, peak {peak:.3} N, |f + 5| ≤ {:.3} N from 0.5 s after it",
        held.iter().map(|f| (f + 5.0).abs()).fold(0.0, f64::max)
    );
}

/// The measured force from a replayed sensor channel instead: a contact read at 1.0 s switches
/// the controller into force control at its next update.
#[test]
fn the_measured_force_comes_from_an_input_channel() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("finger.csv");
    std::fs::write(&csv, "time,grip_force_measured\n0,0\n1.0,-6\n").unwrap();
    let r = run(
        dir.path(),
        &["--inputs", csv.to_str().unwrap(), "--duration", "2"],
    );
    let switch = r
        .iter()
        .position(|x| x.1 == "force")
        .expect("force control");
    let t = r[switch].0;
    assert!(t > 1.0 && t <= 1.0 + 0.04 + 0.002, "switched at {t}");
    assert_eq!(r[switch].2[2], -6.0);
    // A grip stronger than asked (-6 N against -5 N) opens the gripper: e = f_d - f̂ > 0.
    assert!(r.last().unwrap().2[3] > r[switch].2[3]);
}

#[test]
fn gripper_options_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let out = tasl_run(
        &root().join("tasks/grip.task"),
        dir.path(),
        &["--gripper", "no_such_joint", "--duration", "0.01", "-q"],
    );
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no_such_joint") && err.contains("left_finger_joint"),
        "{err}"
    );
    let out = tasl_run(
        &root().join("tasks/admittance.task"),
        dir.path(),
        &["--gripper", "wrist_1_joint", "--duration", "0.01", "-q"],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("scalar input `grip_width`"), "{err}");
}
