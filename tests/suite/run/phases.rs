//! `tasl run` on a task with phases (tasks/press_phases.task): the switch times against the
//! monitors' conditions recomputed from the trace's joint columns with the independent DH
//! kinematics, the phase column and summary.json's phase sequence, per-phase latching, and
//! command continuity across the switches.

use crate::run_common::*;
use std::path::Path;

/// The example's parameters (tasks/press_phases.task).
const DROP: f64 = 0.1;
const CLEARANCE: f64 = 0.005;
const DEPTH: f64 = 0.01;
const PRESS_TIME: f64 = 0.8;
const TOLERANCE: f64 = 0.001;
/// Its joint acceleration limit (rad/s²) and the run's control period (s).
const ACCELERATION: f64 = 4.0;
const DT: f64 = 0.001;

fn run(task: &Path, dir: &Path) -> (Trace, serde_json::Value) {
    let o = tasl_run(task, dir, &[]);
    assert!(
        o.status.success(),
        "tasl run failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    (Trace::read(dir), summary(dir))
}

/// The tcp height of each row, from the joint columns by the DH kinematics.
fn heights(t: &Trace) -> Vec<f64> {
    (0..t.rows.len())
        .map(|i| ur5e_tcp(&t.q(i, &UR5E_JOINTS)).1.z)
        .collect()
}

/// The row indices where the `phase` column changes, with the new phase.
fn switches(t: &Trace) -> Vec<(usize, String)> {
    let c = t.col("phase");
    let mut out = vec![(0, t.rows[0][c].clone())];
    for i in 1..t.rows.len() {
        if t.rows[i][c] != t.rows[i - 1][c] {
            out.push((i, t.rows[i][c].clone()));
        }
    }
    out
}

/// A numeric column whose cells may be empty (`None`).
fn series_or_empty(t: &Trace, name: &str) -> Vec<Option<f64>> {
    let c = t.col(name);
    t.rows
        .iter()
        .map(|r| (!r[c].is_empty()).then(|| r[c].parse().expect("a number")))
        .collect()
}

/// The largest joint velocity change from row `i - 1` to row `i`.
fn velocity_jump(t: &Trace, i: usize) -> f64 {
    UR5E_JOINTS
        .iter()
        .map(|j| {
            let c = t.col(&format!("qdot.{j}"));
            let (a, b): (f64, f64) = (
                t.rows[i - 1][c].parse().unwrap(),
                t.rows[i][c].parse().unwrap(),
            );
            (b - a).abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn press_phases_switch_when_the_monitors_say() {
    let dir = tempfile::tempdir().unwrap();
    let (t, s) = run(&root().join("tasks/press_phases.task"), dir.path());
    let time = t.series("time");
    let z = heights(&t);
    // The DH heights are the task's own tcp (so the conditions below are the monitors').
    for (i, zt) in t.series("tcp_z").iter().enumerate() {
        assert!((zt - z[i]).abs() < 1e-9, "row {i}: {zt} vs {}", z[i]);
    }
    let z0 = z[0];
    let surface = z0 - DROP;

    let sw = switches(&t);
    let names: Vec<&str> = sw.iter().map(|(_, p)| p.as_str()).collect();
    assert_eq!(names, ["approach", "press", "retract"]);
    let (press, retract) = (sw[1].0, sw[2].0);

    // approach -> press: the first row whose height is within the tolerance of the approach
    // goal (the monitor fires on that tick and the press rows drive its command).
    let expect_press = (0..z.len())
        .find(|&i| (z[i] - surface - CLEARANCE).abs() < TOLERANCE)
        .expect("the approach reaches its goal");
    assert_eq!(press, expect_press, "press entered at {}", time[press]);

    // press -> retract: the first press row with more than press_time since the entry.
    let expect_retract = (press..z.len())
        .find(|&i| time[i] - time[press] > PRESS_TIME)
        .expect("the press lasts");
    assert_eq!(
        retract, expect_retract,
        "retract entered at {}",
        time[retract]
    );

    // retract -> stop: the run ends on the first retract row back at the start height.
    let expect_stop = (retract..z.len())
        .find(|&i| (z[i] - z0).abs() < TOLERANCE)
        .expect("the retract gets back");
    assert_eq!(expect_stop, t.rows.len() - 1);
    assert_eq!(s["stop_reason"], "monitor:retract->stop");

    // The event column names the transition on the switching row.
    let ev = t.col("event");
    assert_eq!(t.rows[press][ev], "approach->press");
    assert_eq!(t.rows[retract][ev], "press->retract");

    // summary.json: the phase sequence with the entry times of the trace.
    let phases = s["phases"].as_array().expect("phases in summary.json");
    let seq: Vec<(&str, f64)> = phases
        .iter()
        .map(|p| (p["phase"].as_str().unwrap(), p["time_s"].as_f64().unwrap()))
        .collect();
    assert_eq!(
        seq,
        [
            ("approach", time[0]),
            ("press", time[press]),
            ("retract", time[retract])
        ]
    );

    // phase_time is the time since the entry; initial_value inside `press` is the height at
    // its entry, and the press output is empty outside the press.
    let since = series_or_empty(&t, "time_in_phase");
    for (i, x) in since.iter().enumerate() {
        let entry = sw.iter().rev().find(|(k, _)| *k <= i).unwrap().0;
        let want = time[i] - time[entry];
        assert!((x.unwrap() - want).abs() < 1e-9, "row {i}: {x:?} vs {want}");
    }
    let entry = series_or_empty(&t, "press_entry");
    for (i, e) in entry.iter().enumerate() {
        if (press..retract).contains(&i) {
            assert!((e.unwrap() - z[press]).abs() < 1e-12, "row {i}: {e:?}");
        } else {
            assert!(e.is_none(), "row {i}: press_entry outside the press: {e:?}");
        }
    }
    // The press went below where it started, toward entry − clearance − depth.
    let lowest = z[press..retract]
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    assert!(lowest < surface, "lowest {lowest}, surface {surface}");
    assert!(lowest > z[press] - CLEARANCE - DEPTH - 1e-6);
}

#[test]
fn the_command_is_continuous_across_the_switches() {
    let dir = tempfile::tempdir().unwrap();
    let (t, _) = run(&root().join("tasks/press_phases.task"), dir.path());
    let bound = ACCELERATION * DT;
    let sw = switches(&t);
    for &(k, ref phase) in &sw[1..] {
        // The switching row and the ramp after it.
        let window = k..(k + 200).min(t.rows.len());
        let largest = window
            .clone()
            .map(|i| velocity_jump(&t, i))
            .fold(0.0, f64::max);
        assert!(
            largest <= bound * (1.0 + 1e-9) + 1e-12,
            "entering {phase}: |Δq̇| {largest} > a·dt {bound}"
        );
        if phase == "press" {
            // The press asks for much more than one tick's change: the limit is what holds.
            assert!(
                largest > 0.99 * bound,
                "entering press: |Δq̇| only {largest}"
            );
        }
    }
}

/// Without acceleration limits the same switch jumps: the continuity above is the limits'
/// doing, not a property of the task.
#[test]
fn without_acceleration_limits_the_switch_jumps() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("tasks/press_phases.task")).unwrap();
    let urdf = root().join("urdf/ur5e.urdf");
    let text = text
        .replace("../urdf/ur5e.urdf", urdf.to_str().unwrap())
        .replace("limits acceleration 4", "limits acceleration off");
    let task = dir.path().join("press_unlimited.task");
    std::fs::write(&task, text).unwrap();
    let out = dir.path().join("out");
    let (t, _) = run(&task, &out);
    let sw = switches(&t);
    let press = sw.iter().find(|(_, p)| p == "press").expect("press").0;
    let jump = velocity_jump(&t, press);
    assert!(
        jump > 5.0 * ACCELERATION * DT,
        "the unlimited switch jumps only {jump}"
    );
}
