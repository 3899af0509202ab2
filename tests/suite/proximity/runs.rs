//! Closed-loop runs on the 3R arm: the hand reaching past a sphere with and without the
//! avoidance constraint, and a moving sphere avoided. Distances are recomputed from the
//! recorded joint positions with the forward kinematics and closed forms (sphere–sphere,
//! capsule–sphere), independently of parry.

use crate::run_common::{run_in_process, Trace};
use nalgebra::{Point3, Vector3};
use std::path::Path;
use tasl::control::ControllerSettings;
use tasl::robot::RobotModel;

const JOINTS: [&str; 3] = ["j1", "j2", "j3"];
const BALL: [f64; 3] = [0.36, 0.33, 0.86];
const BALL_RADIUS: f64 = 0.08;
const MARGIN: f64 = 0.03;

fn task(avoid: bool, ball: &str) -> String {
    let avoid = if avoid {
        format!(
            "constraint avoid_hand: error distance(arm.link(\"hand\"), ball, 0.3) target_lower {MARGIN} gain 5 hard\n\
             constraint avoid_link3: error distance(arm.link(\"link3\"), ball, 0.3) target_lower {MARGIN} gain 5 hard\n"
        )
    } else {
        String::new()
    };
    format!(
        "robot arm = urdf(\"arm3.urdf\") initial [0, 0.5, 0.8]\n\
         let ball = sphere({BALL_RADIUS}, frame(rot_z(0), {ball}))\n\
         let goal = vector(0, 0.626, 0.871)\n\
         constraint reach: error arm.frame(\"hand\").origin = goal gain 2 weight 1\n\
         {avoid}\
         duration 4\n"
    )
}

pub(super) fn run(src: &str) -> Trace {
    let loaded = match tasl::lang::load_source(Path::new("avoid.task"), src, &super::data(""), &[])
    {
        Ok(l) => l,
        Err(d) => panic!("{}", d.render(false)),
    };
    let out = run_in_process(loaded, &ControllerSettings::default());
    assert_eq!(out.stop, "duration", "the run stopped early: {}", out.stop);
    parse(&out.trace)
}

/// A trace.csv text as a [`Trace`].
pub(super) fn parse(trace: &str) -> Trace {
    let mut lines = trace.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    Trace { header, rows }
}

/// Distance from point `p` to the segment `a`–`b`.
pub(super) fn segment_distance(p: Point3<f64>, a: Point3<f64>, b: Point3<f64>) -> f64 {
    let ab = b - a;
    let s = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
    (p - (a + ab * s)).norm()
}

/// (hand, link3) distances to a ball centred at `centre(t)`, per trace row.
fn distances(trace: &Trace, centre: impl Fn(f64) -> Vector3<f64>) -> Vec<(f64, f64)> {
    let model = RobotModel::from_file(super::data("arm3.urdf")).unwrap();
    let (hand, link3) = (
        model.link_index("hand").unwrap(),
        model.link_index("link3").unwrap(),
    );
    let times = trace.series("time");
    (0..trace.rows.len())
        .map(|i| {
            let poses = model.forward_kinematics(&trace.q(i, &JOINTS)).unwrap();
            let c = Point3::from(centre(times[i]));
            let h = poses[hand] * Point3::origin();
            let d_hand = (c - h).norm() - 0.05 - BALL_RADIUS;
            let (a, b) = (
                poses[link3] * Point3::new(0.0, 0.0, 0.0),
                poses[link3] * Point3::new(0.0, 0.0, 0.4),
            );
            let d_link3 = segment_distance(c, a, b) - 0.035 - BALL_RADIUS;
            (d_hand, d_link3)
        })
        .collect()
}

fn min_distance(d: &[(f64, f64)]) -> f64 {
    d.iter()
        .map(|(a, b)| a.min(*b))
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn a_hard_distance_band_keeps_the_arm_off_a_sphere_it_would_cross() {
    let ball = format!("vector({}, {}, {})", BALL[0], BALL[1], BALL[2]);
    let centre = |_| Vector3::from(BALL);
    let free = distances(&run(&task(false, &ball)), centre);
    let guarded_trace = run(&task(true, &ball));
    let guarded = distances(&guarded_trace, centre);
    let (free_min, guarded_min) = (min_distance(&free), min_distance(&guarded));
    eprintln!("{} rows", guarded_trace.rows.len());
    eprintln!(
        "minimum distance without the constraint {free_min:.4} m, with it {guarded_min:.4} m"
    );
    assert!(
        free_min < 0.0,
        "the unconstrained reach must cross the sphere ({free_min})"
    );
    assert!(
        guarded_min > MARGIN - 1e-3,
        "penetrated the margin: {guarded_min}"
    );
    // It still gets past the sphere: the hand ends on the goal's side.
    let model = RobotModel::from_file(super::data("arm3.urdf")).unwrap();
    let last = guarded_trace.rows.len() - 1;
    let hand = model
        .forward_kinematics(&guarded_trace.q(last, &JOINTS))
        .unwrap()[model.link_index("hand").unwrap()];
    let end = hand.translation.vector;
    eprintln!(
        "hand ends at {end:?}, {:.3} m from the goal",
        (end - Vector3::new(0.0, 0.626, 0.871)).norm()
    );
    assert!(
        end.y > BALL[1],
        "the hand did not get past the sphere: {end:?}"
    );
}

#[test]
fn a_sphere_moving_in_time_is_avoided() {
    // The sphere sweeps through the hand's resting place and back; the reach goal is where
    // the hand starts, so without avoidance the hand would stay inside the sweep.
    let ball = "vector(0.626 + 0.3 * cos(1.5 * time), 0.3 * sin(1.5 * time) - 0.15, 0.871)";
    let centre = |t: f64| {
        Vector3::new(
            0.626 + 0.3 * (1.5 * t).cos(),
            0.3 * (1.5 * t).sin() - 0.15,
            0.871,
        )
    };
    let src = task(true, ball).replace("vector(0, 0.626, 0.871)", "vector(0.626, 0, 0.871)");
    let free_src = task(false, ball).replace("vector(0, 0.626, 0.871)", "vector(0.626, 0, 0.871)");
    let free = min_distance(&distances(&run(&free_src), centre));
    let guarded = min_distance(&distances(&run(&src), centre));
    eprintln!("moving sphere: minimum distance without the constraint {free:.4} m, with it {guarded:.4} m");
    assert!(free < 0.0, "the sweep must hit the resting hand ({free})");
    assert!(guarded > MARGIN - 1e-3, "penetrated the margin: {guarded}");
}

#[test]
fn an_obstacle_faster_than_the_arm_fails_safely_or_yields() {
    // A sphere flying at 4 m/s through the hand's place; the joints are limited to 2 rad/s.
    let ball = "vector(0.626 + 2 - 4 * time, 0, 0.871)";
    let src = task(true, ball).replace("vector(0, 0.626, 0.871)", "vector(0.626, 0, 0.871)");
    let loaded = tasl::lang::load_source(Path::new("fast.task"), &src, &super::data(""), &[])
        .unwrap_or_else(|d| panic!("{}", d.render(false)));
    let out = run_in_process(loaded, &ControllerSettings::default());
    eprintln!("hard band: stop '{}' after {} ticks", out.stop, out.ticks);
    assert!(!out.trace.contains("NaN") && !out.trace.contains("inf"));
    let trace = parse(&out.trace);
    if out.stop != "duration" {
        // Failed ticks hold the robot: the last rows command zero velocity.
        let last = trace.rows.len() - 1;
        for j in JOINTS {
            let qd: f64 = trace.rows[last][trace.col(&format!("qdot.{j}"))]
                .parse()
                .unwrap();
            assert_eq!(qd, 0.0, "joint {j} still commanded at the stop");
        }
        assert!(out.stop.contains("fail"), "{}", out.stop);
    }
    // The soft band yields: the run goes on to its end without NaN.
    let soft = src.replace("gain 5 hard", "gain 5 weight 10");
    let loaded = tasl::lang::load_source(Path::new("fast.task"), &soft, &super::data(""), &[])
        .unwrap_or_else(|d| panic!("{}", d.render(false)));
    let out = run_in_process(loaded, &ControllerSettings::default());
    assert_eq!(out.stop, "duration");
    let centre = |t: f64| Vector3::new(0.626 + 2.0 - 4.0 * t, 0.0, 0.871);
    let soft_min = min_distance(&distances(&parse(&out.trace), centre));
    eprintln!("soft band: minimum distance {soft_min:.4} m");
    assert!(
        soft_min < MARGIN,
        "the soft band was expected to yield ({soft_min})"
    );
}
