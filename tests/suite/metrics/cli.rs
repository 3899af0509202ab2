//! `tasl plot` and `tasl eval` end to end: output files that are valid SVG and PNG, the
//! numbers of the report, and the errors for bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn tasl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tasl"))
        .args(args)
        .output()
        .unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn demos() -> PathBuf {
    Path::new(env!("TASL_ROOT")).join("tasks/demos")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A trace like `tasl run` writes: joints, ξ, χ and their velocities, a wrench output, a
/// vector output, a scalar output, `event`; `rows` ticks of 1 ms, the contact event at the
/// middle, the force ramping to `force` N in contact.
fn write_trace(path: &Path, rows: usize, force: f64, phase: bool) {
    let mut t = String::from(
        "time,q.j1,qdot.j1,xi,chi[0],xi.dot,chi[0].dot,ft.fx,ft.fy,ft.fz,ft.tx,ft.ty,ft.tz,\
         tcp.x,tcp.y,tcp.z,f_normal",
    );
    t.push_str(if phase { ",phase,event\n" } else { ",event\n" });
    for k in 0..rows {
        let time = k as f64 * 1e-3;
        let contact = k >= rows / 2;
        let f = if contact {
            force * (1.0 + 0.1 * (k as f64 * 0.05).sin())
        } else {
            0.0
        };
        t.push_str(&format!(
            "{time},{},{},{},{},0.5,0,0,0,{},0,0.01,0,{},0,0.3,{f}",
            0.1 * time,
            0.1,
            0.5 * time,
            0.2,
            -f,
            0.4 + 0.01 * time,
        ));
        if phase {
            t.push_str(if contact { ",contact" } else { ",approach" });
        }
        t.push_str(if k == rows / 2 { ",touched\n" } else { ",\n" });
    }
    std::fs::write(path, t).unwrap();
}

#[test]
fn plot_writes_svg_and_png_with_panels_and_events() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("trace.csv");
    write_trace(&trace, 3000, 10.0, true);
    let svg = dir.path().join("trace.svg");
    let o = tasl(&["plot", s(&trace)]);
    assert!(o.status.success(), "{}", text(&o));
    let doc = std::fs::read_to_string(&svg).unwrap();
    assert!(doc.starts_with("<svg") && doc.trim_end().ends_with("</svg>"));
    for want in [
        "position", "force", "moment", "ξ", "χ", "touched", "contact", "ft.fz", "chi[0]",
    ] {
        assert!(doc.contains(want), "no `{want}` in the SVG");
    }
    // Joints and feature velocities are left out by default.
    assert!(!doc.contains("qdot.j1") && !doc.contains("xi.dot"));
    assert!(
        text(&o).contains("5 panels") || text(&o).contains("6 panels"),
        "{}",
        text(&o)
    );

    let png = dir.path().join("fig.png");
    let o = tasl(&[
        "plot",
        s(&trace),
        "-o",
        s(&png),
        "--columns",
        "ft.f*",
        "--columns",
        "xi,chi*",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    // IHDR: width and height, big-endian, after the chunk length and type.
    let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    assert!(width >= 800 && height >= 2 * 200, "{width}×{height}");
    assert!(text(&o).contains("2 panels"), "{}", text(&o));
}

#[test]
fn plot_a_demonstration() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo.svg");
    let o = tasl(&["plot", s(&demos().join("demo_01.csv")), "-o", s(&out)]);
    assert!(o.status.success(), "{}", text(&o));
    let doc = std::fs::read_to_string(&out).unwrap();
    for want in [
        "position",
        "orientation",
        "force",
        "moment",
        "fx",
        "qw",
        "mz",
    ] {
        assert!(doc.contains(want), "no `{want}` in the SVG");
    }
}

#[test]
fn plot_errors_name_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("trace.csv");
    write_trace(&trace, 50, 5.0, false);
    let missing = dir.path().join("nope.csv");
    let o = tasl(&["plot", s(&missing)]);
    assert!(
        !o.status.success() && text(&o).contains("nope.csv"),
        "{}",
        text(&o)
    );

    let o = tasl(&["plot", s(&trace), "--columns", "f_norml"]);
    assert!(!o.status.success());
    assert!(text(&o).contains("did you mean `f_normal`"), "{}", text(&o));

    let o = tasl(&["plot", s(&trace), "-o", s(&dir.path().join("x.pdf"))]);
    assert!(
        !o.status.success() && text(&o).contains(".svg or .png"),
        "{}",
        text(&o)
    );

    let words = dir.path().join("words.csv");
    std::fs::write(&words, "name,colour\nbox,red\n").unwrap();
    let o = tasl(&["plot", s(&words)]);
    assert!(
        !o.status.success() && text(&o).contains("no time column"),
        "{}",
        text(&o)
    );

    let only_time = dir.path().join("only_time.csv");
    std::fs::write(&only_time, "time,event\n0,\n0.1,a\n").unwrap();
    let o = tasl(&["plot", s(&only_time)]);
    assert!(
        !o.status.success() && text(&o).contains("no numeric column"),
        "{}",
        text(&o)
    );

    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "time,x,event\n0,1,\n0.1,oops,\n").unwrap();
    let o = tasl(&["plot", s(&bad)]);
    assert!(!o.status.success());
    assert!(
        text(&o).contains("row 2 (line 3), column `x`"),
        "{}",
        text(&o)
    );
}

/// The force norms of a demonstration CSV, read independently of the crate.
fn demo_force_norms(path: &Path) -> Vec<f64> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (x, y, z) = (col("fx"), col("fy"), col("fz"));
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let f: Vec<f64> = l.split(',').map(|v| v.parse().unwrap()).collect();
            (f[x] * f[x] + f[y] * f[y] + f[z] * f[z]).sqrt()
        })
        .collect()
}

#[test]
fn eval_reports_equal_mass_metrics_and_draws_them() {
    let dir = tempfile::tempdir().unwrap();
    let mut runs = Vec::new();
    for (k, (rows, force)) in [(400, 3.0), (900, 4.0), (1500, 5.0)].iter().enumerate() {
        let p = dir.path().join(format!("run{k}.csv"));
        write_trace(&p, *rows, *force, false);
        runs.push(p);
    }
    let json = dir.path().join("metrics.json");
    let svg = dir.path().join("dist.svg");
    let png = dir.path().join("dist.png");
    let demo_dir = demos();
    let mut args = vec!["eval", "--demos", s(&demo_dir), "--runs"];
    args.extend(runs.iter().map(|p| s(p)));
    args.extend(["--json", s(&json), "--plot", s(&svg), "--resamples", "300"]);
    let o = tasl(&args);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("W1 = "), "{}", text(&o));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let d = &r["demonstrations"];
    assert_eq!(d["episodes"], 5);
    assert_eq!(r["executions"]["episodes"], 3);
    assert_eq!(r["executions"]["signal"], "‖(ft.fx, ft.fy, ft.fz)‖");
    // The equal-mass mean of the demonstrations, by hand: the mean of the per-file means.
    let mut files: Vec<PathBuf> = std::fs::read_dir(demos())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "csv"))
        .collect();
    files.sort();
    let per_file: Vec<f64> = files
        .iter()
        .map(|f| {
            let n = demo_force_norms(f);
            n.iter().sum::<f64>() / n.len() as f64
        })
        .collect();
    let mean = per_file.iter().sum::<f64>() / per_file.len() as f64;
    assert!(
        (d["mean"].as_f64().unwrap() - mean).abs() < 1e-9,
        "{} vs {mean}",
        d["mean"]
    );
    let w = &r["wasserstein1"];
    let (value, lo, hi) = (
        w["value"].as_f64().unwrap(),
        w["ci"][0].as_f64().unwrap(),
        w["ci"][1].as_f64().unwrap(),
    );
    assert!(lo <= value && value <= hi && value > 0.0, "{w}");
    assert_eq!(w["resamples"], 300);
    let doc = std::fs::read_to_string(&svg).unwrap();
    assert!(doc.starts_with("<svg") && doc.contains("ECDF") && doc.contains("demonstrations"));

    // The same runs by scalar column, as a PNG.
    let mut args = vec!["eval", "--demos", s(&demo_dir), "--runs"];
    args.extend(runs.iter().map(|p| s(p)));
    args.extend([
        "--column",
        "f_normal",
        "--plot",
        s(&png),
        "--resamples",
        "50",
    ]);
    let o = tasl(&args);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(&std::fs::read(&png).unwrap()[..8], b"\x89PNG\r\n\x1a\n");
}

#[test]
fn eval_errors_name_file_row_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run.csv");
    write_trace(&run, 100, 5.0, false);
    let demo = demos().join("demo_01.csv");

    let o = tasl(&[
        "eval",
        "--demos",
        s(&demo),
        "--runs",
        s(&run),
        "--column",
        "f_nrmal",
    ]);
    assert!(!o.status.success());
    assert!(
        text(&o).contains("run.csv: no column `f_nrmal`; did you mean `f_normal`?"),
        "{}",
        text(&o)
    );

    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "time,f_normal,event\n0,1,\n0.001,1.x,\n").unwrap();
    let o = tasl(&[
        "eval",
        "--demos",
        s(&demo),
        "--runs",
        s(&bad),
        "--column",
        "f_normal",
    ]);
    assert!(!o.status.success());
    assert!(
        text(&o).contains("bad.csv: row 2 (line 3), column `f_normal`: `1.x` is not a number"),
        "{}",
        text(&o)
    );

    let short = dir.path().join("short.csv");
    std::fs::write(&short, "time,f_normal,event\n0,1\n").unwrap();
    let o = tasl(&[
        "eval",
        "--demos",
        s(&demo),
        "--runs",
        s(&short),
        "--column",
        "f_normal",
    ]);
    assert!(
        !o.status.success() && text(&o).contains("short.csv: row 1 (line 2): 2 fields, expected 3"),
        "{}",
        text(&o)
    );

    let scalar = dir.path().join("scalar.csv");
    std::fs::write(&scalar, "time,f_normal,event\n0,1,\n").unwrap();
    let o = tasl(&["eval", "--demos", s(&demo), "--runs", s(&scalar)]);
    assert!(
        !o.status.success() && text(&o).contains("no force columns"),
        "{}",
        text(&o)
    );

    let empty = dir.path().join("empty.csv");
    std::fs::write(&empty, "time,f_normal,event\n0,,\n").unwrap();
    let o = tasl(&[
        "eval",
        "--demos",
        s(&demo),
        "--runs",
        s(&empty),
        "--column",
        "f_normal",
    ]);
    assert!(
        !o.status.success() && text(&o).contains("no finite value"),
        "{}",
        text(&o)
    );

    let o = tasl(&[
        "eval",
        "--demos",
        s(&dir.path().join("none.csv")),
        "--runs",
        s(&run),
    ]);
    assert!(
        !o.status.success() && text(&o).contains("none.csv"),
        "{}",
        text(&o)
    );

    let o = tasl(&[
        "eval",
        "--demos",
        s(&demo),
        "--runs",
        s(&run),
        "--level",
        "1.5",
    ]);
    assert!(
        !o.status.success() && text(&o).contains("level"),
        "{}",
        text(&o)
    );

    let o = tasl(&[
        "eval",
        "--demos",
        s(&demo),
        "--runs",
        s(&run),
        "--plot",
        s(&dir.path().join("a.jpg")),
    ]);
    assert!(
        !o.status.success() && text(&o).contains(".svg or .png"),
        "{}",
        text(&o)
    );
}

#[test]
fn a_trace_without_events_plots_no_event_series() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("quiet.csv");
    std::fs::write(
        &trace,
        "time,f_normal,never,event\n0,1,,\n0.1,2,,\n0.2,3,,\n",
    )
    .unwrap();
    let out = dir.path().join("quiet.svg");
    let o = tasl(&["plot", s(&trace), "-o", s(&out)]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("1 panel, 0 event/phase markers"),
        "{}",
        text(&o)
    );
    let doc = std::fs::read_to_string(&out).unwrap();
    assert!(doc.contains("f_normal") && !doc.contains(">event<") && !doc.contains(">never<"));
    let o = tasl(&["plot", s(&trace), "--columns", "never"]);
    assert!(
        !o.status.success() && text(&o).contains("no finite value of `never`"),
        "{}",
        text(&o)
    );
}

#[test]
fn an_exit_monitor_from_the_summary_is_marked() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("trace.csv");
    write_trace(&trace, 200, 5.0, false);
    std::fs::write(
        dir.path().join("summary.json"),
        r#"{"stop_reason": "monitor:finished", "ticks": 200}"#,
    )
    .unwrap();
    let out = dir.path().join("t.svg");
    let o = tasl(&["plot", s(&trace), "-o", s(&out)]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("2 event/phase markers"), "{}", text(&o));
    let doc = std::fs::read_to_string(&out).unwrap();
    assert!(doc.contains("finished (exit)") && doc.contains("touched"));
}
