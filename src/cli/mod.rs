//! Command-line subcommands.
pub mod check;
pub mod run;
pub mod urdf;
