//! `tasl run`: parse the arguments, build the library's `Session`, run it, print.
//!
//! Everything a run does is the library's `tasl::session`; this file maps the options onto it
//! and reports on stderr, as it always has.

use super::gripper::GripperArgs;
use super::parse::{parse_nonnegative, parse_numbers, parse_positive};
use super::progress::{progress_bar, Progress};
use super::stream::StreamArgs;
use clap::Args;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use tasl::backends::mujoco::MujocoOptions;
use tasl::lang::load_task_with_package_path;
use tasl::runtime::trace::TraceFormat;
use tasl::runtime::StopReason;
use tasl::session::{
    NetworkOptions, Notice, RobotChoice, RunOptions, RunReport, Session, SessionError,
    SessionParts, TorqueEstimate,
};
use thiserror::Error;

pub use tasl::session::DEFAULT_MAX_FAILURES;
/// Exit code of a run stopped by consecutive solver failures.
pub const EXIT_SOLVER_FAILURES: u8 = 2;
/// Exit code of a run stopped by the robot or its link (`robot:<code>`).
pub const EXIT_ROBOT_STOP: u8 = 3;
/// Exit code of a run stopped by the stream watchdog (`watchdog:<code>`).
pub const EXIT_STREAM_STOP: u8 = 4;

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
    pub stream: StreamArgs,
    /// The dual-mode gripper (`--gripper JOINT`).
    #[command(flatten)]
    pub gripper: GripperArgs,
    /// With `--vision`: seed of the vision error (channel k uses SEED + k) [default: --ft-seed,
    /// so each trial of `tasl sweep --seed` sees its own error].
    #[arg(long = "vision-seed", value_name = "SEED")]
    pub vision_seed: Option<u64>,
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

pub use super::parse::parse_owned as parse_assignment;

/// Errors of `tasl run` (all reported on stderr with exit code 1).
#[derive(Debug, Error)]
pub enum RunError {
    /// The task file did not load; holds the rendered diagnostics.
    #[error("{0}")]
    Task(String),
    /// The session could not be built or run.
    #[error(transparent)]
    Session(#[from] SessionError),
    /// An option that needs a network robot was given with another robot.
    #[error("{0} needs a network robot (--robot udp://HOST:PORT)")]
    NeedsNetworkRobot(&'static str),
    /// The real-time scheduling request was refused.
    #[error("--realtime: {0}")]
    Realtime(#[from] super::realtime::RealtimeError),
}

/// `tasl run`: returns the process exit code (0 normal stop, 1 error, 2 solver failures,
/// 3 the robot stopped the run, 4 the stream's watchdog did).
pub fn run(args: &RunArgs) -> ExitCode {
    match execute(args) {
        Ok(report) => report_finished(args, &report),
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

/// The closing lines of a run that finished, and its exit code.
fn report_finished(args: &RunArgs, report: &RunReport) -> ExitCode {
    let out = &report.outcome;
    eprintln!(
        "{}: {} after {} ticks ({:.3} s simulated){}{}",
        args.file.display(),
        out.stop,
        out.ticks,
        out.sim_time,
        report
            .tick_us()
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
            ExitCode::from(EXIT_STREAM_STOP)
        }
        s if s.is_normal() => ExitCode::SUCCESS,
        _ => ExitCode::from(EXIT_SOLVER_FAILURES),
    }
}

/// Load, build the session, run it; everything `run` does except the closing lines.
pub fn execute(args: &RunArgs) -> Result<RunReport, RunError> {
    let color = std::io::stderr().is_terminal();
    let loaded = load_task_with_package_path(&args.file, &args.set, &args.package_path)
        .map_err(|d| RunError::Task(d.render(color)))?;
    if let Some(w) = loaded.show_warnings(color) {
        eprint!("{w}");
    }
    let robot = robot_choice(args)?;
    let _realtime = if args.realtime {
        Some(super::realtime::request()?)
    } else {
        None
    };
    let session = Session::builder(loaded, session_parts(args))
        .robot(robot)
        .notices(|notice| match notice {
            Notice::Warning(w) => eprintln!("warning: {w}"),
            Notice::Status(s) => eprintln!("{s}"),
        })
        .build()?;
    let bar = progress_bar(
        session.max_ticks(),
        !args.quiet && std::io::stderr().is_terminal(),
    );
    let report = session.run(&mut [&mut Progress(&bar)]);
    bar.finish_and_clear();
    let report = report?;
    for w in &report.summary.warnings {
        eprintln!("warning: {w}");
    }
    if let Some(line) = report
        .summary
        .acceleration_shaped
        .as_ref()
        .and_then(|a| a.message())
    {
        eprintln!("{line}");
    }
    Ok(report)
}

/// The robot of `--robot`, refusing the network options with another.
fn robot_choice(args: &RunArgs) -> Result<RobotChoice, RunError> {
    if !matches!(args.robot, RobotTarget::Udp(_)) {
        if args.lockstep {
            return Err(RunError::NeedsNetworkRobot("--lockstep"));
        }
        if args.realtime {
            return Err(RunError::NeedsNetworkRobot("--realtime"));
        }
    }
    Ok(match &args.robot {
        RobotTarget::Sim => RobotChoice::Kinematic,
        RobotTarget::Mujoco => RobotChoice::Mujoco,
        RobotTarget::Udp(addr) => RobotChoice::Network(NetworkOptions {
            lockstep: args.lockstep,
            watchdog_ms: args.watchdog_ms,
            ..NetworkOptions::new(addr.clone())
        }),
    })
}

/// The session's parts from the arguments.
fn session_parts(args: &RunArgs) -> SessionParts {
    SessionParts {
        run: RunOptions {
            dt: args.dt,
            duration: args.duration,
            q0: args.q0.clone(),
            max_failures: args.max_failures,
            solver: args.solver,
            inputs: args.inputs.clone(),
            input_timeout: args.input_timeout,
            out: Some(args.out.clone()),
            trace_format: args.trace_format,
            package_path: args.package_path.clone(),
        },
        mujoco: MujocoOptions {
            scene: args.scene.clone(),
            ft_sites: args.ft_site.clone(),
            ft_noise: args.ft_noise,
            ft_drift: args.ft_drift,
            ft_seed: args.ft_seed,
            record: args.record.clone(),
            scene_set: args.scene_set.clone(),
            vision: args.vision.clone(),
            vision_seed: args.vision_seed,
        },
        stream: args.stream.options(),
        follow: args.stream.follow.clone(),
        torque: TorqueEstimate {
            channels: args.wrench_from_torques.clone(),
            params: args.dynamics_params.clone(),
            damping: args.torque_damping,
        },
        gripper: super::gripper::config(&args.gripper),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parse::parse_positive;
    use tasl::support::suggest::did_you_mean;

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
