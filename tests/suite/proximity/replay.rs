//! The shipped example tasks/avoid_hand.task with the person's hand replayed from
//! tasks/proximity/hand.csv (`tasl run --inputs`): the arm gives way. Clearances are
//! recomputed from the recorded joints and the recorded hand with closed forms.

use super::runs::segment_distance;
use crate::run_common::{root, tasl_run, Trace};
use nalgebra::{Point3, Vector3};
use tasl::robot::RobotModel;

/// The worst clearance (m) of a run of `task_text` against
/// the replayed hand, and of the arm held still.
fn replayed_clearance(task_text: &str) -> (f64, f64) {
    let dir = tempfile::tempdir().unwrap();
    // In a folder of its own (tests that list tasks/*.task run in parallel), with the robot's
    // path made absolute.
    let arm = root().join("tests/data/proximity/arm3.urdf");
    let task = dir.path().join("avoid_hand.task");
    let text = task_text.replace("../tests/data/proximity/arm3.urdf", arm.to_str().unwrap());
    std::fs::write(&task, text).unwrap();
    let recording = root().join("tasks/proximity/hand.csv");
    let out = tasl_run(
        &task,
        dir.path(),
        &["--inputs", recording.to_str().unwrap()],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let trace = Trace::read(dir.path());
    // The recorded hand, held between samples as the replay does.
    let text = std::fs::read_to_string(&recording).unwrap();
    let samples: Vec<(f64, Vector3<f64>)> = text
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|c| c.parse().unwrap()).collect();
            (v[0], Vector3::new(v[1], v[2], v[3]))
        })
        .collect();
    let person = |t: f64| {
        samples
            .iter()
            .rev()
            .find(|s| s.0 <= t + 1e-9)
            .map_or(Vector3::new(1.5, 0.0, 0.871), |s| s.1)
    };
    let model = RobotModel::from_file(root().join("tests/data/proximity/arm3.urdf")).unwrap();
    let (hand, link3) = (
        model.link_index("hand").unwrap(),
        model.link_index("link3").unwrap(),
    );
    let times = trace.series("time");
    let clearance = |q: &[f64], c: Point3<f64>| {
        let poses = model.forward_kinematics(q).unwrap();
        let d_hand = (c - poses[hand] * Point3::origin()).norm() - 0.05 - 0.08;
        let a = poses[link3] * Point3::origin();
        let b = poses[link3] * Point3::new(0.0, 0.0, 0.4);
        d_hand.min(segment_distance(c, a, b) - 0.035 - 0.08)
    };
    let worst = times
        .iter()
        .enumerate()
        .map(|(i, &t)| clearance(&trace.q(i, &["j1", "j2", "j3"]), Point3::from(person(t))))
        .fold(f64::INFINITY, f64::min);
    // Holding still would have been hit: the recording passes through the resting arm.
    let still = samples
        .iter()
        .map(|s| clearance(&[0.0, 0.5, 0.8], Point3::from(s.1)))
        .fold(f64::INFINITY, f64::min);
    (worst, still)
}

/// The shipped task: the hand is an input `with velocity`, so the bands see its motion in
/// their ∂/∂t and hold the 3 cm margin to within 1 mm at gain 5. The same task without
/// `with velocity` lags by v/gain (0.36 m/s / 5 ≈ 7 cm) and the shapes touch.
#[test]
fn the_arm_gives_way_to_a_replayed_hand() {
    let shipped = std::fs::read_to_string(root().join("tasks/avoid_hand.task")).unwrap();
    assert!(
        shipped.contains(" with velocity"),
        "the shipped task declares the velocity"
    );
    let (worst, still) = replayed_clearance(&shipped);
    let (lagging, _) = replayed_clearance(&shipped.replace(" with velocity", ""));
    eprintln!(
        "replayed hand: clearance of the arm held still {still:.4} m, of the run {worst:.4} m, \
         without the velocity {lagging:.4} m"
    );
    assert!(
        still < 0.0,
        "the recording never reaches the resting arm ({still})"
    );
    assert!(worst > 0.029, "clearance {worst}");
    assert!(lagging < 0.005, "without the velocity: {lagging}");
}
