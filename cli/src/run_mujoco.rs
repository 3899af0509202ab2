//! `tasl run --robot mujoco`: the task's URDF robot in a MuJoCo scene, with one F/T sensor per
//! `wrench` input of the task. A task `environment` declaration's tool (the touching sphere,
//! the sensor link, the tool's mass) is put on the robot; the scene's objects replace the
//! declared obstacles.
use super::run::{RunArgs, RunError};
use std::collections::BTreeMap;
use std::path::Path;
use tasl::robot::RobotModel;
use tasl::runtime::summary::SeriesStats;
use tasl::runtime::{Robot, Stepper};
use tasl::task::environment::Environment;

/// The scene quantities recorded by `--record` (shared with the robot during the run).
#[cfg(feature = "mujoco")]
pub type SceneRecord = std::sync::Arc<std::sync::Mutex<tasl::backends::mujoco::SceneRecord>>;
/// Without the `mujoco` feature nothing is recorded.
#[cfg(not(feature = "mujoco"))]
pub type SceneRecord = std::convert::Infallible;

/// Robot and scene record.
pub type MujocoSetup = (Box<dyn Robot>, Option<SceneRecord>);

/// Writes `out/scene.csv` from the record and returns its statistics for summary.json.
#[cfg(feature = "mujoco")]
pub fn write_scene_record(
    record: Option<&SceneRecord>,
    out: &Path,
) -> Result<BTreeMap<String, BTreeMap<String, SeriesStats>>, RunError> {
    let Some(record) = record else {
        return Ok(BTreeMap::new());
    };
    let record = record.lock().map(|r| r.clone()).unwrap_or_default();
    let path = out.join("scene.csv");
    let io = |source| RunError::Io {
        what: "writing",
        path: path.clone(),
        source,
    };
    let file = std::fs::File::create(&path).map_err(io)?;
    let mut w = std::io::BufWriter::new(file);
    record.write_csv(&mut w).map_err(io)?;
    std::io::Write::flush(&mut w).map_err(io)?;
    Ok(record.stats())
}

/// Without the `mujoco` feature nothing is recorded.
#[cfg(not(feature = "mujoco"))]
pub fn write_scene_record(
    _record: Option<&SceneRecord>,
    _out: &Path,
) -> Result<BTreeMap<String, BTreeMap<String, SeriesStats>>, RunError> {
    Ok(BTreeMap::new())
}

/// The MuJoCo robot of `args` (`--scene`, `--ft-site`), at rest at `q` (task joint order).
#[cfg(feature = "mujoco")]
pub fn robot(
    args: &RunArgs,
    model: Option<RobotModel>,
    base: nalgebra::Isometry3<f64>,
    environment: Option<&Environment>,
    stepper: &Stepper,
    joints: &[(String, tasl::expr::VarId)],
    q: &[f64],
) -> Result<MujocoSetup, RunError> {
    use nalgebra::Isometry3;
    use nalgebra::Vector3;
    use tasl::backends::mujoco::MujocoRobot;
    use tasl::backends::mujoco::{
        contact_tool, FtNoise, FtSensorSpec, MujocoWorld, RobotPlacement, SiteSpec, WorldOptions,
    };
    use tasl::expr::Type;

    let err = |m: String| RunError::Mujoco(m);
    let scene = args
        .scene
        .as_ref()
        .ok_or_else(|| err("needs --scene SCENE.xml".into()))?;
    let model =
        model.ok_or_else(|| err("the task declares no robot (`robot NAME = urdf(...)`)".into()))?;
    let default_link = if model.link_index("tool0").is_some() {
        "tool0".to_string()
    } else {
        model
            .links()
            .last()
            .map(|l| l.name.clone())
            .unwrap_or_default()
    };
    let wrench_inputs: Vec<String> = stepper
        .controller()
        .task()
        .graph()
        .inputs()
        .iter()
        .filter(|i| i.default.ty() == Type::Wrench)
        // Inputs estimated from joint torques have no F/T sensor.
        .filter(|i| !args.wrench_from_torques.iter().any(|(c, _)| *c == i.name))
        .map(|i| i.name.clone())
        .collect();
    for (input, _) in &args.ft_site {
        if !wrench_inputs.contains(input) {
            return Err(err(format!(
                "--ft-site {input}=...: the task has no wrench input `{input}` (its wrench inputs: [{}])",
                wrench_inputs.join(", ")
            )));
        }
    }
    let noise = |k: usize| {
        let [f_sd, t_sd] = args.ft_noise.unwrap_or([0.0, 0.0]);
        let d = args.ft_drift.unwrap_or([0.0; 6]);
        FtNoise {
            force_std: f_sd,
            torque_std: t_sd,
            force_drift: Vector3::new(d[0], d[1], d[2]),
            torque_drift: Vector3::new(d[3], d[4], d[5]),
            seed: args.ft_seed.wrapping_add(k as u64),
        }
    };
    let mut sites = Vec::new();
    let mut ft_sensors = Vec::new();
    let mut tools = Vec::new();
    for (k, input) in wrench_inputs.iter().enumerate() {
        let explicit = args.ft_site.iter().any(|(i, _)| i == input);
        if let Some(env) = environment.filter(|e| e.setup.channel == *input && !explicit) {
            let tool =
                contact_tool(&model, &env.setup, noise(k)).map_err(|e| err(e.to_string()))?;
            tools.push(tool.tool);
            sites.push(tool.site);
            ft_sensors.push(tool.sensor);
            continue;
        }
        let at = args
            .ft_site
            .iter()
            .find(|(i, _)| i == input)
            .map(|(_, s)| s.clone())
            .unwrap_or_else(|| default_link.clone());
        // A link gets a site of its own at its origin; anything else names a scene site.
        let site = if model.link_index(&at).is_some() {
            let name = format!("{input}_ft_site");
            sites.push(SiteSpec {
                name: name.clone(),
                body: at,
                origin: Isometry3::identity(),
            });
            name
        } else {
            at
        };
        ft_sensors.push(FtSensorSpec {
            name: input.clone(),
            site,
            noise: noise(k),
        });
    }
    let options = WorldOptions {
        robot: Some(RobotPlacement {
            model,
            base,
            mesh_search_path: mesh_search_path(args),
        }),
        tools,
        sites,
        ft_sensors,
        ..WorldOptions::default()
    };
    let file = scene.display().to_string();
    let text =
        tasl::support::input_file::read_text(tasl::support::input_file::FileKind::Xml, scene)
            .map_err(|e| err(format!("{file}: cannot read: {e}")))?;
    let text = tasl::backends::scene_template::instantiate(&text, &file, &args.scene_set)
        .map_err(|e| err(e.to_string()))?;
    let dir = MujocoWorld::scene_dir(scene);
    let world =
        MujocoWorld::from_scene_str(&text, &file, &dir, options).map_err(|e| err(e.to_string()))?;
    // Refuse a tick that is not whole MuJoCo steps before the run starts, not at its first tick.
    world.substeps(args.dt).map_err(|e| err(e.to_string()))?;
    let names = joints.iter().map(|(n, _)| n.clone()).collect();
    let mut robot =
        MujocoRobot::new(world, names, wrench_inputs).map_err(|e| err(e.to_string()))?;
    robot.set_positions(q).map_err(|e| err(e.to_string()))?;
    let vector_inputs: Vec<&str> = stepper
        .controller()
        .task()
        .graph()
        .inputs()
        .iter()
        .filter(|i| i.default.ty() == Type::Vector)
        .map(|i| i.name.as_str())
        .collect();
    for (k, (channel, site, radius)) in args.vision.iter().enumerate() {
        if !vector_inputs.contains(&channel.as_str()) {
            return Err(err(format!(
                "--vision {channel}=...: the task has no vector input `{channel}` (its vector inputs: [{}])",
                vector_inputs.join(", ")
            )));
        }
        let seed = args
            .vision_seed
            .unwrap_or(args.ft_seed)
            .wrapping_add(k as u64);
        let error = tasl::backends::mujoco::uniform_in_ball(*radius, seed);
        robot
            .add_vision(channel, site, error)
            .map_err(|e| err(format!("--vision {channel}={site}: {e}")))?;
    }
    let record = if args.record.is_empty() {
        None
    } else {
        let what = args
            .record
            .iter()
            .map(|r| tasl::backends::mujoco::Recorded::parse(r))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| err(format!("--record: {e}")))?;
        Some(
            robot
                .record(&what)
                .map_err(|e| err(format!("--record: {e}")))?,
        )
    };
    Ok((Box::new(robot), record))
}

/// Where meshes are looked for: `--package-path` folders, then ROS_PACKAGE_PATH's (ROS style,
/// `:`-separated), then the task file's folder. (Paths relative to the URDF come first, in
/// the exporter.)
#[cfg(feature = "mujoco")]
fn mesh_search_path(args: &RunArgs) -> Vec<std::path::PathBuf> {
    let mut dirs = args.package_path.clone();
    if let Some(ros) = std::env::var_os("ROS_PACKAGE_PATH") {
        dirs.extend(std::env::split_paths(&ros).filter(|p| !p.as_os_str().is_empty()));
    }
    dirs.extend(args.file.parent().map(|p| p.to_path_buf()));
    dirs
}

/// Without the `mujoco` feature: a clear error.
#[cfg(not(feature = "mujoco"))]
pub fn robot(
    _args: &RunArgs,
    _model: Option<RobotModel>,
    _base: nalgebra::Isometry3<f64>,
    _environment: Option<&Environment>,
    _stepper: &Stepper,
    _joints: &[(String, tasl::expr::VarId)],
    _q: &[f64],
) -> Result<MujocoSetup, RunError> {
    Err(RunError::Mujoco(
        "this tasl was built without the `mujoco` feature: run `bash scripts/setup-mujoco.sh`, \
         then build with `cargo build --features mujoco`"
            .into(),
    ))
}
