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

/// Two phases whose hard velocity rows contradict each other (s rises at 1, s falls at 1): the
/// run is feasible only if the inactive phase's rows take no part. A common monitor's event
/// sends `down` back to `up`, and fires at the start too, where `up` has no transition on it.
const SEESAW: &str = "feature s = 0
monitor low: s < 0.1 => event low
phase up { constraint rise: velocity s = 1 hard }
phase down { constraint fall: velocity s = -1 hard
             output falling = 1 }
transition up -> down when s > 0.5
transition down -> up on low
duration 2
";

/// The seesaw by hand: explicit Euler at 1 ms, the monitors as docs/language.md says
/// (edge-triggered, a phase's own monitor starts inside its band on entry, the switch is
/// the firing tick's). Returns (phase name, s velocity) per tick.
fn seesaw_by_hand(ticks: usize) -> Vec<(&'static str, f64)> {
    let (mut s, mut up) = (0.0_f64, true);
    let mut low_inside = true;
    let mut high_inside = true;
    let mut out = Vec::new();
    for _ in 0..ticks {
        let low_fires = low_inside && s < 0.1;
        low_inside = s >= 0.1;
        if up {
            let high_fires = high_inside && s > 0.5;
            high_inside = s <= 0.5;
            if high_fires {
                up = false;
            }
        } else if low_fires {
            up = true;
            high_inside = true;
        }
        let v = if up { 1.0 } else { -1.0 };
        out.push((if up { "up" } else { "down" }, v));
        s += 0.001 * v;
    }
    out
}

#[test]
fn inactive_phase_rows_take_no_part_with_either_solver() {
    use tasl::solver::{SolverKind, SolverSettings};
    for backend in [SolverKind::Fast, SolverKind::Clarabel] {
        let loaded = tasl::lang::load_source(Path::new("seesaw.task"), SEESAW, Path::new("."), &[])
            .expect("loads");
        let settings = tasl::control::ControllerSettings {
            solver: SolverSettings {
                backend,
                ..SolverSettings::default()
            },
            ..Default::default()
        };
        let run = run_in_process(loaded, &settings);
        let mut lines = run.trace.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
        let (ph, sdot, falling) = (col("phase"), col("s.dot"), col("falling"));
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        let expect = seesaw_by_hand(rows.len());
        let mut switches = 0;
        for (i, (r, (phase, v))) in rows.iter().zip(&expect).enumerate() {
            assert_eq!(r[ph], *phase, "{backend:?} row {i}");
            let got: f64 = r[sdot].parse().unwrap();
            assert!(
                (got - v).abs() < 1e-6,
                "{backend:?} row {i}: ṡ {got}, want {v}"
            );
            assert_eq!(r[falling].is_empty(), *phase == "up", "{backend:?} row {i}");
            switches += usize::from(i > 0 && expect[i - 1].0 != *phase);
        }
        assert!(switches >= 4, "only {switches} switches");
        assert_eq!(run.stop, "duration");
    }
}

/// A tick allocates nothing with phases either, the switching ticks aside (a firing monitor
/// names its event).
#[test]
fn phased_ticks_do_not_allocate() {
    use crate::alloc_count::{ALLOCATIONS, COUNTING};
    let loaded = tasl::lang::load_source(Path::new("seesaw.task"), SEESAW, Path::new("."), &[])
        .expect("loads");
    let mut ctl = tasl::control::Controller::new(loaded.task, &Default::default()).unwrap();
    ctl.tick(0.0).unwrap();
    ctl.integrate(1e-3);
    let (mut quiet, mut switches) = (0, 0);
    for k in 1..2000 {
        let before = ALLOCATIONS.with(|n| n.get());
        COUNTING.with(|c| c.set(true));
        let events = ctl.tick(k as f64 * 1e-3).unwrap().events.len();
        COUNTING.with(|c| c.set(false));
        let n = ALLOCATIONS.with(|n| n.get()) - before;
        if events == 0 {
            assert_eq!(n, 0, "tick {k} allocated {n} times without an event");
            quiet += 1;
        } else {
            switches += 1;
        }
        ctl.integrate(1e-3);
    }
    assert!(
        switches >= 4 && quiet > 1900,
        "{switches} switches, {quiet} quiet ticks"
    );
}
