//! Command-line subcommands: each module owns one `tasl` subcommand.
pub mod assign;
pub mod check;
pub mod eval;
pub mod generate;
pub mod gripper;
pub mod identify;
pub mod learn;
pub mod plot;
pub mod realtime;
pub mod retarget;
pub mod robot_sim;
pub mod run;
pub mod run_mujoco;
pub mod stream;
pub mod sweep;
pub mod urdf;
pub mod urdf_collision;
