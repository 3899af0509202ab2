//! `tasl run`: run a task on the built-in simulated arm and record a trace.
//!
//! The loop, per tick at `t = k·dt` (k = 0, 1, …):
//! 1. read the arm's joint positions into the controller,
//! 2. `Controller::tick(t)` (timed with the wall clock),
//! 3. write one trace row (positions the tick saw, velocities it commanded, outputs, events),
//! 4. stop if an exit monitor fired, the duration is reached, or too many ticks failed in a row,
//! 5. otherwise command the joint velocities to the arm for `dt` and `Controller::integrate(dt)`
//!    (which advances the feature variables; joints are re-read from the arm next tick).

use crate::control::{Controller, ControllerSettings};
use crate::expr::{AnyExpr, VarId};
use crate::lang::load_task;
use crate::sim::inputs::{InputFileError, InputReplay};
use crate::sim::stats::TimingStats;
use crate::sim::summary::{StopReason, Summary};
use crate::sim::trace::{push_value_cells, value_columns, TraceWriter};
use crate::sim::Arm;
use crate::sim::SimArm;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;
use thiserror::Error;

/// Default run length when neither `--duration` nor the task declares one (s).
pub const DEFAULT_DURATION: f64 = 10.0;
/// Default for `--max-failures`.
pub const DEFAULT_MAX_FAILURES: u64 = 10;
/// Exit code of a run stopped by consecutive solver failures.
pub const EXIT_SOLVER_FAILURES: u8 = 2;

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

/// Parse `NAME=VALUE` with a finite numeric value.
pub fn parse_assignment(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| format!("expected NAME=VALUE, got `{s}`"))?;
    let name = name.trim();
    if name.is_empty() {
        return Err(format!("missing name before `=` in `{s}`"));
    }
    let x: f64 = value
        .trim()
        .parse()
        .map_err(|_| format!("`{}` is not a number (in `{s}`)", value.trim()))?;
    if !x.is_finite() {
        return Err(format!(
            "value of `{name}` must be finite, got `{}`",
            value.trim()
        ));
    }
    Ok((name.to_string(), x))
}

pub use crate::suggest::did_you_mean;

/// Event name written in the trace's `event` column on a tick that failed.
pub const FAILURE_EVENT: &str = "solver_failure";
/// Largest number of ticks a run may have (guards against `--dt 1e-12`).
pub const MAX_TICKS: f64 = 1e9;

/// Settings of the run loop.
#[derive(Debug, Clone)]
pub struct LoopSettings {
    /// Control period (s).
    pub dt: f64,
    /// Stop once `t` reaches this (s).
    pub duration: f64,
    /// Stop after this many consecutive failed ticks (0: never).
    pub max_failures: u64,
    /// Recorded inputs replayed before every tick.
    pub inputs: Option<InputReplay>,
}

/// What happened in a run.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// Why it stopped.
    pub stop: StopReason,
    /// Ticks run (= trace rows).
    pub ticks: u64,
    /// Time of the last tick (s).
    pub sim_time: f64,
    /// Statistics of the wall-clock time of `Controller::tick`.
    pub tick_us: Option<TimingStats>,
    /// Failed ticks.
    pub failures: u64,
    /// First failure message.
    pub first_failure: Option<String>,
    /// Ticks on which each event fired.
    pub events: BTreeMap<String, u64>,
}

/// Trace columns for a run: `q.<joint>` for every joint, then `qdot.<joint>`, then every
/// feature's value, then every feature's `.dot`, then the outputs (expanded by type; an output
/// whose column would clash with an earlier one is written as `out.<name>`).
pub fn trace_columns(
    ctrl: &Controller,
    joints: &[(String, VarId)],
    features: &[(String, VarId)],
) -> Vec<String> {
    let mut cols = Vec::new();
    cols.extend(joints.iter().map(|(n, _)| format!("q.{n}")));
    cols.extend(joints.iter().map(|(n, _)| format!("qdot.{n}")));
    cols.extend(features.iter().map(|(n, _)| n.clone()));
    cols.extend(features.iter().map(|(n, _)| format!("{n}.dot")));
    // An output named like a joint/feature column (e.g. `output xi = xi`) gets an `out.`
    // prefix instead of failing the run.
    let taken: std::collections::HashSet<String> = cols.iter().cloned().collect();
    for o in ctrl.task().outputs() {
        let c = value_columns(&o.name, o.expr.ty());
        if c.iter()
            .any(|c| taken.contains(c) || c == "time" || c == "event")
        {
            cols.extend(value_columns(&format!("out.{}", o.name), o.expr.ty()));
        } else {
            cols.extend(c);
        }
    }
    cols
}

/// Run the control loop on `arm` until an exit monitor fires, `settings.duration` is reached
/// or `settings.max_failures` ticks in a row fail, writing one trace row per tick.
///
/// `joints` lists the controller's joint variables in the arm's joint order. Ticks happen at
/// `t = k·dt` for `k = 0 ..= round(duration/dt)`, so the last row of a run that reaches its
/// duration is at `t = duration`. The arm's positions are read into the controller before
/// each tick; after it the joint velocities are commanded to the arm for `dt` and the feature
/// variables are integrated by the controller (explicit Euler). A failed tick commands zero
/// velocity (the controller guarantees it), is counted, and writes `solver_failure` in the
/// `event` column.
pub fn simulate<W: Write>(
    ctrl: &mut Controller,
    arm: &mut dyn Arm,
    joints: &[(String, VarId)],
    features: &[(String, VarId)],
    settings: &LoopSettings,
    trace: &mut TraceWriter<W>,
    progress: &ProgressBar,
) -> Result<Outcome, SimError> {
    let dt = settings.dt;
    let steps = (settings.duration / dt).round();
    if !(steps.is_finite() && steps <= MAX_TICKS) {
        return Err(SimError::TooManyTicks(steps));
    }
    let last_k = steps as u64;
    let outputs: Vec<AnyExpr> = ctrl.task().outputs().iter().map(|o| o.expr).collect();
    let mut q = vec![0.0; joints.len()];
    let mut qdot = vec![0.0; joints.len()];
    let mut cells = Vec::new();
    let mut samples = Vec::with_capacity(last_k as usize + 1);
    let mut failures = 0u64;
    let mut consecutive = 0u64;
    let mut first_failure = None;
    let mut events: BTreeMap<String, u64> = BTreeMap::new();
    let mut k = 0u64;
    let stop = loop {
        let t = k as f64 * dt;
        arm.read_positions(&mut q)?;
        for ((_, v), &x) in joints.iter().zip(&q) {
            ctrl.set_position(*v, x);
        }
        if let Some(inputs) = &settings.inputs {
            inputs.apply(ctrl, t);
        }
        let start = Instant::now();
        let result = ctrl.tick(t).map(|_| ()).map_err(|e| e.to_string());
        samples.push(start.elapsed().as_secs_f64() * 1e6);

        // Monitors are evaluated before the solve, so the report holds this tick's events
        // even when the tick failed.
        let report = ctrl.report();
        let mut names: Vec<&str> = report.events.iter().map(String::as_str).collect();
        let exit = report.exit.clone();
        let report_evaluated = report.evaluated;
        let failure = result.err();
        if failure.is_some() {
            names.push(FAILURE_EVENT);
        }
        for n in &names {
            *events.entry((*n).to_string()).or_default() += 1;
        }

        cells.clear();
        let pos = ctrl.positions();
        let vel = ctrl.velocities();
        cells.extend(joints.iter().map(|(_, v)| pos[v.index()]));
        cells.extend(joints.iter().map(|(_, v)| vel[v.index()]));
        cells.extend(features.iter().map(|(_, v)| pos[v.index()]));
        cells.extend(features.iter().map(|(_, v)| vel[v.index()]));
        for &o in &outputs {
            let before = cells.len();
            push_value_cells(&ctrl.value(o), &mut cells);
            // Not evaluated this tick: empty cells rather than the last tick's values.
            if !report_evaluated {
                cells[before..].iter_mut().for_each(|c| *c = f64::NAN);
            }
        }
        trace.row(t, &cells, &names)?;

        if k.is_multiple_of(64) {
            progress.set_position(k);
        }
        match failure {
            Some(msg) => {
                failures += 1;
                consecutive += 1;
                if first_failure.is_none() {
                    first_failure = Some(msg.clone());
                }
                if settings.max_failures > 0 && consecutive >= settings.max_failures {
                    break StopReason::SolverFailures(format!(
                        "{consecutive} consecutive tick failures, last: {msg}"
                    ));
                }
            }
            None => consecutive = 0,
        }
        if let Some(m) = exit {
            break StopReason::Monitor(m);
        }
        if k >= last_k {
            break StopReason::Duration;
        }
        let vel = ctrl.velocities();
        for ((_, v), qd) in joints.iter().zip(qdot.iter_mut()) {
            *qd = vel[v.index()];
        }
        arm.command_velocities(&qdot, dt)?;
        ctrl.integrate_features(dt);
        k += 1;
    };
    progress.set_position(k + 1);
    Ok(Outcome {
        stop,
        ticks: k + 1,
        sim_time: k as f64 * dt,
        tick_us: TimingStats::from_samples(&samples),
        failures,
        first_failure,
        events,
    })
}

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

/// Errors of the run loop itself.
#[derive(Debug, Error)]
pub enum SimError {
    /// Writing a trace row failed.
    #[error(transparent)]
    Trace(#[from] crate::sim::trace::TraceError),
    /// The arm rejected a read or command.
    #[error("arm: {0}")]
    Arm(#[from] crate::sim::ArmError),
    /// duration / dt is absurdly large.
    #[error("duration / dt gives {0} ticks, more than the limit of 1e9")]
    TooManyTicks(f64),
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
    #[error("compiling task `{path}`: {message}")]
    Compile {
        /// Task file.
        path: String,
        /// The compile error.
        message: String,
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
        source: crate::sim::trace::TraceError,
    },
    /// The simulated arm could not be set up.
    #[error("arm: {0}")]
    Arm(#[from] crate::sim::ArmError),
    /// The run loop failed.
    #[error("run: {0}")]
    Loop(SimError),
    /// The --inputs file is malformed or does not fit the task.
    #[error("--inputs: {0}")]
    Inputs(#[from] InputFileError),
}

/// `tasl run`: returns the process exit code (0 normal stop, 1 error, 2 solver failures).
pub fn run(args: &RunArgs) -> ExitCode {
    match execute(args) {
        Ok(out) => {
            eprintln!(
                "{}: {} after {} ticks ({:.3} s simulated){}{}",
                args.file.display(),
                out.stop,
                out.ticks,
                out.sim_time,
                out.tick_us
                    .map(|t| format!(", tick median {:.0} µs, p99 {:.0} µs", t.median, t.p99))
                    .unwrap_or_default(),
                if out.failures > 0 {
                    format!(", {} failed ticks", out.failures)
                } else {
                    String::new()
                }
            );
            if out.stop.is_normal() {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(EXIT_SOLVER_FAILURES)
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
pub fn execute(args: &RunArgs) -> Result<Outcome, RunError> {
    let color = std::io::stderr().is_terminal();
    let loaded = load_task(&args.file, &args.set).map_err(|d| RunError::Task(d.render(color)))?;
    for w in loaded.warnings() {
        eprintln!("warning: {w}");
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
                    suggestion: did_you_mean(name, joints.iter().map(|(n, _)| n.as_str()))
                        .map(String::from),
                    known: joints.iter().map(|(n, _)| n.clone()).collect(),
                })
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
    let mut ctrl = Controller::new(loaded.task, &ControllerSettings::default()).map_err(|e| {
        RunError::Compile {
            path: path.clone(),
            message: e.to_string(),
        }
    })?;
    for (v, _, x) in &q0_over {
        ctrl.set_position(*v, *x);
    }
    let q_start = joints
        .iter()
        .map(|(_, v)| ctrl.positions()[v.index()])
        .collect();
    let mut arm = SimArm::new(joints.iter().map(|(n, _)| n.clone()).collect(), q_start)?;

    std::fs::create_dir_all(&args.out).map_err(|source| RunError::Io {
        what: "creating output directory",
        path: args.out.clone(),
        source,
    })?;
    let trace_path = args.out.join("trace.csv");
    let file = std::fs::File::create(&trace_path).map_err(|source| RunError::Io {
        what: "creating",
        path: trace_path.clone(),
        source,
    })?;
    let columns = trace_columns(&ctrl, &joints, &features);
    let mut trace =
        TraceWriter::new(std::io::BufWriter::new(file), &columns).map_err(|source| {
            RunError::Trace {
                path: trace_path.clone(),
                source,
            }
        })?;
    let inputs = match &args.inputs {
        Some(path) => Some(InputReplay::from_file(path, &ctrl, args.input_timeout)?),
        None => None,
    };
    let settings = LoopSettings {
        dt: args.dt,
        duration,
        max_failures: args.max_failures,
        inputs,
    };
    let progress = progress_bar(
        (duration / args.dt).round().min(MAX_TICKS) as u64 + 1,
        !args.quiet && std::io::stderr().is_terminal(),
    );
    let result = simulate(
        &mut ctrl, &mut arm, &joints, &features, &settings, &mut trace, &progress,
    );
    progress.finish_and_clear();
    let out = result.map_err(|e| match e {
        SimError::Trace(source) => RunError::Trace {
            path: trace_path.clone(),
            source,
        },
        other => RunError::Loop(other),
    })?;
    trace.finish().map_err(|source| RunError::Trace {
        path: trace_path.clone(),
        source,
    })?;

    let summary = Summary {
        task: path,
        ticks: out.ticks,
        stop_reason: out.stop.to_string(),
        sim_time_s: out.sim_time,
        dt: args.dt,
        duration_s: duration,
        tick_us: out.tick_us,
        solver_failures: out.failures,
        first_failure: out.first_failure.clone(),
        events: out.events.clone(),
    };
    let summary_path = args.out.join("summary.json");
    std::fs::write(&summary_path, summary.to_json() + "\n").map_err(|source| RunError::Io {
        what: "writing",
        path: summary_path,
        source,
    })?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::control::ControllerSettings;
    use crate::expr::{ExprGraph, Scalar, VarInfo, VarKind};
    use crate::sim::SimArm;
    use crate::task::{
        Constraint, ConstraintKind, LimitSettings, Monitor, MonitorAction, Output, Priority,
        Target, Task,
    };

    fn error_constraint(
        name: &str,
        e: AnyExpr,
        gain: f64,
        weight: Scalar,
        priority: Priority,
    ) -> Constraint {
        Constraint::new(
            name,
            ConstraintKind::Error { expr: e, gain },
            Target::Zero,
            priority,
            weight,
        )
        .unwrap()
    }

    /// Runs `task` and returns (outcome, header, rows).
    fn run_task(
        task: Task,
        joints: &[&str],
        features: &[&str],
        settings: LoopSettings,
    ) -> (Outcome, Vec<String>, Vec<Vec<String>>) {
        let find = |n: &&str| (n.to_string(), task.graph().find_variable(n).unwrap());
        let joints: Vec<(String, VarId)> = joints.iter().map(find).collect();
        let features: Vec<(String, VarId)> = features.iter().map(find).collect();
        let mut ctrl = Controller::new(task, &ControllerSettings::default()).unwrap();
        let q0 = joints
            .iter()
            .map(|(_, v)| ctrl.positions()[v.index()])
            .collect();
        let mut arm = SimArm::new(joints.iter().map(|(n, _)| n.clone()).collect(), q0).unwrap();
        let cols = trace_columns(&ctrl, &joints, &features);
        let mut w = TraceWriter::new(Vec::new(), &cols).unwrap();
        let out = simulate(
            &mut ctrl,
            &mut arm,
            &joints,
            &features,
            &settings,
            &mut w,
            &ProgressBar::hidden(),
        )
        .unwrap();
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        let mut lines = text.lines();
        let header = lines.next().unwrap().split(',').map(String::from).collect();
        let rows = lines
            .map(|l| l.split(',').map(String::from).collect())
            .collect();
        (out, header, rows)
    }

    fn col(header: &[String], name: &str) -> usize {
        header.iter().position(|h| h == name).unwrap()
    }

    #[test]
    fn feature_decays_as_discrete_euler_predicts() {
        // e = x, gain K, hard: ẋ = −K x, Euler: x_k = (1 − K dt)^k x_0.
        let mut g = ExprGraph::new();
        let (_, x) = g.add_variable(VarInfo::new("x", VarKind::Feature, 1.0));
        let w = g.constant(1.0);
        let mut task = Task::new(g, LimitSettings::default()).unwrap();
        task.add_constraint(error_constraint("c", x.into(), 2.0, w, Priority::Hard))
            .unwrap();
        task.add_output(Output {
            name: "twice".into(),
            expr: AnyExpr::Scalar(x),
        })
        .unwrap();
        let (out, header, rows) = run_task(
            task,
            &[],
            &["x"],
            LoopSettings {
                dt: 0.01,
                duration: 1.0,
                max_failures: 10,
                inputs: None,
            },
        );
        assert_eq!(out.stop, StopReason::Duration);
        assert_eq!(out.ticks, 101);
        assert_eq!(rows.len(), 101);
        assert!((out.sim_time - 1.0).abs() < 1e-12);
        assert_eq!(header, ["time", "x", "x.dot", "twice", "event"]);
        let (ix, idot) = (col(&header, "x"), col(&header, "x.dot"));
        for (k, r) in rows.iter().enumerate() {
            let xk: f64 = r[ix].parse().unwrap();
            let expect = 0.98f64.powi(k as i32);
            assert!((xk - expect).abs() < 1e-6, "row {k}: {xk} vs {expect}");
            let vk: f64 = r[idot].parse().unwrap();
            assert!((vk + 2.0 * xk).abs() < 1e-5, "row {k}: {vk}");
            let t: f64 = r[0].parse().unwrap();
            assert!((t - k as f64 * 0.01).abs() < 1e-12);
        }
        assert_eq!(out.failures, 0);
        assert!(out.tick_us.is_some());
    }

    #[test]
    fn exit_monitor_stops_on_the_predicted_tick() {
        let mut g = ExprGraph::new();
        let (_, x) = g.add_variable(VarInfo::new("x", VarKind::Feature, 1.0));
        let w = g.constant(1.0);
        let mut task = Task::new(g, LimitSettings::default()).unwrap();
        task.add_constraint(error_constraint("c", x.into(), 2.0, w, Priority::Hard))
            .unwrap();
        task.add_monitor(Monitor {
            name: "half".into(),
            expr: x,
            lower: Some(0.5),
            upper: None,
            action: MonitorAction::Exit,
        })
        .unwrap();
        let (out, _, rows) = run_task(
            task,
            &[],
            &["x"],
            LoopSettings {
                dt: 0.01,
                duration: 10.0,
                max_failures: 10,
                inputs: None,
            },
        );
        // First k with 0.98^k < 0.5.
        let k = (0..).find(|&k| 0.98f64.powi(k) < 0.5).unwrap() as u64;
        assert_eq!(out.stop, StopReason::Monitor("half".into()));
        assert_eq!(out.ticks, k + 1);
        assert_eq!(rows.len() as u64, k + 1);
    }

    #[test]
    fn failing_ticks_command_zero_and_stop_after_the_limit() {
        // A negative weight makes every tick fail.
        let mut g = ExprGraph::new();
        let (_, q) = g.add_variable(VarInfo::new("j", VarKind::Joint, 0.3));
        let w = g.constant(-1.0);
        let mut task = Task::new(g, LimitSettings::default()).unwrap();
        task.add_constraint(error_constraint("c", q.into(), 1.0, w, Priority::Soft))
            .unwrap();
        let (out, header, rows) = run_task(
            task,
            &["j"],
            &[],
            LoopSettings {
                dt: 0.001,
                duration: 1.0,
                max_failures: 7,
                inputs: None,
            },
        );
        assert!(
            matches!(out.stop, StopReason::SolverFailures(_)),
            "{:?}",
            out.stop
        );
        assert!(!out.stop.is_normal());
        assert_eq!(out.ticks, 7);
        assert_eq!(out.failures, 7);
        assert!(out.first_failure.unwrap().contains("weight"));
        assert_eq!(out.events.get(FAILURE_EVENT), Some(&7));
        let (iq, iv, ie) = (
            col(&header, "q.j"),
            col(&header, "qdot.j"),
            col(&header, "event"),
        );
        for r in &rows {
            assert_eq!(r[iq], "0.3");
            assert_eq!(r[iv], "0");
            assert_eq!(r[ie], FAILURE_EVENT);
        }
    }

    #[test]
    fn joints_follow_the_arm_and_limits_hold() {
        // A soft pull to q = 2 on a joint limited to [-1, 1]: the hard limit rows must keep the
        // simulated joint (which clamps nothing) inside on every tick.
        let mut g = ExprGraph::new();
        let mut info = VarInfo::new("j", VarKind::Joint, 0.0);
        info.position_limits = Some((-1.0, 1.0));
        info.velocity_limit = Some(2.0);
        let (_, q) = g.add_variable(info);
        let two = g.constant(2.0);
        let e = g.sub(q, two);
        let w = g.constant(1.0);
        let mut task = Task::new(g, LimitSettings::default()).unwrap();
        task.add_constraint(error_constraint("pull", e.into(), 5.0, w, Priority::Soft))
            .unwrap();
        let (out, header, rows) = run_task(
            task,
            &["j"],
            &[],
            LoopSettings {
                dt: 0.001,
                duration: 3.0,
                max_failures: 10,
                inputs: None,
            },
        );
        assert_eq!(out.stop, StopReason::Duration);
        let (iq, iv) = (col(&header, "q.j"), col(&header, "qdot.j"));
        let mut last = 0.0;
        for r in &rows {
            let qk: f64 = r[iq].parse().unwrap();
            let vk: f64 = r[iv].parse().unwrap();
            assert!(qk <= 1.0 + 1e-9, "joint passed its limit: {qk}");
            assert!(vk.abs() <= 2.0 + 1e-6, "velocity limit: {vk}");
            last = qk;
        }
        // It does get pushed against the limit.
        assert!(last > 0.99, "{last}");
    }

    #[test]
    fn assignments() {
        assert_eq!(parse_assignment("k=2.5"), Ok(("k".to_string(), 2.5)));
        assert_eq!(
            parse_assignment(" k = -1e-3 "),
            Ok(("k".to_string(), -1e-3))
        );
        assert!(parse_assignment("k").unwrap_err().contains("NAME=VALUE"));
        assert!(parse_assignment("=1").unwrap_err().contains("missing name"));
        assert!(parse_assignment("k=abc")
            .unwrap_err()
            .contains("`abc` is not a number"));
        assert!(parse_assignment("k=NaN").unwrap_err().contains("finite"));
        assert!(parse_assignment("k=inf").unwrap_err().contains("finite"));
    }

    #[test]
    fn positive_numbers() {
        assert_eq!(parse_positive("0.001"), Ok(0.001));
        assert!(parse_positive("0").is_err());
        assert!(parse_positive("-1").is_err());
        assert!(parse_positive("nan").is_err());
        assert!(parse_positive("x").is_err());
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
    }
}
