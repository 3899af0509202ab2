//! `tasl run --trace-format bin` writes the same run as the CSV trace, in binary.

use std::process::Command;
use tasl::runtime::trace::read_binary_trace;

#[test]
fn binary_trace_of_a_run_equals_its_csv_trace() {
    let task = concat!(env!("TASL_ROOT"), "/tasks/move_to_pose.task");
    let dir = tempfile::tempdir().unwrap();
    let run = |format: &str| {
        let out = dir.path().join(format);
        let o = Command::new(env!("CARGO_BIN_EXE_tasl"))
            .args(["run", "-q", "--duration", "0.2", "--trace-format", format])
            .arg("--out")
            .arg(&out)
            .arg(task)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out
    };
    let csv = std::fs::read_to_string(run("csv").join("trace.csv")).unwrap();
    let bin = read_binary_trace(&std::fs::read(run("bin").join("trace.bin")).unwrap()).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(bin.columns, header[..header.len() - 1]);
    let mut rows = 0;
    for (r, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        for (k, cell) in cells[..cells.len() - 1].iter().enumerate() {
            let x = bin.row(r)[k];
            if cell.is_empty() {
                assert!(!x.is_finite(), "row {r}, column {}", header[k]);
            } else {
                // The CSV writes the shortest string that reads back as the same f64.
                assert_eq!(cell.parse::<f64>().unwrap(), x, "row {r}, {}", header[k]);
            }
        }
        assert_eq!(bin.events[r], cells[cells.len() - 1], "row {r}");
        rows += 1;
    }
    assert_eq!(bin.rows(), rows);
    assert!(rows > 100);
}

#[test]
fn an_unknown_trace_format_is_refused() {
    let task = concat!(env!("TASL_ROOT"), "/tasks/move_to_pose.task");
    let o = Command::new(env!("CARGO_BIN_EXE_tasl"))
        .args(["run", "--trace-format", "parquet", task])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("use `csv` or `bin`"));
}
