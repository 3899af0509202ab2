//! `Task.controller(...)`: the library's `Stepper` (controller plus the whole safety policy)
//! for a loop the user writes, and the `StepResult` of one step.
//!
//! A step parses its arguments with the GIL held (onto the stack), then releases the GIL for
//! the tick itself and copies what the result needs; only the result is allocated. The
//! stepper sits behind a mutex that is only ever taken without the GIL, so one controller can
//! be shared between threads (their steps then take turns) without a deadlock.

use crate::errors;
use crate::task::TaskData;
use crate::values;
use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyStringMethods};
use smallvec::SmallVec;
use std::sync::{Arc, Mutex};
use std::time::Instant;
use tasl::control::{Controller as RustController, ControllerSettings};
use tasl::expr::{AnyExpr, InputId, Type, Value, VarId};
use tasl::runtime::{Failure as RustFailure, JointState, Stepper, StepperSettings, StopReason};

/// What the step results need to name things, shared by every result of a controller.
pub struct Meta {
    pub task: Arc<TaskData>,
    pub joints: Vec<String>,
    pub features: Vec<(String, VarId)>,
    pub inputs: Vec<(String, Type)>,
    pub outputs: Vec<(String, AnyExpr, Type)>,
    pub phases: Vec<String>,
    pub dt: f64,
}

impl Meta {
    fn input(&self, name: &str) -> Result<(InputId, Type), String> {
        match self.inputs.iter().position(|(n, _)| n == name) {
            Some(i) => Ok((InputId(i as u32), self.inputs[i].1)),
            None => {
                let names: Vec<&str> = self.inputs.iter().map(|(n, _)| n.as_str()).collect();
                let hint = tasl::support::suggest::did_you_mean(name, names.iter().copied())
                    .map(|s| format!(" (did you mean `{s}`?)"))
                    .unwrap_or_default();
                let known = if names.is_empty() {
                    "it has none".to_string()
                } else {
                    format!("its inputs are: {}", names.join(", "))
                };
                Err(format!(
                    "task `{}` has no input `{name}`{hint}; {known}",
                    self.task.path.display()
                ))
            }
        }
    }
}

/// The stepper and what a step changes.
struct Inner {
    stepper: Stepper,
    /// Whether a step has run (the next one first advances the features by `dt`).
    stepped: bool,
}

/// What one step gives back, copied out of the stepper without the GIL.
struct StepOut {
    time: f64,
    command: SmallVec<[f64; 16]>,
    features: Vec<f64>,
    feature_velocities: Vec<f64>,
    outputs: Vec<Value>,
    events: Vec<String>,
    phase: Option<usize>,
    failure: Option<RustFailure>,
    stop: Option<StopReason>,
    tick_time: Option<f64>,
}

/// The joint vector of one step, on the stack for arms of up to 16 joints.
type Joints = SmallVec<[f64; 16]>;

/// The input samples of one step, with the time each was taken.
type Samples = SmallVec<[(InputId, f64, Value); 8]>;

/// A controller stepped by your own loop, with tasl's safety policy: any failure commands
/// exactly zero velocity and says why, inputs have watchdogs, and a run of failures asks to
/// stop.
#[pyclass(frozen, module = "tasl")]
pub struct Controller {
    inner: Mutex<Inner>,
    meta: Arc<Meta>,
}

fn solver_kind(solver: &str) -> PyResult<tasl::solver::SolverKind> {
    solver
        .parse()
        .map_err(|e: String| errors::option(format!("solver: {e}")))
}

impl Controller {
    pub fn new(
        _py: Python<'_>,
        task: Arc<TaskData>,
        dt: f64,
        solver: &str,
        max_failures: u64,
        timeouts: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Controller> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(errors::option(format!(
                "dt must be a positive finite number of seconds, got {dt}"
            )));
        }
        let settings = ControllerSettings {
            solver: tasl::solver::SolverSettings {
                backend: solver_kind(solver)?,
                ..Default::default()
            },
            ..ControllerSettings::default()
        };
        let ctrl = RustController::new(task.task.clone(), &settings).map_err(|e| {
            errors::error(
                errors::Kind::Task,
                format!("compiling task `{}`: {e}", task.path.display()),
            )
        })?;
        let outputs = ctrl
            .task()
            .outputs()
            .iter()
            .map(|o| (o.name.clone(), o.expr, o.expr.ty()))
            .collect();
        let phases = ctrl
            .task()
            .phases()
            .map(|p| p.phases.iter().map(|ph| ph.name.clone()).collect())
            .unwrap_or_default();
        let settings = StepperSettings {
            max_consecutive_failures: max_failures,
        };
        let mut stepper = Stepper::new(ctrl, task.joints.clone(), settings)
            .map_err(|e| errors::error(errors::Kind::Task, e.to_string()))?;
        let meta = Meta {
            joints: task.joints.iter().map(|(n, _)| n.clone()).collect(),
            features: task.features.clone(),
            inputs: task.inputs.clone(),
            outputs,
            phases,
            dt,
            task,
        };
        if let Some(timeouts) = timeouts {
            for (k, v) in timeouts.iter() {
                let name: String = k.extract().map_err(|_| {
                    errors::option(format!(
                        "timeouts: keys are input names, got {}",
                        values::describe(&k)
                    ))
                })?;
                let (id, _) = meta.input(&name).map_err(errors::option)?;
                let seconds: f64 = v.extract().map_err(|_| {
                    errors::option(format!(
                        "timeouts[{name:?}] must be a number of seconds, got {}",
                        values::describe(&v)
                    ))
                })?;
                stepper
                    .set_timeout(id, seconds)
                    .map_err(|e| errors::option(format!("timeouts: {e}")))?;
            }
        }
        Ok(Controller {
            inner: Mutex::new(Inner {
                stepper,
                stepped: false,
            }),
            meta: Arc::new(meta),
        })
    }

    /// Runs `f` on the stepper without the GIL.
    fn with_stepper<T: Send>(&self, py: Python<'_>, f: impl FnOnce(&mut Inner) -> T + Send) -> T {
        py.detach(|| {
            let mut inner = self.inner.lock().unwrap_or_else(|p| p.into_inner());
            f(&mut inner)
        })
    }

    fn joint_vector(&self, q: &Bound<'_, PyAny>, what: &str) -> PyResult<Joints> {
        let n = self.meta.joints.len();
        // A float64 vector is copied element by element: no borrow registration, which costs
        // more than the copy at this size.
        let values: Joints = if let Ok(a) = q.cast::<PyArray1<f64>>() {
            (0..a.len()).filter_map(|i| a.get_owned([i])).collect()
        } else {
            let n = values::numbers_any(q).map_err(|m| errors::input(format!("{what}: {m}")))?;
            if n.ndim() != 1 {
                return Err(errors::input(format!(
                    "{what} must be a vector of {} numbers, got {}",
                    self.meta.joints.len(),
                    n.describe()
                )));
            }
            n.values.into_iter().collect()
        };
        if values.len() != n {
            return Err(errors::input(format!(
                "{what} has {} entries but the task has {n} joints ({})",
                values.len(),
                self.meta.joints.join(", ")
            )));
        }
        Ok(values)
    }

    fn samples(
        &self,
        t: f64,
        inputs: Option<&Bound<'_, PyDict>>,
        stamps: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Samples> {
        let mut out = Samples::new();
        let Some(inputs) = inputs else {
            if stamps.is_some_and(|s| !s.is_empty()) {
                return Err(errors::input("stamps: no inputs are given to stamp"));
            }
            return Ok(out);
        };
        if let Some(stamps) = stamps {
            for k in stamps.keys() {
                if !inputs.contains(&k)? {
                    return Err(errors::input(format!(
                        "stamps: {} is not among the inputs given",
                        values::describe(&k)
                    )));
                }
            }
        }
        for (k, v) in inputs.iter() {
            let name = k.cast::<pyo3::types::PyString>().map_err(|_| {
                errors::input(format!(
                    "inputs: keys are input names (str), got {}",
                    values::describe(&k)
                ))
            })?;
            let name = name.to_cow()?;
            let (id, ty) = self.meta.input(&name).map_err(errors::input)?;
            let value = values::to_value(&v, ty)
                .map_err(|m| errors::input(format!("input `{name}` is a {}: {m}", ty.name())))?;
            let stamp = match stamps.map(|s| s.get_item(&k)).transpose()?.flatten() {
                Some(s) => {
                    let x: f64 = s.extract().map_err(|_| {
                        errors::input(format!(
                            "stamps[{name:?}] must be a time in seconds, got {}",
                            values::describe(&s)
                        ))
                    })?;
                    if !x.is_finite() {
                        return Err(errors::input(format!(
                            "stamps[{name:?}] = {x} is not a finite time"
                        )));
                    }
                    x
                }
                None => t,
            };
            out.push((id, stamp, value));
        }
        Ok(out)
    }

    fn result(&self, py: Python<'_>, out: StepOut) -> PyResult<StepResult> {
        Ok(StepResult {
            command: PyArray1::from_slice(py, &out.command).unbind(),
            out,
            meta: self.meta.clone(),
        })
    }
}

/// One step of the stepper with the samples given; copies what the result holds.
fn step_once(
    inner: &mut Inner,
    meta: &Meta,
    t: f64,
    q: &[f64],
    qd: Option<&[f64]>,
    samples: Samples,
) -> Result<StepOut, tasl::runtime::StepError> {
    let stepper = &mut inner.stepper;
    if inner.stepped {
        stepper.advance(meta.dt);
    }
    for (id, stamp, value) in samples {
        stepper.set_input(id, stamp, value);
    }
    let step = stepper.step(
        t,
        JointState {
            positions: q,
            velocities: qd,
        },
    )?;
    inner.stepped = true;
    let ctrl = stepper.controller();
    let pos = ctrl.positions();
    let vel = stepper.velocities();
    let evaluated = stepper.evaluated();
    let outputs = meta
        .outputs
        .iter()
        .enumerate()
        .map(|(k, (_, e, ty))| {
            if evaluated && ctrl.output_active(k) {
                stepper.value(*e)
            } else {
                values::nan_value(*ty)
            }
        })
        .collect();
    Ok(StepOut {
        time: step.time,
        command: SmallVec::from_slice(stepper.command()),
        features: meta.features.iter().map(|(_, v)| pos[v.index()]).collect(),
        feature_velocities: meta.features.iter().map(|(_, v)| vel[v.index()]).collect(),
        outputs,
        events: stepper.events().map(str::to_string).collect(),
        phase: ctrl.phase(),
        failure: step.failure,
        stop: step.stop,
        tick_time: step.tick_time.map(|d| d.as_secs_f64()),
    })
}

#[pymethods]
impl Controller {
    /// One control step at time `t` (s) with the measured joint positions `q` (numpy array or
    /// sequence, in `joints` order).
    ///
    /// `inputs` maps input names to samples taken now: a float, or numpy arrays / sequences
    /// (vector 3; rotation 3×3 or quaternion [qx, qy, qz, qw]; frame 4×4, [x, y, z, qx, qy,
    /// qz, qw] or (position, quaternion); twist and wrench 6). An input not given keeps its
    /// last sample. `stamps` gives the time a sample was taken, by input name (default `t`):
    /// the watchdog and a `with velocity` input's velocity use it. `qd` are measured joint
    /// velocities (recorded, not used by the controller).
    ///
    /// Each step after the first first advances the feature variables by one period `dt`
    /// with the last command, as `tasl run` does between ticks. A failure (NaN or stale
    /// input, infeasible hard constraints, ...) does not raise: the command is zero and
    /// `failure` says why. Raises `InputError` for arguments that do not fit the task.
    #[pyo3(signature = (t, q, inputs=None, *, stamps=None, qd=None))]
    fn step(
        &self,
        py: Python<'_>,
        t: f64,
        q: &Bound<'_, PyAny>,
        inputs: Option<&Bound<'_, PyDict>>,
        stamps: Option<&Bound<'_, PyDict>>,
        qd: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<StepResult> {
        let q = self.joint_vector(q, "q")?;
        let qd = match qd {
            Some(v) => Some(self.joint_vector(v, "qd")?),
            None => None,
        };
        let samples = self.samples(t, inputs, stamps)?;
        let meta = &self.meta;
        let out = self
            .with_stepper(py, |inner| {
                step_once(inner, meta, t, &q, qd.as_deref(), samples)
            })
            .map_err(|e| errors::input(e.to_string()))?;
        self.result(py, out)
    }

    /// Joint names, in the order of `q` and of the command.
    #[getter]
    fn joints(&self) -> Vec<String> {
        self.meta.joints.clone()
    }

    /// Feature variable names.
    #[getter]
    fn features(&self) -> Vec<String> {
        self.meta.features.iter().map(|(n, _)| n.clone()).collect()
    }

    /// Input names, in declaration order.
    #[getter]
    fn inputs(&self) -> Vec<String> {
        self.meta.inputs.iter().map(|(n, _)| n.clone()).collect()
    }

    /// Output names, in declaration order.
    #[getter]
    fn outputs(&self) -> Vec<String> {
        self.meta
            .outputs
            .iter()
            .map(|(n, _, _)| n.clone())
            .collect()
    }

    /// The control period (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.meta.dt
    }

    /// The task this controller was compiled from.
    #[getter]
    fn task(&self) -> crate::task::Task {
        crate::task::Task {
            data: self.meta.task.clone(),
        }
    }

    /// Joint positions the controller starts from (the task's `initial`).
    #[getter]
    fn initial<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let q = self.with_stepper(py, |inner| {
            let s = &inner.stepper;
            s.controller().joint_positions(s.joints())
        });
        PyArray1::from_vec(py, q)
    }

    /// Gives input `name` a watchdog: a step more than `seconds` after its newest sample
    /// fails as stale (zero command) until a fresh sample arrives.
    fn set_timeout(&self, py: Python<'_>, name: &str, seconds: f64) -> PyResult<()> {
        let (id, _) = self.meta.input(name).map_err(errors::option)?;
        self.with_stepper(py, |inner| inner.stepper.set_timeout(id, seconds))
            .map_err(|e| errors::option(e.to_string()))
    }

    /// Counters over all steps so far: `ticks`, `failures`, `failures_by_reason`,
    /// `first_failure`, `events` (steps on which each fired) and `phases` (entered, with
    /// their times).
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let tally = self.with_stepper(py, |inner| inner.stepper.tally().clone());
        let d = PyDict::new(py);
        d.set_item("ticks", tally.ticks)?;
        d.set_item("failures", tally.failures)?;
        d.set_item("failures_by_reason", tally.failures_by_reason)?;
        d.set_item(
            "first_failure",
            tally.first_failure.map(|f| Failure::from(&f)),
        )?;
        d.set_item("events", tally.events)?;
        let phases = PyList::empty(py);
        for p in &tally.phases {
            phases.append((p.phase.clone(), p.time_s))?;
        }
        d.set_item("phases", phases)?;
        Ok(d)
    }

    /// Benchmark helper: `steps` steps of this controller from Rust alone, from the task's
    /// initial positions, on a kinematic arm integrating `q += dt·q̇` (or at a fixed `q` with
    /// `integrate=False`), as the same loop in Python would. Returns the wall time in
    /// seconds: the baseline that `step()` from Python is compared to.
    #[pyo3(signature = (steps, integrate=true))]
    fn _rust_loop(&self, py: Python<'_>, steps: u64, integrate: bool) -> f64 {
        let meta = &self.meta;
        self.with_stepper(py, |inner| {
            let mut q = inner
                .stepper
                .controller()
                .joint_positions(inner.stepper.joints());
            let start = Instant::now();
            for k in 0..steps {
                if inner.stepped {
                    inner.stepper.advance(meta.dt);
                }
                let _ = inner
                    .stepper
                    .step(k as f64 * meta.dt, JointState::positions(&q));
                inner.stepped = true;
                if integrate {
                    for (qi, v) in q.iter_mut().zip(inner.stepper.command()) {
                        *qi += meta.dt * v;
                    }
                }
            }
            start.elapsed().as_secs_f64()
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Controller(task={:?}, dt={}, joints={})",
            self.meta.task.path.display().to_string(),
            self.meta.dt,
            self.meta.joints.len()
        )
    }
}

/// Why a step failed: `code` (stable, e.g. `stale_input`), `message` (in words) and the input
/// `channel` it is about, if any.
#[pyclass(frozen, get_all, module = "tasl")]
#[derive(Clone, Debug)]
pub struct Failure {
    /// A stable code: `solver_status`, `non_finite_value`, `invalid_input`, `input_dropout`,
    /// `stale_input`, `input_out_of_range`, `bad_weight`, `infeasible_bounds`,
    /// `infeasible_hard`, `non_finite_position`, `non_finite_time`, `non_finite_command`.
    pub code: String,
    /// What happened, in words.
    pub message: String,
    /// The input channel the failure is about, or None.
    pub channel: Option<String>,
}

impl From<&RustFailure> for Failure {
    fn from(f: &RustFailure) -> Failure {
        Failure {
            code: f.reason.code().to_string(),
            message: f.message.clone(),
            channel: f.reason.channel().map(str::to_string),
        }
    }
}

#[pymethods]
impl Failure {
    fn __repr__(&self) -> String {
        format!("Failure(code={:?}, message={:?})", self.code, self.message)
    }
    fn __str__(&self) -> String {
        format!("{}: {}", self.code, self.message)
    }
}

/// What one step did. `command` is the joint velocity command (zero after a failure); the
/// other attributes are built when read.
#[pyclass(frozen, module = "tasl")]
pub struct StepResult {
    command: Py<PyArray1<f64>>,
    out: StepOut,
    meta: Arc<Meta>,
}

#[pymethods]
impl StepResult {
    /// The joint velocity command (rad/s or m/s), in joint order; zero after a failure.
    #[getter]
    fn command(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        self.command.clone_ref(py)
    }

    /// The time of the step (s).
    #[getter]
    fn time(&self) -> f64 {
        self.out.time
    }

    /// True when the step succeeded.
    #[getter]
    fn ok(&self) -> bool {
        self.out.failure.is_none()
    }

    /// Why the step failed (the command is then zero), or None.
    #[getter]
    fn failure(&self) -> Option<Failure> {
        self.out.failure.as_ref().map(Failure::from)
    }

    /// Why the loop should stop after this step (`monitor:NAME`, or the consecutive-failure
    /// stop `error: N consecutive tick failures, last: ...`), or None.
    #[getter]
    fn stop(&self) -> Option<String> {
        self.out.stop.as_ref().map(StopReason::to_string)
    }

    /// Feature variable values after the step, by name.
    #[getter]
    fn features<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        named(py, &self.meta.features, &self.out.features)
    }

    /// Feature variable velocities commanded by the step, by name.
    #[getter]
    fn feature_velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        named(py, &self.meta.features, &self.out.feature_velocities)
    }

    /// Output values by name: floats, or numpy arrays (frame 4×4, rotation 3×3, vector 3,
    /// twist and wrench 6); NaN when not evaluated this step or of another phase.
    #[getter]
    fn outputs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for ((name, _, _), v) in self.meta.outputs.iter().zip(&self.out.outputs) {
            d.set_item(name, values::to_python(py, v)?)?;
        }
        Ok(d)
    }

    /// Names of the events of the step (monitors that fired; `solver_failure` after a
    /// failure).
    #[getter]
    fn events(&self) -> Vec<String> {
        self.out.events.clone()
    }

    /// The active phase, or None for a task without phases.
    #[getter]
    fn phase(&self) -> Option<String> {
        self.out.phase.map(|p| self.meta.phases[p].clone())
    }

    /// Wall time of the controller's tick (s), or None when it did not run.
    #[getter]
    fn tick_time(&self) -> Option<f64> {
        self.out.tick_time
    }

    fn __repr__(&self) -> String {
        let state = match &self.out.failure {
            Some(f) => format!("failure={:?}", f.reason.code()),
            None => "ok".to_string(),
        };
        format!("StepResult(time={}, {state})", self.out.time)
    }
}

fn named<'py>(
    py: Python<'py>,
    names: &[(String, VarId)],
    x: &[f64],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for ((n, _), v) in names.iter().zip(x) {
        d.set_item(n, v)?;
    }
    Ok(d)
}
