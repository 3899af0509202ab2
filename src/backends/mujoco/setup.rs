//! The task's robot in a MuJoCo scene, as a run asks for it ([`MujocoOptions`]): one F/T
//! sensor per `wrench` input that no other source feeds, the task's `environment` tool (the
//! touching sphere, the sensor link, the tool's mass) put on the robot, a simulated vision
//! system for `vector` inputs, and the scene quantities to record. The scene's objects replace
//! the declared obstacles.

use super::MujocoOptions;
use super::{
    contact_tool, uniform_in_ball, FtNoise, FtSensorSpec, MujocoRobot, MujocoWorld, Recorded,
    RobotPlacement, SceneRecord, SiteSpec, WorldOptions,
};
use crate::expr::{InputInfo, Type, VarId};
use crate::robot::RobotModel;
use crate::task::environment::Environment;
use nalgebra::{Isometry3, Vector3};
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

/// What the world is built for: the task's robot, where it starts, and its inputs.
pub struct TaskInWorld<'a> {
    /// The task's one robot.
    pub model: RobotModel,
    /// Where its root sits in the world.
    pub base: Isometry3<f64>,
    /// The task's compliant environment, whose tool is welded onto the robot.
    pub environment: Option<&'a Environment>,
    /// The task's input channels.
    pub inputs: &'a [InputInfo],
    /// The joints, in command order, and where they start.
    pub joints: &'a [(String, VarId)],
    /// Start positions, in `joints`' order.
    pub q: &'a [f64],
    /// Wrench inputs that another source feeds (estimated from torques): no sensor for them.
    pub fed_elsewhere: &'a [String],
    /// Folders searched for meshes after the URDF's own folder.
    pub mesh_search_path: Vec<PathBuf>,
    /// The control period, which must be whole MuJoCo steps.
    pub dt: f64,
}

/// The scene record, shared by the robot (which writes it) and the run (which reads it).
pub type SharedSceneRecord = Arc<Mutex<SceneRecord>>;

/// The MuJoCo robot of `options` for `task`, at rest at its start, and the scene record
/// shared with it when `options` records anything. Errors are in the user's words.
pub fn robot_in_scene(
    options: &MujocoOptions,
    task: TaskInWorld<'_>,
) -> Result<(MujocoRobot, Option<SharedSceneRecord>), String> {
    let scene = options.scene.as_ref().ok_or("needs --scene SCENE.xml")?;
    let wrench_inputs: Vec<String> = task
        .inputs
        .iter()
        .filter(|i| i.default.ty() == Type::Wrench)
        .filter(|i| !task.fed_elsewhere.contains(&i.name))
        .map(|i| i.name.clone())
        .collect();
    for (input, _) in &options.ft_sites {
        if !wrench_inputs.contains(input) {
            return Err(format!(
                "--ft-site {input}=...: the task has no wrench input `{input}` (its wrench inputs: [{}])",
                wrench_inputs.join(", ")
            ));
        }
    }
    let sensors = sensors(options, &task, &wrench_inputs)?;
    let world_options = WorldOptions {
        robot: Some(RobotPlacement {
            model: task.model,
            base: task.base,
            mesh_search_path: task.mesh_search_path,
        }),
        tools: sensors.tools,
        sites: sensors.sites,
        ft_sensors: sensors.ft,
        ..WorldOptions::default()
    };
    let file = scene.display().to_string();
    let text =
        crate::support::input_file::read_text(crate::support::input_file::FileKind::Xml, scene)
            .map_err(|e| format!("{file}: cannot read: {e}"))?;
    let text = crate::backends::scene_template::instantiate(&text, &file, &options.scene_set)
        .map_err(|e| e.to_string())?;
    let dir = MujocoWorld::scene_dir(scene);
    let world = MujocoWorld::from_scene_str(&text, &file, &dir, world_options)
        .map_err(|e| e.to_string())?;
    // Refuse a tick that is not whole MuJoCo steps before the run starts, not at its first tick.
    world.substeps(task.dt).map_err(|e| e.to_string())?;
    let names = task.joints.iter().map(|(n, _)| n.clone()).collect();
    let mut robot = MujocoRobot::new(world, names, wrench_inputs).map_err(|e| e.to_string())?;
    robot.set_positions(task.q).map_err(|e| e.to_string())?;
    add_vision(options, task.inputs, &mut robot)?;
    let record = if options.record.is_empty() {
        None
    } else {
        let what = options
            .record
            .iter()
            .map(|r| Recorded::parse(r))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| format!("--record: {e}"))?;
        Some(robot.record(&what).map_err(|e| format!("--record: {e}"))?)
    };
    Ok((robot, record))
}

/// The F/T sensors, their sites and the tools of the world.
struct Sensors {
    tools: Vec<super::ToolSpec>,
    sites: Vec<SiteSpec>,
    ft: Vec<FtSensorSpec>,
}

/// One sensor per wrench input: the environment's tool for its channel (unless an explicit
/// site is given), else at the given link or site, else at the default link.
fn sensors(
    options: &MujocoOptions,
    task: &TaskInWorld<'_>,
    wrench_inputs: &[String],
) -> Result<Sensors, String> {
    let model = &task.model;
    let default_link = if model.link_index("tool0").is_some() {
        "tool0".to_string()
    } else {
        model
            .links()
            .last()
            .map(|l| l.name.clone())
            .unwrap_or_default()
    };
    let noise = |k: usize| {
        let [f_sd, t_sd] = options.ft_noise.unwrap_or([0.0, 0.0]);
        let d = options.ft_drift.unwrap_or([0.0; 6]);
        FtNoise {
            force_std: f_sd,
            torque_std: t_sd,
            force_drift: Vector3::new(d[0], d[1], d[2]),
            torque_drift: Vector3::new(d[3], d[4], d[5]),
            seed: options.ft_seed.wrapping_add(k as u64),
        }
    };
    let mut out = Sensors {
        tools: Vec::new(),
        sites: Vec::new(),
        ft: Vec::new(),
    };
    for (k, input) in wrench_inputs.iter().enumerate() {
        let explicit = options.ft_sites.iter().find(|(i, _)| i == input);
        if let Some(env) = task
            .environment
            .filter(|e| e.setup.channel == *input && explicit.is_none())
        {
            let tool = contact_tool(model, &env.setup, noise(k)).map_err(|e| e.to_string())?;
            out.tools.push(tool.tool);
            out.sites.push(tool.site);
            out.ft.push(tool.sensor);
            continue;
        }
        let at = explicit.map_or_else(|| default_link.clone(), |(_, s)| s.clone());
        // A link gets a site of its own at its origin; anything else names a scene site.
        let site = if model.link_index(&at).is_some() {
            let name = format!("{input}_ft_site");
            out.sites.push(SiteSpec {
                name: name.clone(),
                body: at,
                origin: Isometry3::identity(),
            });
            name
        } else {
            at
        };
        out.ft.push(FtSensorSpec {
            name: input.clone(),
            site,
            noise: noise(k),
        });
    }
    Ok(out)
}

/// The simulated vision system of `options.vision`, one channel at a time.
fn add_vision(
    options: &MujocoOptions,
    inputs: &[InputInfo],
    robot: &mut MujocoRobot,
) -> Result<(), String> {
    let vector_inputs: Vec<&str> = inputs
        .iter()
        .filter(|i| i.default.ty() == Type::Vector)
        .map(|i| i.name.as_str())
        .collect();
    for (k, (channel, site, radius)) in options.vision.iter().enumerate() {
        if !vector_inputs.contains(&channel.as_str()) {
            return Err(format!(
                "--vision {channel}=...: the task has no vector input `{channel}` (its vector inputs: [{}])",
                vector_inputs.join(", ")
            ));
        }
        let seed = options
            .vision_seed
            .unwrap_or(options.ft_seed)
            .wrapping_add(k as u64);
        let error = uniform_in_ball(*radius, seed);
        robot
            .add_vision(channel, site, error)
            .map_err(|e| format!("--vision {channel}={site}: {e}"))?;
    }
    Ok(())
}
