//! The wrench constraint on the UR5e in a compliant plane: force decay, weight balance,
//! making and breaking contact, free axes. Expected values are closed forms of the stiffness
//! model and the explicit Euler loop, computed here.

use nalgebra::Vector3;
use std::path::Path;
use tasl::backends::contact::CompliantArm;
use tasl::backends::KinematicArm;
use tasl::control::{Controller, ControllerSettings};
use tasl::lang::load_source;
use tasl::runtime::{JointState, Robot, Stepper, StepperSettings};
use tasl::task::environment::{ContactSetup, Obstacle};

pub const DT: f64 = 0.002;
const Q0: &str = "[0, -1.57, 1.57, -1.57, -1.57, 0]";

/// The task `body` on the UR5e (`tcp` bound, `ft` a wrench input) with the arm in `plane` and
/// the sensor on `sensor_link`.
pub fn setup(
    body: &str,
    obstacles: impl FnOnce(Vector3<f64>) -> Vec<Obstacle>,
    sensor_link: &str,
    tool: Option<(f64, Vector3<f64>)>,
) -> (Stepper, CompliantArm) {
    let src = format!(
        "robot arm = urdf(\"ur5e.urdf\") initial {Q0}\nlet tcp = arm.frame(\"tcp\")\n\
         input ft: wrench\n{body}\n"
    );
    let root = Path::new(env!("TASL_ROOT"));
    let loaded = load_source(Path::new("contact.task"), &src, &root.join("urdf"), &[])
        .unwrap_or_else(|d| panic!("{}", d.render(false)));
    let model = loaded.robot.clone().expect("a robot");
    // The closed forms start from rest with the full first-order response: no acceleration
    // ramp and no singularity damping (both on by default, see tests/suite/control).
    let mut task = loaded.task;
    let mut limits = task.limits().clone();
    limits.acceleration = false;
    task.set_limits(limits).unwrap();
    let settings = ControllerSettings {
        damping: 0.0,
        ..ControllerSettings::default()
    };
    let ctrl = Controller::new(task, &settings).unwrap();
    let arm = KinematicArm::at(&loaded.joints, ctrl.joint_positions(&loaded.joints)).unwrap();
    let probe = CompliantArm::new(
        arm.clone(),
        model.clone(),
        vec![],
        contact_setup(sensor_link, tool),
    )
    .unwrap();
    let tcp0 = probe.poses().unwrap().0.translation.vector;
    let robot = CompliantArm::new(
        arm,
        model,
        obstacles(tcp0),
        contact_setup(sensor_link, tool),
    )
    .unwrap();
    let stepper = Stepper::new(ctrl, loaded.joints, StepperSettings::default()).unwrap();
    (stepper, robot)
}

fn contact_setup(sensor_link: &str, tool: Option<(f64, Vector3<f64>)>) -> ContactSetup {
    ContactSetup {
        touching_link: "tcp".into(),
        offset: Vector3::zeros(),
        radius: 0.0,
        sensor_link: sensor_link.into(),
        channel: "ft".into(),
        tool,
    }
}

/// One tick at time `t`, as the runner does it; returns the sensor reading used.
pub fn tick(
    stepper: &mut Stepper,
    robot: &mut CompliantArm,
    t: f64,
) -> (Vector3<f64>, Vector3<f64>) {
    let n = robot.joint_names().len();
    let mut q = vec![0.0; n];
    robot.read_positions(&mut q).unwrap();
    robot.read_sensors(t, stepper).unwrap();
    let reading = robot.last_wrench();
    let step = stepper.step(t, JointState::positions(&q)).unwrap();
    assert!(step.stop.is_none(), "stopped at {t}");
    robot.write_command(stepper.command()).unwrap();
    robot.advance(DT).unwrap();
    stepper.advance(DT);
    reading
}

/// x, y and orientation of the tcp held (hard), so only the normal direction is left.
const HOLD: &str = "\
let p0 = origin(initial_value(tcp))
constraint hold_xy: error [origin(tcp).x - p0.x, origin(tcp).y - p0.y] gain 10 hard
constraint hold_r: error rotation(tcp) = rotation(initial_value(tcp)) gain 10 hard
";

/// Normal force decay for plant stiffness `k_e` and model stiffness `k_x`: the error of the
/// force along the normal follows e_{n+1} = (1 − k₄ (k_e/k_x) dt) e_n, i.e. ≈ exp(−k₄ k_e/k_x t).
fn decay(k_e: f64, k_x: f64) {
    let k4 = 5.0;
    let target = 10.0;
    let depth0 = 0.001;
    let body = format!(
        "{HOLD}constraint c4: wrench tcp measured ft = wrench(vector(0, 0, -{target}), vector(0, 0, 0)) \
         stiffness [{k_x}, {k_x}, {k_x}, 50, 50, 50] axes [z] gain {k4}\n"
    );
    let (mut st, mut robot) = setup(
        &body,
        |p| vec![Obstacle::plane(Vector3::z(), p.z + depth0, k_e, 0.0).unwrap()],
        "tcp",
        None,
    );
    let a = k4 * k_e / k_x;
    let e0 = k_e * depth0 - target;
    let mut worst_euler: f64 = 0.0;
    let mut worst_exp: f64 = 0.0;
    let mut bound: f64 = 0.0;
    for n in 0..1000 {
        let t = n as f64 * DT;
        let (f, _) = tick(&mut st, &mut robot, t);
        // The reading is in tcp axes (z down): the table pushes along −z_tcp.
        let e = -f.z - target;
        let euler = e0 * (1.0 - a * DT).powi(n);
        let exact = e0 * (-a * t).exp();
        worst_euler = worst_euler.max((e - euler).abs());
        worst_exp = worst_exp.max((e - exact).abs());
        bound = bound.max((euler - exact).abs());
    }
    eprintln!(
        "k_e {k_e} k_x {k_x}: |e − Euler| ≤ {worst_euler:.3e} N, |e − exp| ≤ {worst_exp:.3e} N \
         (Euler vs exp {bound:.3e} N)"
    );
    assert!(
        worst_euler < 1e-3 * e0.abs(),
        "Euler closed form: {worst_euler}"
    );
    assert!(
        worst_exp <= bound + 1e-3 * e0.abs(),
        "exp closed form: {worst_exp}"
    );
}

#[test]
fn force_error_decays_as_exp_minus_k4_t_when_stiffnesses_match() {
    decay(5000.0, 5000.0);
}

#[test]
fn force_error_decays_as_exp_minus_k4_ke_over_kx_t() {
    decay(2000.0, 5000.0);
    decay(8000.0, 5000.0);
}

/// With a position constraint pulling the tcp to z_goal below the surface (weight w3, gain
/// k3) against the wrench row (weight w4, gain k4), the steady state balances the two weighted
/// residuals: w3 (k3 (z − z_g))² + w4 (k4 (F − F*)/k_x)² is minimal at rest, i.e. both rows'
/// velocities cancel: w3 k3² (z − z_g) · 1 = w4 k4² (F − F*)/k_x · (k_e / k_x)... solved below.
#[test]
fn steady_state_lands_where_the_weights_balance() {
    let (k_e, k_x, k4, k3, w3, w4) = (4000.0, 5000.0, 4.0, 2.0, 0.5, 1.0);
    let target = 10.0;
    let goal_depth = 0.01;
    // The two soft rows on one direction d (penetration, δ̇ = v):
    //   position row: v = −k3 (δ − δ_g)        (δ_g the goal's depth)
    //   wrench row:   v = (k4/k_x)(F* − k_e δ)  (from ṁ = −k4 (h − h*), m = δ)
    // The QP minimises w3 (v − r3)² + w4 (v − r4)²; at rest v = 0 needs w3 r3 + w4 r4 = 0:
    //   w3 k3 (δ_g − δ) + w4 (k4/k_x)(F* − k_e δ) = 0.
    let delta = (w3 * k3 * goal_depth + w4 * k4 / k_x * target) / (w3 * k3 + w4 * k4 * k_e / k_x);
    let body = format!(
        "{HOLD}let z0 = p0.z\n\
         constraint c3: error origin(tcp).z = z0 - {goal_depth} gain {k3} weight {w3}\n\
         constraint c4: wrench tcp measured ft = wrench(vector(0, 0, -{target}), vector(0, 0, 0)) \
         stiffness [{k_x}, {k_x}, {k_x}, 50, 50, 50] axes [z] gain {k4} weight {w4}\n"
    );
    let (mut st, mut robot) = setup(
        &body,
        |p| vec![Obstacle::plane(Vector3::z(), p.z, k_e, 0.0).unwrap()],
        "tcp",
        None,
    );
    let z_surface = robot.poses().unwrap().0.translation.vector.z;
    for n in 0..3000 {
        tick(&mut st, &mut robot, n as f64 * DT);
    }
    let z = robot.poses().unwrap().0.translation.vector.z;
    let depth = z_surface - z;
    eprintln!("weight balance: depth {depth:.6e} m, predicted {delta:.6e} m");
    assert!(
        (depth - delta).abs() < 1e-3 * delta,
        "depth {depth}, predicted {delta}"
    );
}

/// Approach in free space, touch, press, and leave again: nothing is NaN and the tcp never
/// moves faster than the UR5e's joint velocity limits allow in one tick.
#[test]
fn contact_made_and_broken_has_no_nan_and_no_jump() {
    let body = format!(
        "{HOLD}let z0 = p0.z\n\
         let w4 = conditional(time - 1.5, 0, saturate(time - 0.2, 0, 1))\n\
         let zgoal = conditional(time - 1.5, z0 + 0.01, z0 - 0.02)\n\
         constraint c3: error origin(tcp).z = zgoal gain 3 weight 0.1\n\
         constraint c4: wrench tcp measured ft = wrench(vector(0, 0, -10), vector(0, 0, 0)) \
         stiffness [5000, 5000, 5000, 50, 50, 50] axes [z] gain 5 weight w4\n\
         limits position on velocity on\n"
    );
    let (mut st, mut robot) = setup(
        &body,
        |p| vec![Obstacle::plane(Vector3::z(), p.z - 0.005, 5000.0, 0.3).unwrap()],
        "tcp",
        None,
    );
    let vmax = std::f64::consts::PI; // rad/s, every UR5e joint's limit in ur5e.urdf
    let mut q_prev: Option<Vec<f64>> = None;
    let (mut touched, mut max_f) = (false, 0.0f64);
    for n in 0..1500 {
        let (f, m) = tick(&mut st, &mut robot, n as f64 * DT);
        assert!(
            f.iter().chain(m.iter()).all(|x| x.is_finite()),
            "NaN at tick {n}"
        );
        touched |= f.norm() > 1.0;
        max_f = max_f.max(f.norm());
        let q = robot.arm().positions().to_vec();
        if let Some(p) = &q_prev {
            for (a, b) in q.iter().zip(p) {
                assert!(
                    (a - b).abs() <= vmax * DT * (1.0 + 1e-9),
                    "jump at tick {n}"
                );
            }
        }
        q_prev = Some(q);
    }
    assert!(touched, "never touched");
    let (f, _) = robot.last_wrench();
    assert_eq!(f.norm(), 0.0, "contact not broken at the end");
    eprintln!("make/break: peak force {max_f:.3} N");
}

/// Force control on z only: x is free, and a tangential velocity constraint moves the tcp
/// along x exactly as commanded while the normal force converges.
#[test]
fn free_axes_are_free() {
    let vx = 0.02;
    let body = format!(
        "let p0 = origin(initial_value(tcp))\n\
         constraint hold_y: error origin(tcp).y - p0.y gain 10 hard\n\
         constraint hold_r: error rotation(tcp) = rotation(initial_value(tcp)) gain 10 hard\n\
         constraint slide: velocity origin(tcp).x = {vx} hard\n\
         constraint c4: wrench tcp measured ft = wrench(vector(0, 0, -10), vector(0, 0, 0)) \
         stiffness [5000, 5000, 5000, 50, 50, 50] axes [z] gain 5\n"
    );
    let (mut st, mut robot) = setup(
        &body,
        |p| vec![Obstacle::plane(Vector3::z(), p.z + 0.001, 5000.0, 0.0).unwrap()],
        "tcp",
        None,
    );
    // One row per controlled axis: c4 contributes only c4[z].
    let names: Vec<&str> = st
        .controller()
        .task()
        .constraints()
        .iter()
        .map(|c| c.name())
        .collect();
    assert!(names.contains(&"c4[z]"), "{names:?}");
    assert!(!names.iter().any(|n| n.starts_with("c4[") && *n != "c4[z]"));
    let x0 = robot.poses().unwrap().0.translation.vector.x;
    let steps = 1000;
    let mut f = Vector3::zeros();
    for n in 0..steps {
        f = tick(&mut st, &mut robot, n as f64 * DT).0;
    }
    let x = robot.poses().unwrap().0.translation.vector.x;
    let travelled = x - x0;
    let expected = vx * steps as f64 * DT;
    eprintln!(
        "free axis: travelled {travelled:.6} m of {expected:.6} m, force {:.4} N",
        -f.z
    );
    assert!(
        (travelled - expected).abs() < 1e-3 * expected,
        "{travelled} vs {expected}"
    );
    // Explicit Euler along the curved joint path drifts the tcp by micrometres per tick; the
    // force loop (rate k₄ k_e/k_x = 5/s) holds that drift to a few hundredths of a newton.
    assert!((-f.z - 10.0).abs() < 0.05, "normal force {}", -f.z);
}
