//! The MuJoCo world as a runtime robot (feature `mujoco`): the 2R arm presses a wall at 10 N
//! with the wrench constraint, measured by the MuJoCo F/T sensor.
//!
//! The reference is independent of the controller: the force comes from MuJoCo's own sensor,
//! turned into the world frame with MuJoCo's site pose.
use nalgebra::{Isometry3, Vector3};
use std::path::Path;
use tasl::backends::mujoco::MujocoRobot;
use tasl::backends::mujoco::{
    FtNoise, FtSensorSpec, MujocoWorld, RobotPlacement, SiteSpec, ToolSpec, WorldOptions,
};
use tasl::control::{Controller, ControllerSettings};
use tasl::robot::{Geometry, RobotModel};
use tasl::runtime::{JointState, Robot, Stepper, StepperSettings};

const L1: f64 = 1.0; // planar_2r link lengths
const L2: f64 = 0.8;
const Q0: [f64; 2] = [0.5, -1.5];
const RADIUS: f64 = 0.02;
const GAP: f64 = 0.005;

fn urdf() -> std::path::PathBuf {
    Path::new(env!("TASL_ROOT")).join("urdf/planar_2r.urdf")
}

/// The arm lies in the horizontal plane (joints about the vertical), so the servo carries no
/// gravity and the tool's weight is perpendicular to the pressing axis.
fn press_world() -> MujocoWorld {
    let tip_x = L1 * Q0[0].cos() + L2 * (Q0[0] + Q0[1]).cos();
    let tip_y = L1 * Q0[0].sin() + L2 * (Q0[0] + Q0[1]).sin();
    let wall = tip_x + RADIUS + GAP;
    let scene = format!(
        r#"<mujoco>
  <option timestep="0.001"/>
  <worldbody>
    <body name="wall" pos="{x} {tip_y} 0">
      <geom type="box" size="0.05 0.2 0.2" pos="0.05 0 0"/>
    </body>
  </worldbody>
</mujoco>"#,
        x = wall
    );
    let options = WorldOptions {
        robot: Some(RobotPlacement {
            model: RobotModel::from_file(urdf()).expect("planar_2r.urdf loads"),
            base: Isometry3::identity(),
            mesh_search_path: vec![],
        }),
        tools: vec![ToolSpec {
            name: "tool".into(),
            link: "tip".into(),
            origin: Isometry3::identity(),
            geometry: Geometry::Sphere { radius: RADIUS },
            geometry_origin: Isometry3::identity(),
            mass: 0.1,
            com: None,
            extra_geoms: vec![],
            absorbed_links: vec![],
        }],
        sites: vec![SiteSpec {
            name: "ft_site".into(),
            body: "tool".into(),
            origin: Isometry3::identity(),
        }],
        ft_sensors: vec![FtSensorSpec {
            name: "ft".into(),
            site: "ft_site".into(),
            noise: FtNoise::default(),
        }],
        ..WorldOptions::default()
    };
    MujocoWorld::from_scene_str(&scene, "press.xml", Path::new("."), options)
        .unwrap_or_else(|e| panic!("{e}"))
}

fn press_task(target: f64) -> String {
    format!(
        r#"robot arm = urdf("{urdf}") initial [{q1}, {q2}]
let tip = arm.frame("tip")
let base = arm.frame("base_link")
input ft: wrench
let tf = frame(rotation(base), origin(tip))
let p0 = origin(initial_value(tip))
constraint hold_y: error origin(tip).y - p0.y gain 5 hard
let w4 = saturate(time - 0.2, 0, 1)
constraint approach: velocity origin(tip).x = 0.02 weight 1 - w4
constraint c4: wrench tf measured ft in tip = wrench(vector(-{target}, 0, 0), vector(0, 0, 0))
    stiffness [5000, 5000, 5000, 50, 50, 50] axes [x] gain 5 weight w4
"#,
        urdf = urdf().display(),
        q1 = Q0[0],
        q2 = Q0[1],
    )
}

fn stepper_for(text: &str, name: &str) -> Stepper {
    let path = std::env::temp_dir().join(format!("tasl-mujoco-{}-{name}.task", std::process::id()));
    std::fs::write(&path, text).unwrap();
    let loaded =
        tasl::lang::load_task(&path, &[]).unwrap_or_else(|d| panic!("{}", d.render(false)));
    let joints = loaded.joints.clone();
    let ctrl = Controller::new(loaded.task, &ControllerSettings::default()).unwrap();
    Stepper::new(ctrl, joints, StepperSettings::default()).unwrap()
}

/// The normal force on the tool (N, the wall pushes along world −x), from the MuJoCo sensor.
fn normal_force(robot: &MujocoRobot) -> f64 {
    let w = robot.world();
    let pose = w.sensor_pose("ft").unwrap();
    -(pose.rotation * w.wrench_exact("ft").unwrap().force).x
}

/// One tick as the runtime's runner does it.
fn tick(stepper: &mut Stepper, robot: &mut MujocoRobot, t: f64, dt: f64) {
    let n = robot.joint_names().len();
    let (mut q, mut qdot) = (vec![0.0; n], vec![0.0; n]);
    robot.read_positions(&mut q).unwrap();
    let measured = robot.read_velocities(&mut qdot).unwrap();
    robot.read_sensors(t, stepper).unwrap();
    stepper
        .step(
            t,
            JointState {
                positions: &q,
                velocities: measured.then_some(qdot.as_slice()),
            },
        )
        .unwrap();
    robot.write_command(stepper.command()).unwrap();
    robot.advance(dt).unwrap();
    stepper.advance(dt);
}

#[test]
fn two_link_arm_presses_a_wall_at_ten_newtons() {
    let target = 10.0;
    let mut stepper = stepper_for(&press_task(target), "press");
    let mut robot = MujocoRobot::new(
        press_world(),
        vec!["joint1".into(), "joint2".into()],
        vec!["ft".into()],
    )
    .unwrap();
    robot.set_positions(&Q0).unwrap();
    let dt = 0.002;
    let mut forces = Vec::new();
    for k in 0..2500 {
        let t = k as f64 * dt;
        tick(&mut stepper, &mut robot, t, dt);
        forces.push((t + dt, normal_force(&robot)));
    }
    assert!(forces.iter().all(|(_, f)| f.is_finite()));
    let steady: Vec<f64> = forces
        .iter()
        .filter(|(t, _)| *t >= 4.0)
        .map(|(_, f)| *f)
        .collect();
    let (lo, hi) = steady
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &f| {
            (a.min(f), b.max(f))
        });
    eprintln!("steady-state normal force in [{lo:.4}, {hi:.4}] N");
    assert!(
        (target - 0.5..=target + 0.5).contains(&lo) && (target - 0.5..=target + 0.5).contains(&hi),
        "steady-state force [{lo}, {hi}] N, target {target} ± 0.5 N"
    );
}

#[test]
fn adapter_maps_joints_by_name_and_feeds_the_wrench_channel() {
    // The task's joint order reversed against the world's: commands and readings are mapped.
    let mut robot = MujocoRobot::new(
        press_world(),
        vec!["joint2".into(), "joint1".into()],
        vec!["ft".into()],
    )
    .unwrap();
    robot.set_positions(&[Q0[1], Q0[0]]).unwrap();
    let w = robot.world().joint_positions();
    assert_eq!((w[0], w[1]), (Q0[0], Q0[1]));
    // Away from the wall: joint2 at -0.2 rad/s, joint1 at 0.1 rad/s for 0.5 s.
    robot.write_command(&[-0.2, 0.1]).unwrap();
    for _ in 0..250 {
        robot.advance(0.002).unwrap();
    }
    let mut qdot = [0.0; 2];
    assert!(robot.read_velocities(&mut qdot).unwrap());
    assert!(
        (qdot[0] + 0.2).abs() < 1e-3 && (qdot[1] - 0.1).abs() < 1e-3,
        "{qdot:?}"
    );
    let mut q = [0.0; 2];
    robot.read_positions(&mut q).unwrap();
    let wq = robot.world().joint_positions();
    assert_eq!((q[0], q[1]), (wq[1], wq[0]));
    // The sensor sample reaches the task's `ft` input with the tick's time.
    let text = format!(
        "robot arm = urdf(\"{}\") initial [0, 0]\ninput ft: wrench\n\
         output fx = ft.force.x\noutput fy = ft.force.y\noutput fz = ft.force.z\n\
         output tz = ft.torque.z\n",
        urdf().display()
    );
    let mut stepper = stepper_for(&text, "feed");
    robot.read_sensors(0.0, &mut stepper).unwrap();
    stepper
        .step(
            0.0,
            JointState {
                positions: &q,
                velocities: None,
            },
        )
        .unwrap();
    let outputs = stepper.controller().task().outputs().to_vec();
    let fed: Vec<f64> = outputs
        .iter()
        .map(|o| stepper.value(o.expr).as_scalar().unwrap())
        .collect();
    let expected = robot.world().wrench("ft").unwrap();
    assert_eq!(
        fed,
        [
            expected.force.x,
            expected.force.y,
            expected.force.z,
            expected.torque.z
        ]
    );
    // Free space: the tool's weight (0.1 kg) along world −z, which is the tip's z.
    assert!(
        (expected.force - Vector3::new(0.0, 0.0, -0.981)).norm() < 0.01,
        "{:?}",
        expected.force
    );
    // Bad input is an error, not a panic.
    assert!(robot.write_command(&[f64::NAN, 0.0]).is_err());
    assert!(robot.write_command(&[0.0]).is_err());
    assert!(robot.advance(0.0015).is_err());
    assert!(MujocoRobot::new(press_world(), vec!["joint1".into(), "nope".into()], vec![]).is_err());
}
