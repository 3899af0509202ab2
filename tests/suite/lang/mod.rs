//! The task language: parser, checker, diagnostics (insta snapshots), `tasl check`.

mod bounds;
mod check_cli;
mod checker;
mod diagnostics;
mod etasl_ops;
mod format;
mod fuzz;
mod limits;
mod long_chains;
mod lsp;
mod phases;
mod spline;
mod wrench_diagnostics;
