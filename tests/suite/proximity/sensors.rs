//! Range sensors: rays against closed forms, their derivative against finite differences,
//! and a reading kept above a distance in a closed loop.

use super::runs::parse;
use crate::run_common::run_in_process;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::path::Path;
use std::sync::Arc;
use tasl::control::ControllerSettings;
use tasl::expr::{Evaluator, ExprGraph};
use tasl::geometry::ray::cast;
use tasl::geometry::{Body, Part, RangeSensorNode};
use tasl::robot::{RobotExpressions, RobotModel};

fn body(part: Part) -> Arc<Body> {
    Arc::new(Body::new("b", vec![part]))
}

#[test]
fn rays_hit_planes_and_spheres_where_the_closed_forms_say() {
    let plane = body(Part::plane(Isometry3::identity()));
    for theta in [0.0f64, 0.3, 0.9] {
        // 0.4 m above the plane, looking down tilted by theta.
        let dir = Vector3::new(theta.sin(), 0.0, -theta.cos());
        let hit = cast(
            Vector3::new(0.1, 0.2, 0.4),
            dir,
            2.0,
            std::slice::from_ref(&plane),
            &[Isometry3::identity()],
        );
        let hit = hit.expect("the plane is within range");
        assert!(
            (hit.range - 0.4 / theta.cos()).abs() < 1e-12,
            "{theta}: {hit:?}"
        );
    }
    let up = cast(
        Vector3::new(0.0, 0.0, 0.4),
        Vector3::z(),
        2.0,
        std::slice::from_ref(&plane),
        &[Isometry3::identity()],
    );
    assert!(up.is_none(), "looking away from the plane");
    let ball = body(Part::sphere(Isometry3::identity(), 0.1).unwrap());
    let far = cast(
        Vector3::zeros(),
        Vector3::x(),
        0.5,
        std::slice::from_ref(&ball),
        &[Isometry3::translation(1.0, 0.0, 0.0)],
    );
    assert!(far.is_none(), "beyond the maximum range");
    let near = cast(
        Vector3::zeros(),
        Vector3::x(),
        2.0,
        &[ball],
        &[Isometry3::translation(1.0, 0.0, 0.0)],
    )
    .unwrap();
    assert!((near.range - 0.9).abs() < 1e-12);
}

#[test]
fn the_range_derivative_matches_finite_differences() {
    let model = RobotModel::from_file(super::data("arm3.urdf")).unwrap();
    let hand = model.link_index("hand").unwrap();
    // A tilted box and a sphere in front of the hand's z axis for these configurations.
    let cube_pose = Isometry3::from_parts(
        Translation3::new(1.0, 0.1, 1.0),
        UnitQuaternion::from_euler_angles(0.2, 0.3, 0.1),
    );
    let ball_pose = Isometry3::translation(0.9, -0.2, 0.6);
    let bodies = vec![
        body(Part::cuboid(Isometry3::identity(), Vector3::new(0.2, 0.6, 0.6)).unwrap()),
        body(Part::sphere(Isometry3::identity(), 0.15).unwrap()),
    ];
    let poses = [cube_pose, ball_pose];
    let node = Arc::new(RangeSensorNode::new(2.0, bodies.clone()));
    let mut g = ExprGraph::new();
    let robot = RobotExpressions::build(&model, &mut g).unwrap();
    let sensor = robot.link_frame("hand").unwrap();
    let mut frames = vec![sensor.into()];
    for p in &poses {
        frames.push(g.const_frame(p).into());
    }
    let out = g.node(node, &frames).unwrap();
    let r = out[0].as_scalar().unwrap();
    let vars: Vec<_> = robot.joint_vars().iter().map(|(v, _)| *v).collect();
    let range_at = |q: &[f64]| {
        let f = model.forward_kinematics(q).unwrap()[hand];
        cast(
            f.translation.vector,
            f.rotation * Vector3::z(),
            2.0,
            &bodies,
            &poses,
        )
        .map_or(2.0, |h| h.range)
    };
    let mut hits = 0;
    for q in [
        [0.0, 0.5, 0.8],
        [0.1, 0.6, 0.4],
        [-0.3, 0.4, 1.0],
        [0.2, 0.9, 0.2],
        [-0.1, 0.7, 0.9],
    ] {
        let mut ev = Evaluator::new(&g, &[r.id()]);
        for (v, x) in vars.iter().zip(&q) {
            ev.set_position(*v, *x);
        }
        ev.evaluate(&g, 0.0);
        let value = ev.scalar(r);
        assert!((value - range_at(&q)).abs() < 1e-12);
        if value >= 2.0 {
            continue;
        }
        hits += 1;
        let jac = ev.jacobian(r.into());
        for k in 0..3 {
            let h = 1e-6;
            let (mut qp, mut qm) = (q, q);
            qp[k] += h;
            qm[k] -= h;
            let numeric = (range_at(&qp) - range_at(&qm)) / (2.0 * h);
            let analytic = jac[(0, vars[k].index())];
            assert!(
                (numeric - analytic).abs() < 1e-5,
                "q {q:?} joint {k}: {analytic} vs {numeric}"
            );
        }
    }
    assert!(hits >= 3, "only {hits} configurations see an obstacle");
}

#[test]
fn a_range_reading_kept_above_a_distance_stops_the_hand_before_a_wall() {
    // The hand's z axis points along link3; the reach pushes the hand into a wall whose face
    // is at x = 0.85, and the band keeps the reading along that axis at 0.15 m or more.
    let src = |band: bool| {
        format!(
            "robot arm = urdf(\"arm3.urdf\") initial [0, 0.5, 0.8]\n\
             let wall = box(vector(0.1, 2, 2), frame(rot_z(0), vector(0.9, 0, 0.9)))\n\
             let reading = range_sensor(arm.frame(\"hand\"), 0.5, wall)\n\
             constraint reach: error arm.frame(\"hand\").origin = vector(0.95, 0, 0.9) gain 2 weight 1\n\
             {}duration 3\n",
            if band { "constraint keep: error reading target_lower 0.15 gain 5 hard\n" } else { "" }
        )
    };
    let model = RobotModel::from_file(super::data("arm3.urdf")).unwrap();
    let hand = model.link_index("hand").unwrap();
    let gap_along_axis = |trace: &crate::run_common::Trace| {
        (0..trace.rows.len())
            .map(|i| {
                let f = model
                    .forward_kinematics(&trace.q(i, &["j1", "j2", "j3"]))
                    .unwrap()[hand];
                let u = f.rotation * Vector3::z();
                if u.x > 1e-3 {
                    (0.85 - f.translation.vector.x) / u.x
                } else {
                    f64::INFINITY
                }
            })
            .fold(f64::INFINITY, f64::min)
    };
    let run = |s: &str| {
        let loaded = tasl::lang::load_source(Path::new("sensor.task"), s, &super::data(""), &[])
            .unwrap_or_else(|d| panic!("{}", d.render(false)));
        let out = run_in_process(loaded, &ControllerSettings::default());
        assert_eq!(out.stop, "duration");
        parse(&out.trace)
    };
    let free = gap_along_axis(&run(&src(false)));
    let kept = gap_along_axis(&run(&src(true)));
    eprintln!("range along the hand axis: {free:.4} m without the band, {kept:.4} m with it");
    assert!(
        free < 0.14,
        "the reach must bring the hand close to the wall ({free})"
    );
    assert!(kept > 0.15 - 1e-3, "the reading went below 0.15 m: {kept}");
}
