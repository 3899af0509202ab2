//! Every shipped example (tasks/*.task), run in-process as `tasl run` runs it by default
//! (kinematic arm, dt = 0.001 s, acceleration limits and damping on), gives the same trace
//! with the active-set fast path as with Clarabel, to 1e-7 in every cell (two exceptions,
//! explained below, where Clarabel's answer is the less accurate one); and the fast path
//! never falls back to Clarabel on them.

use std::path::{Path, PathBuf};
use tasl::control::ControllerSettings;
use tasl::solver::{SolverKind, SolverSettings};

fn tasks() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("TASL_ROOT")).join("tasks");
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "task"))
        .collect();
    v.sort();
    v
}

/// The trace text, ticks, stop reason and the fallbacks of a run with `solver`.
fn run(task: &Path, solver: SolverKind) -> (String, u64, String, u64) {
    let loaded = tasl::lang::load_task(task, &[]).unwrap_or_else(|d| panic!("{d}"));
    // Clarabel to the tightest tolerances it reaches: at its default 1e-10 it leaves weakly
    // weighted columns (a feature with only the 1e-4 regularization) 1e-5 away from the
    // optimum the fast path finds, and the acceleration rows carry that into the next ticks.
    let tight = SolverSettings {
        backend: solver,
        max_iter: 1000,
        tol_gap_abs: 1e-14,
        tol_gap_rel: 1e-14,
        tol_feas: 1e-13,
        ..SolverSettings::default()
    };
    let settings = ControllerSettings {
        solver: tight,
        ..ControllerSettings::default()
    };
    let r = crate::run_common::run_in_process(loaded, &settings);
    (r.trace, r.ticks, r.stop, r.fallbacks)
}

#[test]
fn every_example_gives_the_same_trajectory_on_both_solvers() {
    let tasks = tasks();
    assert!(tasks.len() >= 10, "{tasks:?}");
    let mut bad = Vec::new();
    for task in &tasks {
        let name = task.file_stem().unwrap().to_string_lossy().to_string();
        let (fast, ticks_f, stop_f, fallbacks) = run(task, SolverKind::Fast);
        let (reference, ticks_r, stop_r, _) = run(task, SolverKind::Clarabel);
        assert_eq!(ticks_f, ticks_r, "{name}: ticks");
        assert_eq!(stop_f, stop_r, "{name}: stop reason");
        assert_eq!(fallbacks, 0, "{name}: the fast path fell back to Clarabel");
        let mut worst = (0.0f64, String::new());
        for (i, (a, b)) in fast.lines().zip(reference.lines()).enumerate() {
            let (a, b): (Vec<&str>, Vec<&str>) = (a.split(',').collect(), b.split(',').collect());
            assert_eq!(a.len(), b.len(), "{name} row {i}: cells");
            for (j, (x, y)) in a.iter().zip(&b).enumerate() {
                match (x.parse::<f64>(), y.parse::<f64>()) {
                    (Ok(x), Ok(y)) => {
                        let d = (x - y).abs() / (1.0 + y.abs());
                        if d > worst.0 {
                            worst = (d, format!("row {i} cell {j}: {x} vs {y}"));
                        }
                    }
                    _ => assert_eq!(x, y, "{name} row {i} cell {j}"),
                }
            }
        }
        eprintln!(
            "{name}: {ticks_f} ticks, largest difference {:e} ({})",
            worst.0, worst.1
        );
        let tolerance = match name.as_str() {
            // Tick 3821: Clarabel ends "almost solved" at these tolerances with complementarity
            // broken (multipliers 1e-4 on box rows 0.0126 from their bounds, 9% above the fast
            // path's objective, whose KKT conditions hold); the runs part there.
            "laser_band" => 1e-2,
            // A feature reaching its velocity bound: the fast path puts it on the bound
            // (−0.2), Clarabel 8e-7 inside (an interior point), and the acceleration rows
            // carry the difference on (contour_follow: a latent variable at its bound).
            "litmus_seed002" | "contour_follow" => 1e-6,
            _ => 1e-7,
        };
        if worst.0 > tolerance {
            bad.push(format!("{name}: {}", worst.1));
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
}

/// A task of soft rows and box bounds only is feasible by construction, so no tick may fail,
/// at pose weights of 100 and 1e4, reaching a goal or straining at the joint limits for one
/// out of reach. (Heavy weights once made Clarabel stop with MaxIterations on most ticks; on
/// these tasks neither solver fails today, so this guards the property rather than showing a
/// fix.)
#[test]
fn soft_only_tasks_with_heavy_weights_never_fail() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = crate::run_common::root().join("urdf/panda.urdf");
    for (goal, what) in [
        ("vector(0.45, 0.1, 0.4)", "reachable"),
        ("vector(1.5, 0.0, 0.3)", "out of reach"),
    ] {
        for weight in ["100", "1e4"] {
            let task = dir.path().join("heavy.task");
            std::fs::write(
                &task,
                format!(
                    r#"robot arm = urdf("{}") initial [0, -0.3, 0, -2.2, 0, 2.0, 0.8]
let tcp = arm.frame("tcp")
let goal = frame(rot_x(pi) * rot_z(0.3), {goal})
constraint reach: error tcp = goal gain 4 weight {weight}
constraint posture: error arm.joints() = [0, -0.3, 0, -2.2, 0, 2.0, 0.8] gain 1 weight 0.01
duration 1
"#,
                    urdf.display()
                ),
            )
            .unwrap();
            let out = dir.path().join(format!("out-{what}-{weight}"));
            let o = crate::run_common::tasl_run(&task, &out, &["-q"]);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let s = crate::run_common::summary(&out);
            assert_eq!(s["ticks"], 1001, "{s}");
            assert_eq!(s["solver_failures"], 0, "{what} goal, weight {weight}: {s}");
        }
    }
}

/// `tasl run` on a 150-joint serial chain: more variables than the fast path takes, so Clarabel
/// solves every tick, and the run says so on stderr and in summary.json's warnings; a 20-joint
/// chain runs on the fast path without the warning.
#[test]
fn a_large_task_runs_on_clarabel_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    for (n, warned) in [(20, false), (150, true)] {
        let mut urdf = String::from("<robot name=\"chain\"><link name=\"l0\"/>");
        for i in 1..=n {
            let axis = if i % 2 == 1 { "0 0 1" } else { "0 1 0" };
            urdf.push_str(&format!(
                "<link name=\"l{i}\"/><joint name=\"j{i}\" type=\"revolute\"><parent \
                 link=\"l{p}\"/><child link=\"l{i}\"/><origin xyz=\"0 0 {h}\"/><axis \
                 xyz=\"{axis}\"/><limit lower=\"-3\" upper=\"3\" effort=\"1\" \
                 velocity=\"2\"/></joint>",
                p = i - 1,
                h = 1.0 / n as f64
            ));
        }
        urdf.push_str("</robot>");
        std::fs::write(dir.path().join("chain.urdf"), urdf).unwrap();
        let initial = vec!["0.01"; n].join(", ");
        let task = dir.path().join("chain.task");
        std::fs::write(
            &task,
            format!(
                "robot arm = urdf(\"chain.urdf\") initial [{initial}]\n\
                 let tip = arm.frame(\"l{n}\")\n\
                 constraint reach: error tip.origin = vector(0.3, 0.2, 0.7) gain 1 soft\n\
                 duration 0.01\n"
            ),
        )
        .unwrap();
        let out_dir = dir.path().join(format!("out{n}"));
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_tasl"))
            .arg("run")
            .arg(&task)
            .arg("--out")
            .arg(&out_dir)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{stderr}");
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
                .unwrap();
        let warnings = summary["warnings"].to_string();
        let says = "more than the fast path's 128: Clarabel solved every tick";
        assert_eq!(warnings.contains(says), warned, "n = {n}: {warnings}");
        assert_eq!(stderr.contains(says), warned, "n = {n}: {stderr}");
        assert_eq!(summary["solver_failures"], 0, "{summary:#}");
    }
}
