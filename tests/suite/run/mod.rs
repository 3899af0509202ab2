//! Running tasks: `tasl run`, the shipped examples, input replay, the README example.

mod binary_trace;
mod cli;
mod examples;
mod golden;
mod input_fuzz;
mod inputs;
mod link_stop;
mod network;
mod newcomer;
mod phases;
mod readme_example;
mod replay_quaternion;
mod runtime;
mod session;
mod solvers;
mod sweep;
mod two_robots;
