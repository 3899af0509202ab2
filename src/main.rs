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
    /// Learn a traPPCA model from demonstration CSV files.
    Learn(tasl::cli::learn::LearnArgs),
    /// Sample a learned model (optionally conditioned on a position) into a CSV.
    Generate(tasl::cli::generate::GenerateArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Learn(args) => tasl::cli::learn::run(args),
        Command::Generate(args) => tasl::cli::generate::run(args),
    }
}
