//! Contour following (seed 002, section V.B) in MuJoCo: the success detectors of
//! tasks/scenes/contour.xml checked with the scripted teacher, and a reduced sweep of
//! tasks/contour_follow.task (feature `mujoco`).
//!
//! The detectors are MuJoCo's: the touch sensors on the section's 20 sites (normal force of
//! the contacts inside each) and the workpiece body's displacement. The teacher's strokes are
//! planned from the true workpiece pose and never see a controller.
use crate::run_common::root;
use tasl::lfd::Demonstration;
use tasl_teach::contour::{
    perform, Outcome, Placement, Sensing, Setup, Stroke, DRAG_THRESHOLD, SECTION_SITES,
};

/// The friction force that holds the workpiece: the mat's μ = 1 times the 2 kg workpiece's
/// weight (the scene's numbers, not the simulation's).
const HOLDING_FORCE: f64 = 1.0 * 2.0 * 9.81;

fn stroke(edit: impl FnOnce(&mut Stroke)) -> Outcome {
    let mut s = Stroke::default();
    edit(&mut s);
    perform(
        &Setup::shipped(&root()),
        Placement::default(),
        &s,
        &Sensing::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// The recorded force norms while the bearing is in the middle of the section (the middle
/// third of the samples whose force exceeds 2 N).
fn mid_contact_forces(d: &Demonstration) -> Vec<f64> {
    let f: Vec<f64> = d
        .force
        .iter()
        .map(|f| f.norm())
        .filter(|&f| f > 2.0)
        .collect();
    let n = f.len();
    f[n / 3..2 * n / 3].to_vec()
}

/// A calm stroke at the true pose follows the whole section while in contact (every site
/// touched: coverage ≥ 95 %) without moving the workpiece, and the force the F/T sensor
/// records along the section is the one the hand pushes with through its wrist.
#[test]
fn teacher_follow_at_the_true_pose_succeeds() {
    let o = stroke(|_| {});
    assert_eq!(o.touch_max.len(), SECTION_SITES);
    assert!(
        o.coverage() >= 0.95,
        "coverage {}: {:?}",
        o.coverage(),
        o.touch_max
    );
    assert!((o.coverage() - 1.0).abs() < 1e-12, "{:?}", o.touch_max);
    assert!(!o.dragged(), "moved {} m", o.displacement_max);
    assert!(o.success());
    let f = mid_contact_forces(&o.demonstration);
    let mean = f.iter().sum::<f64>() / f.len() as f64;
    let target = Stroke::default().normal_force;
    assert!(
        (mean - target).abs() < 0.25 * target,
        "mean normal force {mean} N, the hand pushes {target} N"
    );
}

/// Pushing far harder than the mat's friction holds (45 N against μ m g = 19.6 N) drags the
/// workpiece: the displacement detector says so, and the force did exceed the holding force.
#[test]
fn a_push_far_too_hard_is_detected_as_dragged() {
    let o = stroke(|s| s.normal_force = 45.0);
    assert!(o.dragged(), "moved only {} m", o.displacement_max);
    assert!(o.displacement_max > DRAG_THRESHOLD);
    assert!(
        o.force_max > HOLDING_FORCE,
        "largest force {} N, holding force {HOLDING_FORCE} N",
        o.force_max
    );
    assert!(!o.success());
}

/// A path 20 mm outside the contour never touches it: coverage far below 95 %, nothing
/// dragged. One that stops 30° before the section's end (of 90°) covers only part of it.
#[test]
fn a_path_that_misses_the_contour_is_detected_as_low_coverage() {
    let o = stroke(|s| s.radial_offset = 0.02);
    assert!(o.coverage() < 0.95, "coverage {}", o.coverage());
    assert_eq!(o.coverage(), 0.0, "{:?}", o.touch_max);
    assert!(!o.dragged());
    assert!(!o.success());
    // Stopping 30° short of the section's end leaves its last third untouched.
    let o = stroke(|s| s.overrun = -(30f64.to_radians()));
    assert!(o.coverage() < 0.95, "coverage {}", o.coverage());
    assert!(o.coverage() > 0.5, "coverage {}", o.coverage());
    assert!(!o.dragged());
}

/// `--require` conditions of a contour sweep: every section site touched, workpiece not dragged.
fn detector_conditions() -> Vec<String> {
    let mut c = vec![format!("scene.workpiece.displacement.max<{DRAG_THRESHOLD}")];
    c.extend((0..SECTION_SITES).map(|k| format!("scene.touch_{k:02}.0.max>=1")));
    c
}

/// The reduced sweep of docs/applications/contour.md: motion + wrench with p* from the
/// simulated vision (5 mm error) succeeds, and p* shifted 30 mm on purpose fails, detected by
/// the scene's detectors (the run itself ends normally, at its exit monitor).
#[test]
fn reduced_sweep_succeeds_and_detects_a_30_mm_shift() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_tasl"));
    cmd.args(["sweep", "tasks/contour_follow.task", "--grid", "dpx=0,0.03"])
        .args(["--set", "constraint_set=0", "--trials", "1", "--seed", "3"])
        .args(["--success", "monitor:finished", "--quiet"])
        .args(["--out", out.to_str().unwrap()]);
    for c in detector_conditions() {
        cmd.args(["--require", &c]);
    }
    cmd.args([
        "--",
        "--robot",
        "mujoco",
        "--scene",
        "tasks/scenes/contour.xml",
    ])
    .args(["--vision", "p_star=first_contact,0.005"])
    .args(["--record", "body:workpiece"]);
    for k in 0..SECTION_SITES {
        cmd.args(["--record", &format!("sensor:touch_{k:02}")]);
    }
    let o = cmd.current_dir(root()).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    let cells = report["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 2);
    for cell in cells {
        let dpx = cell["params"]["dpx"].as_f64().unwrap();
        let run = &cell["runs"][0];
        assert_eq!(run["stop_reason"], "monitor:finished", "{run}");
        if dpx == 0.0 {
            assert_eq!(run["success"], true, "{run}");
        } else {
            assert_eq!(run["success"], false, "{run}");
            let unmet = run["unmet"].as_array().unwrap();
            assert!(
                unmet
                    .iter()
                    .any(|u| u.as_str().unwrap().starts_with("scene.")),
                "{run}"
            );
        }
    }
}

/// The shipped demonstrations are what the documented teacher command writes
/// (`teach_contour --seed 1`): the same session regenerated matches them sample by sample
/// (within the CSV's rounding, and loosely enough for another machine's floating point).
#[test]
fn shipped_demonstrations_come_from_the_seeded_teacher() {
    let setup = Setup::shipped(&root());
    for (k, (placement, stroke, sensing)) in
        tasl_teach::contour::session(1, 5).into_iter().enumerate()
    {
        let path = root().join(format!("tasks/contour/demos/demo_{:02}.csv", k + 1));
        let shipped = Demonstration::from_csv_file(&path).unwrap_or_else(|e| panic!("{e}"));
        let d = perform(&setup, placement, &stroke, &sensing)
            .unwrap_or_else(|e| panic!("{e}"))
            .demonstration;
        assert_eq!(d.len(), shipped.len(), "{}", path.display());
        for i in 0..d.len() {
            assert!(
                (d.t[i] - shipped.t[i]).abs() < 1e-3,
                "{} t[{i}]",
                path.display()
            );
            let dp = (d.position[i] - shipped.position[i]).norm();
            let df = (d.force[i] - shipped.force[i]).norm();
            assert!(
                dp < 1e-4 && df < 0.05,
                "{} row {i}: {dp} m, {df} N",
                path.display()
            );
        }
    }
}
