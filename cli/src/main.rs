//! The `tasl` command line.
mod check;
mod eval;
mod fmt;
mod generate;
mod gripper;
mod identify;
mod learn;
mod lsp;
mod parse;
mod plot;
mod plotting;
mod progress;
mod realtime;
mod retarget;
mod robot_sim;
mod run;
mod stream;
mod sweep;
mod urdf;
mod urdf_collision;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "tasl",
    version,
    about = "Constraint-based task specification for robots"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Parse and check a task file, and summarize it.
    Check(check::CheckArgs),
    /// Rewrite task files in the canonical layout, keeping comments (`--check` to only test).
    Fmt(fmt::FmtArgs),
    /// A language server for `.task` files over stdio (diagnostics, hover, go to definition).
    Lsp,
    /// Inspect a URDF: kinematic tree, or forward kinematics and Jacobian of a link.
    Urdf(urdf::UrdfArgs),
    /// Run a task on the built-in simulated arm or a network robot; writes trace.csv and
    /// summary.json.
    Run(Box<run::RunArgs>),
    /// Run a task over a grid of parameter overrides and scene perturbations, several trials
    /// per cell, in parallel; writes sweep.json, sweep.md and the failed runs' traces.
    Sweep(sweep::SweepArgs),
    /// Serve the built-in kinematic arm of a URDF over the tasl robot protocol (UDP).
    RobotSim(robot_sim::RobotSimArgs),
    /// Learn a traPPCA model from demonstration CSV files.
    Learn(learn::LearnArgs),
    /// Sample a learned model (optionally conditioned on a position) into a CSV.
    Generate(generate::GenerateArgs),
    /// Plot a trace (or a demonstration) against time as SVG or PNG, with monitor events.
    Plot(plot::PlotArgs),
    /// Fit a robot's dynamic parameters (gravity, inertia, friction) to a joint recording.
    Identify(identify::IdentifyArgs),
    /// A tool trajectory seen by a camera, through a chain of frames, into a robot joint
    /// trajectory (tasl's own tracking task as the inverse kinematics).
    Retarget(retarget::RetargetArgs),
    /// Force-imitation metrics between demonstrations and executions: equal-mass weighted
    /// statistics and the Wasserstein-1 distance with a bootstrap confidence interval.
    Eval(eval::EvalArgs),
}

fn main() -> ExitCode {
    // clap exits with 2 on a malformed command line; bad input is exit 1 for every command
    // (docs/cli.md), and 2 is `tasl run`'s "stopped by --max-failures".
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            // `--help` and `--version` are reported through the error path on stdout.
            return if e.use_stderr() {
                ExitCode::from(1)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    match cli.command {
        Command::Check(args) => check::run(&args),
        Command::Fmt(args) => fmt::run(&args),
        Command::Lsp => lsp::run(),
        Command::Urdf(a) => urdf::run(a),
        Command::Run(args) => run::run(&args),
        Command::Sweep(args) => sweep::run(&args),
        Command::RobotSim(args) => robot_sim::run(&args),
        Command::Learn(args) => learn::run(args),
        Command::Generate(args) => generate::run(args),
        Command::Plot(args) => plot::run(&args),
        Command::Eval(args) => eval::run(&args),
        Command::Identify(args) => identify::run(&args),
        Command::Retarget(args) => retarget::run(&args),
    }
}
