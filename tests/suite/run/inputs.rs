//! `tasl run --inputs`: recorded input channels replayed with a zero-order hold. Tracking is
//! checked against the closed form of the Euler-discretized first-order loop; dropouts and a
//! stale sensor must command exactly zero velocity on every affected tick and say why; a bad
//! file is an error naming the file, row and column.

use crate::run_common::*;
use std::path::Path;

const TASK: &str = "\
feature s = 0
input target: scalar = 0
input push: wrench
constraint follow: error s - target gain 5
output f = push.force.z
duration 1
";

const DT: f64 = 0.001;
const K: f64 = 5.0;

fn setup(dir: &Path, inputs: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let task = dir.join("follow.task");
    std::fs::write(&task, TASK).unwrap();
    let csv = dir.join("inputs.csv");
    std::fs::write(&csv, inputs).unwrap();
    (task, csv)
}

/// The explicit-Euler closed loop for `n` ticks. Each tick's QP minimizes
/// `(ṡ + K(s − target))² + r·ṡ²` (soft weight 1, default regularization r = 1e-4), so
/// `ṡ = −K(s − target)/(1 + r)` and `s ← target + (s − target)(1 − K·dt/(1 + r))`.
fn euler(s: f64, target: f64, n: usize) -> f64 {
    let r = 1e-4;
    target + (s - target) * (1.0 - K * DT / (1.0 + r)).powi(n as i32)
}

#[test]
fn replayed_inputs_are_held_and_dropouts_and_stale_samples_stop_the_motion() {
    let dir = tempfile::tempdir().unwrap();
    // A nan target at 0.4 s and an empty push.fz cell at 0.9 s are dropouts.
    let text = "time,target,push.fx,push.fy,push.fz,push.tx,push.ty,push.tz\n\
                0,0.5,0,0,1,0,0,0\n\
                0.2,1.0,0,0,2,0,0,0\n\
                0.4,nan,0,0,3,0,0,0\n\
                0.5,1.0,0,0,4,0,0,0\n\
                0.9,2.0,0,0,,0,0,0\n";
    let (task, csv) = setup(dir.path(), text);
    let out = dir.path().join("out");
    let o = tasl_run(
        &task,
        &out,
        &[
            "--inputs",
            csv.to_str().unwrap(),
            "--input-timeout",
            "0.25",
            "--max-failures",
            "0",
        ],
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    let t = Trace::read(&out);
    let (time, s, sdot) = (t.series("time"), t.series("s"), t.series("s.dot"));
    let event = t.col("event");
    let tick = |x: f64| time.iter().position(|&u| (u - x).abs() < 1e-9).unwrap();

    // Rows 0 .. 0.2 s: target 0.5 from s = 0; 0.2 .. 0.4 s: target 1.0.
    let s02 = euler(0.0, 0.5, 200);
    assert!(
        (s[tick(0.2)] - s02).abs() < 1e-9,
        "{} vs {s02}",
        s[tick(0.2)]
    );
    let s04 = euler(s02, 1.0, 200);
    assert!(
        (s[tick(0.4)] - s04).abs() < 1e-9,
        "{} vs {s04}",
        s[tick(0.4)]
    );
    // The force input is held too: the output shows each row's value, and on a tick that
    // failed before evaluating (here: the nan target) the output cell is empty, not the
    // previous tick's value.
    let f = |x: f64| t.rows[tick(x)][t.col("f")].clone();
    assert_eq!(
        (f(0.1), f(0.3), f(0.45), f(0.55)),
        ("1".into(), "2".into(), String::new(), "4".into())
    );

    let failed = |i: usize| t.rows[i][event].contains("solver_failure");
    for i in 0..time.len() {
        let u = time[i];
        // A nan target (0.4 ≤ t < 0.5), an empty force cell (t ≥ 0.9) and a stale row
        // (0.75 < t < 0.9: the 0.5 s row is more than 0.25 s old) must all stop the motion.
        let dropout = (0.4..0.5 - 1e-9).contains(&u) || u > 0.9 - 1e-9;
        let stale = u > 0.75 + 1e-9 && u < 0.9 - 1e-9;
        if dropout || stale {
            assert!(failed(i), "t = {u}: the tick should have failed");
            assert_eq!(sdot[i], 0.0, "t = {u}: velocity must be exactly zero");
        } else {
            assert!(!failed(i), "t = {u}: unexpected failure");
        }
    }
    // Between the dropout and the stale window the loop runs again from where it stopped.
    let s06 = euler(s04, 1.0, 100);
    assert!(
        (s[tick(0.6)] - s06).abs() < 1e-9,
        "{} vs {s06}",
        s[tick(0.6)]
    );
    let sum = summary(&out);
    let first = sum["first_failure"].as_str().unwrap();
    assert!(
        first.contains("target") && first.contains("not finite"),
        "{first}"
    );
    assert_eq!(sum["solver_failures"], 100 + 149 + 101, "{sum}");
}

#[test]
fn stale_inputs_say_how_old_they_are() {
    let dir = tempfile::tempdir().unwrap();
    let (task, csv) = setup(dir.path(), "time,target\n0,1\n");
    let out = dir.path().join("out");
    let o = tasl_run(
        &task,
        &out,
        &["--inputs", csv.to_str().unwrap(), "--input-timeout", "0.05"],
    );
    // Default --max-failures 10: the run stops once the sample is stale for 10 ticks.
    assert_eq!(o.status.code(), Some(2));
    let sum = summary(&out);
    let first = sum["first_failure"].as_str().unwrap();
    assert!(
        first.contains("target") && first.contains("stale") && first.contains("0.05 s timeout"),
        "{first}"
    );
    assert_eq!(sum["ticks"], 51 + 10, "{sum}");
    // Counted as stale input, not as a solver failure.
    assert_eq!(sum["failures_by_reason"]["stale_input"], 10, "{sum}");
    assert_eq!(sum["solver_failures"], 10, "{sum}");
}

#[test]
fn replay_files_may_use_tabs_and_quotes_like_demonstrations() {
    let dir = tempfile::tempdir().unwrap();
    let (task, csv) = setup(dir.path(), "\"time\"\t\"target\"\n0\t\"2\"\n");
    let out = dir.path().join("out");
    let o = tasl_run(&task, &out, &["--inputs", csv.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let t = Trace::read(&out);
    let s = t.series("s");
    // The closed loop towards the replayed target 2.
    let n = s.len() - 1;
    assert!(
        (s[n] - euler(0.0, 2.0, n)).abs() < 1e-9,
        "{} vs {}",
        s[n],
        euler(0.0, 2.0, n)
    );
}

#[test]
fn bad_input_files_name_the_file_row_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "time,targte\n0,1\n",
            "column `targte` is not an input",
            "did you mean `target`",
        ),
        ("t,target\n0,1\n", "first column must be `time`", "line 1"),
        (
            "time,push.fx,push.fy\n0,1,2\n",
            "input `push` (wrench) needs",
            "missing push.fz",
        ),
        (
            "time,target\n0,1\n0.2,2\n0.1,3\n",
            "row 3 (line 4)",
            "time 0.1",
        ),
        (
            "time,target\n0,1\n0.1,abc\n",
            "row 2 (line 3), column `target`",
            "`abc`",
        ),
        (
            "time,target\n0,1,2\n",
            "row 1 (line 2): 3 fields, expected 2",
            "fields",
        ),
        ("time,target\n", "no data rows", "inputs.csv"),
        (
            "time,target,target\n0,1,1\n",
            "appears more than once",
            "`target`",
        ),
    ];
    for (text, want, also) in cases {
        let (task, csv) = setup(dir.path(), text);
        let o = tasl_run(
            &task,
            &dir.path().join("out"),
            &["--inputs", csv.to_str().unwrap()],
        );
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{text}: {stderr}");
        assert!(
            stderr.contains("inputs.csv") && stderr.contains(want) && stderr.contains(also),
            "{text}: {stderr}"
        );
    }
    let (task, _) = setup(dir.path(), "time\n0\n");
    let o = tasl_run(
        &task,
        &dir.path().join("out"),
        &["--inputs", "no/such/file.csv"],
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr.contains("no/such/file.csv"), "{stderr}");
}
