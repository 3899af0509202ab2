//! The `tasl` command line.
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
    Check(tasl::cli::check::CheckArgs),
    /// Inspect a URDF: kinematic tree, or forward kinematics and Jacobian of a link.
    Urdf(tasl::cli::urdf::UrdfArgs),
    /// Run a task on the built-in simulated arm; writes trace.csv and summary.json.
    Run(tasl::cli::run::RunArgs),
    /// Learn a traPPCA model from demonstration CSV files.
    Learn(tasl::cli::learn::LearnArgs),
    /// Sample a learned model (optionally conditioned on a position) into a CSV.
    Generate(tasl::cli::generate::GenerateArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Check(args) => tasl::cli::check::run(&args),
        Command::Urdf(a) => tasl::cli::urdf::run(a),
        Command::Run(args) => tasl::cli::run::run(&args),
        Command::Learn(args) => tasl::cli::learn::run(args),
        Command::Generate(args) => tasl::cli::generate::run(args),
    }
}
