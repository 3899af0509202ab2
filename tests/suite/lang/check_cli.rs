//! `tasl check` on the command line.

use std::process::Command;

fn tasl() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tasl"))
}

#[test]
fn check_litmus_prints_summary() {
    let out = tasl()
        .args(["check", "tasks/litmus_seed002.task"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("variables: 11 (6 joints, 5 features)"),
        "{stdout}"
    );
    // c1 (3) + c3 position (3) + c3 orientation (3) soft error rows; c5 (3) hard error rows.
    assert!(
        stdout.contains("error          3 hard rows,   9 soft rows"),
        "{stdout}"
    );
    assert!(
        stdout.contains("velocity       0 hard rows,   1 soft rows"),
        "{stdout}"
    );
    assert!(stdout.contains("monitors: 1"), "{stdout}");
    assert!(stdout.contains("outputs: 3"), "{stdout}");
    assert!(
        stdout.contains("params: k1=15, w1=1.25, w2=2, k3=4, w3=1"),
        "{stdout}"
    );
}

#[test]
fn check_set_overrides_parameter() {
    let out = tasl()
        .args([
            "check",
            "tasks/litmus_seed002.task",
            "--set",
            "k1=7.5",
            "--set",
            "w3=3",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("k1=7.5"), "{stdout}");
    assert!(stdout.contains("w3=3"), "{stdout}");
}

#[test]
fn check_unknown_set_fails_with_suggestion() {
    let out = tasl()
        .args(["check", "tasks/litmus_seed002.task", "--set", "k_1=3"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("no parameter 'k_1'"), "{stderr}");
    assert!(stderr.contains("did you mean 'k1'?"), "{stderr}");
}

#[test]
fn check_bad_file_reports_on_stderr_and_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.task");
    std::fs::write(
        &p,
        "feature s = 0\nconstraint c: error s gain 0\nlet x = norm(s)\n",
    )
    .unwrap();
    let out = tasl().arg("check").arg(&p).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(out.stdout.is_empty());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("bad.task:2:28"), "{stderr}");
    assert!(
        stderr.contains("the gain K must be positive, found 0"),
        "{stderr}"
    );
    assert!(stderr.contains("bad.task:3:14"), "{stderr}");
    assert!(stderr.contains("2 errors"), "{stderr}");
}

#[test]
fn check_missing_file_exits_1() {
    let out = tasl()
        .args(["check", "no/such/file.task"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read task file"));
}

#[test]
fn check_malformed_set_is_a_usage_error() {
    let out = tasl()
        .args(["check", "tasks/litmus_seed002.task", "--set", "k1"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("NAME=VALUE"));
}

#[test]
fn check_reports_urdf_warnings_without_failing() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("one.urdf"),
        r#"<robot name="one">
  <link name="base"/><link name="arm"/>
  <joint name="swing" type="revolute">
    <parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="0" effort="1"/>
  </joint>
</robot>"#,
    )
    .unwrap();
    let task = dir.path().join("t.task");
    std::fs::write(
        &task,
        "robot r = urdf(\"one.urdf\")\nconstraint c: error r.joint(\"swing\") = 0.5 gain 1 weight 1 soft\n",
    )
    .unwrap();
    let out = tasl().arg("check").arg(&task).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("warning[tasl::urdf]") && stderr.contains("swing"),
        "the missing velocity limit of 'swing' is reported: {stderr}"
    );
}
