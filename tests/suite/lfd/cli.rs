//! `tasl learn` / `tasl generate` on the sample demonstrations in tasks/demos.
use std::path::{Path, PathBuf};
use std::process::Command;

fn tasl() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tasl"))
}

fn demos_dir() -> PathBuf {
    Path::new(env!("TASL_ROOT")).join("tasks/demos")
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn learn_then_generate() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("model.json");
    let report = dir.path().join("report.json");
    let out = tasl()
        .args(["learn"])
        .arg(demos_dir())
        .args(["--latent", "4", "-o"])
        .arg(&model)
        .arg("--report")
        .arg(&report)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("M = 4")
            && stdout.contains("demo_01.csv")
            && stdout.contains("reconstruction RMSE"),
        "{stdout}"
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let demos = r["demonstrations"].as_array().unwrap();
    assert_eq!(demos.len(), 5);
    for d in demos {
        let segs = d["segments"].as_array().unwrap();
        assert_eq!(segs.len(), 2);
        assert_eq!(segs[0]["end_index"], segs[1]["start_index"]);
        assert!(segs[0]["end_time"].as_f64().unwrap() > 2.0);
        assert_eq!(d["latent"].as_array().unwrap().len(), 4);
    }
    assert!(
        r["rmse"]["position_m"].as_f64().unwrap() < 1e-6,
        "M = N-1 reproduces the training set"
    );
    assert_eq!(r["variance_explained"].as_array().unwrap().len(), 5);

    // Mean trajectory.
    let mean_csv = dir.path().join("mean.csv");
    let out = tasl()
        .arg("generate")
        .arg(&model)
        .args(["--samples", "101", "-o"])
        .arg(&mean_csv)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (header, rows) = read_csv(&mean_csv);
    assert_eq!(
        header.join(","),
        "xi,px,py,pz,qx,qy,qz,qw,fx,fy,fz,mx,my,mz,xidot"
    );
    assert_eq!(rows.len(), 101);
    assert_eq!(rows[0][0], 0.0);
    assert_eq!(rows[100][0], 2.0);
    for r in &rows {
        let qn = (r[4] * r[4] + r[5] * r[5] + r[6] * r[6] + r[7] * r[7]).sqrt();
        assert!((qn - 1.0).abs() < 1e-6 && r[14] > 0.0);
    }
    // Conditioned: p_f(1) hits the requested point.
    let generate_at_1 = |extra: &[&str], csv: &Path| {
        tasl()
            .arg("generate")
            .arg(&model)
            .args([
                "--at",
                "1",
                "--position",
                "0.14,-0.12,0.29",
                "--samples",
                "101",
            ])
            .args(extra)
            .arg("-o")
            .arg(csv)
            .output()
            .unwrap()
    };
    let cond_csv = dir.path().join("cond.csv");
    let out = generate_at_1(&[], &cond_csv);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("random-walk rate"),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let (_, rows) = read_csv(&cond_csv);
    let at1 = &rows[50];
    assert_eq!(at1[0], 1.0);
    let err = ((at1[1] - 0.14).powi(2) + (at1[2] + 0.12).powi(2) + (at1[3] - 0.29).powi(2)).sqrt();
    assert!(err < 2e-3, "p_f(1) off by {err} m");

    // `--drift none` is the paper's conditioning: a latent vector alone, which differs.
    let paper_csv = dir.path().join("paper.csv");
    let out = generate_at_1(&["--drift", "none"], &paper_csv);
    assert!(out.status.success());
    assert!(!String::from_utf8_lossy(&out.stdout).contains("random-walk rate"));
    let (_, paper) = read_csv(&paper_csv);
    let moved = rows
        .iter()
        .zip(&paper)
        .map(|(a, b)| (a[2] - b[2]).abs())
        .fold(0.0, f64::max);
    assert!(moved > 1e-6, "the drift changed nothing ({moved} m)");
    let bad = tasl()
        .arg("generate")
        .arg(&model)
        .args(["--drift", "sometimes", "-o"])
        .arg(&paper_csv)
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(1));
}

#[test]
fn errors_name_file_and_row_and_exit_1() {
    let dir = tempfile::tempdir().unwrap();
    let src = std::fs::read_to_string(demos_dir().join("demo_02.csv")).unwrap();
    let mut lines: Vec<String> = src.lines().map(String::from).collect();
    let mut f: Vec<String> = lines[10].split(',').map(String::from).collect();
    f[9] = "nan".into();
    lines[10] = f.join(",");
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, lines.join("\n")).unwrap();
    let out = tasl()
        .arg("learn")
        .arg(demos_dir().join("demo_01.csv"))
        .arg(&bad)
        .args(["-o"])
        .arg(dir.path().join("m.json"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.starts_with("error: ")
            && err.contains("bad.csv: row 10 (line 11)")
            && err.contains("`fy`"),
        "{err}"
    );
    assert!(!err.contains("panicked"));

    // Too many latent dimensions for 5 demonstrations.
    let out = tasl()
        .arg("learn")
        .arg(demos_dir())
        .args(["--latent", "5", "-o"])
        .arg(dir.path().join("m.json"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("at least 6"));

    // A broken model file.
    let m = dir.path().join("broken.json");
    std::fs::write(&m, "{\"format\": 3}").unwrap();
    let out = tasl()
        .arg("generate")
        .arg(&m)
        .args(["-o"])
        .arg(dir.path().join("x.csv"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("broken.json"));
}

/// Bad input exits 1, option-parse errors included; `--help` and `--version` exit 0.
#[test]
fn exit_codes_are_1_for_bad_input_and_0_for_help() {
    let code = |args: &[&str]| tasl().args(args).output().unwrap().status.code();
    assert_eq!(code(&["learn", "--bogus"]), Some(1));
    assert_eq!(code(&["generate", "model.json"]), Some(1), "missing -o");
    assert_eq!(
        code(&["learn", "--latent", "x", "-o", "m.json", "d"]),
        Some(1)
    );
    assert_eq!(code(&["no-such-command"]), Some(1));
    assert_eq!(code(&[]), Some(1));
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.json");
    let mut learn = tasl();
    learn
        .arg("learn")
        .arg(demos_dir())
        .args(["--segments", "0", "-o"])
        .arg(&out);
    assert_eq!(learn.output().unwrap().status.code(), Some(1));
    assert_eq!(code(&["--help"]), Some(0));
    assert_eq!(code(&["learn", "--help"]), Some(0));
    assert_eq!(code(&["--version"]), Some(0));
}
