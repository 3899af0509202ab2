//! The `limits` clauses for acceleration limits and joint regularization weights.

use std::path::{Path, PathBuf};
use tasl::control::{Controller, ControllerSettings};

fn load(source: &str) -> Result<tasl::lang::LoadedTask, String> {
    let base = PathBuf::from(env!("TASL_ROOT")).join("tasks");
    tasl::lang::load_source(Path::new("t.task"), source, &base, &[]).map_err(|d| d.to_string())
}

const ROBOT: &str = r#"robot arm = urdf("../urdf/planar_2r.urdf") initial [0, 0]
"#;

#[test]
fn one_acceleration_limit_for_every_joint() {
    let t = load(&format!("{ROBOT}limits acceleration 5")).unwrap();
    let limits = t.task.limits();
    assert!(limits.acceleration);
    for (_, v) in &t.joints {
        let info = &t.task.graph().variables()[v.index()];
        assert_eq!(limits.acceleration_limit(*v, info), Some(5.0));
    }
}

#[test]
fn per_joint_acceleration_limits_and_the_default() {
    let t = load(&format!("{ROBOT}limits acceleration [3, 4]")).unwrap();
    let limits = t.task.limits();
    let got: Vec<_> = t
        .joints
        .iter()
        .map(|(_, v)| limits.acceleration_limit(*v, &t.task.graph().variables()[v.index()]))
        .collect();
    assert_eq!(got, vec![Some(3.0), Some(4.0)]);
    // Without a clause: v_max / 0.25 s (the planar arm's joints have v_max = 2 rad/s).
    let t = load(ROBOT).unwrap();
    let (_, v) = t.joints[0];
    let info = &t.task.graph().variables()[v.index()];
    assert_eq!(t.task.limits().acceleration_limit(v, info), Some(8.0));
    let t = load(&format!("{ROBOT}limits acceleration off")).unwrap();
    assert!(!t.task.limits().acceleration);
    assert_eq!(t.task.limits().acceleration_limit(v, info), None);
}

#[test]
fn bad_acceleration_limits_are_refused() {
    let e = load(&format!("{ROBOT}limits acceleration [3, 4, 5]")).unwrap_err();
    assert!(e.contains("3 values for 2 joints"), "{e}");
    let e = load(&format!("{ROBOT}limits acceleration -1")).unwrap_err();
    assert!(e.contains("must be positive"), "{e}");
    let e = load(&format!("{ROBOT}limits acceleration [1, 0]")).unwrap_err();
    assert!(e.contains("must be positive"), "{e}");
}

#[test]
fn joint_regularization_weights_reach_the_qp() {
    let t = load(&format!("{ROBOT}limits regularization [0.5, 0.25]")).unwrap();
    let joints = t.joints.clone();
    let settings = ControllerSettings {
        damping: 0.0,
        ..ControllerSettings::default()
    };
    let ctrl = Controller::new(t.task, &settings).unwrap();
    let p = ctrl.qp_data().p.to_vec();
    assert_eq!(p[ctrl.column(joints[0].1)], 0.5);
    assert_eq!(p[ctrl.column(joints[1].1)], 0.25);
    let t = load(&format!("{ROBOT}limits regularization 0.125")).unwrap();
    for (_, v) in &t.joints {
        assert_eq!(t.task.graph().variables()[v.index()].weight, Some(0.125));
    }
    let e = load("limits regularization 0.1").unwrap_err();
    assert!(e.contains("before the robot"), "{e}");
}
