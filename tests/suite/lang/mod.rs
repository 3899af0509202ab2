//! The task language: parser, checker, diagnostics (insta snapshots), `tasl check`.

mod bounds;
mod builder;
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
mod resources;
mod spline;
mod wrench_diagnostics;

use std::path::Path;
use tasl::expr::AnyExpr;
use tasl::lang::{load_source, LoadedTask};

/// Loads `src` as `t.task` beside tests/lang_fixtures; panics with the rendered diagnostics.
fn load_fixture(src: &str) -> LoadedTask {
    load_source(
        Path::new("t.task"),
        src,
        Path::new("tests/lang_fixtures"),
        &[],
    )
    .unwrap_or_else(|d| panic!("{}", d.render(false)))
}

/// Renders the diagnostics of `src` as `case.task` beside tests/lang_fixtures, with `--set`
/// `overrides` (miette, no color); panics if it loads.
fn fixture_diagnostics(src: &str, overrides: &[(String, f64)]) -> String {
    match load_source(
        Path::new("case.task"),
        src,
        Path::new("tests/lang_fixtures"),
        overrides,
    ) {
        Ok(_) => panic!("expected diagnostics for:\n{src}"),
        Err(d) => {
            assert!(!d.is_empty());
            d.render(false)
        }
    }
}

/// The expression of output `name`.
fn output(t: &LoadedTask, name: &str) -> AnyExpr {
    t.task
        .outputs()
        .iter()
        .find(|o| o.name == name)
        .unwrap_or_else(|| panic!("no output {name}"))
        .expr
}
