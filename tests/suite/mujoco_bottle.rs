//! The bottle-opening application (docs/applications/bottle.md) in MuJoCo: the success
//! detector (the cork's hinge, read from the simulation) against the teacher's gestures, and
//! a reduced Table II sweep of the execution task through `tasl sweep`.
use crate::run_common::root;
use nalgebra::Vector3;
use tasl::lfd::preprocess::segment_count;
use tasl::lfd::PreprocessOptions;
use tasl_teach::bottle::{teach, Gesture, Session, Setup, CORK_OPEN_RAD};

fn session(gesture: Gesture) -> Session {
    Session::nominal(gesture)
}

/// The scripted opening at the true pose levers the cork well past the threshold, its
/// recording splits into approach, contact and retract with the paper's thresholds, and it
/// presses along the blade against the skirt (over 5 N); the same
/// gesture 3 cm beside the cork, pressing down on the cork and pushing it sideways leave it
/// closed (below a tenth of the threshold, so the detector is not marginal).
#[test]
fn the_cork_opens_only_when_levered() {
    let setup = Setup::shipped(&root()).noiseless();
    let open = teach(&setup, &session(Gesture::Open)).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        open.cork_max > 1.3 * CORK_OPEN_RAD,
        "the opening turned the cork {} rad",
        open.cork_max
    );
    assert!(open.opened());
    let options = PreprocessOptions {
        force_threshold: 0.9,
        moment_threshold: 0.01,
        ..PreprocessOptions::default()
    };
    assert_eq!(
        segment_count(&open.demonstration, &options),
        3,
        "approach, contact, retract"
    );
    // The hand presses the hook 5 mm along the blade (the task frame's x) into its 1500 N/m
    // wrist: the skirt pushes back along -x by well over the 2.6-3 N of a 2 mm press, which
    // is what gives the execution's wrench constraint its reach toward the skirt.
    let along_blade = open
        .demonstration
        .force
        .iter()
        .map(|f| -f.x)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        along_blade > 5.0,
        "the skirt pushed back along the blade with at most {along_blade} N"
    );

    for (name, gesture) in [
        (
            "beside the cork",
            Gesture::Miss(Vector3::new(0.03, 0.0, 0.0)),
        ),
        ("pressing", Gesture::Press),
        ("pushing", Gesture::Push),
    ] {
        let o = teach(&setup, &session(gesture)).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            !o.opened() && o.cork_max < 0.1 * CORK_OPEN_RAD,
            "{name}: the cork turned {} rad",
            o.cork_max
        );
        if name != "beside the cork" {
            assert!(
                o.max_force > 5.0,
                "{name}: only {} N on the cork",
                o.max_force
            );
        }
    }
}

/// `tasl sweep` over the shipped execution task (motion + wrench, p* from vision with its
/// ±5 mm error): at the vision's point the cork comes off; with p* shifted 30 mm along x the
/// hook closes beside the cork and the detector reports the failure.
#[test]
fn reduced_table2_sweep_detects_a_forced_failure() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sw");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_tasl"))
        .args(["sweep", "tasks/bottle_open.task", "--grid", "dx=0,0.03"])
        .args(["--trials", "1", "--seed", "1", "--jobs", "2", "--quiet"])
        .args(["--success", "monitor:finished"])
        .args(["--require", "scene.cork_hinge.position.max>0.5"])
        .args(["--out", out.to_str().unwrap()])
        .args([
            "--",
            "--robot",
            "mujoco",
            "--scene",
            "tasks/scenes/bottle.xml",
        ])
        .args(["--vision", "p_star=cork_contact,0.005"])
        .args(["--record", "joint:cork_hinge"])
        .current_dir(root())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    let outcome: Vec<(String, bool)> = report["cells"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["params"]["dx"].as_f64().unwrap().to_string(),
                c["runs"][0]["success"].as_bool().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        outcome,
        [("0".to_string(), true), ("0.03".to_string(), false)],
        "{report:#}"
    );
}

/// The speed-up of seed 002 (Fig. 4d): the 1.5× opener with ξ̇_f × 3.5, toward the ground-truth
/// contact point, with the model and Table I parameters unchanged, opens the cork. It failed
/// (hook short of the cork) while the w₄ ramp was 1 s of clock time instead of a stretch of ξ.
#[test]
fn sped_up_long_opener_opens_the_cork() {
    let dir = tempfile::tempdir().unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_tasl"))
        .args([
            "run",
            "tasks/bottle_open_long.task",
            "--set",
            "xi_speed=3.5",
        ])
        .args(["--robot", "mujoco", "--scene", "tasks/scenes/bottle.xml"])
        .args(["--vision", "p_star=cork_contact,0"])
        .args(["--record", "joint:cork_hinge"])
        .args(["--out", dir.path().to_str().unwrap()])
        .current_dir(root())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["stop_reason"], "monitor:finished", "{summary:#}");
    let opened = summary["scene"]["cork_hinge"]["position"]["max"]
        .as_f64()
        .unwrap();
    assert!(opened > 0.5, "cork hinge reached {opened} rad");
    // The run is sped up: it ends in well under half the 1× run's 9 s.
    assert!(summary["sim_time_s"].as_f64().unwrap() < 4.0, "{summary:#}");
}
