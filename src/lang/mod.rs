//! The `.task` language: grammar (grammar/task.pest), syntax tree, parser, checker and
//! elaboration into the engine's [`crate::task::Task`], and diagnostics.

pub mod ast;
pub mod diagnostic;
pub mod parser;

pub use diagnostic::{Diagnostic, Diagnostics};
