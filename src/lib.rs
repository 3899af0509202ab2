//! tasl: constraint-based task specification for robots.
//!
//! Data flows one way: text → AST → checked task → compiled controller → tick.
#![deny(unsafe_code)]

pub mod cli;
pub mod control;
pub mod expr;
pub mod lang;
pub mod lfd;
#[cfg(feature = "mujoco")]
pub mod mujoco;
pub mod robot;
pub mod sim;
pub mod solver;
pub mod suggest;
pub mod task;
