//! Command-line subcommands: each module owns one `tasl` subcommand.
pub mod assign;
pub mod check;
pub mod generate;
pub mod learn;
pub mod run;
pub mod urdf;
