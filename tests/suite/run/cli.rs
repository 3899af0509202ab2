//! `tasl run` error handling: exit codes and messages for bad input.

use crate::run_common::*;

#[test]
fn bad_task_file_exits_1_with_a_diagnostic() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.task");
    std::fs::write(
        &bad,
        "feature s = 0\nconstraint c: error s + undefined_name gain 1\n",
    )
    .unwrap();
    let o = tasl_run(&bad, &dir.path().join("out"), &[]);
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("undefined_name"), "{err}");
    assert!(err.contains("bad.task"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    // Nothing is written for a task that did not load.
    assert!(!dir.path().join("out").join("trace.csv").exists());
}

#[test]
fn missing_task_file_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    let o = tasl_run(&dir.path().join("nope.task"), dir.path(), &[]);
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("nope.task"), "{err}");
}

#[test]
fn unknown_q0_joint_suggests_the_closest() {
    let dir = tempfile::tempdir().unwrap();
    let o = tasl_run(
        &root().join("tasks/weights.task"),
        dir.path(),
        &["--q0", "elbow_jiont=1.0"],
    );
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("elbow_jiont"), "{err}");
    assert!(err.contains("did you mean `elbow_joint`"), "{err}");
}

#[test]
fn q0_sets_the_initial_joint_positions() {
    let dir = tempfile::tempdir().unwrap();
    let o = tasl_run(
        &root().join("tasks/weights.task"),
        dir.path(),
        &[
            "--q0",
            "shoulder_pan_joint=0.4,wrist_3_joint=-0.2",
            "--duration",
            "0.01",
        ],
    );
    assert!(o.status.success(), "{}", stderr_of(&o));
    let t = Trace::read(dir.path());
    assert_eq!(t.series("q.shoulder_pan_joint")[0], 0.4);
    assert_eq!(t.series("q.wrist_3_joint")[0], -0.2);
    // A 0.01 s run at 1 ms has ticks at 0, 1, …, 10 ms.
    assert_eq!(t.rows.len(), 11);
}

#[test]
fn unwritable_output_directory_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a_file");
    std::fs::write(&file, "x").unwrap();
    let task = dir.path().join("ok.task");
    std::fs::write(&task, "feature x = 1\nconstraint c: error x gain 1\n").unwrap();
    let o = tasl_run(&task, &file.join("sub"), &["--duration", "0.01"]);
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("output directory"), "{err}");
}

#[test]
fn bad_numbers_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    for args in [
        vec!["--dt", "nan"],
        vec!["--dt", "0"],
        vec!["--duration", "-1"],
        vec!["--set", "w1=inf"],
        vec!["--q0", "elbow_joint"],
    ] {
        let o = tasl_run(&root().join("tasks/weights.task"), dir.path(), &args);
        let err = stderr_of(&o);
        assert_ne!(o.status.code(), Some(0), "{args:?}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

#[test]
fn unknown_set_parameter_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let o = tasl_run(
        &root().join("tasks/weights.task"),
        dir.path(),
        &["--set", "w3=1"],
    );
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("w3"), "{err}");
}

#[test]
fn solver_failures_stop_with_exit_code_2() {
    // A weight that turns negative after 5 ms makes every later tick fail.
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("fail.task");
    std::fs::write(
        &f,
        "feature x = 1\nconstraint c: error x gain 1 weight 0.005 - time\nduration 1\n",
    )
    .unwrap();
    let o = tasl_run(&f, &dir.path().join("out"), &["--max-failures", "4"]);
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let s = summary(&dir.path().join("out"));
    assert!(
        s["stop_reason"].as_str().unwrap().starts_with("error: "),
        "{s}"
    );
    assert_eq!(s["solver_failures"], 4);
    let t = Trace::read(&dir.path().join("out"));
    let ev = t.col("event");
    assert_eq!(t.rows.last().unwrap()[ev], "solver_failure");
    assert_eq!(t.rows[0][ev], "");
    // Zero velocity on failed ticks.
    assert_eq!(t.last("x.dot"), 0.0);
}

/// The MuJoCo-only options are refused on the other robots, with the option named; a bad
/// noise value is refused by the option parser, naming the option.
#[test]
fn mujoco_options_need_the_mujoco_robot() {
    let dir = tempfile::tempdir().unwrap();
    let task = root().join("tasks/press.task");
    for extra in [
        &["--scene", "tasks/scenes/table.xml"][..],
        &["--ft-noise", "2,0.12"],
        &["--ft-drift", "0.1,0.01"],
    ] {
        let o = tasl_run(&task, &dir.path().join("out"), extra);
        let err = stderr_of(&o);
        assert_ne!(o.status.code(), Some(0), "{extra:?}: {err}");
        assert!(
            err.contains(extra[0]) && err.contains("needs --robot mujoco"),
            "{extra:?}: {err}"
        );
    }
    let o = tasl_run(
        &task,
        &dir.path().join("out"),
        &["--robot", "mujoco", "--ft-noise=-1,0"],
    );
    let err = stderr_of(&o);
    assert!(!o.status.success() && err.contains("--ft-noise"), "{err}");
}
