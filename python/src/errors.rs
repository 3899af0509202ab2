//! The exceptions the package raises, and the conversions of the library's errors into them.
//!
//! The exception classes are Python classes (python/tasl/_errors.py), so that they can derive
//! from the built-in ones a Python user catches (`OSError`, `ValueError`) as well as from
//! `tasl.Error`; they are looked up once and raised from here.

use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyList;

static ERRORS: PyOnceLock<Py<PyModule>> = PyOnceLock::new();

/// Which exception class of `tasl._errors`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// The task does not check (`TaskError`, with diagnostics).
    Task,
    /// A URDF the task names cannot be loaded (`UrdfError`, a `TaskError`).
    Urdf,
    /// Demonstrations, a learned model, or the metrics (`ModelError`).
    Model,
    /// A file cannot be read or written (`FileError`, an `OSError`).
    File,
    /// An option of a call is out of range or does not fit (`OptionError`, a `ValueError`).
    Option,
    /// A value given to a step does not fit the task (`InputError`, a `ValueError`).
    Input,
    /// A robot, its link or a simulated world cannot be set up, or failed (`RobotError`).
    Robot,
}

impl Kind {
    fn class_name(self) -> &'static str {
        match self {
            Kind::Task => "TaskError",
            Kind::Urdf => "UrdfError",
            Kind::Model => "ModelError",
            Kind::File => "FileError",
            Kind::Option => "OptionError",
            Kind::Input => "InputError",
            Kind::Robot => "RobotError",
        }
    }
}

fn class<'py>(py: Python<'py>, kind: Kind) -> PyResult<Bound<'py, PyAny>> {
    let module = ERRORS.get_or_try_init(py, || py.import("tasl._errors").map(Bound::unbind))?;
    module.bind(py).getattr(kind.class_name())
}

/// An exception of `kind` with `message`.
pub fn error(kind: Kind, message: impl Into<String>) -> PyErr {
    let message = message.into();
    Python::attach(
        |py| match class(py, kind).and_then(|c| c.call1((message,))) {
            Ok(value) => PyErr::from_value(value),
            Err(e) => e,
        },
    )
}

/// A `TaskError` (or `UrdfError`) whose text is `rendered` and whose `diagnostics` are the
/// given objects.
pub fn task_error(kind: Kind, rendered: String, diagnostics: Vec<Py<PyAny>>) -> PyErr {
    Python::attach(|py| {
        let made = PyList::new(py, diagnostics)
            .and_then(|list| class(py, kind).and_then(|c| c.call1((rendered, list))));
        match made {
            Ok(value) => PyErr::from_value(value),
            Err(e) => e,
        }
    })
}

/// A `ModelError`, or a `FileError` when the learning module could not read or write a file.
pub fn lfd(e: tasl::lfd::LfdError) -> PyErr {
    let kind = match e {
        tasl::lfd::LfdError::Io { .. } => Kind::File,
        _ => Kind::Model,
    };
    error(kind, e.to_string())
}

/// A `ModelError` (the metrics), or a `FileError` for an unreadable file.
pub fn metrics(e: tasl::metrics::MetricsError) -> PyErr {
    let text = e.to_string();
    let kind = match e {
        tasl::metrics::MetricsError::Io { .. } => Kind::File,
        _ => Kind::Model,
    };
    error(kind, text)
}

/// An `OptionError`.
pub fn option(message: impl Into<String>) -> PyErr {
    error(Kind::Option, message)
}

/// An `InputError`.
pub fn input(message: impl Into<String>) -> PyErr {
    error(Kind::Input, message)
}
