//! The `tasl` command line.
mod cli;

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
    Check(cli::check::CheckArgs),
    /// Rewrite task files in the canonical layout, keeping comments (`--check` to only test).
    Fmt(cli::fmt::FmtArgs),
    /// A language server for `.task` files over stdio (diagnostics, hover, go to definition).
    Lsp,
    /// Inspect a URDF: kinematic tree, or forward kinematics and Jacobian of a link.
    Urdf(cli::urdf::UrdfArgs),
    /// Run a task on the built-in simulated arm or a network robot; writes trace.csv and
    /// summary.json.
    Run(Box<cli::run::RunArgs>),
    /// Run a task over a grid of parameter overrides and scene perturbations, several trials
    /// per cell, in parallel; writes sweep.json, sweep.md and the failed runs' traces.
    Sweep(cli::sweep::SweepArgs),
    /// Serve the built-in kinematic arm of a URDF over the tasl robot protocol (UDP).
    RobotSim(cli::robot_sim::RobotSimArgs),
    /// Learn a traPPCA model from demonstration CSV files.
    Learn(cli::learn::LearnArgs),
    /// Sample a learned model (optionally conditioned on a position) into a CSV.
    Generate(cli::generate::GenerateArgs),
    /// Plot a trace (or a demonstration) against time as SVG or PNG, with monitor events.
    Plot(cli::plot::PlotArgs),
    /// Fit a robot's dynamic parameters (gravity, inertia, friction) to a joint recording.
    Identify(cli::identify::IdentifyArgs),
    /// A tool trajectory seen by a camera, through a chain of frames, into a robot joint
    /// trajectory (tasl's own tracking task as the inverse kinematics).
    Retarget(cli::retarget::RetargetArgs),
    /// Force-imitation metrics between demonstrations and executions: equal-mass weighted
    /// statistics and the Wasserstein-1 distance with a bootstrap confidence interval.
    Eval(cli::eval::EvalArgs),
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
        Command::Check(args) => cli::check::run(&args),
        Command::Fmt(args) => cli::fmt::run(&args),
        Command::Lsp => cli::lsp::run(),
        Command::Urdf(a) => cli::urdf::run(a),
        Command::Run(args) => cli::run::run(&args),
        Command::Sweep(args) => cli::sweep::run(&args),
        Command::RobotSim(args) => cli::robot_sim::run(&args),
        Command::Learn(args) => cli::learn::run(args),
        Command::Generate(args) => cli::generate::run(args),
        Command::Plot(args) => cli::plot::run(&args),
        Command::Eval(args) => cli::eval::run(&args),
        Command::Identify(args) => cli::identify::run(&args),
        Command::Retarget(args) => cli::retarget::run(&args),
    }
}
