//! The `tasl` subcommands.

pub mod run;
