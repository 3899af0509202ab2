//! Randomized avoidance: 1000 runs of the 3R arm reaching for a random goal with a sphere
//! placed on the straight path, a hard distance band on the hand, link3 and link2. The
//! distances are recomputed from the recorded joints with closed forms.

use super::runs::{parse, segment_distance};
use crate::run_common::run_in_process;
use nalgebra::{Point3, Vector3};
use std::path::Path;
use tasl::control::ControllerSettings;
use tasl::robot::RobotModel;
use tasl::support::random::SplitMix64;

const MARGIN: f64 = 0.02;

/// The smallest distance of the hand sphere, link3's and link2's capsules to the ball.
fn clearance(model: &RobotModel, q: &[f64], centre: Vector3<f64>, radius: f64) -> f64 {
    let poses = model.forward_kinematics(q).unwrap();
    let c = Point3::from(centre);
    let idx = |n: &str| model.link_index(n).unwrap();
    let hand = (c - poses[idx("hand")] * Point3::origin()).norm() - 0.05;
    let seg = |link: &str, r: f64| {
        let p = poses[idx(link)];
        segment_distance(c, p * Point3::origin(), p * Point3::new(0.0, 0.0, 0.4)) - r
    };
    hand.min(seg("link3", 0.035)).min(seg("link2", 0.04)) - radius
}

#[test]
fn a_thousand_random_reaches_never_penetrate() {
    let model = RobotModel::from_file(super::data("arm3.urdf")).unwrap();
    let hand = model.link_index("hand").unwrap();
    let mut rng = SplitMix64::new(0x9e37_79b9_7f4a_7c15);
    let (mut runs, mut below_margin, mut penetrations, mut early_stops) = (0, 0, 0, 0);
    let mut worst = f64::INFINITY;
    let mut free_penetrations = 0;
    while runs < 1000 {
        let q0 = [
            rng.range(-1.0, 1.0),
            rng.range(0.2, 0.8),
            rng.range(0.4, 1.2),
        ];
        let qg = [
            q0[0] + rng.range(0.8, 2.0) * if rng.range(0.0, 1.0) < 0.5 { -1.0 } else { 1.0 },
            rng.range(0.2, 0.8),
            rng.range(0.4, 1.2),
        ];
        let start = model.forward_kinematics(&q0).unwrap()[hand]
            .translation
            .vector;
        let goal = model.forward_kinematics(&qg).unwrap()[hand]
            .translation
            .vector;
        let radius = rng.range(0.04, 0.09);
        let centre = (start + goal) / 2.0
            + Vector3::new(
                rng.range(-0.03, 0.03),
                rng.range(-0.03, 0.03),
                rng.range(-0.03, 0.03),
            );
        // Placements that already touch the arm at the start or at the goal are drawn again.
        if clearance(&model, &q0, centre, radius) < MARGIN + 0.01
            || clearance(&model, &qg, centre, radius) < 0.0
        {
            continue;
        }
        let ball = format!(
            "sphere({radius}, frame(rot_z(0), vector({}, {}, {})))",
            centre.x, centre.y, centre.z
        );
        let avoid: String = ["hand", "link3", "link2"]
            .iter()
            .map(|l| format!("constraint avoid_{l}: error distance(arm.link(\"{l}\"), ball, 0.25) target_lower {MARGIN} gain 5 hard\n"))
            .collect();
        let src = format!(
            "robot arm = urdf(\"arm3.urdf\") initial [{}, {}, {}]\n\
             let ball = {ball}\n\
             constraint reach: error arm.frame(\"hand\").origin = vector({}, {}, {}) gain 2 weight 1\n\
             {avoid}duration 1.5\n",
            q0[0], q0[1], q0[2], goal.x, goal.y, goal.z
        );
        let load = |src: &str| {
            tasl::lang::load_source(Path::new("random.task"), src, &super::data(""), &[])
                .unwrap_or_else(|d| panic!("{}", d.render(false)))
        };
        if runs < 100 {
            // The same reach without the band: the placements must be in the way.
            let free = parse(
                &run_in_process(
                    load(&src.replace(&avoid, "")),
                    &ControllerSettings::default(),
                )
                .trace,
            );
            let min = (0..free.rows.len())
                .step_by(5)
                .map(|i| clearance(&model, &free.q(i, &["j1", "j2", "j3"]), centre, radius))
                .fold(f64::INFINITY, f64::min);
            if min < -1e-3 {
                free_penetrations += 1;
            }
        }
        let out = run_in_process(load(&src), &ControllerSettings::default());
        if out.stop != "duration" {
            early_stops += 1;
        }
        assert!(!out.trace.contains("NaN"), "NaN in run {runs}");
        let trace = parse(&out.trace);
        let min = (0..trace.rows.len())
            .step_by(5)
            .map(|i| clearance(&model, &trace.q(i, &["j1", "j2", "j3"]), centre, radius))
            .fold(f64::INFINITY, f64::min);
        worst = worst.min(min);
        if min < MARGIN - 1e-3 {
            below_margin += 1;
        }
        if min < -1e-3 {
            penetrations += 1;
        }
        runs += 1;
    }
    eprintln!("without the band, {free_penetrations} of the first 100 reaches penetrate");
    assert!(
        free_penetrations >= 50,
        "the placements are rarely in the way: {free_penetrations}"
    );
    eprintln!(
        "{runs} runs: {penetrations} penetrations beyond 1 mm, {below_margin} below the margin by more than 1 mm, {early_stops} stopped early, worst clearance {worst:.4} m"
    );
    assert_eq!(penetrations, 0);
}
