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
    /// Inspect a URDF: kinematic tree, or forward kinematics and Jacobian of a link.
    Urdf(tasl::cli::urdf::UrdfArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Urdf(a) => tasl::cli::urdf::run(a),
    }
}
