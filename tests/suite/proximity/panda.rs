//! tasks/panda_avoid.task: the Panda reaches towards a table while a sphere comes the other
//! way. Clearances are recomputed from the recorded joints with the forward kinematics and
//! closed forms (sphere–sphere, sphere–plane) over the URDF's collision spheres.

use super::runs::parse;
use crate::run_common::{root, run_in_process};
use nalgebra::{Point3, Vector3};
use tasl::control::ControllerSettings;
use tasl::robot::{Geometry, RobotModel};

const LINKS: [&str; 4] = ["panda_link5", "panda_link6", "panda_link7", "panda_hand"];

/// (smallest link–ball clearance, smallest hand–table clearance) over the run of `src`.
fn clearances(src: &str) -> (f64, f64) {
    let path = root().join("tasks/panda_avoid.task");
    let loaded = tasl::lang::load_source(&path, src, &root().join("tasks"), &[])
        .unwrap_or_else(|d| panic!("{}", d.render(false)));
    let joints: Vec<String> = loaded.joints.iter().map(|(n, _)| n.clone()).collect();
    let out = run_in_process(loaded, &ControllerSettings::default());
    assert_eq!(out.stop, "duration");
    let trace = parse(&out.trace);
    let model =
        RobotModel::from_file(root().join("tests/data/proximity/panda_spheres.urdf")).unwrap();
    let names: Vec<&str> = joints.iter().map(String::as_str).collect();
    let times = trace.series("time");
    let (mut ball_min, mut table_min) = (f64::INFINITY, f64::INFINITY);
    for (i, &t) in times.iter().enumerate() {
        let poses = model.forward_kinematics(&trace.q(i, &names)).unwrap();
        let ball = Point3::new(0.47, 0.5 - 0.25 * t, 0.3);
        for link in LINKS {
            let k = model.link_index(link).unwrap();
            for c in &model.links()[k].collisions {
                let Geometry::Sphere { radius } = c.geometry else {
                    panic!("spheres only")
                };
                let centre = poses[k] * (c.origin * Point3::origin());
                ball_min = ball_min.min((centre - ball).norm() - radius - 0.07);
                if link == "panda_hand" {
                    table_min = table_min.min(centre.coords.dot(&Vector3::z()) - radius - 0.2);
                }
            }
        }
    }
    (ball_min, table_min)
}

#[test]
fn the_panda_reaches_past_a_moving_sphere_and_stops_above_the_table() {
    let src = std::fs::read_to_string(root().join("tasks/panda_avoid.task")).unwrap();
    let (ball, table) = clearances(&src);
    // The same reach with the bands opened up.
    let free_src = src
        .replace("target_lower 0.03", "target_lower -10")
        .replace("target_lower 0.02", "target_lower -10");
    let (free_ball, free_table) = clearances(&free_src);
    eprintln!("panda: sphere clearance {ball:.4} m (free {free_ball:.4}), table clearance {table:.4} m (free {free_table:.4})");
    assert!(
        free_ball < 0.0 && free_table < 0.0,
        "the free reach must hit both"
    );
    assert!(ball > 0.03 - 1e-3, "{ball}");
    assert!(table > 0.02 - 1e-3, "{table}");
}
