//! MuJoCo world (feature `mujoco`): library version, velocity servo, F/T sensing, pressing.
//!
//! References are independent of the code under test: closed-form 2R kinematics, m·g, frame
//! rotations built here, and the balance of two sensors on either side of a contact.
use nalgebra::{DVector, Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};
use std::f64::consts::FRAC_PI_2;
use std::path::Path;
use tasl::backends::mujoco::{
    FtNoise, FtSensorSpec, MujocoError, MujocoWorld, RobotPlacement, ServoGains, SiteSpec,
    ToolSpec, WorldOptions,
};
use tasl::robot::{Geometry, RobotModel};

const G: f64 = 9.81; // MuJoCo's default gravity magnitude
const L1: f64 = 1.0; // planar_2r link lengths
const L2: f64 = 0.8;

fn planar_2r() -> RobotModel {
    RobotModel::from_file(Path::new(env!("TASL_ROOT")).join("urdf/planar_2r.urdf"))
        .expect("planar_2r.urdf loads")
}

/// The arm's plane turned vertical: base rotated +90° about world x, so base (x, y) is world
/// (x, z) and gravity acts in the arm's plane.
fn vertical_base() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), FRAC_PI_2),
    )
}

/// Tip position in the world for the vertical arm (closed form).
fn tip_world(q: &[f64]) -> Vector3<f64> {
    let (a, b) = (q[0], q[0] + q[1]);
    Vector3::new(
        L1 * a.cos() + L2 * b.cos(),
        0.0,
        L1 * a.sin() + L2 * b.sin(),
    )
}

fn world(scene: &str, options: WorldOptions) -> MujocoWorld {
    MujocoWorld::from_scene_str(scene, "test.xml", Path::new("."), options)
        .unwrap_or_else(|e| panic!("{e}"))
}

fn tip_site() -> SiteSpec {
    SiteSpec {
        name: "tip_site".into(),
        body: "tip".into(),
        origin: Isometry3::identity(),
    }
}

#[test]
fn library_version_equals_bindings_version() {
    tasl::backends::mujoco::check_library_version().expect("library and bindings agree");
    // The pinned version of the issue, not read back from the bindings.
    assert_eq!(tasl::backends::mujoco::library_version(), "3.17.0");
    assert_eq!(tasl::backends::mujoco::bindings_version(), "3.17.0");
    assert_eq!(tasl::backends::mujoco::library_version_number(), 3_017_000);
}

#[test]
fn arm_follows_constant_velocity_command() {
    let scene = r#"<mujoco><option timestep="0.001"/><worldbody/></mujoco>"#;
    let mut w = world(
        scene,
        WorldOptions {
            robot: Some(RobotPlacement {
                model: planar_2r(),
                base: vertical_base(),
                mesh_search_path: vec![],
            }),
            sites: vec![tip_site()],
            ..Default::default()
        },
    );
    assert_eq!(w.joint_names(), ["joint1", "joint2"]);
    let q0 = [0.3, 0.5];
    let cmd = [0.4, -0.6];
    w.set_joint_positions(&DVector::from_row_slice(&q0))
        .unwrap();
    w.set_joint_velocity_command(&DVector::from_row_slice(&cmd))
        .unwrap();
    let dt = 0.01;
    let mut worst_velocity = 0.0f64;
    let mut worst_position = 0.0f64;
    let mut worst_tip = 0.0f64;
    for k in 1..=100 {
        w.step(dt).unwrap();
        let t = k as f64 * dt;
        assert!(
            (w.time() - t).abs() < 1e-9,
            "MuJoCo time {} vs tick {t}",
            w.time()
        );
        let q = w.joint_positions();
        let qdot = w.joint_velocities();
        // The tip site (MuJoCo's kinematics) sits where the closed form puts the measured q.
        let tip = w.site_pose("tip_site").unwrap().translation.vector;
        worst_tip = worst_tip.max((tip - tip_world(q.as_slice())).norm());
        // Critically damped at 20 Hz: settled after 0.2 s (the start is a velocity step).
        if t >= 0.2 {
            for i in 0..2 {
                worst_velocity = worst_velocity.max((qdot[i] - cmd[i]).abs());
                worst_position = worst_position.max((q[i] - (q0[i] + cmd[i] * t)).abs());
            }
        }
    }
    assert!(
        worst_velocity < 1e-3,
        "|q̇ − q̇_cmd| = {worst_velocity} rad/s"
    );
    // The start transient (≈ 2/ω_n · |q̇_cmd| ≈ 10 mrad) has decayed by t ≥ 0.2 s; a servo
    // without gravity compensation would sag by c/(M ω_n²) ≈ 0.5 mrad here.
    assert!(
        worst_position < 1e-4,
        "|q − (q0 + q̇_cmd t)| = {worst_position} rad"
    );
    assert!(worst_tip < 1e-9, "tip site vs closed form: {worst_tip} m");
}

#[test]
fn step_must_be_an_integer_number_of_timesteps() {
    let scene = r#"<mujoco><option timestep="0.002"/><worldbody/></mujoco>"#;
    let mut w = world(scene, WorldOptions::default());
    assert!(matches!(
        w.step(0.003),
        Err(MujocoError::StepNotMultiple { .. })
    ));
    w.step(0.004).unwrap();
    assert!((w.time() - 0.004).abs() < 1e-12);
}

#[test]
fn bad_scenes_give_errors_naming_the_file() {
    let opts = WorldOptions::default;
    let e = MujocoWorld::from_scene_str("<mujoco><worldbody>", "a.xml", Path::new("."), opts())
        .unwrap_err();
    assert!(matches!(e, MujocoError::SceneXml { .. }), "{e}");
    let e = MujocoWorld::from_scene_str("<robot/>", "b.xml", Path::new("."), opts()).unwrap_err();
    assert!(e.to_string().starts_with("b.xml: "), "{e}");
    let e = MujocoWorld::from_scene_str(
        r#"<mujoco><worldbody><geom type="nonsense"/></worldbody></mujoco>"#,
        "c.xml",
        Path::new("."),
        opts(),
    )
    .unwrap_err();
    assert!(
        matches!(e, MujocoError::Compile { .. }) && e.to_string().starts_with("c.xml"),
        "{e}"
    );
    let e = MujocoWorld::load("/nonexistent/scene.xml", opts()).unwrap_err();
    assert!(matches!(e, MujocoError::Io { .. }), "{e}");
    // A package:// mesh that is not on the search path: the message says what to pass.
    let urdf = r#"<robot name="r"><link name="a"/><joint name="j" type="revolute">
        <parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
        <link name="b"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
        <collision><geometry><mesh filename="package://pkg/meshes/b.stl"/></geometry></collision></link></robot>"#;
    let model = RobotModel::from_str(urdf, "r.urdf").unwrap();
    let e = MujocoWorld::from_scene_str(
        "<mujoco/>",
        "d.xml",
        Path::new("."),
        WorldOptions {
            robot: Some(RobotPlacement {
                model,
                base: Isometry3::identity(),
                mesh_search_path: vec!["/nonexistent".into()],
            }),
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(matches!(e, MujocoError::MeshNotFound { .. }), "{e}");
    assert!(
        e.to_string().contains("/nonexistent/pkg/meshes/b.stl"),
        "{e}"
    );
}

/// A box of mass `BOX_MASS` on a massless plate whose sensor site is turned +90° about x.
const BOX_MASS: f64 = 2.5;
const PLATE_SCENE: &str = r#"<mujoco>
  <option timestep="0.001"/>
  <worldbody>
    <body name="plate">
      <geom type="box" size="0.5 0.5 0.05" pos="0 0 -0.05" mass="0"/>
      <site name="plate_site" euler="90 0 0"/>
    </body>
    <body name="box" pos="0.02 -0.01 0.1005">
      <freejoint/>
      <geom type="box" size="0.1 0.1 0.1" mass="2.5"/>
    </body>
  </worldbody>
</mujoco>"#;

fn plate_world(noise: FtNoise) -> MujocoWorld {
    world(
        PLATE_SCENE,
        WorldOptions {
            ft_sensors: vec![FtSensorSpec {
                name: "plate".into(),
                site: "plate_site".into(),
                noise,
            }],
            ..Default::default()
        },
    )
}

#[test]
fn box_on_plate_reads_its_weight_in_the_sensor_frame() {
    let mut w = plate_world(FtNoise::default());
    for _ in 0..100 {
        w.step(0.01).unwrap();
    }
    let f = w.wrench("plate").unwrap();
    // The box pushes the plate down with m·g: world (0, 0, −m g), seen in a frame turned
    // +90° about x, whose y axis is the world's −z... computed, not assumed.
    let r_site = Rotation3::from_axis_angle(&Vector3::x_axis(), FRAC_PI_2);
    let expected = r_site.inverse() * Vector3::new(0.0, 0.0, -BOX_MASS * G);
    assert!(
        (f.force - expected).norm() < 0.01 * BOX_MASS * G,
        "force {:?} vs {:?}",
        f.force,
        expected
    );
    // The sensor's frame is the site's frame: MuJoCo's site orientation matches ours.
    let pose = w.sensor_pose("plate").unwrap();
    assert!((pose.rotation.to_rotation_matrix().matrix() - r_site.matrix()).norm() < 1e-12);
    // The box's centre is 2 cm along x, −1 cm along y from the site: torque = r × F.
    let r = r_site.inverse() * Vector3::new(0.02, -0.01, 0.0);
    let torque = r.cross(&expected);
    assert!(
        (f.torque - torque).norm() < 0.01 * BOX_MASS * G * 0.03,
        "torque {:?} vs {:?}",
        f.torque,
        torque
    );
}

#[test]
fn sensor_noise_is_seeded_and_drift_is_linear() {
    let noise = FtNoise {
        force_std: 0.2,
        torque_std: 0.0,
        force_drift: Vector3::new(0.5, 0.0, 0.0),
        torque_drift: Vector3::zeros(),
        seed: 7,
    };
    let run = |noise: FtNoise| {
        let mut w = plate_world(noise);
        let mut errors = Vec::new();
        for _ in 0..400 {
            w.step(0.005).unwrap();
            let d = w.wrench("plate").unwrap().force - w.wrench_exact("plate").unwrap().force;
            errors.push((w.time(), d));
        }
        errors
    };
    let a = run(noise.clone());
    let b = run(noise.clone());
    assert_eq!(a, b, "same seed, same noise");
    let n = a.len() as f64;
    // Residual after removing the drift: zero mean, standard deviation σ (sampling error of
    // 400 samples: ~σ/20 on the mean, ~σ/28 on the std).
    let residual: Vec<f64> = a.iter().map(|(t, d)| d.x - 0.5 * t).collect();
    let mean = residual.iter().sum::<f64>() / n;
    let std = (residual.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / n).sqrt();
    assert!(mean.abs() < 0.04, "mean {mean}");
    assert!((std - 0.2).abs() < 0.03, "std {std}");
    let other = run(FtNoise { seed: 8, ..noise });
    assert_ne!(a, other, "another seed, other noise");
}

#[test]
fn tool_pressing_down_on_a_fixed_box_reads_a_growing_normal_force() {
    let q0 = [0.5, -1.5];
    let tip = tip_world(&q0);
    let radius = 0.02;
    let gap = 0.005;
    let table_mass = 4.0;
    let tool_mass = 0.1;
    let top = tip.z - radius - gap;
    let scene = format!(
        r#"<mujoco>
  <option timestep="0.001"/>
  <worldbody>
    <body name="table" pos="{x} 0 {top}">
      <geom type="box" size="0.1 0.1 0.05" pos="0 0 -0.05" mass="{table_mass}"/>
      <site name="table_site"/>
    </body>
  </worldbody>
</mujoco>"#,
        x = tip.x
    );
    let mut w = world(
        &scene,
        WorldOptions {
            robot: Some(RobotPlacement {
                model: planar_2r(),
                base: vertical_base(),
                mesh_search_path: vec![],
            }),
            tools: vec![ToolSpec {
                name: "tool".into(),
                link: "tip".into(),
                origin: Isometry3::identity(),
                geometry: Geometry::Sphere { radius },
                geometry_origin: Isometry3::identity(),
                mass: tool_mass,
                com: None,
                extra_geoms: vec![],
                absorbed_links: vec![],
            }],
            sites: vec![SiteSpec {
                name: "ft_site".into(),
                body: "tool".into(),
                origin: Isometry3::identity(),
            }],
            ft_sensors: vec![
                FtSensorSpec {
                    name: "tool".into(),
                    site: "ft_site".into(),
                    noise: FtNoise::default(),
                },
                FtSensorSpec {
                    name: "table".into(),
                    site: "table_site".into(),
                    noise: FtNoise::default(),
                },
            ],
            servo: ServoGains::default(),
            timestep: None,
        },
    );
    w.set_joint_positions(&DVector::from_row_slice(&q0))
        .unwrap();
    // Joint velocity that moves the tip straight down at 2 cm/s (2R Jacobian inverse).
    let v = 0.02;
    let (s1, c1) = q0[0].sin_cos();
    let (s12, c12) = (q0[0] + q0[1]).sin_cos();
    let j = nalgebra::Matrix2::new(-L1 * s1 - L2 * s12, -L2 * s12, L1 * c1 + L2 * c12, L2 * c12);
    let qdot = j.try_inverse().unwrap() * nalgebra::Vector2::new(0.0, -v);
    w.set_joint_velocity_command(&DVector::from_row_slice(qdot.as_slice()))
        .unwrap();

    // Force in the world frame from the sensor-frame reading.
    let world_force = |w: &MujocoWorld, name: &str| {
        let pose = w.sensor_pose(name).unwrap();
        pose.rotation * w.wrench(name).unwrap().force
    };
    let mut normal = Vec::new();
    for k in 1..=60 {
        w.step(0.01).unwrap();
        let t = k as f64 * 0.01;
        let tool = world_force(&w, "tool");
        let table = world_force(&w, "table");
        if (0.15..0.2).contains(&t) {
            // Free space: the sensor carries only the tool's weight, downwards.
            let expected = Vector3::new(0.0, 0.0, -tool_mass * G);
            assert!((tool - expected).norm() < 0.02, "t = {t}: {tool:?}");
        }
        if t >= 0.35 {
            // Both sides of the contact: what pushes the tool up pushes the table down, so
            // the two readings sum to the weights they carry (quasi-static).
            let sum = tool + table;
            let weights = Vector3::new(0.0, 0.0, -(tool_mass + table_mass) * G);
            assert!(
                (sum - weights).norm() < 0.05,
                "t = {t}: {sum:?} vs {weights:?}"
            );
            // Normal force = the upward push on the tool, beyond the tool's weight.
            let n = tool.z + tool_mass * G;
            // Pressing down: the force is mostly along the world z axis; the tangential part
            // is static friction against the arm's slight sideways deflection.
            assert!(tool.x.abs() < 0.3 * n.abs() + 0.02, "t = {t}: {tool:?}");
            normal.push(n);
        }
    }
    // The reading is in the sensor frame, not the world frame: the tool frame is turned by
    // q1 + q2 about the (world −y) joint axis, so the raw reading has an x component.
    let raw = w.wrench("tool").unwrap().force;
    let q = w.joint_positions();
    let angle = q[0] + q[1];
    let frame =
        vertical_base().rotation * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle);
    let pose = w.sensor_pose("tool").unwrap();
    assert!(
        pose.rotation.angle_to(&frame) < 1e-9,
        "sensor frame {pose:?}"
    );
    assert!(
        raw.x.abs() > 0.5 * raw.norm() * angle.sin().abs(),
        "raw {raw:?}"
    );
    assert!(
        normal.first().unwrap() > &0.5,
        "in contact by 0.35 s: {normal:?}"
    );
    assert!(
        normal.windows(2).all(|p| p[1] > p[0]),
        "the normal force grows while the reference keeps going down: {normal:?}"
    );
    assert!(normal.last().unwrap() > &5.0, "{normal:?}");
}
