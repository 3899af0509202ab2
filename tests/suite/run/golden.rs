//! Every shipped example (tasks/*.task) run in-process through the library (runner, kinematic
//! arm, trace recorder, the CLI defaults dt = 0.001 s and 10 failures) reproduces the traces
//! recorded from the command line before the runtime existed (tests/data/golden: every 50th
//! row from the first, plus the last; ticks and stop reason).
//!
//! The traces predate the acceleration limits, braking rows and singularity-robust damping,
//! which change every trajectory by design; they are switched off here
//! (`LimitSettings::acceleration`, `ControllerSettings::damping`), so the test still proves
//! that everything else reproduces the recorded behaviour exactly.

use std::path::{Path, PathBuf};
use tasl::control::ControllerSettings;

fn root() -> PathBuf {
    PathBuf::from(env!("TASL_ROOT"))
}

/// Runs `task` as `tasl run` does by default; returns the trace text, ticks and stop reason.
fn run(task: &Path) -> (String, u64, String) {
    let mut loaded = tasl::lang::load_task(task, &[]).unwrap_or_else(|d| panic!("{d}"));
    let limits = tasl::task::LimitSettings {
        acceleration: false,
        ..loaded.task.limits().clone()
    };
    loaded.task.set_limits(limits).unwrap();
    let settings = ControllerSettings {
        damping: 0.0,
        // Recorded with Clarabel, compared at 1e-12: the fast path agrees to ~1e-11.
        solver: tasl::solver::SolverSettings {
            backend: tasl::solver::SolverKind::Clarabel,
            ..Default::default()
        },
        ..ControllerSettings::default()
    };
    let r = crate::run_common::run_in_process(loaded, &settings);
    (r.trace, r.ticks, r.stop)
}

fn same_cell(a: &str, b: &str) -> bool {
    if a == b {
        return true;
    }
    match (a.parse::<f64>(), b.parse::<f64>()) {
        (Ok(x), Ok(y)) => (x - y).abs() <= 1e-12 * x.abs().max(1.0),
        _ => false,
    }
}

#[test]
fn shipped_examples_reproduce_the_recorded_traces() {
    let dir = root().join("tests/data/golden");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| {
            let p = e.unwrap().path();
            (p.extension()? == "csv").then(|| p.file_stem().unwrap().to_string_lossy().into())
        })
        .collect();
    names.sort();
    assert!(names.len() >= 8, "golden files: {names:?}");
    let mut bad = Vec::new();
    for name in &names {
        let (text, ticks, stop) = run(&root().join("tasks").join(format!("{name}.task")));
        let meta: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join(format!("{name}.json"))).unwrap(),
        )
        .unwrap();
        assert_eq!(meta["ticks"], ticks, "{name}: ticks");
        assert_eq!(meta["stop_reason"], stop.as_str(), "{name}: stop reason");

        let gold = std::fs::read_to_string(dir.join(format!("{name}.csv"))).unwrap();
        let mut gold_lines = gold.lines();
        let mut lines = text.lines();
        assert_eq!(gold_lines.next(), lines.next(), "{name}: header");
        let rows: Vec<&str> = lines.collect();
        assert_eq!(rows.len() as u64, ticks, "{name}: trace rows");
        let mut picked: Vec<usize> = (0..rows.len()).step_by(50).collect();
        if picked.last() != Some(&(rows.len() - 1)) {
            picked.push(rows.len() - 1);
        }
        let gold_rows: Vec<&str> = gold_lines.collect();
        assert_eq!(gold_rows.len(), picked.len(), "{name}: sampled rows");
        for (g, &i) in gold_rows.iter().zip(&picked) {
            let (a, b): (Vec<&str>, Vec<&str>) =
                (g.split(',').collect(), rows[i].split(',').collect());
            assert_eq!(a.len(), b.len(), "{name} row {i}: cells");
            assert_eq!(a.last(), b.last(), "{name} row {i}: events");
            if let Some(j) = (0..a.len()).find(|&j| !same_cell(a[j], b[j])) {
                bad.push(format!("{name} row {i} cell {j}: {} vs {}", a[j], b[j]));
                break;
            }
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
}
