//! Command-line subcommands.
pub mod urdf;
