//! The pieces the paper's applications are built from (feature `mujoco`): the tool beyond the
//! F/T sensor made of the URDF's collision shapes, the simulated teacher with its compliant
//! wrist, tracker and recorder, the simulated vision system and scene-sensor recording.
//!
//! References: the spring of the scene's compliant mount (a MuJoCo joint, read from the
//! simulation), springs in series in closed form, a second MuJoCo F/T sensor placed at the
//! task frame, and sample statistics against the noise models' parameters.
use crate::run_common::{root, summary, tasl_run, Trace};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::f64::consts::PI;
use std::path::Path;
use tasl::backends::mujoco::{
    tool_from_urdf, uniform_in_ball, FtNoise, FtSensorSpec, MujocoWorld, RobotPlacement, SiteSpec,
    UrdfTool, WorldOptions,
};
use tasl::robot::RobotModel;
use tasl_teach::{in_task_frame, DemoRecorder, Teacher, TeachingTool, Tracker, Wrist};

/// The table of tasks/scenes/table.xml: top at z = 0.35 m over (-0.45, -0.133), on a 5000 N/m
/// mount.
const TABLE_TOP: f64 = 0.35;
const TABLE_XY: [f64; 2] = [-0.45, -0.133];
const MOUNT_K: f64 = 5000.0;

/// A hook-like tool: a box 8 cm beyond the sensor flange, the task frame at its far face,
/// with the contact sphere of the `environment` clause small and at the flange. With
/// `lift = true` the flange rides on a vertical prismatic joint (a one-joint robot).
fn tool_urdf(dir: &Path, lift: bool) -> RobotModel {
    let inertial = r#"<inertial><mass value="0.001"/><inertia ixx="1e-7" iyy="1e-7" izz="1e-7" ixy="0" ixz="0" iyz="0"/></inertial>"#;
    let arm = if lift {
        format!(
            r#"<link name="base"/>
  <joint name="lift" type="prismatic"><parent link="base"/><child link="flange"/>
    <origin xyz="{} {} 0.60" rpy="{PI} 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="1000" velocity="1"/></joint>"#,
            TABLE_XY[0], TABLE_XY[1]
        )
    } else {
        String::new()
    };
    let text = format!(
        r#"<robot name="tool">
  {arm}
  <link name="flange">{inertial}</link>
  <joint name="flange_to_hook" type="fixed"><parent link="flange"/><child link="hook"/>
    <origin xyz="0 0 0.08"/></joint>
  <link name="hook">{inertial}
    <collision><origin xyz="0.01 0 0"/><geometry><box size="0.04 0.02 0.01"/></geometry></collision>
  </link>
  <joint name="hook_to_tcp" type="fixed"><parent link="hook"/><child link="tcp"/>
    <origin xyz="0 0 0.005"/></joint>
  <link name="tcp"/>
</robot>"#
    );
    let path = dir.join(if lift { "lift.urdf" } else { "tool.urdf" });
    std::fs::write(&path, text).unwrap();
    RobotModel::from_file(&path).unwrap_or_else(|e| panic!("{e}"))
}

const TOOL_MASS: f64 = 0.3;

fn tool(model: &RobotModel, channel: &str) -> tasl::backends::mujoco::ContactTool {
    tool_from_urdf(
        model,
        &UrdfTool {
            sensor_link: "flange",
            touching_link: "flange",
            offset: Vector3::zeros(),
            radius: 0.002,
            tool: Some((TOOL_MASS, Vector3::new(0.0, 0.0, 0.04))),
            channel,
        },
        FtNoise::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

fn table_scene() -> (String, String) {
    let path = root().join("tasks/scenes/table.xml");
    let text = std::fs::read_to_string(&path).unwrap();
    let text = tasl::backends::scene_template::instantiate(&text, "table.xml", &[]).unwrap();
    (text, path.display().to_string())
}

/// The mount spring's force (N, upwards on the tool) from the table's slide joint.
fn mount_force(world: &MujocoWorld) -> f64 {
    -MOUNT_K * world.scene_joint_position("table_mount").unwrap()
}

/// The hook's box beyond the sensor belongs to the tool: pressed onto the spring-mounted table
/// by a one-joint robot, the sensor reads the mount spring's force, and the export moved the
/// hook's geometry off the hook link onto the tool body.
#[test]
fn collision_shapes_beyond_the_sensor_are_the_sensed_tool() {
    let dir = tempfile::tempdir().unwrap();
    let model = tool_urdf(dir.path(), true);
    let ft = tool(&model, "ft");
    assert_eq!(ft.tool.extra_geoms.len(), 1, "the hook's box");
    assert_eq!(ft.tool.absorbed_links, ["hook", "tcp"]);
    // A second sensor at the task frame, on the same tool body: MuJoCo's own wrench there.
    let task_frame = Isometry3::translation(0.0, 0.0, 0.085);
    let (text, file) = table_scene();
    let options = WorldOptions {
        robot: Some(RobotPlacement {
            model: model.clone(),
            base: Isometry3::identity(),
            mesh_search_path: vec![],
        }),
        tools: vec![ft.tool.clone()],
        sites: vec![
            ft.site.clone(),
            SiteSpec {
                name: "task_site".into(),
                body: ft.tool.name.clone(),
                origin: task_frame,
            },
        ],
        ft_sensors: vec![
            ft.sensor.clone(),
            FtSensorSpec {
                name: "at_task".into(),
                site: "task_site".into(),
                noise: FtNoise::default(),
            },
        ],
        ..WorldOptions::default()
    };
    let mut world = MujocoWorld::from_scene_str(&text, &file, Path::new("."), options)
        .unwrap_or_else(|e| panic!("{e}"));
    let mjcf = world.mjcf().to_string();
    assert!(
        mjcf.contains("ft_tool_geom_1"),
        "the box is on the tool body"
    );
    let at = mjcf.find("name='hook'").expect("the hook link's body");
    let hook = &mjcf[mjcf[..at].rfind("<body").unwrap()..];
    let hook = &hook[..hook.find("</body>").unwrap()];
    assert!(
        !hook.contains("<geom"),
        "the hook link keeps no geom: {hook}"
    );

    // The box's far face starts 0.60 - 0.085 = 0.515 m up; lower it 0.175 m (to the table
    // top) plus 4 mm, at 0.1 m/s, then hold (MuJoCo's soft contact takes about 1 mm of it).
    let depth = 0.004;
    let travel = 0.60 - 0.085 - TABLE_TOP + depth;
    world
        .set_joint_velocity_command(&nalgebra::DVector::from_element(1, 0.1))
        .unwrap();
    let steps = (travel / 0.1 / 0.001).round() as usize;
    for _ in 0..steps {
        world.step(0.001).unwrap();
    }
    world
        .set_joint_velocity_command(&nalgebra::DVector::zeros(1))
        .unwrap();
    for _ in 0..1500 {
        world.step(0.001).unwrap();
    }
    let spring = mount_force(&world);
    assert!(spring > 5.0, "the box pushes the table down: {spring} N");
    // The sensor reads the tool's weight (0.3 kg, along the tool's +z, which points down)
    // minus the contact, whose force on the tool is up, i.e. along the tool's -z.
    let w = world.wrench_exact("ft").unwrap();
    let contact = -(w.force.z - TOOL_MASS * 9.81);
    assert!(
        (contact - spring).abs() < 0.01 * spring,
        "sensor {contact} N against the mount spring {spring} N"
    );
    // The wrench moved to the task frame equals MuJoCo's sensor placed there.
    let moved = in_task_frame(&w, &task_frame);
    let there = world.wrench_exact("at_task").unwrap();
    assert!(
        (moved.force - there.force).norm() < 1e-9 * (1.0 + there.force.norm()),
        "{moved:?} vs {there:?}"
    );
    assert!(
        (moved.torque - there.torque).norm() < 1e-9 * (1.0 + there.torque.norm()),
        "{moved:?} vs {there:?}"
    );
    assert!(
        there.torque.norm() > 1e-3,
        "the off-centre box makes a moment"
    );
}

fn down() -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI)
}

fn pose(x: f64, y: f64, z: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(x, y, z), down())
}

/// A teacher with the default wrist holding the hook tool over the table scene, its task frame
/// at `start`.
fn teacher_over_table(start: Isometry3<f64>) -> Teacher {
    let dir = tempfile::tempdir().unwrap();
    let model = tool_urdf(dir.path(), false);
    let (text, file) = table_scene();
    Teacher::new(
        &text,
        &file,
        Path::new("."),
        TeachingTool {
            tool: tool(&model, "ft"),
            task_frame: Isometry3::translation(0.0, 0.0, 0.085),
        },
        Wrist::default(),
        start,
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// The teacher presses the same tool onto the table through its wrist: the balanced reading
/// in the task frame equals the mount spring, and the force follows the two springs in series
/// (wrist 1500 N/m, mount 5000 N/m) from how far the hand goes below the table top.
#[test]
fn teacher_presses_through_its_compliant_wrist() {
    let wrist = Wrist::default();
    let start = pose(TABLE_XY[0], TABLE_XY[1], TABLE_TOP + 0.05);
    let mut teacher = teacher_over_table(start);
    teacher.command(&start).unwrap();
    for _ in 0..500 {
        teacher.step().unwrap();
    }
    teacher.tare().unwrap();
    let rest = teacher.task_frame_pose().unwrap();
    let sag = start.translation.vector.z - rest.translation.vector.z;
    let weight_sag = TOOL_MASS * 9.81 / wrist.stiffness;
    assert!(
        (sag - weight_sag).abs() < 0.1 * weight_sag,
        "the tool sags {sag} m under its weight on the wrist spring, expected {weight_sag}"
    );
    // The hand goes 1 cm below the table top, relative to where the tool hangs (the command
    // is the unloaded wrist's pose, `sag` above the hanging tool), in 1 s.
    let d = 0.01;
    let target_z = TABLE_TOP - d + sag;
    for k in 1..=1000 {
        let s = k as f64 / 1000.0;
        let z = (TABLE_TOP + 0.05) * (1.0 - s) + target_z * s;
        teacher.command(&pose(TABLE_XY[0], TABLE_XY[1], z)).unwrap();
        teacher.step().unwrap();
    }
    for _ in 0..2000 {
        teacher.step().unwrap();
    }
    let spring = mount_force(teacher.world());
    let w = teacher.wrench().unwrap();
    // The task frame's z is the world's down: the table pushes the tool along -z.
    assert!(
        (-w.force.z - spring).abs() < 0.02 * spring,
        "teacher's sensor {} N against the mount spring {spring} N",
        -w.force.z
    );
    let series = wrist.stiffness * MOUNT_K / (wrist.stiffness + MOUNT_K) * d;
    assert!(
        (spring - series).abs() < 0.05 * series,
        "mount {spring} N against springs in series {series} N"
    );
}

/// The tracker's white jitter and slow drift have the standard deviations asked for, and the
/// drift is correlated over its time constant while the jitter is not.
#[test]
fn tracker_noise_has_the_asked_statistics() {
    let truth = pose(0.1, 0.2, 0.3);
    let (jitter, drift, tau) = (0.001, 0.003, 2.0);
    let mut sum2 = 0.0;
    let mut lag = 0.0;
    let n = 200;
    let mut count = 0;
    for seed in 0..n {
        let mut t = Tracker::new(jitter, drift, tau, 0.0, seed);
        let first = t.measure(0.0, &truth).translation.vector - truth.translation.vector;
        let later = t.measure(0.1, &truth).translation.vector - truth.translation.vector;
        sum2 += first.norm_squared();
        lag += first.dot(&later);
        count += 3;
    }
    let var = sum2 / count as f64;
    let expected = jitter * jitter + drift * drift;
    assert!(
        (var - expected).abs() < 0.15 * expected,
        "variance {var}, expected {expected}"
    );
    // Only the drift carries over 0.1 s: covariance drift² e^(-0.1/τ).
    let cov = lag / count as f64;
    let expected_cov = drift * drift * (-0.1f64 / tau).exp();
    assert!(
        (cov - expected_cov).abs() < 0.2 * expected_cov,
        "lag covariance {cov}, expected {expected_cov}"
    );
}

/// The recorder samples at its rate, in the demonstration CSV format that `tasl learn` reads.
#[test]
fn recorder_writes_demonstration_csv_at_its_rate() {
    let mut teacher = teacher_over_table(pose(0.2, 0.2, 0.6));
    let mut rec = DemoRecorder::new(120.0, Tracker::new(0.0, 0.0, 1.0, 0.0, 1));
    rec.sample(&teacher).unwrap();
    for _ in 0..1000 {
        teacher.step().unwrap();
        rec.sample(&teacher).unwrap();
    }
    let demo = rec.finish("recorded");
    assert_eq!(demo.len(), 121, "120 Hz over 1 s, both ends");
    let spacing = demo.t.windows(2).map(|w| w[1] - w[0]);
    for s in spacing {
        assert!((s - 1.0 / 120.0).abs() <= 0.001 + 1e-9, "spacing {s}");
    }
    let csv = demo.to_csv_string(5);
    let back = tasl::lfd::Demonstration::from_csv_str("recorded.csv", &csv).unwrap();
    assert_eq!(back.len(), demo.len());
    // Free space, noiseless tracker: the task frame hangs below the hand by the weight's sag.
    let z = back.position[120].z;
    assert!(
        (z - (0.6 - TOOL_MASS * 9.81 / 1500.0)).abs() < 2e-4,
        "z {z}"
    );
}

/// Vision errors are uniform in the ball: inside it, and with E[(r/R)³] = 1/2.
#[test]
fn vision_error_is_uniform_in_its_ball() {
    let radius = 0.005;
    let n = 4000;
    let mut cube_mean = 0.0;
    let mut mean = Vector3::zeros();
    for seed in 0..n {
        let e = uniform_in_ball(radius, seed);
        assert!(e.norm() <= radius, "{e:?}");
        cube_mean += (e.norm() / radius).powi(3) / n as f64;
        mean += e / n as f64;
    }
    assert!((cube_mean - 0.5).abs() < 0.02, "E[(r/R)^3] = {cube_mean}");
    assert!(mean.norm() < 0.05 * radius, "mean {mean:?}");
    assert_eq!(uniform_in_ball(0.0, 7), Vector3::zeros());
}

/// `tasl run --vision` feeds a task's vector input from a scene site (exactly, or within the
/// error ball, the same every tick), and `--record sensor:NAME` records an MJCF sensor.
#[test]
fn run_vision_and_scene_sensor_record() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = root().join("urdf/ur5e.urdf");
    let task = dir.path().join("seen.task");
    std::fs::write(
        &task,
        format!(
            "robot arm = urdf(\"{}\") initial [0, -1.57, 1.57, -1.57, -1.57, 0]\n\
             input target: vector = vector(0, 0, 0)\n\
             constraint hold: error arm.frame(\"tool0\").origin = origin(initial_value(arm.frame(\"tool0\"))) gain 1 soft\n\
             output seen = target\n\
             duration 0.02\n",
            urdf.display()
        ),
    )
    .unwrap();
    let scene = dir.path().join("scene.xml");
    std::fs::write(
        &scene,
        r#"<mujoco><option timestep="0.001"/><worldbody>
             <body name="marker" pos="0.3 0.2 0.1"><site name="mark" pos="0 0 0.05"/></body>
           </worldbody>
           <sensor><framepos name="markpos" objtype="site" objname="mark"/></sensor></mujoco>"#,
    )
    .unwrap();
    let run = |out: &Path, vision: &str| {
        let o = tasl_run(
            &task,
            out,
            &[
                "--robot",
                "mujoco",
                "--scene",
                scene.to_str().unwrap(),
                "--vision",
                vision,
                "--ft-seed",
                "3",
                "--record",
                "sensor:markpos",
            ],
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let trace = Trace::read(out);
        let rows: Vec<Vector3<f64>> = (0..trace.rows.len())
            .map(|i| {
                Vector3::new(
                    trace.series("seen.x")[i],
                    trace.series("seen.y")[i],
                    trace.series("seen.z")[i],
                )
            })
            .collect();
        rows
    };
    let truth = Vector3::new(0.3, 0.2, 0.15);
    let exact = run(&dir.path().join("exact"), "target=mark");
    assert!(exact.len() > 5);
    for v in &exact {
        assert!((v - truth).norm() < 1e-12, "{v:?}");
    }
    let s = summary(&dir.path().join("exact"));
    for (k, want) in [0.3, 0.2, 0.15].iter().enumerate() {
        let got = s["scene"]["markpos"][k.to_string()]["max"]
            .as_f64()
            .unwrap();
        assert!((got - want).abs() < 1e-12, "markpos.{k} {got}");
    }
    let noisy = run(&dir.path().join("noisy"), "target=mark,0.005");
    let error = noisy[0] - truth;
    assert!(error.norm() <= 0.005 && error.norm() > 1e-6, "{error:?}");
    for v in &noisy {
        assert_eq!(*v, noisy[0], "seen once, the same every tick");
    }
    // An unknown input is an error naming the task's vector inputs.
    let o = tasl_run(
        &task,
        &dir.path().join("bad"),
        &[
            "--robot",
            "mujoco",
            "--scene",
            scene.to_str().unwrap(),
            "--vision",
            "p_star=mark",
        ],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("[target]"), "{err}");
}

/// tasl's rigid-body dynamics against MuJoCo's (an independent implementation, on the robot
/// exported from the same URDF): M(q) and C(q, q̇)q̇ + G(q) on the UR5e and the Panda.
#[test]
fn dynamics_match_mujoco() {
    use tasl::dynamics::{bias_torques, mass_matrix, standard_gravity};
    let scene = r#"<mujoco><option timestep="0.001"/><worldbody/></mujoco>"#;
    let mut rng = tasl::support::random::SplitMix64::new(5);
    let mut next = || rng.uniform();
    for name in ["ur5e.urdf", "panda.urdf"] {
        let model = RobotModel::from_file(root().join("urdf").join(name)).unwrap();
        let mut world = MujocoWorld::from_scene_str(
            scene,
            "empty.xml",
            Path::new("."),
            WorldOptions {
                robot: Some(RobotPlacement {
                    model: model.clone(),
                    base: Isometry3::identity(),
                    mesh_search_path: vec![],
                }),
                ..WorldOptions::default()
            },
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let n = model.dof();
        for _ in 0..10 {
            let q: Vec<f64> = model
                .independent_joints()
                .iter()
                .map(|&j| {
                    let l = &model.joints()[j].limits;
                    let (lo, hi) = (l.lower.unwrap().max(-3.0), l.upper.unwrap().min(3.0));
                    lo + (hi - lo) * next()
                })
                .collect();
            let qd: Vec<f64> = (0..n).map(|_| 3.0 * next() - 1.5).collect();
            world
                .set_joint_state(
                    &nalgebra::DVector::from_column_slice(&q),
                    &nalgebra::DVector::from_column_slice(&qd),
                )
                .unwrap();
            let (m_mj, bias_mj) = world.robot_dynamics().unwrap();
            let m = mass_matrix(&model, &q).unwrap();
            let bias = bias_torques(&model, &q, &qd, &standard_gravity()).unwrap();
            assert!(
                (&m - &m_mj).amax() < 1e-9,
                "{name}: M differs by {}",
                (&m - &m_mj).amax()
            );
            assert!(
                (&bias - &bias_mj).amax() < 1e-9,
                "{name}: bias differs by {}: {bias} vs {bias_mj}",
                (&bias - &bias_mj).amax()
            );
        }
    }
}
