//! Tool-trajectory retargeting (`tasl::lfd::retarget`, `tasl retarget`): the frame chain against
//! transforms computed by hand, a reachable trajectory replayed through tasl's tracking task
//! against the forward kinematics of the joint path that made it, and unreachable samples
//! reported with their time.
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::f64::consts::FRAC_PI_2;
use std::path::Path;
use tasl::lfd::retarget::{parse_frame, solve, FrameChain, IkSettings, Problem};
use tasl::robot::RobotModel;

fn ur5e() -> (std::path::PathBuf, RobotModel) {
    let path = Path::new(env!("TASL_ROOT")).join("urdf/ur5e.urdf");
    let model = RobotModel::from_file(&path).unwrap();
    (path, model)
}

#[test]
fn frame_chain_matches_hand_computed_transforms() {
    let chain = FrameChain {
        // The camera 1 m along the task's x, turned 90° about z.
        camera_in_task: parse_frame("1,0,0,0,0,0.7071067811865476,0.7071067811865476").unwrap(),
        task_in_base: parse_frame("0,0,0.5,0,0,0,1").unwrap(),
        tool_in_ee: parse_frame("0,0,0.1,0,0,0,1").unwrap(),
    };
    let tool_in_camera = Isometry3::translation(0.2, 0.0, 0.0);
    let ee = chain.end_effector(&tool_in_camera);
    // Tool in task: (1, 0, 0) + Rz(90°)(0.2, 0, 0) = (1, 0.2, 0); in base: (1, 0.2, 0.5); the
    // end effector 0.1 m back along the tool's z (the base's z): (1, 0.2, 0.4), turned 90°.
    assert!(
        (ee.translation.vector - Vector3::new(1.0, 0.2, 0.4)).norm() < 1e-12,
        "{ee}"
    );
    let rz = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), FRAC_PI_2);
    assert!(ee.rotation.angle_to(&rz) < 1e-12);
    for bad in ["1,2,3", "1,2,3,0,0,0,2", "1,2,x,0,0,0,1", "1,2,inf,0,0,0,1"] {
        let err = parse_frame(bad).unwrap_err().to_string();
        assert!(
            err.contains(bad) && err.contains("x,y,z,qx,qy,qz,qw"),
            "{err}"
        );
    }
}

/// A smooth joint path of the UR5e made into a tool trajectory seen by a camera: retargeted
/// back, the end effector follows it within 1e-5 m, on the same joint branch.
#[test]
fn a_reachable_trajectory_is_replayed_within_tolerance() {
    let (path, model) = ur5e();
    let tool0 = model.link_index("tool0").unwrap();
    let q_of = |t: f64| -> Vec<f64> {
        let base = [0.3, -1.4, 1.5, -1.6, -1.5, 0.2];
        base.iter()
            .enumerate()
            .map(|(k, b)| b + 0.3 * (1.3 * t + k as f64).sin() - 0.3 * (k as f64).sin())
            .collect()
    };
    let chain = FrameChain {
        camera_in_task: Isometry3::from_parts(
            Translation3::new(0.4, -0.2, 1.2),
            UnitQuaternion::from_euler_angles(3.0, 0.1, -0.4),
        ),
        task_in_base: Isometry3::translation(-0.3, 0.1, 0.0),
        tool_in_ee: Isometry3::translation(0.0, 0.0, 0.15),
    };
    let mut targets = Vec::new();
    let mut tool_in_camera = Vec::new();
    for k in 0..=100 {
        let t = 0.02 * k as f64;
        let ee = model.forward_kinematics(&q_of(t)).unwrap()[tool0];
        // What the camera would see: invert the chain.
        let seen =
            chain.camera_in_task.inverse() * chain.task_in_base.inverse() * ee * chain.tool_in_ee;
        tool_in_camera.push((t, seen));
        targets.push((t, chain.end_effector(&seen)));
    }
    let q0 = q_of(0.0);
    let out = solve(
        &path,
        &model,
        "tool0",
        &targets,
        &q0,
        &IkSettings::default(),
    )
    .unwrap();
    assert!(out.problems.is_empty(), "{:?}", out.problems);
    let mut worst = 0.0f64;
    let mut branch = 0.0f64;
    for (k, (t, goal)) in targets.iter().enumerate() {
        let ee = model.forward_kinematics(&out.q[k]).unwrap()[tool0];
        worst = worst.max((ee.translation.vector - goal.translation.vector).norm());
        for (a, b) in out.q[k].iter().zip(q_of(*t)) {
            branch = branch.max((a - b).abs());
        }
    }
    assert!(worst < 1e-5, "position error up to {worst} m");
    assert!(
        branch < 1e-3,
        "the same joint branch: up to {branch} rad apart"
    );
}

/// A target 2 m away is reported with its time, and the trajectory stays continuous.
#[test]
fn unreachable_samples_are_reported_with_their_time() {
    let (path, model) = ur5e();
    let tool0 = model.link_index("tool0").unwrap();
    let q0 = [0.3, -1.4, 1.5, -1.6, -1.5, 0.2];
    let home = model.forward_kinematics(&q0).unwrap()[tool0];
    let far = Isometry3::from_parts(Translation3::new(2.0, 0.0, 0.5), home.rotation);
    let targets = vec![(0.0, home), (0.5, far), (1.0, home)];
    let out = solve(
        &path,
        &model,
        "tool0",
        &targets,
        &q0,
        &IkSettings::default(),
    )
    .unwrap();
    let unreachable: Vec<f64> = out
        .problems
        .iter()
        .filter_map(|p| match p {
            Problem::Unreachable { t, .. } => Some(*t),
            _ => None,
        })
        .collect();
    assert_eq!(unreachable, [0.5], "{:?}", out.problems);
    assert!(out
        .problems
        .iter()
        .any(|p| p.to_string().starts_with("t = 0.5 s: unreachable")));
    let err = solve(
        &path,
        &model,
        "tool9",
        &targets,
        &q0,
        &IkSettings::default(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("did you mean `tool0`"), "{err}");
}

/// `tasl retarget` end to end: frames inline and from a file, a CSV in, a joint CSV out; bad
/// cells named by file, row and column.
#[test]
fn retarget_command_writes_the_joint_trajectory() {
    let dir = tempfile::tempdir().unwrap();
    let (_, model) = ur5e();
    let tool0 = model.link_index("tool0").unwrap();
    let q0 = [0.3, -1.4, 1.5, -1.6, -1.5, 0.2];
    let mut csv = String::from("t,px,py,pz,qx,qy,qz,qw,fx\n");
    for k in 0..10 {
        let mut q = q0;
        q[0] += 0.01 * k as f64;
        // Camera = task = base, tool = end effector: the tool trajectory is tool0's pose.
        let p = model.forward_kinematics(&q).unwrap()[tool0];
        let r = p.rotation.quaternion();
        let v = p.translation.vector;
        csv += &format!(
            "{},{},{},{},{},{},{},{},0\n",
            0.1 * k as f64,
            v.x,
            v.y,
            v.z,
            r.i,
            r.j,
            r.k,
            r.w
        );
    }
    let traj = dir.path().join("tool.csv");
    std::fs::write(&traj, &csv).unwrap();
    let identity = dir.path().join("identity.txt");
    std::fs::write(&identity, "# the identity\n0,0,0\n0,0,0,1\n").unwrap();
    let out = dir.path().join("robot.csv");
    let run = |traj: &Path| {
        std::process::Command::new(env!("CARGO_BIN_EXE_tasl"))
            .current_dir(env!("TASL_ROOT"))
            .arg("retarget")
            .arg(traj)
            .arg("urdf/ur5e.urdf")
            .args(["--camera-in-task", "0,0,0,0,0,0,1", "--task-in-base"])
            .arg(&identity)
            .args(["--tool-in-ee", "0,0,0,0,0,0,1", "--q0"])
            .arg("shoulder_pan_joint=0.3,shoulder_lift_joint=-1.4,elbow_joint=1.5,wrist_1_joint=-1.6,wrist_2_joint=-1.5,wrist_3_joint=0.2")
            .arg("-o")
            .arg(&out)
            .output()
            .unwrap()
    };
    let o = run(&traj);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert!(rows[0].starts_with("time,q.shoulder_pan_joint,"));
    assert_eq!(rows.len(), 11);
    let last: Vec<f64> = rows[10].split(',').map(|x| x.parse().unwrap()).collect();
    assert!(
        (last[0] - 0.9).abs() < 1e-12 && (last[1] - 0.39).abs() < 1e-4,
        "{last:?}"
    );
    std::fs::write(
        &traj,
        // Row 3's px becomes `oops…`, not a number.
        csv.replace("\n0.2,", "\n0.2,oops"),
    )
    .unwrap();
    let o = run(&traj);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "a bad file fails");
    assert!(
        err.contains("tool.csv: row 3 (line 4), column `px`"),
        "{err}"
    );
}
