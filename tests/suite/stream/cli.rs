//! `tasl run` stream options: bad maps, bad chunk files and conflicts are clear errors.

use crate::run_common::{root, tasl_run};

fn fails(extra: &[&str], says: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let out = tasl_run(&root().join("tasks/admittance.task"), dir.path(), extra);
    assert_ne!(out.status.code(), Some(0), "{extra:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    for s in says {
        assert!(err.contains(s), "{extra:?}: `{s}` not in {err}");
    }
}

#[test]
fn bad_stream_options_are_refused_with_a_reason() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("c.jsonl");
    let f = file.to_str().unwrap();
    std::fs::write(&file, "{\"type\":\"end\"}\n").unwrap();
    fails(
        &["--stream-file", f, "--stream-map", "pose=nope"],
        &["no input `nope`", "x_ref"],
    );
    fails(
        &["--stream-file", f, "--stream-map", "posture=x_ref"],
        &["unknown stream field `posture`"],
    );
    fails(
        &["--stream-file", f, "--stream-map", "pose=f_ref"],
        &["`pose` needs a Frame input", "`f_ref` is Wrench"],
    );
    fails(
        &["--stream", "127.0.0.1:1", "--stream-file", f],
        &["cannot be used with"],
    );
    std::fs::write(
        &file,
        "{\"type\":\"chunk\",\"samples\":[{\"t\":0,\"pose\":[0,0,0,0,0,0,1]}]}\n{\"type\":\"chunk\",\"samples\":[{\"t\":1,\"pose\":[0,0,0,0,0,0,3]}]}\n",
    )
    .unwrap();
    fails(
        &["--stream-file", f],
        &["c.jsonl: line 2", "quaternion norm 3"],
    );
    let csv = dir.path().join("in.csv");
    std::fs::write(
        &csv,
        "time,f_ref.fx,f_ref.fy,f_ref.fz,f_ref.tx,f_ref.ty,f_ref.tz\n0,0,0,0,0,0,0\n",
    )
    .unwrap();
    fails(
        &["--stream-file", f, "--inputs", csv.to_str().unwrap()],
        &["`f_ref` is fed both by the stream and by --inputs"],
    );
    fails(
        &["--stream", "127.0.0.1:0", "--stream-wait", "0.2"],
        &["no client connected within 0.2 s"],
    );
}

#[test]
fn a_stopped_stream_file_exits_with_the_watchdog_code() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("c.jsonl");
    std::fs::write(
        &file,
        "{\"type\":\"chunk\",\"samples\":[{\"t\":0,\"grip_width\":0},{\"t\":0.3,\"grip_width\":0}]}\n",
    )
    .unwrap();
    let task = dir.path().join("g.task");
    std::fs::write(
        &task,
        format!(
            "robot arm = urdf(\"{}\")\ninput grip_width: scalar = 0\nconstraint c: error arm.joint(\"elbow_joint\") = grip_width gain 1\n",
            root().join("urdf/ur5e.urdf").display()
        ),
    )
    .unwrap();
    let out = tasl_run(
        &task,
        &dir.path().join("o"),
        &["--stream-file", file.to_str().unwrap(), "-q"],
    );
    assert_eq!(
        out.status.code(),
        Some(4),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("o/summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["stop_reason"], "watchdog:stream_exhausted");
    assert!((summary["sim_time_s"].as_f64().unwrap() - 0.301).abs() < 1e-9);
}
