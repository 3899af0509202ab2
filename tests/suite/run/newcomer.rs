//! What a newcomer trips on when running a task: the messages name the thing that is wrong,
//! and the trace's times are what was asked for.

use crate::run_common::*;
use std::path::Path;

/// A task beside a copy-free URDF path: written into `dir`, which must be two levels below
/// the repository so that `../../urdf` does not apply; the URDF is named absolutely.
fn write_task(dir: &Path, name: &str, body: &str) -> std::path::PathBuf {
    let urdf = root().join("urdf/ur5e.urdf");
    let text = format!(
        "robot arm = urdf(\"{}\") initial [0, -1.5708, 1.5708, -1.5708, -1.5708, 0]\n\
         let tcp = arm.frame(\"tcp\")\n{body}",
        urdf.display()
    );
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// Two hard velocity constraints on the tool height disagree: the failure names them, and
/// neither of the two compatible hard constraints.
#[test]
fn an_infeasible_hard_set_names_its_constraints() {
    let dir = tempfile::tempdir().unwrap();
    let task = write_task(
        dir.path(),
        "conflict.task",
        "constraint side: error tcp.origin.y = 0.1 gain 1 hard\n\
         constraint up: velocity tcp.origin.z = 0.05 hard\n\
         constraint turn: velocity arm.joint(\"wrist_3_joint\") = 0.1 hard\n\
         constraint down: velocity tcp.origin.z = -0.05 hard\n\
         duration 0.005\n",
    );
    let out = dir.path().join("out");
    let o = tasl_run(&task, &out, &[]);
    let err = stderr_of(&o);
    // 6 failed ticks, fewer than --max-failures: the run ends normally.
    assert_eq!(o.status.code(), Some(0), "{err}");
    let s = summary(&out);
    let first = s["first_failure"].as_str().unwrap_or_default().to_string();
    assert_eq!(
        first,
        "hard constraints 'up' and 'down' cannot hold together within the joint limits \
         (QP infeasible)",
        "{s}"
    );
    assert_eq!(s["failures_by_reason"]["infeasible_hard"], 6, "{s}");
    // Each named constraint is needed: without either, the task runs.
    for drop in ["up", "down"] {
        let text = std::fs::read_to_string(&task).unwrap();
        let kept: String = text
            .lines()
            .filter(|l| !l.starts_with(&format!("constraint {drop}:")))
            .map(|l| format!("{l}\n"))
            .collect();
        let t = dir.path().join(format!("without_{drop}.task"));
        std::fs::write(&t, kept).unwrap();
        let o = tasl_run(&t, &dir.path().join(format!("out_{drop}")), &[]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr_of(&o));
    }
}

/// An empty or NaN cell of a replayed input names its column, recording time and line.
#[test]
fn a_dropout_cell_names_its_column_and_time() {
    let dir = tempfile::tempdir().unwrap();
    let task = write_task(
        dir.path(),
        "replay.task",
        "input goal: vector = vector(0.3, 0.1, 0.3)\n\
         constraint reach: error tcp.origin = goal gain 3\n\
         duration 0.04\n",
    );
    let cases = [
        (
            "time,goal.x,goal.y,goal.z\n0,0.3,0.1,0.3\n0.01,0.3,,0.3\n",
            "column `goal.y` is empty at recording time 0.01 s",
            3,
        ),
        (
            "time,goal.x,goal.y,goal.z\n0,0.3,0.1,0.3\n0.005,0.3,0.1,0.3\n0.02,nan,0.1,inf\n",
            "column `goal.x` is `NaN`, column `goal.z` is `inf` at recording time 0.02 s",
            4,
        ),
    ];
    for (k, (csv, expected, line)) in cases.iter().enumerate() {
        let file = dir.path().join(format!("goal{k}.csv"));
        std::fs::write(&file, csv).unwrap();
        let out = dir.path().join(format!("out{k}"));
        let o = tasl_run(&task, &out, &["--inputs", file.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr_of(&o));
        let first = summary(&out)["first_failure"]
            .as_str()
            .unwrap_or_default()
            .to_string();
        let whole = format!(
            "input 'goal': value is not finite: {expected} ({}, line {line})",
            file.display()
        );
        assert_eq!(first, whole);
    }
}

/// The last trace row is the last tick at or before the duration, times carry no rounding
/// noise, and a duration that is not a whole number of periods is said.
#[test]
fn trace_times_are_clean_and_end_at_the_duration() {
    let dir = tempfile::tempdir().unwrap();
    let task = write_task(
        dir.path(),
        "times.task",
        "constraint reach: error tcp.origin = vector(0.3, 0.1, 0.3) gain 3\n",
    );
    for (duration, dt, last, warns) in [
        ("1.5", "0.001", "1.5", false),
        ("1.5015", "0.001", "1.501", true),
        ("0.7", "0.003", "0.699", true),
        ("0.25", "0.01", "0.25", false),
    ] {
        let out = dir.path().join(format!("out_{duration}_{dt}"));
        let o = tasl_run(&task, &out, &["--duration", duration, "--dt", dt]);
        let err = stderr_of(&o);
        assert_eq!(o.status.code(), Some(0), "{err}");
        let text = std::fs::read_to_string(out.join("trace.csv")).unwrap();
        let times: Vec<&str> = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').next().unwrap())
            .collect();
        assert_eq!(*times.last().unwrap(), last, "duration {duration}, dt {dt}");
        // Every time is k·dt in its shortest decimal form: no 1.0010000000000001.
        let step: f64 = dt.parse().unwrap();
        for (k, t) in times.iter().enumerate() {
            let decimals = dt.split('.').nth(1).map_or(0, str::len);
            let exact = format!("{:.*}", decimals, k as f64 * step);
            let exact = exact.trim_end_matches('0').trim_end_matches('.');
            let exact = if exact.is_empty() { "0" } else { exact };
            assert_eq!(*t, exact, "row {k}");
        }
        // `warnings` is left out of summary.json when there are none.
        let summary = summary(&out);
        let warned = summary["warnings"].as_array().is_some_and(|ws| {
            ws.iter().any(|w| {
                w.as_str()
                    .is_some_and(|w| w.contains("not a whole number of periods"))
            })
        });
        assert_eq!(warned, warns, "duration {duration}, dt {dt}: {err}");
    }
}

/// A task named without a folder: the note on relative paths shows the current folder, not
/// an empty `()`.
#[test]
fn the_relative_path_note_shows_the_folder() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("lost.task"),
        "robot arm = urdf(\"nowhere/arm.urdf\")\n",
    )
    .unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_tasl"))
        .args(["check", "lost.task"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(!err.contains("()"), "{err}");
    let folder = std::fs::canonicalize(dir.path()).unwrap();
    assert!(
        err.contains(&format!("task file's folder ({})", folder.display())),
        "{err}"
    );
}

/// `tasl check` shows a warning where it is, with its help, not only its message.
#[test]
fn check_renders_warnings_with_their_help() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = root().join("urdf/ur5e.urdf");
    let task = dir.path().join("over.task");
    std::fs::write(
        &task,
        format!(
            "robot arm = urdf(\"{}\") initial [0, -1.57, 3.3, -1.57, -1.57, 0]\n",
            urdf.display()
        ),
    )
    .unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_tasl"))
        .args(["check", task.to_str().unwrap()])
        .output()
        .unwrap();
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(err.contains("warning[tasl::bad_value]"), "{err}");
    assert!(err.contains("over.task:1:"), "{err}");
    assert!(err.contains("bringing the joint back inside"), "{err}");
}
