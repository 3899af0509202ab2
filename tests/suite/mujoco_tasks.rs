//! The shipped contact tasks in MuJoCo through `tasl run --robot mujoco` (feature `mujoco`).
//!
//! The forces checked come from MuJoCo's own F/T sensor on the tool body that tasl puts where
//! the task's `environment` declaration says the tool is; the scenes' compliant mounts
//! (tasks/scenes) are MuJoCo joints with springs. Nothing here recomputes the controller.
use crate::run_common::{root, summary, tasl_run, Trace};
use std::path::{Path, PathBuf};

/// `task` (a file under tasks/) copied into `dir` with its URDF path made absolute and
/// `edit` applied, so a test can drop a monitor or lengthen the run.
fn task_variant(dir: &Path, task: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let text = std::fs::read_to_string(root().join("tasks").join(task)).expect("task exists");
    let urdf = root().join("urdf").display().to_string();
    let text = edit(text.replace("\"../urdf", &format!("\"{urdf}")));
    let path = dir.join(task);
    std::fs::write(&path, text).expect("write the task variant");
    path
}

fn run_ok(task: &Path, out: &Path, extra: &[&str]) {
    let o = tasl_run(task, out, extra);
    assert!(
        o.status.success(),
        "tasl run {} failed: {}",
        task.display(),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Samples of `series` with time in [t0, t1].
fn window(trace: &Trace, series: &str, t0: f64, t1: f64) -> Vec<f64> {
    let t = trace.series("time");
    let v = trace.series(series);
    t.iter()
        .zip(v)
        .filter(|(t, _)| **t >= t0 && **t <= t1)
        .map(|(_, v)| v)
        .collect()
}

/// The Panda presses the spring-mounted box of tasks/scenes/box.xml at 10 N, through its 0.5 kg
/// tool: 10 ± 0.5 N in steady state (the run is lengthened and its exit monitor dropped so the
/// steady state is observed, not just reached).
#[test]
fn panda_presses_the_box_at_10_n() {
    let dir = tempfile::tempdir().unwrap();
    let task = task_variant(dir.path(), "panda_press.task", |t| {
        let start = t.find("monitor held").expect("the task has its monitor");
        let end = t[start..].find("=> exit").unwrap() + start + "=> exit".len();
        format!("{}{}", &t[..start], &t[end..]).replace("duration 10", "duration 6")
    });
    let out = dir.path().join("out");
    let scene = root().join("tasks/scenes/box.xml");
    run_ok(
        &task,
        &out,
        &["--robot", "mujoco", "--scene", scene.to_str().unwrap()],
    );
    let trace = Trace::read(&out);
    let steady = window(&trace, "f_normal", 4.0, 6.0);
    assert!(steady.len() > 1900, "{} samples in 4..6 s", steady.len());
    let (lo, hi) = steady
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &f| (a.min(f), b.max(f)));
    eprintln!("Panda on the box, 4-6 s: [{lo:.4}, {hi:.4}] N");
    assert!(
        lo > 9.5 && hi < 10.5,
        "steady force in [{lo}, {hi}] N, wanted 10 ± 0.5"
    );
    // Free space before contact: the compensated 0.5 kg tool reads (almost) nothing.
    let free = window(&trace, "f_normal", 0.2, 0.9);
    let worst = free.iter().fold(0.0f64, |m, f| m.max(f.abs()));
    assert!(
        worst < 0.05,
        "free-space compensated reading up to {worst} N"
    );
}

/// tasks/press.task as shipped, on the UR5e and the table scene: it reaches its goal (the
/// `held` monitor: within 0.05 N of 10 N after 3 s).
#[test]
fn ur5e_press_task_reaches_its_goal_in_mujoco() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let scene = root().join("tasks/scenes/table.xml");
    run_ok(
        &root().join("tasks/press.task"),
        &out,
        &[
            "--robot",
            "mujoco",
            "--scene",
            scene.to_str().unwrap(),
            "--record",
            "joint:table_mount",
        ],
    );
    let s = summary(&out);
    assert_eq!(s["stop_reason"], "monitor:held", "{s}");
    let trace = Trace::read(&out);
    assert!((trace.last("f_normal") - 10.0).abs() < 0.05);
    // Independently of the sensor: the table's mount spring (k_e = 5000 N/m) carries the
    // normal force, so its deflection is F / k_e (the mount's damper is at rest by then).
    let deflection = s["scene"]["table_mount"]["position"]["final"]
        .as_f64()
        .unwrap();
    let spring_force = -5000.0 * deflection;
    eprintln!(
        "press in MuJoCo: sensor {:.4} N, mount spring {spring_force:.4} N",
        trace.last("f_normal")
    );
    assert!(
        (spring_force - 10.0).abs() < 0.1,
        "spring force {spring_force} N"
    );
    let recorded = std::fs::read_to_string(out.join("scene.csv")).unwrap();
    assert!(recorded.starts_with("time,table_mount.position\n"));
}

/// tasks/slide.task as shipped, on the table scene: once sliding starts (t = 3 s) the tool
/// stays in contact over the whole 0.08 m path, with the normal force near its target.
#[test]
fn slide_keeps_contact_over_the_whole_path() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let scene = root().join("tasks/scenes/table.xml");
    run_ok(
        &root().join("tasks/slide.task"),
        &out,
        &["--robot", "mujoco", "--scene", scene.to_str().unwrap()],
    );
    let s = summary(&out);
    assert_eq!(s["stop_reason"], "monitor:done", "{s}");
    let trace = Trace::read(&out);
    assert!(trace.last("travelled") > 0.08);
    let sliding = window(&trace, "f_normal", 3.0, f64::MAX);
    let lo = sliding.iter().cloned().fold(f64::MAX, f64::min);
    let hi = sliding.iter().cloned().fold(f64::MIN, f64::max);
    let mean = sliding.iter().sum::<f64>() / sliding.len() as f64;
    eprintln!("normal force while sliding: [{lo:.3}, {hi:.3}] N, mean {mean:.4} N");
    assert!(
        lo > 8.0 && hi < 12.0,
        "normal force while sliding in [{lo}, {hi}] N"
    );
    assert!((mean - 10.0).abs() < 0.5, "mean normal force {mean} N");
}

/// The language's tool compensation (`tool_weight`, the same nodes the wrench constraint's
/// `tool` clause subtracts) against MuJoCo's sensor on a 0.6 kg tool with an off-axis centre
/// of mass, held still in free space at 20 random Panda poses: under 0.05 N and 0.005 N·m.
#[test]
fn compensated_tool_reads_nothing_at_20_random_orientations() {
    // Panda joint limits, shrunk by 0.2 rad.
    let limits = [
        (-2.9, 2.9),
        (-1.56, 1.56),
        (-2.9, 2.9),
        (-2.87, -0.27),
        (-2.9, 2.9),
        (0.18, 3.55),
        (-2.9, 2.9),
    ];
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("empty.xml");
    std::fs::write(
        &scene,
        r#"<mujoco><option timestep="0.001"/><worldbody/></mujoco>"#,
    )
    .unwrap();
    let urdf = root().join("urdf/panda.urdf");
    let mut seed = tasl::support::random::SplitMix64::new(2026);
    let mut worst = (0.0f64, 0.0f64);
    for k in 0..20 {
        let q: Vec<String> = limits
            .iter()
            .map(|(lo, hi)| format!("{:.4}", lo + (hi - lo) * seed.uniform()))
            .collect();
        let task = dir.path().join(format!("hold{k}.task"));
        std::fs::write(
            &task,
            format!(
                r#"robot arm = urdf("{urdf}") initial [{q}]
let flange = arm.frame("panda_link8")
input ft: wrench
environment plane normal [0, 0, 1] offset -10 stiffness 1000
    touching "tcp" radius 0.01 sensor ft in "panda_link8" tool mass 0.6 com [0.01, -0.02, 0.07]
constraint hold: error arm.joints() = [{q}] gain 5 hard
let u = ft - tool_weight(flange, 0.6, vector(0.01, -0.02, 0.07))
output f_residual = norm(u.force)
output m_residual = norm(u.torque)
output f_raw = norm(ft.force)
duration 0.5
"#,
                urdf = urdf.display(),
                q = q.join(", ")
            ),
        )
        .unwrap();
        let out = dir.path().join(format!("out{k}"));
        run_ok(
            &task,
            &out,
            &["--robot", "mujoco", "--scene", scene.to_str().unwrap()],
        );
        let trace = Trace::read(&out);
        // The raw reading is the tool's weight: the test would pass vacuously otherwise.
        assert!((trace.last("f_raw") - 0.6 * 9.81).abs() < 0.05, "pose {k}");
        worst.0 = worst.0.max(trace.last("f_residual"));
        worst.1 = worst.1.max(trace.last("m_residual"));
    }
    eprintln!(
        "compensated tool at 20 poses: up to {:.2e} N, {:.2e} N·m",
        worst.0, worst.1
    );
    assert!(
        worst.0 < 0.05 && worst.1 < 0.005,
        "compensated reading up to {} N, {} N·m",
        worst.0,
        worst.1
    );
}

/// A URDF whose collision mesh is `package://pkg/meshes/link.stl`: found through
/// `--package-path` or ROS_PACKAGE_PATH; without either, a clear error that says what to pass.
#[test]
fn package_meshes_resolve_through_the_package_path() {
    let dir = tempfile::tempdir().unwrap();
    let meshes = dir.path().join("pkgs/pkg/meshes");
    std::fs::create_dir_all(&meshes).unwrap();
    // A small tetrahedron, as binary STL (MuJoCo reads no ASCII STL).
    let (o, x, y, z) = (
        [0.0f32; 3],
        [0.05, 0.0, 0.0],
        [0.0, 0.05, 0.0],
        [0.0, 0.0, 0.05],
    );
    let faces = [[o, y, x], [o, x, z], [o, z, y], [x, y, z]];
    let mut stl = vec![0u8; 80];
    stl.extend((faces.len() as u32).to_le_bytes());
    for f in faces {
        stl.extend([0.0f32; 3].iter().flat_map(|c| c.to_le_bytes()));
        for v in f {
            stl.extend(v.iter().flat_map(|c| c.to_le_bytes()));
        }
        stl.extend([0u8; 2]);
    }
    std::fs::write(meshes.join("link.stl"), stl).unwrap();
    std::fs::write(
        dir.path().join("r.urdf"),
        r#"<robot name="r"><link name="base"/>
  <joint name="j" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="1" effort="10"/></joint>
  <link name="arm"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <collision><geometry><mesh filename="package://pkg/meshes/link.stl"/></geometry></collision></link>
</robot>"#,
    )
    .unwrap();
    let task = dir.path().join("spin.task");
    std::fs::write(
        &task,
        "robot r = urdf(\"r.urdf\") initial [0]\nconstraint spin: velocity r.joint(\"j\") = 0.1\nduration 0.2\n",
    )
    .unwrap();
    let scene = dir.path().join("empty.xml");
    std::fs::write(
        &scene,
        r#"<mujoco><option timestep="0.001"/><worldbody/></mujoco>"#,
    )
    .unwrap();
    let base = ["--robot", "mujoco", "--scene", scene.to_str().unwrap()];
    let out = dir.path().join("out");
    let pkgs = dir.path().join("pkgs");
    let mut with_path = base.to_vec();
    with_path.extend(["--package-path", pkgs.to_str().unwrap()]);
    run_ok(&task, &out, &with_path);
    let o = tasl_run(&task, &out, &base);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("package://pkg/meshes/link.stl") && err.contains("--package-path"),
        "{err}"
    );
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_tasl"))
        .args([
            "run",
            task.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(base)
        .env(
            "ROS_PACKAGE_PATH",
            format!("/nonexistent:{}", pkgs.display()),
        )
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// `--ft-noise` adds seeded white noise of the given deviation to the sensor: in free space the
/// reading's spread matches it, the same seed repeats the run exactly and another seed does not.
/// A `--dt` that is not whole MuJoCo steps is refused before the run starts.
#[test]
fn sensor_noise_options_and_the_time_base() {
    let dir = tempfile::tempdir().unwrap();
    let task = task_variant(dir.path(), "press.task", |t| {
        t.replace("duration 10", "duration 0.8")
    });
    let scene = root().join("tasks/scenes/table.xml");
    let run = |name: &str, seed: &str| {
        let out = dir.path().join(name);
        run_ok(
            &task,
            &out,
            &[
                "--robot",
                "mujoco",
                "--scene",
                scene.to_str().unwrap(),
                "--ft-noise",
                "2,0.12",
                "--ft-seed",
                seed,
            ],
        );
        Trace::read(&out).series("f_normal")
    };
    let (a, b, c) = (run("a", "7"), run("b", "7"), run("c", "8"));
    assert_eq!(a, b, "the same seed repeats the run");
    assert_ne!(a, c, "another seed draws other noise");
    // Free space (no contact before 0.8 s): the reading is the noise alone.
    let n = a.len() as f64;
    let mean = a.iter().sum::<f64>() / n;
    let sd = (a.iter().map(|f| (f - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    assert!(
        mean.abs() < 0.2 && (sd - 2.0).abs() < 0.15,
        "mean {mean}, sd {sd}"
    );

    let o = tasl_run(
        &task,
        &dir.path().join("d"),
        &[
            "--robot",
            "mujoco",
            "--scene",
            scene.to_str().unwrap(),
            "--dt",
            "0.0015",
        ],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("--dt") && err.contains("0.001"), "{err}");
}

/// `tasl sweep --scene-grid` varies a scene placeholder: the table of tasks/scenes/table.xml at
/// its nominal height is pressed; lowered by 25 cm it is never reached. `tasl run --scene-set`
/// refuses a name the scene does not have.
#[test]
fn sweep_over_a_scene_placeholder() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sw");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_tasl"))
        .args([
            "sweep",
            "tasks/press.task",
            "--scene-grid",
            "table_z=0.34,0.09",
        ])
        .args(["--duration", "6", "--quiet", "--out", out.to_str().unwrap()])
        // The mount's spring deflection in steady state is the normal force over k_e: 10 N is
        // 2 mm; success also needs it within 1.5–2.5 mm (measured from MuJoCo, not the task).
        .args(["--require", "scene.table_mount.position.final<-0.0015"])
        .args(["--require", "scene.table_mount.position.final>-0.0025"])
        .args([
            "--",
            "--robot",
            "mujoco",
            "--scene",
            "tasks/scenes/table.xml",
        ])
        .args(["--record", "joint:table_mount"])
        .current_dir(root())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    let outcome: Vec<(String, bool)> = report["cells"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["scene"]["table_z"].as_str().unwrap().to_string(),
                c["runs"][0]["success"].as_bool().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        outcome,
        [("0.34".to_string(), true), ("0.09".to_string(), false)]
    );

    let scene = root().join("tasks/scenes/table.xml");
    let o = tasl_run(
        &root().join("tasks/press.task"),
        &dir.path().join("x"),
        &[
            "--robot",
            "mujoco",
            "--scene",
            scene.to_str().unwrap(),
            "--scene-set",
            "table_y=0",
        ],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("table_y") && err.contains("table_z"), "{err}");
}

/// Seed 000's point: the wrench estimated from the Panda's joint torques (eq. 9, the URDF's
/// inertials) stands in for the wrist F/T sensor. Both read side by side while the Panda
/// presses the box: the estimate at the flange agrees with MuJoCo's sensor there within 1 %
/// of the 10 N press (and of the tool's weight) throughout the steady contact.
#[test]
fn wrench_from_joint_torques_agrees_with_the_wrist_sensor() {
    let dir = tempfile::tempdir().unwrap();
    let task = task_variant(dir.path(), "panda_press.task", |t| {
        let start = t.find("monitor held").expect("the task has its monitor");
        let end = t[start..].find("=> exit").unwrap() + start + "=> exit".len();
        format!(
            "{}{}\ninput ft_est: wrench\noutput sensed = ft.force\noutput estimated = ft_est.force\n\
             output sensed_m = ft.torque\noutput estimated_m = ft_est.torque\n",
            &t[..start],
            &t[end..]
        )
        .replace("duration 10", "duration 5")
    });
    let out = dir.path().join("out");
    let scene = root().join("tasks/scenes/box.xml");
    run_ok(
        &task,
        &out,
        &[
            "--robot",
            "mujoco",
            "--scene",
            scene.to_str().unwrap(),
            "--wrench-from-torques",
            "ft_est=panda_link8",
        ],
    );
    let trace = Trace::read(&out);
    let mut worst_f = 0.0f64;
    let mut worst_m = 0.0f64;
    for axis in ["x", "y", "z"] {
        let s = window(&trace, &format!("sensed.{axis}"), 3.5, 5.0);
        let e = window(&trace, &format!("estimated.{axis}"), 3.5, 5.0);
        let sm = window(&trace, &format!("sensed_m.{axis}"), 3.5, 5.0);
        let em = window(&trace, &format!("estimated_m.{axis}"), 3.5, 5.0);
        for k in 0..s.len() {
            worst_f = worst_f.max((s[k] - e[k]).abs());
            worst_m = worst_m.max((sm[k] - em[k]).abs());
        }
    }
    eprintln!("torque-based wrench vs F/T: worst |Δf| {worst_f:.4} N, |Δm| {worst_m:.5} N·m");
    assert!(worst_f < 0.1, "force differs by up to {worst_f} N");
    assert!(worst_m < 0.01, "moment differs by up to {worst_m} N·m");
    // And it is a real reading: the press shows on it.
    let fz = window(&trace, "estimated.z", 4.0, 5.0);
    assert!(fz.iter().all(|f| f.abs() > 5.0), "the 10 N press: {fz:?}");
}

/// Identification end to end (seed 000, appendix): the Panda carries a 0.5 kg tool its URDF
/// does not know. It stops at six poses, then moves, recording its joints and servo torques
/// (`--record torques`), 2 s at each pose, and in a second recording moves without stopping;
/// `tasl identify` fits gravity on the stops, inertia and friction on the motion. In a run
/// that first stops and then moves along another path,
/// the wrench estimated from torques with the identified parameters reads (almost) nothing
/// in free space, while with the URDF's inertials it reads the tool's weight, as the wrist
/// F/T sensor does.
#[test]
fn identified_dynamics_absorb_an_unmodelled_tool() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = root().join("urdf/panda.urdf");
    let q0 = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
    let mut text = format!(
        "robot arm = urdf(\"{}\") initial [{}]\n\
         input ft: wrench\ninput ft_est: wrench\n\
         environment box center [2, 2, -1] size [0.1, 0.1, 0.1] stiffness 5000 friction 0.3\n\
         \x20   touching \"panda_link8\" radius 0.01 sensor ft in \"panda_link8\" tool mass 0.5 com [0, 0, 0.05]\n\
         param t_static = 12\n\
         let hold = 2 * floor(conditional(t_static - time, time, t_static) / 2)\n\
         let s = conditional(time - t_static, time - t_static, 0)\n\
         param moving = 0\n\
         limits velocity on\n",
        urdf.display(),
        q0.map(|v| v.to_string()).join(", ")
    );
    for (k, q) in q0.iter().enumerate() {
        let j = k + 1;
        text += &format!(
            "constraint m{j}: error arm.joint(\"panda_joint{j}\") = {q} + (1 - moving) * (0.3 * sin(1.7 * hold + {j}) + 0.25 * sin({w} * s)) + moving * 0.3 * (1 - cos({w} * time)) gain 15 weight 1\n",
            w = 1.1 + 0.3 * k as f64
        );
    }
    text += "output sensed = ft.force\noutput estimated = ft_est.force\nduration 18\n";
    let task = dir.path().join("identify.task");
    std::fs::write(&task, text).unwrap();
    let scene = dir.path().join("empty.xml");
    std::fs::write(
        &scene,
        r#"<mujoco><option timestep="0.001"/><worldbody/></mujoco>"#,
    )
    .unwrap();
    // At 1 kHz the recorded servo torque and the differentiated velocity belong to the same
    // instant (at 100 Hz the servo's transient within a tick blurs q̈).
    let mujoco = [
        "--robot",
        "mujoco",
        "--scene",
        scene.to_str().unwrap(),
        "--dt",
        "0.001",
    ];
    // The appendix's two modes: stops at poses (gravity), then a continuous motion (inertia).
    let (stops, moving) = (dir.path().join("stops"), dir.path().join("moving"));
    let mut args = mujoco.to_vec();
    args.extend(["--record", "torques", "--duration", "12"]);
    run_ok(&task, &stops, &args);
    args.extend(["--set", "moving=1"]);
    run_ok(&task, &moving, &args);
    let params = dir.path().join("params.json");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_tasl"))
        .args([
            "identify",
            "--urdf",
            urdf.to_str().unwrap(),
            "-o",
            params.to_str().unwrap(),
        ])
        .arg("--static")
        .arg(stops.join("scene.csv"))
        .arg(moving.join("scene.csv"))
        .output()
        .unwrap();
    let msg = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{msg}");
    eprintln!("{msg}");
    let fit: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&params).unwrap()).unwrap();
    assert!(
        fit["report"]["static_samples"].as_u64().unwrap() > 50,
        "{}",
        fit["report"]
    );
    // The estimate in a second run, during the motion (t > 13 s), with each model.
    let estimate = |extra: &[&str]| {
        let out = dir.path().join(format!("est{}", extra.len()));
        let mut args = mujoco.to_vec();
        args.extend(["--wrench-from-torques", "ft_est=panda_link8"]);
        args.extend(extra);
        run_ok(&task, &out, &args);
        let trace = Trace::read(&out);
        let norm = |name: &str| -> Vec<f64> {
            let (x, y, z) = (
                window(&trace, &format!("{name}.x"), 13.0, 18.0),
                window(&trace, &format!("{name}.y"), 13.0, 18.0),
                window(&trace, &format!("{name}.z"), 13.0, 18.0),
            );
            (0..x.len())
                .map(|k| (x[k] * x[k] + y[k] * y[k] + z[k] * z[k]).sqrt())
                .collect()
        };
        (norm("estimated"), norm("sensed"))
    };
    let (urdf_est, sensed) = estimate(&[]);
    let (identified, _) = estimate(&["--dynamics-params", params.to_str().unwrap()]);
    let max = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(*x));
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    eprintln!(
        "free-space |f|: identified mean {:.3} max {:.3} N; URDF mean {:.3} N; wrist sensor mean {:.3} N",
        mean(&identified),
        max(&identified),
        mean(&urdf_est),
        mean(&sensed)
    );
    // The tool weighs 4.9 N: the URDF-based estimate sees it like the wrist sensor.
    assert!(
        (mean(&sensed) - 0.5 * 9.81).abs() < 0.1,
        "sensor {}",
        mean(&sensed)
    );
    assert!(
        (mean(&urdf_est) - mean(&sensed)).abs() < 0.1,
        "URDF estimate {}",
        mean(&urdf_est)
    );
    assert!(
        max(&identified) < 0.1,
        "identified estimate up to {}",
        max(&identified)
    );
}

/// The first tick reads the arm at rest: its F/T sensor sees the tool's weight as the servo
/// holds it, not an arm in free fall (a `tare` on tick 0 would otherwise subtract a wrong
/// bias). tasks/slide.task's compensated reading is zero at t = 0.
#[test]
fn first_tick_reads_the_arm_held_at_rest() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let scene = root().join("tasks/scenes/table.xml");
    run_ok(
        &root().join("tasks/slide.task"),
        &out,
        &[
            "--robot",
            "mujoco",
            "--scene",
            scene.to_str().unwrap(),
            "--duration",
            "0.01",
        ],
    );
    let f0 = Trace::read(&out).series("f_normal")[0];
    assert!(f0.abs() < 1e-3, "compensated reading at t = 0: {f0} N");
}

/// A robot with a `base` stands at that pose in the MuJoCo scene: the tool0 body MuJoCo
/// reports is where the task's `arm.frame("tool0")` (base ∘ FK) puts it, on the first tick and
/// after moving. Two robots are refused by name.
#[test]
fn a_based_robot_stands_at_its_base_in_mujoco() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = root().join("urdf/ur5e.urdf");
    let task = dir.path().join("based.task");
    std::fs::write(
        &task,
        format!(
            "robot arm = urdf(\"{}\") base frame(rot_z(0.5), vector(0.3, -0.2, 0.1)) initial [0, -1.5708, 1.5708, -1.5708, -1.5708, 0]\n\
             let tcp = arm.frame(\"tool0\")\n\
             constraint move: velocity arm.joint(\"shoulder_pan_joint\") = 0.5\n\
             output tool = tcp.origin\n\
             duration 0.5\n",
            urdf.display()
        ),
    )
    .unwrap();
    let scene = dir.path().join("empty.xml");
    std::fs::write(
        &scene,
        "<mujoco model=\"empty\"><option timestep=\"0.001\" gravity=\"0 0 0\"/><worldbody/></mujoco>",
    )
    .unwrap();
    let out = dir.path().join("out");
    run_ok(
        &task,
        &out,
        &[
            "--robot",
            "mujoco",
            "--scene",
            scene.to_str().unwrap(),
            "--record",
            "body:tool0",
        ],
    );
    let trace = Trace::read(&out);
    let text = std::fs::read_to_string(out.join("scene.csv")).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let tool = |i: usize| ["tool.x", "tool.y", "tool.z"].map(|c| trace.series(c)[i]);
    // The first record is the start; the last is after the last tick's motion.
    let start = tool(0);
    for k in 0..3 {
        assert!(
            (rows[0][k + 1] - start[k]).abs() < 1e-6,
            "start {k}: {:?} vs {start:?}",
            rows[0]
        );
    }
    assert!(
        (start[0] - 0.3).abs() > 0.05,
        "the base moved the tool off the URDF's own pose"
    );
    let moved = (0..3)
        .map(|k| rows[rows.len() - 1][k + 1] - rows[0][k + 1])
        .map(|d| d * d)
        .sum::<f64>();
    assert!(moved.sqrt() > 0.05, "the arm turned");

    let out2 = dir.path().join("two");
    let two = dir.path().join("two.task");
    std::fs::write(
        &two,
        format!(
            "robot a = urdf(\"{0}\")\nrobot b = urdf(\"{0}\") base frame(rot_z(0), vector(1, 0, 0))\n",
            urdf.display()
        ),
    )
    .unwrap();
    let o = tasl_run(
        &two,
        &out2,
        &["--robot", "mujoco", "--scene", scene.to_str().unwrap()],
    );
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("one robot") && err.contains("2 robots (a, b)"),
        "{err}"
    );
}
