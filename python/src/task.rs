//! `tasl.load` and `tasl.check`, the `Task` they give and the `Diagnostic` objects.

use crate::errors::{self, Kind};
use crate::model::Model;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use tasl::expr::{Type, VarId};
use tasl::lang::{Diagnostic as RustDiagnostic, Diagnostics, FileResources, Resources};
use tasl::lfd::model::LearnedModel;

/// One problem (or remark) found in a task file.
#[pyclass(frozen, get_all, module = "tasl")]
#[derive(Clone, Debug)]
pub struct Diagnostic {
    /// A stable name of the kind of problem, e.g. `tasl::unknown_name` (docs/language.md).
    pub code: String,
    /// `error`, `warning` or `note`.
    pub severity: String,
    /// The task file as named by the caller.
    pub file: String,
    /// 1-based line of the problem, or None for a problem without a place in the file.
    pub line: Option<usize>,
    /// 1-based column (in characters), or None.
    pub column: Option<usize>,
    /// What is wrong, in the task author's terms.
    pub message: String,
    /// The text shown under the place (may be empty).
    pub label: String,
    /// Extra facts.
    pub notes: Vec<String>,
    /// A suggestion, or None.
    pub help: Option<String>,
}

#[pymethods]
impl Diagnostic {
    fn __repr__(&self) -> String {
        format!(
            "Diagnostic(code={:?}, severity={:?}, file={:?}, line={}, column={}, message={:?})",
            self.code,
            self.severity,
            self.file,
            self.line.map_or("None".into(), |l| l.to_string()),
            self.column.map_or("None".into(), |c| c.to_string()),
            self.message
        )
    }

    /// `FILE:LINE:COLUMN: SEVERITY[CODE]: MESSAGE`, the one-line form editors read.
    fn __str__(&self) -> String {
        let place = match (self.line, self.column) {
            (Some(l), Some(c)) => format!("{}:{l}:{c}", self.file),
            _ => self.file.clone(),
        };
        format!(
            "{place}: {}[{}]: {}",
            self.severity, self.code, self.message
        )
    }
}

impl Diagnostic {
    fn new(all: &Diagnostics, d: &RustDiagnostic) -> Diagnostic {
        let (line, column) = match d.span {
            Some(s) => {
                let (l, c) = all.line_col(s.start);
                (Some(l), Some(c))
            }
            None => (None, None),
        };
        Diagnostic {
            code: d.code.as_str().to_string(),
            severity: d.severity.as_str().to_string(),
            file: all.path.display().to_string(),
            line,
            column,
            message: d.message.clone(),
            label: d.label.clone(),
            notes: d.notes.clone(),
            help: d.help.clone(),
        }
    }

    /// Every item of `all`, as Python objects.
    fn all(py: Python<'_>, all: &Diagnostics) -> PyResult<Vec<Py<PyAny>>> {
        all.items
            .iter()
            .map(|d| Ok(Py::new(py, Diagnostic::new(all, d))?.into_any()))
            .collect()
    }
}

/// The task's files, plus learned models handed over in memory; remembers whether a URDF
/// failed to load, so that the error raised can say so by its class.
struct TaskResources {
    files: FileResources,
    models: HashMap<String, Arc<LearnedModel>>,
    urdf_failed: AtomicBool,
}

impl Resources for TaskResources {
    fn robot(&self, path: &str) -> Result<tasl::lang::RobotModel, tasl::robot::UrdfError> {
        self.files.robot(path).inspect_err(|_| {
            self.urdf_failed.store(true, Ordering::Relaxed);
        })
    }
    fn model(&self, path: &str) -> Result<Arc<LearnedModel>, tasl::lfd::LfdError> {
        match self.models.get(path) {
            Some(m) => Ok(m.clone()),
            None => self.files.model(path),
        }
    }
    fn source_name(&self, path: &str) -> String {
        self.files.source_name(path)
    }
    fn path_note(&self) -> String {
        if self.models.is_empty() {
            return self.files.path_note();
        }
        let mut names: Vec<&str> = self.models.keys().map(String::as_str).collect();
        names.sort_unstable();
        format!(
            "{}; models given in memory: {}",
            self.files.path_note(),
            names.join(", ")
        )
    }
    fn text(&self, path: &str, kind: tasl::lang::DataFile) -> std::io::Result<String> {
        self.files.text(path, kind)
    }
    fn mesh(
        &self,
        filename: &str,
        urdf: Option<&str>,
    ) -> Result<tasl::geometry::mesh::MeshSource, String> {
        self.files.mesh(filename, urdf)
    }
}

/// What `load` and `check` were asked to read.
pub struct Request {
    /// The name diagnostics give the task.
    pub path: PathBuf,
    /// The task's text, or the error of reading it (rendered as the CLI renders it).
    pub source: String,
    /// Where its relative paths point.
    pub base_dir: PathBuf,
    pub overrides: Vec<(String, f64)>,
    pub package_path: Vec<PathBuf>,
    pub models: HashMap<String, Arc<LearnedModel>>,
}

impl Request {
    /// From the arguments of `load`/`check`: a path, or source text.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        path: Option<PathBuf>,
        source: Option<String>,
        name: Option<String>,
        base_dir: Option<PathBuf>,
        set: Option<&Bound<'_, PyDict>>,
        package_path: Option<Vec<PathBuf>>,
        models: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Request> {
        let overrides = overrides(set)?;
        let models = model_map(models)?;
        let package_path = package_path.unwrap_or_default();
        match (path, source) {
            (Some(path), None) => {
                if name.is_some() || base_dir.is_some() {
                    return Err(errors::option(
                        "`name` and `base_dir` go with `source=`; a task file is named by its \
                         path and its paths are relative to its folder",
                    ));
                }
                let text = read_task(&path)?;
                let base_dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
                Ok(Request {
                    path,
                    source: text,
                    base_dir,
                    overrides,
                    package_path,
                    models,
                })
            }
            (None, Some(source)) => Ok(Request {
                path: PathBuf::from(name.unwrap_or_else(|| "<source>".into())),
                source,
                base_dir: base_dir.unwrap_or_else(|| PathBuf::from(".")),
                overrides,
                package_path,
                models,
            }),
            (Some(_), Some(_)) => Err(errors::option(
                "give either a task file's path or `source=` text, not both",
            )),
            (None, None) => Err(errors::option(
                "give a task file's path, or its text as `source=`",
            )),
        }
    }

    /// Parses, checks and elaborates the task (without the GIL).
    pub fn load(self, py: Python<'_>) -> (Result<tasl::LoadedTask, Diagnostics>, bool) {
        py.detach(move || {
            let resources = TaskResources {
                files: FileResources::new(&self.base_dir).with_package_path(&self.package_path),
                models: self.models,
                urdf_failed: AtomicBool::new(false),
            };
            let loaded =
                tasl::lang::load_source_with(&self.path, &self.source, &resources, &self.overrides);
            (loaded, resources.urdf_failed.load(Ordering::Relaxed))
        })
    }
}

/// The task file's text; a file that cannot be read raises `FileError` with the diagnostic
/// `tasl check` prints.
fn read_task(path: &Path) -> PyResult<String> {
    use tasl::support::input_file::{read_text, FileKind};
    read_text(FileKind::Task, path).map_err(|e| {
        let d = Diagnostics::new(
            path,
            "",
            vec![RustDiagnostic::global(
                tasl::lang::Code::Io,
                format!("cannot read task file: {e}"),
            )],
        );
        errors::error(Kind::File, d.to_string())
    })
}

/// `set={"k": 4}` as the library's overrides, every value a finite number.
fn overrides(set: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, f64)>> {
    let Some(set) = set else {
        return Ok(Vec::new());
    };
    let mut out = Vec::with_capacity(set.len());
    for (k, v) in set.iter() {
        let name: String = k.extract().map_err(|_| {
            errors::option(format!(
                "set: a parameter name must be a str, got {}",
                crate::values::describe(&k)
            ))
        })?;
        let x: f64 = v.extract().map_err(|_| {
            errors::option(format!(
                "set: parameter `{name}` must be a number, got {}",
                crate::values::describe(&v)
            ))
        })?;
        if !x.is_finite() {
            return Err(errors::option(format!(
                "set: parameter `{name}` = {x} is not finite"
            )));
        }
        out.push((name, x));
    }
    Ok(out)
}

/// `models={"demos/model.json": model}`: learned models served to the task by the path it
/// writes in `load("...")`.
fn model_map(models: Option<&Bound<'_, PyDict>>) -> PyResult<HashMap<String, Arc<LearnedModel>>> {
    let mut out = HashMap::new();
    let Some(models) = models else {
        return Ok(out);
    };
    for (k, v) in models.iter() {
        let path: String = k.extract().map_err(|_| {
            errors::option(format!(
                "models: a key must be the path the task loads the model from (a str), got {}",
                crate::values::describe(&k)
            ))
        })?;
        let model = v.cast::<Model>().map_err(|_| {
            errors::option(format!(
                "models[{path:?}] must be a tasl.Model, got {}",
                crate::values::describe(&v)
            ))
        })?;
        out.insert(path, model.get().shared());
    }
    Ok(out)
}

/// An input channel of a task.
#[pyclass(frozen, get_all, module = "tasl")]
#[derive(Debug)]
pub struct InputInfo {
    /// Its name.
    pub name: String,
    /// `scalar`, `vector`, `rotation`, `frame`, `twist` or `wrench`.
    pub type_: String,
    /// The value used until a step gives one (a float or a numpy array).
    pub default: Py<PyAny>,
    /// Whether the task declares it `with velocity`.
    pub with_velocity: bool,
}

#[pymethods]
impl InputInfo {
    /// The type, as a keyword-free attribute name.
    #[getter(r#type)]
    fn type_name(&self) -> String {
        self.type_.clone()
    }
    fn __repr__(&self) -> String {
        format!("InputInfo(name={:?}, type={:?})", self.name, self.type_)
    }
}

/// An output of a task.
#[pyclass(frozen, get_all, module = "tasl")]
#[derive(Clone, Debug)]
pub struct OutputInfo {
    /// Its name.
    pub name: String,
    /// Its type (as for inputs).
    pub type_: String,
    /// Its trace columns (`name`, or `name.x`, `name.y`, ...).
    pub columns: Vec<String>,
}

#[pymethods]
impl OutputInfo {
    #[getter(r#type)]
    fn type_name(&self) -> String {
        self.type_.clone()
    }
    fn __repr__(&self) -> String {
        format!("OutputInfo(name={:?}, type={:?})", self.name, self.type_)
    }
}

/// A checked task: everything a controller is compiled from, and its description.
pub struct TaskData {
    pub task: tasl::Task,
    pub path: PathBuf,
    pub joints: Vec<(String, VarId)>,
    pub features: Vec<(String, VarId)>,
    pub inputs: Vec<(String, Type)>,
    pub params: Vec<(String, f64)>,
    pub duration: Option<f64>,
    pub robots: Vec<String>,
    pub warnings: Vec<Diagnostic>,
    pub warnings_text: Option<String>,
}

/// A checked task (from `tasl.load`). It describes itself and compiles controllers.
#[pyclass(frozen, module = "tasl")]
pub struct Task {
    pub data: Arc<TaskData>,
}

impl Task {
    fn new(loaded: tasl::LoadedTask) -> Task {
        let warnings_text = loaded.warning_report().map(|r| r.to_string());
        let warnings = match loaded.warning_report() {
            Some(report) => report
                .items
                .iter()
                .map(|d| Diagnostic::new(&report, d))
                .collect(),
            None => Vec::new(),
        };
        let graph = loaded.task.graph();
        let inputs = loaded
            .inputs
            .iter()
            .map(|(n, id)| (n.clone(), graph.inputs()[id.index()].default.ty()))
            .collect();
        Task {
            data: Arc::new(TaskData {
                path: loaded.path.clone(),
                joints: loaded.joints.clone(),
                features: loaded.features.clone(),
                inputs,
                params: loaded.params.clone(),
                duration: loaded.duration,
                robots: loaded.robots.iter().map(|r| r.name.clone()).collect(),
                warnings,
                warnings_text,
                task: loaded.task,
            }),
        }
    }
}

#[pymethods]
impl Task {
    /// The task file (or the name given to `source=` text).
    #[getter]
    fn path(&self) -> String {
        self.data.path.display().to_string()
    }

    /// Joint names, in the order of `q` and of the command.
    #[getter]
    fn joints(&self) -> Vec<String> {
        self.data.joints.iter().map(|(n, _)| n.clone()).collect()
    }

    /// Initial joint positions (the task's `initial`), in joint order.
    #[getter]
    fn initial<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let vars = self.data.task.graph().variables();
        let q: Vec<f64> = self
            .data
            .joints
            .iter()
            .map(|(_, v)| vars[v.index()].initial)
            .collect();
        PyArray1::from_vec(py, q)
    }

    /// Feature variable names (array elements as `name[i]`).
    #[getter]
    fn features(&self) -> Vec<String> {
        self.data.features.iter().map(|(n, _)| n.clone()).collect()
    }

    /// The input channels, in declaration order.
    #[getter]
    fn inputs(&self, py: Python<'_>) -> PyResult<Vec<InputInfo>> {
        let graph = self.data.task.graph();
        graph
            .inputs()
            .iter()
            .map(|info| {
                Ok(InputInfo {
                    name: info.name.clone(),
                    type_: info.default.ty().name().to_string(),
                    default: crate::values::to_python(py, &info.default)?.unbind(),
                    with_velocity: info.has_time_derivative,
                })
            })
            .collect()
    }

    /// The outputs, in declaration order.
    #[getter]
    fn outputs(&self) -> Vec<OutputInfo> {
        self.data
            .task
            .outputs()
            .iter()
            .map(|o| OutputInfo {
                name: o.name.clone(),
                type_: o.expr.ty().name().to_string(),
                columns: tasl::runtime::trace::value_columns(&o.name, o.expr.ty()),
            })
            .collect()
    }

    /// Parameters with their values after `set` overrides.
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (n, v) in &self.data.params {
            d.set_item(n, v)?;
        }
        Ok(d)
    }

    /// Phase names in declaration order, or None for a task without phases.
    #[getter]
    fn phases(&self) -> Option<Vec<String>> {
        self.data
            .task
            .phases()
            .map(|p| p.phases.iter().map(|ph| ph.name.clone()).collect())
    }

    /// The duration the task declares (s), or None.
    #[getter]
    fn duration(&self) -> Option<f64> {
        self.data.duration
    }

    /// Robot names, in declaration order.
    #[getter]
    fn robots(&self) -> Vec<String> {
        self.data.robots.clone()
    }

    /// Constraint names, in declaration order.
    #[getter]
    fn constraints(&self) -> Vec<String> {
        self.data
            .task
            .constraints()
            .iter()
            .map(|c| c.name().to_string())
            .collect()
    }

    /// Monitor names, in declaration order.
    #[getter]
    fn monitors(&self) -> Vec<String> {
        self.data
            .task
            .monitors()
            .iter()
            .map(|m| m.name.clone())
            .collect()
    }

    /// The columns of the trace `tasl run` writes for this task (without `time`, `phase`
    /// and `event`).
    #[getter]
    fn columns(&self) -> Vec<String> {
        tasl::runtime::trace::trace_columns(&self.data.task, &self.data.joints, &self.data.features)
    }

    /// Remarks that do not refuse the task (URDF joints without limits, ...).
    #[getter]
    fn warnings(&self) -> Vec<Diagnostic> {
        self.data.warnings.clone()
    }

    /// The warnings rendered as `tasl check` prints them, or None without warnings.
    #[getter]
    fn warnings_text(&self) -> Option<String> {
        self.data.warnings_text.clone()
    }

    /// A controller for your own loop: see `Controller.step`.
    ///
    /// `dt` is the control period (s): the features advance by one period per step, as in
    /// `tasl run`. `solver` is `"fast"` (the active-set path, Clarabel as fallback) or
    /// `"clarabel"`. After `max_failures` consecutive failed steps a step asks to stop
    /// (0: never). `timeouts` gives input channels a watchdog (s): a step more than that after
    /// the newest sample fails as stale.
    #[pyo3(signature = (dt=0.001, *, solver="fast", max_failures=10, timeouts=None))]
    fn controller(
        &self,
        py: Python<'_>,
        dt: f64,
        solver: &str,
        max_failures: i64,
        timeouts: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<crate::controller::Controller> {
        let max_failures = u64::try_from(max_failures).map_err(|_| {
            errors::option(format!(
                "max_failures must be 0 (never stop) or a positive count, got {max_failures}"
            ))
        })?;
        crate::controller::Controller::new(
            py,
            self.data.clone(),
            dt,
            solver,
            max_failures,
            timeouts,
        )
    }

    fn __repr__(&self) -> String {
        format!(
            "Task(path={:?}, joints={}, inputs={}, outputs={})",
            self.data.path.display().to_string(),
            self.data.joints.len(),
            self.data.inputs.len(),
            self.data.task.outputs().len()
        )
    }
}

/// Loads and checks a task: from a file (`load("tasks/press.task")`) or from text
/// (`load(source="...", base_dir=".")`). Raises `TaskError` (with `diagnostics`) when the task
/// does not check, `UrdfError` when its URDF cannot be loaded, `FileError` when the file
/// cannot be read.
#[pyfunction]
#[pyo3(signature = (path=None, *, source=None, set=None, package_path=None, models=None, name=None, base_dir=None))]
#[allow(clippy::too_many_arguments)]
pub fn load(
    py: Python<'_>,
    path: Option<PathBuf>,
    source: Option<String>,
    set: Option<&Bound<'_, PyDict>>,
    package_path: Option<Vec<PathBuf>>,
    models: Option<&Bound<'_, PyDict>>,
    name: Option<String>,
    base_dir: Option<PathBuf>,
) -> PyResult<Task> {
    let request = Request::new(path, source, name, base_dir, set, package_path, models)?;
    match request.load(py) {
        (Ok(loaded), _) => Ok(Task::new(loaded)),
        (Err(d), urdf) => Err(refused(py, &d, urdf)),
    }
}

/// The exception for a task that does not check.
pub fn refused(py: Python<'_>, d: &Diagnostics, urdf_failed: bool) -> PyErr {
    let kind = if urdf_failed { Kind::Urdf } else { Kind::Task };
    match Diagnostic::all(py, d) {
        Ok(items) => errors::task_error(kind, d.to_string(), items),
        Err(e) => e,
    }
}

/// The diagnostics of a task, errors and warnings, without raising for a task that does not
/// check (an empty list: the task is fine). `FileError` if the file cannot be read.
#[pyfunction]
#[pyo3(signature = (path=None, *, source=None, set=None, package_path=None, models=None, name=None, base_dir=None))]
#[allow(clippy::too_many_arguments)]
pub fn check<'py>(
    py: Python<'py>,
    path: Option<PathBuf>,
    source: Option<String>,
    set: Option<&Bound<'py, PyDict>>,
    package_path: Option<Vec<PathBuf>>,
    models: Option<&Bound<'py, PyDict>>,
    name: Option<String>,
    base_dir: Option<PathBuf>,
) -> PyResult<Bound<'py, PyList>> {
    let request = Request::new(path, source, name, base_dir, set, package_path, models)?;
    let items = match request.load(py).0 {
        Ok(loaded) => match loaded.warning_report() {
            Some(report) => Diagnostic::all(py, &report)?,
            None => Vec::new(),
        },
        Err(d) => Diagnostic::all(py, &d)?,
    };
    PyList::new(py, items)
}
