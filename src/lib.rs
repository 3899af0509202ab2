//! tasl: constraint-based task specification for robots.
//!
//! Data flows one way: text → AST → checked task → compiled controller → tick.
#![deny(unsafe_code)]

pub mod expr;
pub mod cli;
pub mod lfd;
