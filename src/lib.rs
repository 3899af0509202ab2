//! tasl: constraint-based task specification for robots.
//!
//! Data flows one way: text → AST → checked task → compiled controller → tick.
#![deny(unsafe_code)]

pub mod cli;
pub mod control;
pub mod expr;
pub mod lfd;
pub mod solver;
pub mod task;
