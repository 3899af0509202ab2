//! `tasl robot-sim`: the reference robot side. Serves the built-in kinematic arm of a URDF
//! over the tasl robot protocol (`docs/robot-protocol.md`), in real time or lock-step as the
//! controller's `HELLO` asks, until interrupted.

use clap::Args;
use std::net::UdpSocket;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use tasl::backends::udp::server::{joints_of, ServerError};
use tasl::backends::udp::{KinematicServedArm, RobotSide, ServedArm, ServerSettings};
use tasl::robot::RobotModel;
use thiserror::Error;

/// Arguments of `tasl robot-sim`.
#[derive(Debug, Clone, Args)]
pub struct RobotSimArgs {
    /// The URDF whose independent joints are served; for a task with several robots, one
    /// `NAME=FILE.urdf` per robot, in the task's order: their joints are served as
    /// `NAME.joint`, as the task names them.
    #[arg(required = true, num_args = 1.., value_name = "[NAME=]FILE.urdf")]
    pub urdf: Vec<String>,
    /// The UDP address to listen on.
    #[arg(long, value_name = "HOST:PORT")]
    pub listen: String,
    /// Initial joint positions by joint name (comma-separated, repeatable); other joints start
    /// at 0, or at the nearest limit if 0 is outside their limits.
    #[arg(long, value_name = "NAME=VALUE,...", value_delimiter = ',', value_parser = super::parse::parse_owned)]
    pub q0: Vec<(String, f64)>,
    /// Start every joint where this task starts it (its `initial`), so that a run of the
    /// task on this robot begins where the same run on the built-in arm does; `--q0` still
    /// overrides single joints.
    #[arg(long = "initial-from", value_name = "TASK")]
    pub initial_from: Option<PathBuf>,
    /// The robot's own cycle in real-time mode (s).
    #[arg(long, default_value_t = 0.001, value_parser = super::parse::parse_positive)]
    pub period: f64,
    /// The longest watchdog (ms) this robot accepts: it holds position after this long without
    /// a valid command (a HELLO may ask for a shorter one).
    #[arg(long, value_name = "N", default_value_t = 50, value_parser = clap::value_parser!(u32).range(1..=60_000))]
    pub watchdog_ms: u32,
}

/// Errors of `tasl robot-sim` (exit code 1).
#[derive(Debug, Error)]
pub enum RobotSimError {
    /// Several URDFs, not each with its robot's name.
    #[error(
        "serving several robots needs each as NAME=FILE.urdf (the task's robot names), found `{0}`"
    )]
    Unnamed(String),
    /// Two robots with one name.
    #[error("robot `{0}` is given twice")]
    DuplicateRobot(String),
    /// The URDF did not load.
    #[error("{}: {source}", path.display())]
    Urdf {
        /// The file.
        path: PathBuf,
        /// The error (boxed: it is large).
        source: Box<tasl::robot::UrdfError>,
    },
    /// `--q0` names a joint the URDF does not have.
    #[error("--q0: unknown joint `{name}`; joints: {}", known.join(", "))]
    UnknownJoint {
        /// The name given.
        name: String,
        /// The URDF's independent joints.
        known: Vec<String>,
    },
    /// The `--initial-from` task did not load.
    #[error("--initial-from: {0}")]
    Task(String),
    /// The `--initial-from` task has a joint this robot does not serve.
    #[error("--initial-from {task}: the task's joint `{joint}` is not served here; joints: {}", known.join(", "))]
    TaskJoint {
        /// The task file.
        task: String,
        /// The joint.
        joint: String,
        /// The served joints.
        known: Vec<String>,
    },
    /// The address could not be bound.
    #[error("--listen {addr}: {source}")]
    Bind {
        /// The address.
        addr: String,
        /// The socket error.
        source: std::io::Error,
    },
    /// The robot side failed.
    #[error(transparent)]
    Server(#[from] ServerError),
}

/// `tasl robot-sim`: serves until killed; exit code 1 on a setup error.
pub fn run(args: &RobotSimArgs) -> ExitCode {
    match serve(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The `--initial-from` task's start positions, each checked to be a served joint.
fn initial_positions(
    args: &RobotSimArgs,
    joints: &[tasl::backends::udp::wire::JointInfo],
) -> Result<Vec<(String, f64)>, RobotSimError> {
    let Some(task) = &args.initial_from else {
        return Ok(Vec::new());
    };
    let loaded = tasl::load_task(task, &[]).map_err(|d| RobotSimError::Task(d.to_string()))?;
    let initial = loaded.initial_positions();
    if let Some((joint, _)) = initial
        .iter()
        .find(|(n, _)| !joints.iter().any(|j| j.name == *n))
    {
        return Err(RobotSimError::TaskJoint {
            task: task.display().to_string(),
            joint: joint.clone(),
            known: joints.iter().map(|j| j.name.clone()).collect(),
        });
    }
    Ok(initial)
}

fn serve(args: &RobotSimArgs) -> Result<(), RobotSimError> {
    // `NAME=FILE` names a robot; a bare FILE is a task's only robot, its joints unprefixed.
    let named = |a: &str| {
        a.split_once('=')
            .filter(|(n, _)| {
                !n.is_empty() && n.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            })
            .map(|(n, f)| (Some(n.to_string()), PathBuf::from(f)))
            .unwrap_or((None, PathBuf::from(a)))
    };
    let robots: Vec<(Option<String>, PathBuf)> = args.urdf.iter().map(|a| named(a)).collect();
    let mut joints = Vec::new();
    let mut seen: Vec<&str> = Vec::new();
    for (k, (name, path)) in robots.iter().enumerate() {
        if robots.len() > 1 && name.is_none() {
            return Err(RobotSimError::Unnamed(args.urdf[k].clone()));
        }
        if let Some(n) = name {
            if seen.contains(&n.as_str()) {
                return Err(RobotSimError::DuplicateRobot(n.clone()));
            }
            seen.push(n);
        }
        let model = RobotModel::from_file(path).map_err(|source| RobotSimError::Urdf {
            path: path.clone(),
            source: Box::new(source),
        })?;
        joints.extend(joints_of(&model).into_iter().map(|mut j| {
            if let Some(n) = name {
                j.name = format!("{n}.{}", j.name);
            }
            j
        }));
    }
    let mut q0: Vec<f64> = joints
        .iter()
        .map(|j| 0.0f64.clamp(j.lower, j.upper))
        .collect();
    for (name, x) in initial_positions(args, &joints)?.iter().chain(&args.q0) {
        match joints.iter().position(|j| &j.name == name) {
            Some(k) => q0[k] = *x,
            None => {
                return Err(RobotSimError::UnknownJoint {
                    name: name.clone(),
                    known: joints.iter().map(|j| j.name.clone()).collect(),
                })
            }
        }
    }
    let socket = UdpSocket::bind(&args.listen).map_err(|source| RobotSimError::Bind {
        addr: args.listen.clone(),
        source,
    })?;
    let local = socket.local_addr().map_err(|source| RobotSimError::Bind {
        addr: args.listen.clone(),
        source,
    })?;
    let settings = ServerSettings {
        period: args.period,
        max_watchdog_ms: args.watchdog_ms,
    };
    let mut side = RobotSide::new(socket, KinematicServedArm::new(joints, q0), settings)?;
    side.set_log(|line| eprintln!("robot-sim: {line}"));
    eprintln!(
        "robot-sim: serving {} joints of {} on udp://{local}",
        side.arm().joints().len(),
        args.urdf.join(", ")
    );
    // Runs until the process is interrupted; the robot side holds whenever no controller
    // commands it.
    let stop = AtomicBool::new(false);
    side.serve(&stop)?;
    Ok(())
}
