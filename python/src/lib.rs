//! `tasl._tasl`, the extension module of the `tasl` Python package (python/tasl/).
//!
//! * [`task`]: `load`, `check`, `Task`, `Diagnostic`;
//! * [`controller`]: `Task.controller(...)` and its `step`, the library's `Stepper` for a loop
//!   the user writes;
//! * [`run`]: `run`, a whole run through the library's `Session`, as `tasl run` makes it;
//! * [`model`]: `learn`, `Model`, `eval`;
//! * [`values`]: numpy arrays and floats to and from task values;
//! * [`errors`]: the exception classes (defined in Python, raised from here).

mod controller;
mod errors;
mod model;
mod run;
mod task;
mod values;

use pyo3::prelude::*;

/// The library's version and build: `(package version, whether MuJoCo is built in)`.
#[pyfunction]
fn build_info() -> (&'static str, bool) {
    (env!("CARGO_PKG_VERSION"), cfg!(feature = "mujoco"))
}

#[pymodule]
fn _tasl(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(task::load, m)?)?;
    m.add_function(wrap_pyfunction!(task::check, m)?)?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(model::learn, m)?)?;
    m.add_function(wrap_pyfunction!(model::evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(build_info, m)?)?;
    m.add_class::<task::Task>()?;
    m.add_class::<task::Diagnostic>()?;
    m.add_class::<task::InputInfo>()?;
    m.add_class::<task::OutputInfo>()?;
    m.add_class::<controller::Controller>()?;
    m.add_class::<controller::StepResult>()?;
    m.add_class::<controller::Failure>()?;
    m.add_class::<run::RunResult>()?;
    m.add_class::<model::Model>()?;
    m.add_class::<model::Generated>()?;
    Ok(())
}
