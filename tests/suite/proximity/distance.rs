//! Signed distances against closed forms, and the distance node's derivative against
//! finite differences of the distance itself (separated and penetrating).

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::sync::Arc;
use tasl::expr::{Evaluator, ExprGraph, Frame, VarInfo, VarKind};
use tasl::geometry::{signed_distance, Body, DistanceNode, Part};
use tasl::robot::{RobotExpressions, RobotModel};
use tasl::support::random::SplitMix64;

fn at(x: f64, y: f64, z: f64) -> Isometry3<f64> {
    Isometry3::translation(x, y, z)
}

fn body(part: Part) -> Body {
    Body::new("b", vec![part])
}

#[test]
fn sphere_sphere_matches_the_centre_distance_minus_radii() {
    let a = body(Part::sphere(Isometry3::identity(), 0.3).unwrap());
    let b = body(Part::sphere(Isometry3::identity(), 0.2).unwrap());
    for (c, _) in [
        (Vector3::new(1.0, 0.5, -0.2), ()),
        (Vector3::new(0.1, 0.2, 0.05), ()),
    ] {
        let pb = at(c.x, c.y, c.z);
        let p = signed_distance(&a, &at(0.0, 0.0, 0.0), &b, &pb, f64::INFINITY);
        assert!((p.distance - (c.norm() - 0.5)).abs() < 1e-9, "{p:?}");
        assert!((p.normal - c.normalize()).norm() < 1e-9);
        // distance = n·(p_B − p_A), separated or penetrating.
        assert!((p.normal.dot(&(p.point_b - p.point_a)) - p.distance).abs() < 1e-9);
    }
}

#[test]
fn box_plane_is_the_lowest_corner_height() {
    // A box of half sides (0.1, 0.2, 0.3) rotated about x by 0.4 rad over the plane z = 0.
    let r = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.4);
    let cube = body(Part::cuboid(Isometry3::identity(), Vector3::new(0.2, 0.4, 0.6)).unwrap());
    let plane = body(Part::plane(Isometry3::identity()));
    for h in [1.0, 0.2, 0.05] {
        let pose = Isometry3::from_parts(Translation3::new(0.3, -0.1, h), r);
        // Lowest corner: −(|R_z·h|) summed over the axes.
        let lowest = h
            - (0..3)
                .map(|k| {
                    let half = [0.1, 0.2, 0.3][k];
                    (r * Vector3::<f64>::ith(k, 1.0)).z.abs() * half
                })
                .sum::<f64>();
        let p = signed_distance(&cube, &pose, &plane, &Isometry3::identity(), f64::INFINITY);
        assert!(
            (p.distance - lowest).abs() < 1e-9,
            "h {h}: {} vs {lowest}",
            p.distance
        );
        assert!((p.normal + Vector3::z()).norm() < 1e-9, "{:?}", p.normal);
    }
}

#[test]
fn capsule_sphere_is_the_segment_distance_minus_radii() {
    // Capsule along z of half length 0.2, radius 0.05; spheres beside and beyond its end.
    let cap = body(Part::capsule(Isometry3::identity(), 0.05, 0.4).unwrap());
    let ball = body(Part::sphere(Isometry3::identity(), 0.1).unwrap());
    for c in [
        Vector3::<f64>::new(0.4, 0.0, 0.1),
        Vector3::new(0.3, 0.2, 0.5),
        Vector3::new(0.0, 0.0, -0.6),
        Vector3::new(0.1, 0.05, 0.0),
    ] {
        let nearest = Vector3::new(0.0, 0.0, c.z.clamp(-0.2, 0.2));
        let expected = (c - nearest).norm() - 0.15;
        let p = signed_distance(
            &cap,
            &Isometry3::identity(),
            &ball,
            &at(c.x, c.y, c.z),
            10.0,
        );
        assert!(
            (p.distance - expected).abs() < 1e-9,
            "{c:?}: {} vs {expected}",
            p.distance
        );
    }
}

#[test]
fn capsule_capsule_between_skew_axes() {
    // Axis z at the origin and axis x at height... offset along y by 0.5: the segments'
    // nearest points are (0,0,0) and (0,0.5,0), distance 0.5 minus both radii.
    let a = body(Part::capsule(Isometry3::identity(), 0.05, 0.4).unwrap());
    let b = body(Part::capsule(Isometry3::identity(), 0.07, 0.4).unwrap());
    let pb = Isometry3::from_parts(
        Translation3::new(0.0, 0.5, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2),
    );
    let p = signed_distance(&a, &Isometry3::identity(), &b, &pb, 10.0);
    assert!((p.distance - 0.38).abs() < 1e-9, "{p:?}");
}

#[test]
fn beyond_the_activation_distance_the_value_is_a_lower_bound() {
    let a = body(Part::sphere(Isometry3::identity(), 0.1).unwrap());
    let p = signed_distance(&a, &at(0.0, 0.0, 0.0), &a, &at(2.0, 0.0, 0.0), 0.5);
    assert!(!p.active);
    assert!(p.distance >= 0.5 && p.distance <= 1.8 + 1e-12, "{p:?}");
    let q = signed_distance(&a, &at(0.0, 0.0, 0.0), &a, &at(0.5, 0.0, 0.0), 0.5);
    assert!(q.active && (q.distance - 0.3).abs() < 1e-9);
}

/// The arm's link frames, a distance node between `link` and `obstacle` at `obstacle_pose`,
/// and the node's distance and joint Jacobian at `q`, with central differences of the
/// distance computed from the forward kinematics and the same query.
fn node_and_differences(
    link: &str,
    obstacle: Body,
    obstacle_pose: Isometry3<f64>,
    q: &[f64],
) -> (f64, Vec<f64>, Vec<f64>) {
    let model = RobotModel::from_file(super::data("arm3.urdf")).unwrap();
    let li = model.link_index(link).unwrap();
    let link_body = Arc::new(Body::from_link(&model, li, None, &[]).unwrap());
    let obstacle = Arc::new(obstacle);
    let node = Arc::new(DistanceNode::new(link_body, obstacle, f64::INFINITY));

    let mut g = ExprGraph::new();
    let robot = RobotExpressions::build(&model, &mut g).unwrap();
    let frame = robot.link_frame(link).unwrap();
    let ob = match g.constant_value(&tasl::expr::Value::Frame {
        rotation: obstacle_pose.rotation.to_rotation_matrix().into_inner(),
        origin: obstacle_pose.translation.vector,
    }) {
        tasl::expr::AnyExpr::Frame(f) => f,
        _ => unreachable!(),
    };
    let out = g
        .node(node.clone(), &[frame.into(), Frame::into(ob)])
        .unwrap();
    let d = out[0].as_scalar().unwrap();
    let mut ev = Evaluator::new(&g, &[d.id()]);
    let vars: Vec<_> = robot.joint_vars().iter().map(|(v, _)| *v).collect();
    for (v, x) in vars.iter().zip(q) {
        ev.set_position(*v, *x);
    }
    ev.evaluate(&g, 0.0);
    let value = ev.scalar(d);
    let jac = ev.jacobian(d.into());
    let analytic: Vec<f64> = (0..q.len()).map(|k| jac[(0, vars[k].index())]).collect();

    let distance_at = |q: &[f64]| {
        let poses = model.forward_kinematics(q).unwrap();
        node.query(&poses[li], &obstacle_pose).distance
    };
    let h = 1e-6;
    let numeric: Vec<f64> = (0..q.len())
        .map(|k| {
            let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
            qp[k] += h;
            qm[k] -= h;
            (distance_at(&qp) - distance_at(&qm)) / (2.0 * h)
        })
        .collect();
    assert!((distance_at(q) - value).abs() < 1e-12);
    (value, analytic, numeric)
}

fn assert_close(analytic: &[f64], numeric: &[f64], tol: f64, what: &str) {
    for (a, n) in analytic.iter().zip(numeric) {
        assert!(
            (a - n).abs() < tol,
            "{what}: analytic {analytic:?} vs numeric {numeric:?}"
        );
    }
}

#[test]
fn jacobian_matches_finite_differences_at_random_configurations() {
    // A small deterministic generator: the configurations are random but reproducible.
    let mut rng = SplitMix64::new(0x2545_f491_4f6c_dd1d);
    let mut uniform = |lo: f64, hi: f64| rng.range(lo, hi);
    let mut checked = 0;
    for _ in 0..40 {
        let q = [uniform(-2.0, 2.0), uniform(-1.5, 1.5), uniform(-2.0, 2.0)];
        let c = Vector3::new(uniform(-0.8, 0.8), uniform(-0.8, 0.8), uniform(0.2, 1.2));
        for (link, obstacle) in [
            ("link3", Part::sphere(Isometry3::identity(), 0.1).unwrap()),
            (
                "hand",
                Part::cuboid(Isometry3::identity(), Vector3::new(0.2, 0.1, 0.3)).unwrap(),
            ),
            (
                "link2",
                Part::capsule(Isometry3::identity(), 0.05, 0.3).unwrap(),
            ),
        ] {
            let (d, a, n) = node_and_differences(link, body(obstacle), at(c.x, c.y, c.z), &q);
            if d > 0.0 {
                // GJK (box, capsule pairs) stops with witness points good to about 1e-5 m
                // along flat or straight features, hence the looser tolerance.
                assert_close(
                    &a,
                    &n,
                    1e-4,
                    &format!("{link} at {q:?}, obstacle {c:?}, d {d}"),
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 60, "only {checked} separated cases");
}

#[test]
fn jacobian_stays_defined_when_penetrating() {
    // The hand sphere (radius 0.05) 0.03 deep into a sphere obstacle of radius 0.1, off the
    // arm's plane so every joint moves the distance.
    let q = [0.3, 0.4, 0.5];
    let model = RobotModel::from_file(super::data("arm3.urdf")).unwrap();
    let hand = model.forward_kinematics(&q).unwrap()[model.link_index("hand").unwrap()];
    let dir = Vector3::new(0.3, -0.5, 0.8).normalize();
    let c = hand.translation.vector + dir * 0.12;
    let obstacle = body(Part::sphere(Isometry3::identity(), 0.1).unwrap());
    let (d, a, n) = node_and_differences("hand", obstacle, at(c.x, c.y, c.z), &q);
    assert!((d + 0.03).abs() < 1e-9, "depth {d}");
    assert_close(&a, &n, 1e-5, "penetrating sphere");
    // A box obstacle the hand sphere sinks into through a face.
    let box_centre = hand.translation.vector + Vector3::new(0.0, 0.0, 0.12);
    let cube = body(Part::cuboid(Isometry3::identity(), Vector3::new(0.4, 0.4, 0.2)).unwrap());
    let (d, a, n) = node_and_differences(
        "hand",
        cube,
        at(box_centre.x, box_centre.y, box_centre.z),
        &q,
    );
    assert!((d + 0.03).abs() < 1e-9, "depth {d}");
    assert_close(&a, &n, 1e-5, "penetrating box");
}

#[test]
fn at_a_non_smooth_point_the_value_is_finite_and_the_derivative_one_of_the_sides() {
    // A sphere centre exactly on a box's edge diagonal: two faces are equally near. The
    // derivative is that of one face (a one-sided difference), never NaN.
    let q = [0.0, 0.0, 0.0];
    let model = RobotModel::from_file(super::data("arm3.urdf")).unwrap();
    let hand = model.forward_kinematics(&q).unwrap()[model.link_index("hand").unwrap()];
    let c = hand.translation.vector + Vector3::new(0.2, 0.0, 0.2);
    let cube = body(Part::cuboid(Isometry3::identity(), Vector3::new(0.2, 0.2, 0.2)).unwrap());
    let (d, a, _) = node_and_differences("hand", cube, at(c.x, c.y, c.z), &q);
    assert!(d.is_finite() && a.iter().all(|x| x.is_finite()));
    // Concentric: the normal is arbitrary, the value is −(r_A + r_B) and finite.
    let ball = body(Part::sphere(Isometry3::identity(), 0.1).unwrap());
    let hv = hand.translation.vector;
    let (d, a, _) = node_and_differences("hand", ball, at(hv.x, hv.y, hv.z), &q);
    assert!(
        (d + 0.15).abs() < 1e-9 && a.iter().all(|x| x.is_finite()),
        "{d} {a:?}"
    );
}

#[test]
fn the_node_tracks_a_variable_obstacle_position() {
    // An obstacle whose x is a feature variable: ∂d/∂x = n_x for a sphere pair.
    let mut g = ExprGraph::new();
    let (xv, x) = g.add_variable(VarInfo::new("x", VarKind::Feature, 0.7));
    let zero = g.constant(0.0);
    let rot = g.rot_z(zero);
    let o = g.vector(zero, zero, zero);
    let p = g.vector(x, zero, zero);
    let (fa, fb) = (g.frame(rot, o), g.frame(rot, p));
    let a = Arc::new(body(Part::sphere(Isometry3::identity(), 0.2).unwrap()));
    let out = g
        .node(
            Arc::new(DistanceNode::new(a.clone(), a, 1.0)),
            &[fa.into(), fb.into()],
        )
        .unwrap();
    let d = out[0].as_scalar().unwrap();
    let mut ev = Evaluator::new(&g, &[d.id()]);
    ev.evaluate(&g, 0.0);
    assert!((ev.scalar(d) - 0.3).abs() < 1e-12);
    assert!((ev.jacobian(d.into())[(0, xv.index())] - 1.0).abs() < 1e-12);
}

#[test]
fn sphere_box_is_the_distance_to_the_clamped_point() {
    // Box of half sides (0.2, 0.1, 0.3) rotated about z by 0.7; the nearest box point of a
    // centre c is c clamped to the box in the box frame.
    let r = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.7);
    let pose = Isometry3::from_parts(Translation3::new(0.1, 0.2, 0.3), r);
    let half = Vector3::new(0.2, 0.1, 0.3);
    let cube = body(Part::cuboid(Isometry3::identity(), half * 2.0).unwrap());
    let ball = body(Part::sphere(Isometry3::identity(), 0.05).unwrap());
    for c in [
        Vector3::<f64>::new(0.8, 0.1, 0.2),
        Vector3::new(-0.4, 0.9, 0.9),
        Vector3::new(0.1, 0.2, -0.5),
        Vector3::new(0.15, 0.25, 0.3),
    ] {
        let local = pose.inverse() * nalgebra::Point3::from(c);
        let inside = local
            .coords
            .iter()
            .zip(half.iter())
            .all(|(x, h)| x.abs() <= *h);
        let expected = if inside {
            // Inside: minus the depth to the nearest face, minus the radius.
            -(0..3)
                .map(|k| half[k] - local[k].abs())
                .fold(f64::INFINITY, f64::min)
                - 0.05
        } else {
            let clamped = local.coords.zip_map(&half, |x, h| x.clamp(-h, h));
            (local.coords - clamped).norm() - 0.05
        };
        let p = signed_distance(&cube, &pose, &ball, &at(c.x, c.y, c.z), 10.0);
        assert!(
            (p.distance - expected).abs() < 1e-9,
            "{c:?}: {} vs {expected}",
            p.distance
        );
    }
}
