//! `tasl.run(...)`: a whole run through the library's `Session`, the one `tasl run` makes.
//!
//! The keyword arguments map onto the library's own option types (`SessionParts`,
//! `RunOptions`, `MujocoOptions`, `NetworkOptions`, `TorqueEstimate`), as `tasl run` maps its
//! flags, and the session's builder refuses what does not fit, with its own messages. The
//! session is built and run without the GIL (it is not `Send`, so it lives inside the one
//! closure that releases the GIL); every `progress_interval` seconds an observer takes the
//! GIL back to call the progress callback and to let Ctrl-C through. The trace comes back as
//! numpy arrays by column: read from the session's in-memory trace, written in the binary
//! format, when there is no output folder, else from a second recorder of that format
//! beside the session's files (whose format the caller chose).

use crate::errors::{self, Kind};
use crate::task::Request;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::cell::RefCell;
use std::path::PathBuf;
use std::rc::Rc;
use std::time::{Duration, Instant};
use tasl::backends::mujoco::MujocoOptions;
use tasl::runtime::trace::{read_binary_trace, BinaryTrace, TraceFormat, TraceRecorder};
use tasl::runtime::{Observer, RecordError, RunnerError, Step, Stepper};
use tasl::session::{
    NetworkOptions, Notice, RobotChoice, RunOptions, RunReport, Session, SessionError,
    SessionParts, TorqueEstimate, DEFAULT_MAX_FAILURES, DEFAULT_WATCHDOG_MS,
};

/// The robot a run commands, as `robot=` names it (a `RobotChoice` without the caller's own
/// robot, which is not `Send`).
#[derive(Debug, Clone, PartialEq, Eq)]
enum RobotName {
    Kinematic,
    Network(String),
    Mujoco,
}

impl RobotName {
    fn parse(s: &str) -> PyResult<RobotName> {
        match s {
            "kinematic" | "sim" => return Ok(RobotName::Kinematic),
            "mujoco" => return Ok(RobotName::Mujoco),
            _ => {}
        }
        match s.strip_prefix("udp://") {
            Some(addr)
                if addr
                    .rsplit_once(':')
                    .is_some_and(|(h, p)| !h.is_empty() && p.parse::<u16>().is_ok()) =>
            {
                Ok(RobotName::Network(addr.to_string()))
            }
            _ => Err(errors::option(format!(
                "robot: expected \"kinematic\", \"mujoco\" or \"udp://HOST:PORT\", got {s:?}"
            ))),
        }
    }

    fn choice(&self, lockstep: bool, watchdog_ms: u32) -> RobotChoice {
        match self {
            RobotName::Kinematic => RobotChoice::Kinematic,
            RobotName::Mujoco => RobotChoice::Mujoco,
            RobotName::Network(addr) => RobotChoice::Network(NetworkOptions {
                lockstep,
                watchdog_ms,
                ..NetworkOptions::new(addr.clone())
            }),
        }
    }
}

/// The exception for a session that could not be built or run.
fn session_error(e: SessionError) -> PyErr {
    let kind = match &e {
        SessionError::UnknownJoint { .. }
        | SessionError::BadDuration(_)
        | SessionError::NoJoints(_)
        | SessionError::DtLongerThanDuration { .. }
        | SessionError::NeedsMujoco(_)
        | SessionError::FedTwice { .. }
        | SessionError::TorqueWrench(_)
        | SessionError::Gripper(_)
        | SessionError::Stream(_) => Kind::Option,
        SessionError::Loop(RunnerError::TooManyTicks(_) | RunnerError::BadPeriod(_)) => {
            Kind::Option
        }
        SessionError::Compile { .. } => Kind::Task,
        SessionError::Io { .. } | SessionError::Trace { .. } => Kind::File,
        SessionError::Inputs(_) => Kind::Input,
        SessionError::Arm(_)
        | SessionError::Step(_)
        | SessionError::Loop(_)
        | SessionError::Connect(_)
        | SessionError::Mujoco(_) => Kind::Robot,
    };
    errors::error(kind, e.to_string())
}

/// Calls the progress callback (with the GIL) every `interval` of wall time, and lets a
/// pending Ctrl-C stop the run; an exception of either ends the run and is raised.
struct Progress {
    callback: Option<Py<PyAny>>,
    interval: Duration,
    last: Instant,
    ticks: u64,
    max_ticks: u64,
    raised: Option<PyErr>,
}

impl Progress {
    fn call(&mut self) -> PyResult<()> {
        let (ticks, max) = (self.ticks, self.max_ticks);
        let callback = self.callback.as_ref();
        Python::attach(|py| {
            py.check_signals()?;
            if let Some(cb) = callback {
                cb.call1(py, (ticks, max))?;
            }
            Ok(())
        })
    }
}

impl Progress {
    fn new(py: Python<'_>, callback: Option<Py<PyAny>>, interval: f64) -> PyResult<Progress> {
        if let Some(cb) = &callback {
            if !cb.bind(py).is_callable() {
                return Err(errors::option(format!(
                    "progress must be callable (ticks_done, max_ticks), got {}",
                    crate::values::describe(cb.bind(py))
                )));
            }
        }
        if !(interval.is_finite() && interval >= 0.0) {
            return Err(errors::option(format!(
                "progress_interval must be a non-negative number of seconds, got {interval}"
            )));
        }
        Ok(Progress {
            callback,
            interval: Duration::from_secs_f64(interval),
            last: Instant::now(),
            ticks: 0,
            max_ticks: 0,
            raised: None,
        })
    }
}

/// `watchdog_ms`, as `tasl run --watchdog-ms` takes it (1 to 60000).
fn watchdog(ms: i64) -> PyResult<u32> {
    u32::try_from(ms)
        .ok()
        .filter(|w| (1..=60_000).contains(w))
        .ok_or_else(|| errors::option(format!("watchdog_ms must be between 1 and 60000, got {ms}")))
}

/// `torque_damping` (λ ≥ 0), by default the library's.
fn damping(lambda: Option<f64>) -> PyResult<f64> {
    match lambda {
        Some(l) if !(l.is_finite() && l >= 0.0) => Err(errors::option(format!(
            "torque_damping must be a non-negative number, got {l}"
        ))),
        Some(l) => Ok(l),
        None => Ok(tasl::dynamics::DEFAULT_WRENCH_DAMPING),
    }
}

/// `trace_format`: `"csv"` or `"bin"`.
fn trace_format(name: &str) -> PyResult<TraceFormat> {
    match name {
        "csv" => Ok(TraceFormat::Csv),
        "bin" => Ok(TraceFormat::Binary),
        other => Err(errors::option(format!(
            "trace_format: {other:?} is not a trace format: use \"csv\" or \"bin\""
        ))),
    }
}

impl<B: tasl::solver::QpBackend> Observer<B> for Progress {
    fn step(&mut self, _: &Stepper<B>, _: &Step) -> Result<(), RecordError> {
        self.ticks += 1;
        if self.last.elapsed() < self.interval {
            return Ok(());
        }
        self.last = Instant::now();
        self.call().map_err(|e| {
            self.raised = Some(e);
            RecordError::Io(std::io::Error::other("stopped from Python"))
        })
    }
}

/// What a run gives back from the thread-free part.
struct Finished {
    report: RunReport,
    trace: Vec<u8>,
    progress: Progress,
}

/// A failed run: the session's error, or the exception the progress callback raised.
enum Failed {
    Session(SessionError),
    Python(PyErr),
}

/// Builds and runs the session (called without the GIL).
fn run_session(
    loaded: tasl::LoadedTask,
    mut parts: SessionParts,
    robot: RobotChoice,
    mut progress: Progress,
) -> (Result<Finished, Failed>, Vec<Notice>) {
    let notices = Rc::new(RefCell::new(Vec::new()));
    let sink = notices.clone();
    let in_memory = parts.run.out.is_none();
    if in_memory {
        parts.run.trace_format = TraceFormat::Binary;
    }
    let features = loaded.features.clone();
    let result = (|| {
        let session = Session::builder(loaded, parts)
            .robot(robot)
            .notices(move |n| sink.borrow_mut().push(n))
            .build()
            .map_err(Failed::Session)?;
        progress.max_ticks = session.max_ticks();
        let mut own = if in_memory {
            None
        } else {
            let recorder = TraceRecorder::with_format(
                Vec::new(),
                session.stepper(),
                &features,
                TraceFormat::Binary,
            )
            .map_err(|source| {
                Failed::Session(SessionError::Trace {
                    path: PathBuf::from("(memory)"),
                    source,
                })
            })?;
            Some(recorder)
        };
        let ran = match own.as_mut() {
            Some(recorder) => session.run(&mut [&mut progress, recorder]),
            None => session.run(&mut [&mut progress]),
        };
        let mut report = match ran {
            Ok(r) => r,
            Err(e) => {
                return Err(match progress.raised.take() {
                    Some(raised) => Failed::Python(raised),
                    None => Failed::Session(e),
                })
            }
        };
        let trace = match own {
            Some(recorder) => recorder.finish().map_err(|source| {
                Failed::Session(SessionError::Trace {
                    path: PathBuf::from("(memory)"),
                    source,
                })
            })?,
            None => report.trace.take().unwrap_or_default(),
        };
        Ok(Finished {
            report,
            trace,
            progress,
        })
    })();
    let notices = notices.take();
    (result, notices)
}

/// The result of `tasl.run`.
#[pyclass(frozen, module = "tasl")]
pub struct RunResult {
    trace: Py<PyDict>,
    summary: Py<PyAny>,
    columns: Vec<String>,
    notices: Vec<String>,
    stop_reason: String,
    ok: bool,
    ticks: u64,
    out: Option<PathBuf>,
}

#[pymethods]
impl RunResult {
    /// The trace by column name, as `trace.csv` has it: numpy float64 arrays (`time`, `q.J`,
    /// `qdot.J`, features, outputs; NaN where the CSV cell is empty), then `phase` (for a task
    /// with phases) and `event` as numpy arrays of str.
    #[getter]
    fn trace(&self, py: Python<'_>) -> Py<PyDict> {
        self.trace.clone_ref(py)
    }

    /// The run's record: the fields of `summary.json`, as a dict.
    #[getter]
    fn summary(&self, py: Python<'_>) -> Py<PyAny> {
        self.summary.clone_ref(py)
    }

    /// The trace's numeric column names, in order (`time` first).
    #[getter]
    fn columns(&self) -> Vec<String> {
        self.columns.clone()
    }

    /// Why the run stopped: `duration`, `monitor:NAME`, `error: ...`, `robot:...`.
    #[getter]
    fn stop_reason(&self) -> String {
        self.stop_reason.clone()
    }

    /// True for a normal end (what `tasl run` exits 0 for): not stopped by failures, the
    /// robot or a stream's watchdog.
    #[getter]
    fn ok(&self) -> bool {
        self.ok
    }

    /// Ticks run (= trace rows).
    #[getter]
    fn ticks(&self) -> u64 {
        self.ticks
    }

    /// What the session reported while it ran (e.g. a network robot's remarks), in order.
    #[getter]
    fn notices(&self) -> Vec<String> {
        self.notices.clone()
    }

    /// The output folder the files were written to, or None.
    #[getter]
    fn out(&self) -> Option<PathBuf> {
        self.out.clone()
    }

    fn __repr__(&self) -> String {
        format!(
            "RunResult(stop_reason={:?}, ticks={}, columns={})",
            self.stop_reason,
            self.ticks,
            self.columns.len()
        )
    }
}

/// The trace's columns as numpy arrays, by name.
fn trace_dict<'py>(py: Python<'py>, t: &BinaryTrace) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let (n, rows) = (t.columns.len(), t.rows());
    for (c, name) in t.columns.iter().enumerate() {
        let column = PyArray1::from_iter(py, (0..rows).map(|r| t.values[r * n + c]));
        d.set_item(name, column)?;
    }
    let numpy = py.import("numpy")?;
    if !t.phases.is_empty() {
        d.set_item(
            "phase",
            numpy.call_method1("array", (PyList::new(py, &t.phases)?,))?,
        )?;
    }
    let events = PyList::new(py, &t.events)?;
    // An empty list would give float64: the column is text.
    let text = numpy.getattr("str_")?;
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", text)?;
    d.set_item(
        "event",
        numpy.call_method("array", (events,), Some(&kwargs))?,
    )?;
    Ok(d)
}

/// Options given as `{name: value}` dicts, as `(name, value)` pairs.
fn pairs<'py, T: pyo3::conversion::FromPyObjectOwned<'py>>(
    what: &str,
    d: Option<&Bound<'py, PyDict>>,
) -> PyResult<Vec<(String, T)>> {
    let Some(d) = d else {
        return Ok(Vec::new());
    };
    d.iter()
        .map(|(k, v)| {
            let name: String = k.extract().map_err(|_| {
                errors::option(format!(
                    "{what}: keys are names (str), got {}",
                    crate::values::describe(&k)
                ))
            })?;
            let value: T = v.extract().map_err(|_| {
                errors::option(format!(
                    "{what}[{name:?}] has the wrong type: {}",
                    crate::values::describe(&v)
                ))
            })?;
            Ok((name, value))
        })
        .collect()
}

/// `vision={"p_star": "cork_edge"}` or `{"p_star": ("cork_edge", 0.005)}`.
fn vision(d: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, String, f64)>> {
    let Some(d) = d else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for (k, v) in d.iter() {
        let bad = || {
            errors::option(format!(
                "vision: expected {{CHANNEL: SITE}} or {{CHANNEL: (SITE, ERROR_M)}}, got {} for {}",
                crate::values::describe(&v),
                crate::values::describe(&k)
            ))
        };
        let channel: String = k.extract().map_err(|_| bad())?;
        let (site, error): (String, f64) = match v.extract::<String>() {
            Ok(site) => (site, 0.0),
            Err(_) => v.extract().map_err(|_| bad())?,
        };
        if !(error.is_finite() && error >= 0.0) {
            return Err(errors::option(format!(
                "vision[{channel:?}]: the error radius must be a non-negative number of metres, \
                 got {error}"
            )));
        }
        out.push((channel, site, error));
    }
    Ok(out)
}

/// `ft_noise=(FORCE_SD, TORQUE_SD)`, both ≥ 0.
fn ft_noise(v: Option<Vec<f64>>) -> PyResult<Option<[f64; 2]>> {
    match v.as_deref() {
        None => Ok(None),
        Some(&[f, t]) if f >= 0.0 && t >= 0.0 => Ok(Some([f, t])),
        Some(other) => Err(errors::option(format!(
            "ft_noise: expected (FORCE_SD, TORQUE_SD), both non-negative, got {other:?}"
        ))),
    }
}

/// `ft_drift=(F, T)` (the same rate on each axis) or six rates.
fn ft_drift(v: Option<Vec<f64>>) -> PyResult<Option<[f64; 6]>> {
    let finite = |x: &[f64]| x.iter().all(|v| v.is_finite());
    match v.as_deref() {
        None => Ok(None),
        Some(&[f, t]) if finite(&[f, t]) => Ok(Some([f, f, f, t, t, t])),
        Some(&[a, b, c, d, e, f]) if finite(&[a, b, c, d, e, f]) => Ok(Some([a, b, c, d, e, f])),
        Some(other) => Err(errors::option(format!(
            "ft_drift: expected (FORCE_RATE, TORQUE_RATE) or six finite rates, got {other:?}"
        ))),
    }
}

fn positive(what: &str, v: Option<f64>) -> PyResult<Option<f64>> {
    match v {
        Some(x) if !(x.is_finite() && x > 0.0) => Err(errors::option(format!(
            "{what} must be a positive finite number of seconds, got {x}"
        ))),
        _ => Ok(v),
    }
}

fn count(what: &str, v: i64) -> PyResult<u64> {
    u64::try_from(v).map_err(|_| errors::option(format!("{what} must not be negative, got {v}")))
}

/// Runs a task as `tasl run` does, through the library's `Session`: on the built-in
/// kinematic arm (`robot="kinematic"`), a network robot (`"udp://HOST:PORT"`) or MuJoCo
/// (`"mujoco"`, with `scene=`). Returns a `RunResult` (trace by column, summary); writes
/// trace.csv (or trace.bin), summary.json and the other records into `out` when given.
///
/// The options are `tasl run`'s (docs/cli.md), by the same names: `dt`, `duration`, `set`,
/// `q0` (by joint name), `max_failures`, `solver`, `inputs` (a CSV replayed),
/// `input_timeout`, `trace_format` (`"csv"` or `"bin"`), `package_path`; with a network
/// robot `lockstep`, `watchdog_ms`; with MuJoCo `scene`, `ft_sites`, `ft_noise`, `ft_drift`,
/// `ft_seed`, `record`, `scene_set`, `vision`, `vision_seed`; `follow` (a joint trajectory),
/// `wrench_from_torques`, `dynamics_params`, `torque_damping`; `models` as for `load`.
///
/// The run releases the GIL. `progress(ticks_done, max_ticks)` is called every
/// `progress_interval` seconds and once at the end; an exception it raises (or Ctrl-C) stops
/// the run and is raised. A run that stops on failures or by the robot returns normally
/// (`ok` is False); options that do not fit raise `OptionError`, a robot that cannot be
/// reached `RobotError`, a task that does not check `TaskError`, unwritable files `FileError`.
#[pyfunction]
#[pyo3(signature = (
    path, *, robot="kinematic", scene=None, duration=None, dt=0.001, set=None, q0=None,
    inputs=None, input_timeout=None, max_failures=DEFAULT_MAX_FAILURES as i64, solver="fast",
    out=None, trace_format="csv", package_path=None, models=None, lockstep=false,
    watchdog_ms=DEFAULT_WATCHDOG_MS as i64, ft_sites=None, ft_noise=None, ft_drift=None,
    ft_seed=0, record=None, scene_set=None, vision=None, vision_seed=None, follow=None,
    wrench_from_torques=None, dynamics_params=None, torque_damping=None, progress=None,
    progress_interval=0.1
))]
#[allow(clippy::too_many_arguments)]
pub fn run(
    py: Python<'_>,
    path: PathBuf,
    robot: &str,
    scene: Option<PathBuf>,
    duration: Option<f64>,
    dt: f64,
    set: Option<&Bound<'_, PyDict>>,
    q0: Option<&Bound<'_, PyDict>>,
    inputs: Option<PathBuf>,
    input_timeout: Option<f64>,
    max_failures: i64,
    solver: &str,
    out: Option<PathBuf>,
    trace_format: &str,
    package_path: Option<Vec<PathBuf>>,
    models: Option<&Bound<'_, PyDict>>,
    lockstep: bool,
    watchdog_ms: i64,
    ft_sites: Option<&Bound<'_, PyDict>>,
    ft_noise: Option<Vec<f64>>,
    ft_drift: Option<Vec<f64>>,
    ft_seed: i64,
    record: Option<Vec<String>>,
    scene_set: Option<&Bound<'_, PyDict>>,
    vision: Option<&Bound<'_, PyDict>>,
    vision_seed: Option<i64>,
    follow: Option<PathBuf>,
    wrench_from_torques: Option<&Bound<'_, PyDict>>,
    dynamics_params: Option<PathBuf>,
    torque_damping: Option<f64>,
    progress: Option<Py<PyAny>>,
    progress_interval: f64,
) -> PyResult<RunResult> {
    let robot = RobotName::parse(robot)?;
    if !matches!(robot, RobotName::Network(_)) && lockstep {
        return Err(errors::option(
            "lockstep needs a network robot (robot=\"udp://HOST:PORT\")",
        ));
    }
    let watchdog_ms = watchdog(watchdog_ms)?;
    if input_timeout.is_some() && inputs.is_none() {
        return Err(errors::option(
            "input_timeout goes with inputs= (a replayed inputs file)",
        ));
    }
    if dynamics_params.is_some() && wrench_from_torques.is_none() {
        return Err(errors::option(
            "dynamics_params goes with wrench_from_torques=",
        ));
    }
    let progress = Progress::new(py, progress, progress_interval)?;
    let package_path = package_path.unwrap_or_default();
    let parts = SessionParts {
        run: RunOptions {
            dt,
            duration: positive("duration", duration)?,
            q0: pairs("q0", q0)?,
            max_failures: count("max_failures", max_failures)?,
            solver: solver
                .parse()
                .map_err(|e: String| errors::option(format!("solver: {e}")))?,
            inputs,
            input_timeout: positive("input_timeout", input_timeout)?,
            out: out.clone(),
            trace_format: self::trace_format(trace_format)?,
            package_path: package_path.clone(),
        },
        mujoco: MujocoOptions {
            scene,
            ft_sites: pairs("ft_sites", ft_sites)?,
            ft_noise: self::ft_noise(ft_noise)?,
            ft_drift: self::ft_drift(ft_drift)?,
            ft_seed: count("ft_seed", ft_seed)?,
            record: record.unwrap_or_default(),
            scene_set: pairs("scene_set", scene_set)?,
            vision: self::vision(vision)?,
            vision_seed: vision_seed.map(|s| count("vision_seed", s)).transpose()?,
        },
        stream: None,
        follow,
        torque: TorqueEstimate {
            channels: pairs("wrench_from_torques", wrench_from_torques)?,
            params: dynamics_params,
            damping: damping(torque_damping)?,
        },
        gripper: None,
    };
    let request = Request::new(
        Some(path),
        None,
        None,
        None,
        set,
        Some(package_path),
        models,
    )?;
    let loaded = match request.load(py) {
        (Ok(loaded), _) => loaded,
        (Err(d), urdf) => return Err(crate::task::refused(py, &d, urdf)),
    };
    let (result, notices) = py.detach(move || {
        let robot = robot.choice(lockstep, watchdog_ms);
        run_session(loaded, parts, robot, progress)
    });
    into_result(py, result, notices, out)
}

/// The result of a run, or its exception; the session's warnings become Python warnings.
fn into_result(
    py: Python<'_>,
    result: Result<Finished, Failed>,
    notices: Vec<Notice>,
    out: Option<PathBuf>,
) -> PyResult<RunResult> {
    let mut statuses = Vec::new();
    for n in notices {
        match n {
            Notice::Warning(w) => {
                let warnings = py.import("warnings")?;
                warnings.call_method1(
                    "warn",
                    (w, py.get_type::<pyo3::exceptions::PyUserWarning>()),
                )?;
            }
            Notice::Status(s) => statuses.push(s),
        }
    }
    let mut finished = match result {
        Ok(f) => f,
        Err(Failed::Session(e)) => return Err(session_error(e)),
        Err(Failed::Python(e)) => return Err(e),
    };
    if finished.progress.callback.is_some() {
        finished.progress.call()?;
    }
    let trace = read_binary_trace(&finished.trace)
        .map_err(|e| errors::error(Kind::File, format!("reading the run's trace back: {e}")))?;
    let summary = py
        .import("json")?
        .call_method1("loads", (finished.report.summary.to_json(),))?;
    let outcome = &finished.report.outcome;
    Ok(RunResult {
        trace: trace_dict(py, &trace)?.unbind(),
        summary: summary.unbind(),
        columns: trace.columns.clone(),
        notices: statuses,
        stop_reason: outcome.stop.to_string(),
        ok: outcome.stop.is_normal(),
        ticks: outcome.ticks,
        out,
    })
}
