//! Self-collision kept during a large posture change: the 3R arm folds its elbow down past
//! its own column. Clearances are recomputed from the recorded joints: the hand sphere and
//! link3's capsule against link1's cylinder (point-to-cylinder distance, exact, minimised
//! along link3's axis at 0.5 mm spacing).

use super::runs::parse;
use crate::run_common::run_in_process;
use nalgebra::{Point3, Vector2};
use std::path::Path;
use tasl::control::ControllerSettings;
use tasl::robot::RobotModel;

const MARGIN: f64 = 0.01;

/// Distance from `p` (link1 frame) to link1's cylinder: radius 0.05, z from 0 to 0.3.
fn to_cylinder(p: Point3<f64>) -> f64 {
    let radial = Vector2::new(p.x, p.y).norm() - 0.05;
    let axial = (p.z - 0.3).max(-p.z);
    if radial <= 0.0 && axial <= 0.0 {
        radial.max(axial)
    } else {
        Vector2::new(radial.max(0.0), axial.max(0.0)).norm()
    }
}

fn clearance(model: &RobotModel, q: &[f64]) -> f64 {
    let poses = model.forward_kinematics(q).unwrap();
    let idx = |n: &str| model.link_index(n).unwrap();
    let to_link1 = poses[idx("link1")].inverse();
    let hand = to_cylinder(to_link1 * (poses[idx("hand")] * Point3::origin())) - 0.05;
    let link3 = (0..=800)
        .map(|k| {
            let p = poses[idx("link3")] * Point3::new(0.0, 0.0, 0.4 * k as f64 / 800.0);
            to_cylinder(to_link1 * p) - 0.035
        })
        .fold(f64::INFINITY, f64::min);
    hand.min(link3)
}

fn run(src: &str) -> (String, Vec<f64>) {
    let model = RobotModel::from_file(super::data("arm3.urdf")).unwrap();
    let loaded = tasl::lang::load_source(Path::new("fold.task"), src, &super::data(""), &[])
        .unwrap_or_else(|d| panic!("{}", d.render(false)));
    let out = run_in_process(loaded, &ControllerSettings::default());
    let trace = parse(&out.trace);
    let c = (0..trace.rows.len())
        .step_by(10)
        .map(|i| clearance(&model, &trace.q(i, &["j1", "j2", "j3"])))
        .collect();
    (out.stop, c)
}

#[test]
fn self_distances_keep_the_folding_arm_off_itself() {
    let base = "robot arm = urdf(\"arm3.urdf\") initial [0, 0, 0]\n\
                constraint posture: error arm.joints() = [0, 1.5, 2.7] gain 2 weight 1\n\
                duration 4\n";
    let (stop, free) = run(base);
    assert_eq!(stop, "duration");
    let free_min = free.iter().copied().fold(f64::INFINITY, f64::min);
    let guarded_src = format!(
        "{base}constraint self: error self_distances(arm, 0.15, \"arm3.srdf\") target_lower {MARGIN} gain 5 hard\n"
    );
    let (stop, guarded) = run(&guarded_src);
    assert_eq!(stop, "duration");
    let guarded_min = guarded.iter().copied().fold(f64::INFINITY, f64::min);
    eprintln!("folding: minimum clearance to link1 without self-avoidance {free_min:.4} m, with it {guarded_min:.4} m");
    assert!(
        free_min < -0.05,
        "the fold must hit the column without the band ({free_min})"
    );
    assert!(
        guarded_min > MARGIN - 1e-3,
        "self-penetration: {guarded_min}"
    );
}
