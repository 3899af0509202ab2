//! `tasl sweep`: the grid, the success criterion, the kept failures and the reports.

use crate::run_common::*;
use std::process::Command;

fn sweep(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_tasl"))
        .arg("sweep")
        .args(args)
        .current_dir(root())
        .output()
        .expect("the tasl binary starts")
}

/// A reduced sweep of tasks/press.task: two force targets × two gains. With k4 = 5 the task
/// reaches its goal; with k4 = 0.3 the force error decays twenty times slower and the `held`
/// monitor cannot fire within 4 s: the forced failure the success criterion must detect.
#[test]
fn a_grid_of_overrides_with_successes_and_a_forced_failure() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sw");
    let o = sweep(&[
        "tasks/press.task",
        "--grid",
        "k4=5,0.3",
        "--grid",
        "f_press=8,10",
        "--duration",
        "4",
        "--jobs",
        "2",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(report["runs"], 4);
    assert_eq!(report["successes"], 2);
    let cells = report["cells"].as_array().unwrap();
    for c in cells {
        let k4 = c["params"]["k4"].as_f64().unwrap();
        let run = &c["runs"][0];
        let ok = k4 == 5.0;
        assert_eq!(run["success"], ok, "{c}");
        if ok {
            assert_eq!(run["stop_reason"], "monitor:held");
            assert!(run["run_dir"].is_null(), "successful runs are not kept");
        } else {
            assert_eq!(run["stop_reason"], "duration");
            // The failed run is kept, with its trace, for inspection.
            let kept = std::path::Path::new(run["run_dir"].as_str().unwrap());
            let trace = Trace::read(kept);
            assert!((trace.last("time") - 4.0).abs() < 1e-9);
        }
    }
    // The cells are the cartesian product, last axis fastest.
    let order: Vec<(f64, f64)> = cells
        .iter()
        .map(|c| {
            (
                c["params"]["k4"].as_f64().unwrap(),
                c["params"]["f_press"].as_f64().unwrap(),
            )
        })
        .collect();
    assert_eq!(order, [(5.0, 8.0), (5.0, 10.0), (0.3, 8.0), (0.3, 10.0)]);
    let md = std::fs::read_to_string(out.join("sweep.md")).unwrap();
    assert!(
        md.contains("| k4 | f_press | success | stop reasons |"),
        "{md}"
    );
    assert!(md.contains("| 5 | 8 | ✓ 1/1 | monitor:held |"), "{md}");
    assert!(md.contains("| 0.3 | 10 | × 0/1 | duration |"), "{md}");
}

/// `--success` names the stop reasons that count; bad sweeps are refused before any run.
#[test]
fn success_criterion_and_refusals() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sw");
    let o = sweep(&[
        "tasks/press.task",
        "--grid",
        "k4=5",
        "--duration",
        "4",
        "--success",
        "duration",
        "--trials",
        "2",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(
        (report["runs"].as_u64(), report["successes"].as_u64()),
        (Some(2), Some(0))
    );

    for (args, needle) in [
        (
            &["tasks/press.task", "--grid", "k5=1,2"][..],
            "did you mean",
        ),
        (
            &["tasks/press.task", "--grid", "k4=1,x"],
            "not a finite number",
        ),
        (
            &["tasks/press.task", "--scene-grid", "tilt=0,5"],
            "--robot mujoco --scene",
        ),
        (
            &["tasks/press.task", "--grid", "k4=1", "--set", "k4=2"],
            "once",
        ),
    ] {
        let o = sweep(&[args, &["--out", out.to_str().unwrap()]].concat());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains(needle),
            "{args:?}: {err}"
        );
    }
}
