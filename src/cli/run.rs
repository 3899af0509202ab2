//! `tasl run`: run a task on the built-in kinematic arm and record a trace.
//!
//! This module only wires the runtime together from the arguments: the task's
//! [`Stepper`], a [`KinematicArm`], a [`SimClock`], the `--inputs` replay, and the trace,
//! tick-time and progress observers; the loop itself is [`Runner::run`].

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use tasl::control::{CompileError, Controller, ControllerSettings};
use tasl::lang::load_task_with_package_path;
use tasl::robots::udp::{channel_type, ClientSettings, ConnectError, LinkSession, UdpRobot};
use tasl::robots::KinematicArm;
use tasl::runtime::replay::{InputFileError, InputReplay};
use tasl::runtime::stats::TickTimes;
use tasl::runtime::summary::Summary;
use tasl::runtime::trace::{TraceError, TraceFormat, TraceRecorder};
use tasl::runtime::{
    Clock, Observer, Outcome, RecordError, Robot, Runner, RunnerError, SimClock, Step, StepError,
    Stepper, StepperSettings, StopReason,
};
use thiserror::Error;

/// Default run length when neither `--duration` nor the task declares one (s).
pub const DEFAULT_DURATION: f64 = 10.0;
/// Default for `--max-failures`.
pub const DEFAULT_MAX_FAILURES: u64 = 10;
/// Exit code of a run stopped by consecutive solver failures.
pub const EXIT_SOLVER_FAILURES: u8 = 2;
/// Exit code of a run stopped by the robot or its link (`robot:<code>`).
pub const EXIT_ROBOT_STOP: u8 = 3;

/// Arguments of `tasl run`.
#[derive(Debug, Clone, Args)]
pub struct RunArgs {
    /// The task file to run.
    pub file: PathBuf,
    /// Control period in seconds.
    #[arg(long, default_value_t = 0.001, value_parser = parse_positive)]
    pub dt: f64,
    /// Stop after this many seconds of simulated time [default: the task's declared
    /// duration, else 10].
    #[arg(long, value_parser = parse_positive)]
    pub duration: Option<f64>,
    /// Override a task parameter (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_assignment)]
    pub set: Vec<(String, f64)>,
    /// Initial joint positions by joint name (comma-separated, repeatable); other joints
    /// start at the task's initial values.
    #[arg(long, value_name = "NAME=VALUE,...", value_delimiter = ',', value_parser = parse_assignment)]
    pub q0: Vec<(String, f64)>,
    /// Output directory for trace.csv and summary.json (created if missing).
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// The trace's format: `csv` (trace.csv) or `bin` (trace.bin: a header of column names,
    /// then little-endian f64 rows; read it with `tasl::runtime::trace::read_binary_trace`).
    #[arg(long, value_name = "csv|bin", default_value = "csv", value_parser = parse_trace_format)]
    pub trace_format: TraceFormat,
    /// Stop the run after this many consecutive failed ticks (0 = never stop for failures).
    #[arg(long, default_value_t = DEFAULT_MAX_FAILURES)]
    pub max_failures: u64,
    /// Replay recorded input channels from this CSV (`time`, then the inputs' columns named
    /// as in the trace; empty or `nan` cells are dropouts).
    #[arg(long, value_name = "FILE.csv")]
    pub inputs: Option<PathBuf>,
    /// With --inputs: an input whose last sample is older than this (s) is stale, and the
    /// tick commands zero velocity.
    #[arg(long, value_name = "S", value_parser = parse_positive, requires = "inputs")]
    pub input_timeout: Option<f64>,
    /// No progress bar even on a terminal.
    #[arg(long, short)]
    pub quiet: bool,
    /// The robot: `sim` (the built-in kinematic arm) or `udp://HOST:PORT` (a robot side
    /// speaking the tasl robot protocol, e.g. `tasl robot-sim`).
    #[arg(long, default_value = "sim", value_parser = parse_robot)]
    pub robot: RobotTarget,
    /// With a network robot: lock-step mode (the robot steps once per command; deterministic)
    /// instead of real time.
    #[arg(long)]
    pub lockstep: bool,
    /// With a network robot: watchdog time (ms) of both sides: the robot holds after this long
    /// without a command, tasl stops after this long without a state.
    #[arg(long, value_name = "N", default_value_t = 50, value_parser = clap::value_parser!(u32).range(1..=60_000))]
    pub watchdog_ms: u32,
    /// Request real-time scheduling (SCHED_FIFO) and locked memory for the run; fails with a
    /// clear message if the system does not permit it.
    #[arg(long)]
    pub realtime: bool,
    /// With `--robot mujoco`: the MuJoCo scene (MJCF) the task's URDF robot is put into.
    #[arg(long, value_name = "SCENE.xml")]
    pub scene: Option<PathBuf>,
    /// With `--robot mujoco`: where the F/T sensor feeding wrench input INPUT sits: a URDF link
    /// (a sensor site is added at its origin) or a site of the scene (repeatable)
    /// [default: the link `tool0` if the robot has one, else its last link].
    #[arg(long = "ft-site", value_name = "INPUT=LINK_OR_SITE", value_parser = parse_ft_site)]
    pub ft_site: Vec<(String, String)>,
    /// The QP solver: `fast` (the active-set fast path, falling back to Clarabel when it fails
    /// numerically) or `clarabel` (the interior-point reference).
    #[arg(long, value_name = "fast|clarabel", default_value = "fast")]
    pub solver: tasl::solver::SolverKind,
    /// With `--robot mujoco`: white Gaussian noise on every F/T sensor, standard deviation per
    /// axis of the force (N) and torque (N·m), e.g. `2,0.12` for 1 % of a JR3 67M's range.
    #[arg(long = "ft-noise", value_name = "FORCE_SD,TORQUE_SD", value_parser = parse_ft_noise)]
    pub ft_noise: Option<[f64; 2]>,
    /// With `--robot mujoco`: linear drift of every F/T sensor's bias in its own axes, force
    /// (N/s) then torque (N·m/s): two values (the same on each axis) or six.
    #[arg(long = "ft-drift", value_name = "FORCE_RATE,TORQUE_RATE", value_parser = parse_ft_drift)]
    pub ft_drift: Option<[f64; 6]>,
    /// With `--robot mujoco`: record a scene body (`body:NAME` or `NAME`: position,
    /// displacement, rotation), joint (`joint:NAME`: position), MJCF sensor (`sensor:NAME`),
    /// or the robot's joint state and torques (`torques`: `q.J`, `qd.J`, `tau.J`, the input of
    /// `tasl identify`) after every step, into scene.csv and summary.json's `scene`
    /// (repeatable).
    #[arg(
        long = "record",
        value_name = "body:NAME|joint:NAME|sensor:NAME|torques"
    )]
    pub record: Vec<String>,
    /// With `--robot mujoco`: a value for the scene's placeholder `${NAME}` (repeatable),
    /// e.g. a tilt or a position varied by `tasl sweep --scene-grid`.
    #[arg(long = "scene-set", value_name = "NAME=VALUE", value_parser = parse_scene_set)]
    pub scene_set: Vec<(String, String)>,
    /// A folder searched for the URDF's meshes (repeatable; collision meshes of distance
    /// constraints, and MuJoCo's): for `package://NAME/rest`, the folder containing NAME;
    /// searched before ROS_PACKAGE_PATH.
    #[arg(long = "package-path", value_name = "DIR")]
    pub package_path: Vec<PathBuf>,
    /// With `--robot mujoco`: seed of the F/T sensor noise (sensor k uses SEED + k).
    #[arg(long = "ft-seed", value_name = "SEED", default_value_t = 0)]
    pub ft_seed: u64,
    /// With `--robot mujoco`: a simulated vision system feeding the task's `vector` input
    /// CHANNEL with the world position of the scene site SITE, seen once at the start, plus an
    /// error drawn uniformly in the ball of radius ERROR m (default 0) (repeatable): seed
    /// 002's contact point p* from a 3D camera, e.g. `p_star=cork_edge,0.005` for ± 5 mm.
    #[arg(long = "vision", value_name = "CHANNEL=SITE[,ERROR]", value_parser = parse_vision)]
    pub vision: Vec<(String, String, f64)>,
    /// A wrench input estimated from the robot's measured joint torques instead of an F/T
    /// sensor (seed 000, eq. 9): `CHANNEL=LINK`, the wrench at the URDF link LINK, in its frame,
    /// with the convention of a wrist sensor there (repeatable). Needs a robot that reports
    /// joint torques and velocities (`--robot mujoco`).
    #[arg(long = "wrench-from-torques", value_name = "CHANNEL=LINK", value_parser = parse_ft_site)]
    pub wrench_from_torques: Vec<(String, String)>,
    /// With `--wrench-from-torques`: dynamics parameters identified by `tasl identify`, used
    /// instead of the URDF's inertials (and with its joint friction).
    #[arg(
        long = "dynamics-params",
        value_name = "PARAMS.json",
        requires = "wrench_from_torques"
    )]
    pub dynamics_params: Option<PathBuf>,
    /// With `--wrench-from-torques`: the damping λ of the pseudo-inverse (Jᵀ)⁺ = (JJᵀ + λ²I)⁻¹J.
    #[arg(long = "torque-damping", value_name = "LAMBDA", default_value_t = tasl::dynamics::DEFAULT_WRENCH_DAMPING, value_parser = parse_nonnegative)]
    pub torque_damping: f64,
    /// The reference stream (`--stream`, `--stream-file`, docs/streaming.md).
    #[command(flatten)]
    pub stream: super::stream::StreamArgs,
    /// The dual-mode gripper (`--gripper JOINT`).
    #[command(flatten)]
    pub gripper: super::gripper::GripperArgs,
    /// With `--vision`: seed of the vision error (channel k uses SEED + k) [default: --ft-seed,
    /// so each trial of `tasl sweep --seed` sees its own error].
    #[arg(long = "vision-seed", value_name = "SEED")]
    pub vision_seed: Option<u64>,
}

/// Parse a finite number >= 0.
pub fn parse_nonnegative(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!("expected a finite number >= 0, got `{s}`")),
    }
}

/// Parse `--vision CHANNEL=SITE[,ERROR]`.
pub fn parse_vision(s: &str) -> Result<(String, String, f64), String> {
    let bad = || format!("expected CHANNEL=SITE or CHANNEL=SITE,ERROR (ERROR in m), got `{s}`");
    let (channel, rest) = s.split_once('=').ok_or_else(bad)?;
    let (site, error) = match rest.split_once(',') {
        Some((site, e)) => {
            let e: f64 = e.trim().parse().map_err(|_| bad())?;
            if !(e.is_finite() && e >= 0.0) {
                return Err(format!(
                    "--vision {s}: the error radius must be a non-negative number of metres"
                ));
            }
            (site, e)
        }
        None => (rest, 0.0),
    };
    let (channel, site) = (channel.trim(), site.trim());
    if channel.is_empty() || site.is_empty() {
        return Err(bad());
    }
    Ok((channel.to_string(), site.to_string(), error))
}

/// Parse `--scene-set NAME=VALUE` (VALUE any text, e.g. `0.1` or `5 0 0`).
pub fn parse_scene_set(s: &str) -> Result<(String, String), String> {
    match s.split_once('=') {
        Some((a, b)) if !a.trim().is_empty() => Ok((a.trim().to_string(), b.to_string())),
        _ => Err(format!("expected NAME=VALUE, got `{s}`")),
    }
}

/// Parse comma-separated finite numbers, `what` naming them in the error.
fn parse_numbers(s: &str, what: &str) -> Result<Vec<f64>, String> {
    s.split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("{what}: `{}` is not a finite number", x.trim()))
        })
        .collect()
}

/// Parse `--ft-noise FORCE_SD,TORQUE_SD` (both ≥ 0).
pub fn parse_ft_noise(s: &str) -> Result<[f64; 2], String> {
    match parse_numbers(s, "--ft-noise")?[..] {
        [f, t] if f >= 0.0 && t >= 0.0 => Ok([f, t]),
        [_, _] => Err(format!(
            "--ft-noise: standard deviations must not be negative, got `{s}`"
        )),
        _ => Err(format!("expected FORCE_SD,TORQUE_SD, got `{s}`")),
    }
}

/// Parse `--ft-drift`: `F,T` (the same rate on each axis) or `FX,FY,FZ,TX,TY,TZ`.
pub fn parse_ft_drift(s: &str) -> Result<[f64; 6], String> {
    match parse_numbers(s, "--ft-drift")?[..] {
        [f, t] => Ok([f, f, f, t, t, t]),
        [a, b, c, d, e, f] => Ok([a, b, c, d, e, f]),
        _ => Err(format!(
            "expected FORCE_RATE,TORQUE_RATE or FX,FY,FZ,TX,TY,TZ, got `{s}`"
        )),
    }
}

/// Parse `--ft-site INPUT=LINK_OR_SITE`.
pub fn parse_ft_site(s: &str) -> Result<(String, String), String> {
    match s.split_once('=') {
        Some((a, b)) if !a.trim().is_empty() && !b.trim().is_empty() => {
            Ok((a.trim().to_string(), b.trim().to_string()))
        }
        _ => Err(format!("expected INPUT=LINK_OR_SITE, got `{s}`")),
    }
}

/// Where `tasl run` sends its commands.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RobotTarget {
    /// The built-in kinematic arm, in simulated time.
    Sim,
    /// A network robot at `HOST:PORT`.
    Udp(String),
    /// The task's robot in a MuJoCo scene (`--scene`; needs the `mujoco` feature).
    Mujoco,
}

/// Parse `--robot`: `sim`, `mujoco` or `udp://HOST:PORT`.
pub fn parse_robot(s: &str) -> Result<RobotTarget, String> {
    if s == "sim" {
        return Ok(RobotTarget::Sim);
    }
    if s == "mujoco" {
        return Ok(RobotTarget::Mujoco);
    }
    match s.strip_prefix("udp://") {
        Some(addr)
            if addr
                .rsplit_once(':')
                .is_some_and(|(h, p)| !h.is_empty() && p.parse::<u16>().is_ok()) =>
        {
            Ok(RobotTarget::Udp(addr.to_string()))
        }
        _ => Err(format!(
            "expected `sim`, `mujoco` or `udp://HOST:PORT`, got `{s}`"
        )),
    }
}

/// Parses `--trace-format`: `csv` or `bin`.
pub fn parse_trace_format(s: &str) -> Result<TraceFormat, String> {
    match s.trim() {
        "csv" => Ok(TraceFormat::Csv),
        "bin" => Ok(TraceFormat::Binary),
        other => Err(format!(
            "`{other}` is not a trace format: use `csv` or `bin`"
        )),
    }
}

/// Parse a positive finite number (for `--dt`, `--duration`).
pub fn parse_positive(s: &str) -> Result<f64, String> {
    let x: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number"))?;
    if !x.is_finite() || x <= 0.0 {
        return Err(format!("must be a positive finite number, got `{s}`"));
    }
    Ok(x)
}

pub use super::assign::parse_owned as parse_assignment;

pub use tasl::suggest::did_you_mean;

/// A progress bar over `ticks` ticks on stderr, hidden when `visible` is false.
pub fn progress_bar(ticks: u64, visible: bool) -> ProgressBar {
    if !visible {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(ticks);
    if let Ok(style) =
        ProgressStyle::with_template("{bar:40.cyan/blue} {pos}/{len} ticks  {elapsed} (eta {eta})")
    {
        pb.set_style(style);
    }
    pb
}

/// Observer moving a progress bar every 64 ticks.
struct Progress<'a>(&'a ProgressBar);

impl Observer for Progress<'_> {
    fn step(&mut self, stepper: &Stepper, _: &Step) -> Result<(), RecordError> {
        let k = stepper.tally().ticks - 1;
        if k.is_multiple_of(64) {
            self.0.set_position(k);
        }
        Ok(())
    }
}

/// Errors of `tasl run` (all reported on stderr with exit code 1).
#[derive(Debug, Error)]
pub enum RunError {
    /// The task file did not load; holds the rendered diagnostics.
    #[error("{0}")]
    Task(String),
    /// `--q0` names a joint the task's robot does not have.
    #[error("--q0: unknown joint `{name}`{}; joints: {}", suggestion.as_ref().map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default(), known.join(", "))]
    UnknownJoint {
        /// The name given.
        name: String,
        /// The closest joint name, if any.
        suggestion: Option<String>,
        /// All joint names.
        known: Vec<String>,
    },
    /// The run duration is not a positive finite number.
    #[error("run duration must be positive and finite, got {0}")]
    BadDuration(f64),
    /// `--q0` given although the task has no robot joints.
    #[error("--q0 given but task `{0}` has no robot joints")]
    NoJoints(String),
    /// `--dt` is larger than the duration.
    #[error("--dt ({dt} s) is longer than the run duration ({duration} s)")]
    DtLongerThanDuration {
        /// Control period.
        dt: f64,
        /// Run duration.
        duration: f64,
    },
    /// The controller could not be built from the task.
    #[error("compiling task `{path}`: {source}")]
    Compile {
        /// Task file.
        path: String,
        /// The compile error.
        source: CompileError,
    },
    /// A file or directory could not be written.
    #[error("{what} `{}`: {source}", path.display())]
    Io {
        /// What was being done.
        what: &'static str,
        /// The path concerned.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The trace could not be written.
    #[error("trace `{}`: {source}", path.display())]
    Trace {
        /// The trace file.
        path: PathBuf,
        /// The trace error.
        source: TraceError,
    },
    /// The simulated arm could not be set up.
    #[error("arm: {0}")]
    Arm(#[from] tasl::runtime::RobotError),
    /// The stepper could not be set up.
    #[error("run: {0}")]
    Step(#[from] StepError),
    /// The run loop failed.
    #[error("run: {0}")]
    Loop(RunnerError),
    /// The --inputs file is malformed or does not fit the task.
    #[error("--inputs: {0}")]
    Inputs(#[from] InputFileError),
    /// The network robot could not be reached or does not fit the task; nothing moved.
    #[error("{0}")]
    Connect(#[from] ConnectError),
    /// An option that needs a network robot was given with `--robot sim`.
    #[error("{0} needs a network robot (--robot udp://HOST:PORT)")]
    NeedsNetworkRobot(&'static str),
    /// `--robot mujoco` could not be set up.
    #[error("--robot mujoco: {0}")]
    Mujoco(String),
    /// `--wrench-from-torques` does not fit the task or its robot.
    #[error("--wrench-from-torques {0}")]
    TorqueWrench(String),
    /// An option that needs `--robot mujoco` was given without it.
    #[error("{0} needs --robot mujoco")]
    NeedsMujoco(&'static str),
    /// The gripper could not be set up.
    #[error("--gripper: {0}")]
    Gripper(#[from] tasl::robots::gripper::GripperJointError),
    /// The reference stream could not be set up.
    #[error("stream: {0}")]
    Stream(#[from] tasl::stream::StreamError),
    /// The real-time scheduling request was refused.
    #[error("--realtime: {0}")]
    Realtime(#[from] super::realtime::RealtimeError),
}

/// `tasl run`: returns the process exit code (0 normal stop, 1 error, 2 solver failures).
pub fn run(args: &RunArgs) -> ExitCode {
    match execute(args) {
        Ok(Finished {
            outcome: out,
            tick_us,
        }) => {
            eprintln!(
                "{}: {} after {} ticks ({:.3} s simulated){}{}",
                args.file.display(),
                out.stop,
                out.ticks,
                out.sim_time,
                tick_us
                    .map(|t| format!(", tick median {:.0} µs, p99 {:.0} µs", t.median, t.p99))
                    .unwrap_or_default(),
                if out.failures > 0 {
                    format!(", {} failed ticks", out.failures)
                } else {
                    String::new()
                }
            );
            match &out.stop {
                StopReason::Robot { message, .. } => {
                    eprintln!("error: {message}; the robot was told to hold");
                    ExitCode::from(EXIT_ROBOT_STOP)
                }
                StopReason::Watchdog { message, .. } => {
                    eprintln!("error: {message}; the robot was commanded zero velocity");
                    ExitCode::from(super::stream::EXIT_STREAM_STOP)
                }
                s if s.is_normal() => ExitCode::SUCCESS,
                _ => ExitCode::from(EXIT_SOLVER_FAILURES),
            }
        }
        Err(e) => {
            match &e {
                // The diagnostics rendering is complete by itself.
                RunError::Task(text) => {
                    eprint!("{text}{}", if text.ends_with('\n') { "" } else { "\n" })
                }
                other => eprintln!("error: {other}"),
            }
            ExitCode::FAILURE
        }
    }
}

/// Load, set up, run and record; everything `run` does except reporting.
pub fn execute(args: &RunArgs) -> Result<Finished, RunError> {
    let color = std::io::stderr().is_terminal();
    let loaded = load_task_with_package_path(&args.file, &args.set, &args.package_path)
        .map_err(|d| RunError::Task(d.render(color)))?;
    if let Some(w) = loaded.show_warnings(color) {
        eprint!("{w}");
    }
    let duration = args
        .duration
        .or(loaded.duration)
        .unwrap_or(DEFAULT_DURATION);
    if !(duration.is_finite() && duration > 0.0) {
        return Err(RunError::BadDuration(duration));
    }
    if args.dt > duration {
        return Err(RunError::DtLongerThanDuration {
            dt: args.dt,
            duration,
        });
    }
    let path = args.file.display().to_string();
    if args.robot != RobotTarget::Mujoco {
        if args.scene.is_some() {
            return Err(RunError::NeedsMujoco("--scene"));
        }
        if !args.ft_site.is_empty() {
            return Err(RunError::NeedsMujoco("--ft-site"));
        }
        if args.ft_noise.is_some() {
            return Err(RunError::NeedsMujoco("--ft-noise"));
        }
        if args.ft_drift.is_some() {
            return Err(RunError::NeedsMujoco("--ft-drift"));
        }
        if !args.scene_set.is_empty() {
            return Err(RunError::NeedsMujoco("--scene-set"));
        }
        if !args.record.is_empty() {
            return Err(RunError::NeedsMujoco("--record"));
        }
        if !args.vision.is_empty() {
            return Err(RunError::NeedsMujoco("--vision"));
        }
    }
    if matches!(args.robot, RobotTarget::Sim | RobotTarget::Mujoco) {
        if args.lockstep {
            return Err(RunError::NeedsNetworkRobot("--lockstep"));
        }
        if args.realtime {
            return Err(RunError::NeedsNetworkRobot("--realtime"));
        }
    }
    if !args.q0.is_empty() && loaded.joints.is_empty() {
        return Err(RunError::NoJoints(path));
    }
    let joints = loaded.joints.clone();
    let features = loaded.features.clone();
    // Resolve --q0 before compiling so a typo is reported without further work.
    let mut q0_over = Vec::new();
    for (name, x) in &args.q0 {
        match joints.iter().find(|(n, _)| n == name) {
            Some((_, v)) => q0_over.push((*v, name.clone(), *x)),
            None => {
                return Err(RunError::UnknownJoint {
                    name: name.clone(),
                    // With several robots, a bare URDF joint name is the robots' `NAME.joint`.
                    suggestion: joints
                        .iter()
                        .find(|(n, _)| {
                            n.strip_suffix(name.as_str())
                                .is_some_and(|r| r.ends_with('.'))
                        })
                        .map(|(n, _)| n.as_str())
                        .or_else(|| did_you_mean(name, joints.iter().map(|(n, _)| n.as_str())))
                        .map(String::from),
                    known: joints.iter().map(|(n, _)| n.clone()).collect(),
                });
            }
        }
    }
    for (v, name, x) in &q0_over {
        if let Some((lo, hi)) = loaded.task.graph().variables()[v.index()].position_limits {
            if *x < lo || *x > hi {
                eprintln!("warning: --q0 {name}={x} is outside the joint's limits [{lo}, {hi}]");
            }
        }
    }
    // MuJoCo and the torque-to-wrench estimate model one robot; several are refused here,
    // before anything runs (the built-in arm and the network robot take the joint vector of
    // all of them).
    let robot_names: Vec<&str> = loaded.robots.iter().map(|r| r.name.as_str()).collect();
    let several = (robot_names.len() > 1)
        .then(|| format!("{} robots ({})", robot_names.len(), robot_names.join(", ")));
    if let Some(several) = &several {
        if args.robot == RobotTarget::Mujoco {
            return Err(RunError::Mujoco(format!(
                "the MuJoCo backend runs a task with one robot; {path} declares {several}; \
                 run it on the built-in arm (`--robot sim`) or a network robot"
            )));
        }
        if !args.wrench_from_torques.is_empty() {
            return Err(RunError::TorqueWrench(format!(
                "needs a task with one robot; {path} declares {several}"
            )));
        }
    }
    let base = loaded
        .robots
        .first()
        .map_or_else(nalgebra::Isometry3::identity, |r| r.base);
    if let Some(r) = loaded.robots.first().filter(|r| !r.at_origin()) {
        if !args.wrench_from_torques.is_empty() {
            return Err(RunError::TorqueWrench(format!(
                "needs the robot at the world origin (its gravity and wrench frames are the \
                 URDF root's), but '{}' has a `base`",
                r.name
            )));
        }
    }
    let (environment, robot_model) = (loaded.environment, loaded.robot);
    let torque_model = robot_model.clone();
    let settings = ControllerSettings {
        solver: tasl::solver::SolverSettings {
            backend: args.solver,
            ..Default::default()
        },
        // The acceleration and braking rows of the first tick assume this period.
        period: args.dt,
        ..ControllerSettings::default()
    };
    let mut ctrl = Controller::new(loaded.task, &settings).map_err(|source| RunError::Compile {
        path: path.clone(),
        source,
    })?;
    for (v, _, x) in &q0_over {
        ctrl.set_position(*v, *x);
    }
    let q_start = ctrl.joint_positions(&joints);
    let mut replay = match &args.inputs {
        Some(path) => Some(InputReplay::from_file(path, &ctrl)?),
        None => None,
    };
    let stream_map = super::stream::resolve_map(&args.stream, &ctrl)?;
    let streamed = |name: &str| stream_map.iter().any(|(_, _, n)| n == name);
    if let Some(name) = replay
        .as_ref()
        .and_then(|r| r.inputs().into_iter().find(|n| streamed(n)))
    {
        return Err(tasl::stream::StreamError::FedTwice(name.to_string()).into());
    }
    // A network robot: every task input the protocol carries and --inputs does not feed is a
    // robot channel, in declaration order.
    let link = match &args.robot {
        RobotTarget::Sim | RobotTarget::Mujoco => None,
        RobotTarget::Udp(addr) => {
            if !args.q0.is_empty() {
                eprintln!("warning: --q0 is ignored with a network robot: the run starts where the robot is");
            }
            let replayed: Vec<String> = replay
                .as_ref()
                .map(|r| r.inputs().iter().map(|s| s.to_string()).collect())
                .unwrap_or_default();
            let mut channels = Vec::new();
            let mut feeds = Vec::new();
            for (i, info) in ctrl.task().graph().inputs().iter().enumerate() {
                let ty = info.default.ty();
                let estimated = args
                    .wrench_from_torques
                    .iter()
                    .any(|(c, _)| *c == info.name);
                if replayed.contains(&info.name) || estimated || streamed(&info.name) {
                    continue;
                }
                if let Some(wire_ty) = channel_type(ty) {
                    channels.push(tasl::robots::udp::wire::Channel {
                        name: info.name.clone(),
                        ty: wire_ty,
                    });
                    feeds.push((tasl::expr::InputId(i as u32), ty));
                }
            }
            let limits: Vec<(String, (f64, f64))> = joints
                .iter()
                .map(|(n, v)| {
                    let lim = ctrl.task().graph().variables()[v.index()]
                        .position_limits
                        .unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
                    (n.clone(), lim)
                })
                .collect();
            let settings = ClientSettings {
                period: args.dt,
                watchdog_ms: args.watchdog_ms,
                lockstep: args.lockstep,
                ..ClientSettings::default()
            };
            // The joint torques for --wrench-from-torques come last, after the inputs' channels.
            let torque_channel = (!args.wrench_from_torques.is_empty()).then(|| {
                channels.push(tasl::robots::udp::wire::Channel {
                    name: "joint_torques".into(),
                    ty: tasl::robots::udp::wire::ChannelType::JointTorques,
                });
                channels.len() - 1
            });
            let robot = UdpRobot::connect(addr, &limits, &channels, settings)?;
            for w in robot.warnings() {
                eprintln!("warning: {w}");
            }
            let session = LinkSession::new(robot, args.lockstep, feeds);
            if let Some(k) = torque_channel {
                session.set_torque_channel(k);
            }
            Some(session)
        }
    };
    let _realtime = if args.realtime {
        Some(super::realtime::request()?)
    } else {
        None
    };
    let settings = StepperSettings {
        max_consecutive_failures: args.max_failures,
    };
    let link_inputs: Vec<tasl::expr::InputId> = match &link {
        Some(_) => ctrl
            .task()
            .graph()
            .inputs()
            .iter()
            .enumerate()
            .filter(|(_, info)| {
                channel_type(info.default.ty()).is_some()
                    && !args
                        .wrench_from_torques
                        .iter()
                        .any(|(c, _)| *c == info.name)
                    && !replay
                        .as_ref()
                        .is_some_and(|r| r.inputs().contains(&info.name.as_str()))
                    && !streamed(&info.name)
            })
            .map(|(i, _)| tasl::expr::InputId(i as u32))
            .collect(),
        None => Vec::new(),
    };
    let warning_nodes = ctrl.task().graph().user_node_objects();
    let limits = ctrl.task().limits();
    let gain_warning = (limits.position && limits.gain * args.dt > 1.0).then(|| {
        format!(
            "limits gain {} with --dt {} s: K·dt > 1 would step past the position limits; \
             the limit rows act with the gain 1/dt = {}",
            limits.gain,
            args.dt,
            1.0 / args.dt
        )
    });
    let mut stepper = Stepper::new(ctrl, joints.clone(), settings)?;
    if let (Some(replay), Some(timeout)) = (&replay, args.input_timeout) {
        for input in replay.channels() {
            stepper.set_timeout(input, timeout)?;
        }
    }
    // A robot channel without a fresh sample for the watchdog time is stale.
    for input in link_inputs {
        stepper.set_timeout(input, f64::from(args.watchdog_ms) * 1e-3)?;
    }
    let runner = Runner::new(duration);
    let ticks = runner.ticks(args.dt).map_err(RunError::Loop)?;
    let end = runner.end_time(args.dt).map_err(RunError::Loop)?;
    // The run keeps its period: a duration that is not a whole number of periods ends at the
    // last tick before it, and says so.
    let period_warning = (duration - end > 1e-9 * duration.max(1.0)).then(|| {
        format!(
            "duration {duration} s is not a whole number of periods of --dt {} s: the last tick \
             is at t = {} s",
            args.dt,
            tasl::runtime::trace::format_number(end)
        )
    });

    std::fs::create_dir_all(&args.out).map_err(|source| RunError::Io {
        what: "creating output directory",
        path: args.out.clone(),
        source,
    })?;
    let trace_path = args.out.join(args.trace_format.file_name());
    let file = std::fs::File::create(&trace_path).map_err(|source| RunError::Io {
        what: "creating",
        path: trace_path.clone(),
        source,
    })?;
    let trace_error = |source| RunError::Trace {
        path: trace_path.clone(),
        source,
    };
    let mut trace = TraceRecorder::with_format(
        std::io::BufWriter::new(file),
        &stepper,
        &features,
        args.trace_format,
    )
    .map_err(trace_error)?;
    let mut times = TickTimes::with_capacity(ticks as usize);
    let bar = progress_bar(ticks, !args.quiet && std::io::stderr().is_terminal());
    let mut progress = Progress(&bar);
    let mut shaping = tasl::runtime::summary::AccelerationTally::new(&stepper);
    let mut scene_record = None;
    let mut follow = super::stream::open_follow(&args.stream, &stepper, &q_start)?;
    let mut stream = super::stream::open(&args.stream, &stream_map, &stepper)?;
    // A live stream paces the simulated robots in real time, as the policy runs.
    let sim_clock = |dt| -> Box<dyn Clock> {
        if args.stream.live() {
            Box::new(tasl::runtime::WallClock::new(dt))
        } else {
            Box::new(SimClock::new(dt))
        }
    };
    let (mut robot, mut clock): (Box<dyn Robot>, Box<dyn Clock>) = match &link {
        None if args.robot == RobotTarget::Mujoco => {
            // The scene's objects replace the declared obstacles; the declared tool (sphere,
            // sensor, mass) is put on the robot (src/mujoco/tool.rs).
            let (robot, record) = super::run_mujoco::robot(
                args,
                robot_model,
                base,
                environment.as_ref(),
                &stepper,
                &joints,
                &q_start,
            )?;
            scene_record = record;
            (robot, sim_clock(args.dt))
        }
        None => {
            let arm = KinematicArm::new(joints.iter().map(|(n, _)| n.clone()).collect(), q_start)?;
            // A declared environment makes the simulated arm touch it (src/contact).
            let robot: Box<dyn Robot> = match (&environment, robot_model) {
                (Some(env), Some(model)) => Box::new(env.wrap(arm, model)?),
                _ => Box::new(arm),
            };
            (robot, sim_clock(args.dt))
        }
        Some(session) => {
            if environment.is_some() {
                eprintln!(
                    "warning: the task's `environment` is simulated only on the built-in arm; \
                     the network robot touches the real world"
                );
            }
            let (r, c) = session.split(args.dt);
            (Box::new(r), Box::new(c))
        }
    };
    if !args.wrench_from_torques.is_empty() {
        let model = torque_model.ok_or_else(|| {
            RunError::TorqueWrench("needs the task's robot (`robot NAME = urdf(...)`)".into())
        })?;
        let mut channels = Vec::new();
        for (channel, link) in &args.wrench_from_torques {
            let id = stepper
                .input(channel)
                .map_err(|e| RunError::TorqueWrench(format!("{channel}=...: {e}")))?;
            if stepper.controller().task().graph().inputs()[id.0 as usize]
                .default
                .ty()
                != tasl::expr::Type::Wrench
            {
                return Err(RunError::TorqueWrench(format!(
                    "{channel}=...: input `{channel}` is not a wrench"
                )));
            }
            channels.push((id, link.clone()));
        }
        let fail = |e: String| RunError::TorqueWrench(format!("(torques to wrench): {e}"));
        let mut wrapped = tasl::robots::torque_wrench::TorqueWrench::new(
            robot,
            model,
            &channels,
            args.torque_damping,
        )
        .map_err(|e| fail(e.to_string()))?;
        if let Some(path) = &args.dynamics_params {
            let file = path.display().to_string();
            let text = tasl::input_file::read_text(tasl::input_file::FileKind::Json, path)
                .map_err(|e| fail(format!("{file}: cannot read: {e}")))?;
            let fit: tasl::dynamics::identify::IdentifiedDynamics = serde_json::from_str(&text)
                .map_err(|e| fail(format!("{file}: not a `tasl identify` parameter file: {e}")))?;
            wrapped = wrapped
                .with_identified(fit)
                .map_err(|e| fail(format!("{file}: {e}")))?;
        }
        robot = Box::new(wrapped);
    }
    let gripper_records = match super::gripper::config(&args.gripper) {
        Some(cfg) => {
            let g = tasl::robots::gripper::GripperJoint::new(robot, &stepper, cfg)?;
            let records = g.records();
            robot = Box::new(g);
            Some(records)
        }
        None => None,
    };
    let mut sources: Vec<&mut dyn tasl::runtime::InputSource> = Vec::new();
    if let Some(r) = replay.as_mut() {
        sources.push(r);
    }
    if let Some(s) = stream.as_mut() {
        sources.push(s);
    }
    if let Some(f) = follow.as_mut() {
        sources.push(f);
    }
    let result = runner.run(
        &mut stepper,
        robot.as_mut(),
        clock.as_mut(),
        &mut sources,
        &mut [&mut trace, &mut times, &mut progress, &mut shaping],
    );
    if let Some(session) = &link {
        let normal = result.as_ref().is_ok_and(|o| o.stop.is_normal());
        session.close(
            u16::from(!normal),
            if normal {
                "run finished"
            } else {
                "run stopped"
            },
        );
    }
    drop(sources);
    if let (Some(s), Ok(out)) = (stream.as_mut(), &result) {
        super::stream::finish(s, out.sim_time, &out.stop, &stream_map, &args.out).map_err(
            |source| RunError::Io {
                what: "writing",
                path: args.out.join("stream.json"),
                source,
            },
        )?;
    }
    if let Some(records) = &gripper_records {
        super::gripper::write_records(&records.borrow(), &args.out).map_err(|source| {
            RunError::Io {
                what: "writing",
                path: args.out.join("gripper.csv"),
                source,
            }
        })?;
    }
    bar.set_position(stepper.tally().ticks);
    bar.finish_and_clear();
    let out = result.map_err(|e| match e {
        RunnerError::Record(RecordError::Trace(source)) => trace_error(source),
        other => RunError::Loop(other),
    })?;
    trace.finish().map_err(trace_error)?;

    let tick_us = times.stats();
    let summary = Summary {
        task: path,
        ticks: out.ticks,
        stop_reason: out.stop.to_string(),
        sim_time_s: out.sim_time,
        dt: args.dt,
        duration_s: duration,
        tick_us,
        solver_failures: out.failures,
        solver_fallbacks: stepper.controller().solver_fallbacks(),
        max_box_projection: stepper.controller().max_box_projection(),
        acceleration_shaped: shaping.summary(),
        failures_by_reason: out.failures_by_reason.clone(),
        first_failure: out.first_failure.as_ref().map(|f| f.message.clone()),
        events: out.events.clone(),
        phases: stepper.tally().phases.clone(),
        link: link.as_ref().map(LinkSession::link_summary),
        realtime: link.as_ref().and_then(LinkSession::pacing_summary),
        scene: super::run_mujoco::write_scene_record(scene_record.as_ref(), &args.out)?,
        warnings: gain_warning
            .into_iter()
            .chain(period_warning)
            .chain(solver_size_warning(stepper.controller().backend()))
            .chain(warning_nodes.iter().flat_map(|n| n.warnings()))
            .collect(),
    };
    for w in &summary.warnings {
        eprintln!("warning: {w}");
    }
    if let Some(line) = summary
        .acceleration_shaped
        .as_ref()
        .and_then(|a| a.message())
    {
        eprintln!("{line}");
    }
    let summary_path = args.out.join("summary.json");
    std::fs::write(&summary_path, summary.to_json() + "\n").map_err(|source| RunError::Io {
        what: "writing",
        path: summary_path,
        source,
    })?;
    Ok(Finished {
        outcome: out,
        tick_us,
    })
}

/// What a successful `tasl run` reports.
#[derive(Debug, Clone)]
pub struct Finished {
    /// How the run went.
    pub outcome: Outcome,
    /// Wall-clock statistics of `Controller::tick` (µs).
    pub tick_us: Option<tasl::runtime::stats::TimingStats>,
}

/// The size rule of the default solver, when it sent every tick to Clarabel.
fn solver_size_warning(qp: &tasl::solver::DefaultQp) -> Option<String> {
    qp.fast_path_declined().map(|(n, limit)| {
        format!(
            "the tick QP has {n} variables, more than the fast path's {limit}: \
             Clarabel solved every tick (faster at this size; see docs/speed.md)"
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positive_numbers() {
        assert_eq!(parse_positive("0.001"), Ok(0.001));
        assert!(parse_positive("0").is_err());
        assert!(parse_positive("-1").is_err());
        assert!(parse_positive("nan").is_err());
        assert!(parse_positive("x").is_err());
    }

    #[test]
    fn robot_targets() {
        assert_eq!(parse_robot("sim"), Ok(RobotTarget::Sim));
        assert_eq!(parse_robot("mujoco"), Ok(RobotTarget::Mujoco));
        assert_eq!(
            parse_ft_site("ft=tool0"),
            Ok(("ft".to_string(), "tool0".to_string()))
        );
        assert!(parse_ft_site("ft").is_err() && parse_ft_site("=tool0").is_err());
        assert_eq!(parse_ft_noise("2, 0.12"), Ok([2.0, 0.12]));
        assert!(parse_ft_noise("-1,0").is_err() && parse_ft_noise("1").is_err());
        assert!(parse_ft_noise("nan,0").is_err());
        assert_eq!(
            parse_ft_drift("0.1,0.01"),
            Ok([0.1, 0.1, 0.1, 0.01, 0.01, 0.01])
        );
        assert_eq!(
            parse_ft_drift("1,2,3,4,5,6"),
            Ok([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
        );
        assert!(parse_ft_drift("1,2,3").is_err() && parse_ft_drift("1,inf").is_err());
        assert_eq!(
            parse_robot("udp://127.0.0.1:30200"),
            Ok(RobotTarget::Udp("127.0.0.1:30200".into()))
        );
        assert_eq!(
            parse_robot("udp://robot.local:1"),
            Ok(RobotTarget::Udp("robot.local:1".into()))
        );
        for bad in [
            "udp://host",
            "udp://:1",
            "udp://h:99999",
            "tcp://h:1",
            "simulated",
        ] {
            assert!(parse_robot(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn suggestions() {
        let joints = [
            "shoulder_pan_joint",
            "shoulder_lift_joint",
            "elbow_joint",
            "wrist_1_joint",
        ];
        assert_eq!(did_you_mean("elbow_jiont", joints), Some("elbow_joint"));
        assert_eq!(did_you_mean("elbow", joints), Some("elbow_joint"));
        assert_eq!(did_you_mean("Wrist_1_Joint", joints), Some("wrist_1_joint"));
        assert_eq!(
            did_you_mean("shoulder_lft_joint", joints),
            Some("shoulder_lift_joint")
        );
        assert_eq!(did_you_mean("gripper", joints), None);
    }

    #[test]
    fn args_parse_through_clap() {
        use clap::Parser;
        #[derive(Parser)]
        struct T {
            #[command(flatten)]
            run: RunArgs,
        }
        let t = T::try_parse_from([
            "x",
            "a.task",
            "--dt",
            "0.002",
            "--set",
            "k=3",
            "--set",
            "w=0.5",
            "--q0",
            "j1=0.1,j2=-0.2",
            "--q0",
            "j3=1",
        ])
        .unwrap();
        assert_eq!(t.run.dt, 0.002);
        assert_eq!(t.run.set, vec![("k".into(), 3.0), ("w".into(), 0.5)]);
        assert_eq!(
            t.run.q0,
            vec![("j1".into(), 0.1), ("j2".into(), -0.2), ("j3".into(), 1.0)]
        );
        assert_eq!(t.run.out, PathBuf::from("out"));
        assert_eq!(t.run.duration, None);
        assert_eq!(t.run.max_failures, DEFAULT_MAX_FAILURES);
        assert!(T::try_parse_from(["x", "a.task", "--dt", "-1"]).is_err());
        assert!(T::try_parse_from(["x", "a.task", "--q0", "j1"]).is_err());
        assert_eq!(t.run.solver, tasl::solver::SolverKind::Fast);
        let c = T::try_parse_from(["x", "a.task", "--solver", "clarabel"]).unwrap();
        assert_eq!(c.run.solver, tasl::solver::SolverKind::Clarabel);
        assert!(T::try_parse_from(["x", "a.task", "--solver", "osqp"]).is_err());
    }
}
