//! The compiled controller and its tick.
//!
//! Compiling a [`Task`] fixes the layout of `x = [q̇; χ̇_f; ε]` (`layout.rs`), the constraint
//! rows of eqs. (11)–(13) (`rows.rs`), the velocity box rows of the limit sources
//! ([`LimitSource`], `limits.rs`) and the QP sparsity pattern (`assembly.rs`); `tick.rs` is
//! the tick. Each [`Controller::tick`] evaluates the expression graph (values, Jacobians, ∂/∂t
//! in one forward pass), fills `H`, `A`, `L_A ≤ A x ≤ U_A` in place and solves one weighted QP
//! for `x` (seed 002, eqs. 10–13) with the [`QpBackend`]. A tick allocates nothing unless a
//! monitor fires.
//!
//! A soft row gets one slack ε (`J ẋ − ε`), weighted in `H` by the constraint's weight; a hard
//! row has none. Every variable's velocity carries a regularization weight (default
//! [`ControllerSettings::default`]'s `1e-4`, as eTaSL's default regularization factor).
//!
//! The task is valid by construction ([`crate::task`]), so compiling checks nothing about it.

mod assembly;
mod conflict;
mod damping;
mod error;
mod layout;
mod levels;
mod limits;
mod phases;
mod rows;
mod tick;

pub use error::{CompileError, TickError};
pub use limits::{
    BoxSides, JointLimits, LimitSource, TaskVelocityBounds, VelocityBoxes, RECOVERY_SPEED,
};
pub use tick::{TickReport, TickTiming};

use crate::expr::{AnyExpr, Evaluator, ExprId, InputId, Scalar, Value, VarId, VarKind};
use crate::solver::{DefaultQp, QpBackend, QpStructure, SolverSettings};
use crate::task::Task;
use assembly::{Nz, RowBuilder};
use layout::Layout;
use limits::BoxRows;
use rows::{Row, SlackWeight};

/// Controller options.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerSettings {
    /// Regularization weight on every variable's velocity unless the variable sets its own.
    pub regularization: f64,
    /// Tolerances and iteration limit of the QP backend.
    pub solver: SolverSettings,
    /// Control period (s) assumed by the acceleration rows when the tick times give none: at
    /// the first tick (relative to a robot at rest) and when `t` does not advance.
    pub period: f64,
    /// Singularity-robust damping factor λ of the task error, applied while a step is not
    /// achieved: every joint's weight grows by `ψ(ρ) λ E` (`E = ½ Σ ŵ_c r_c²` over the soft
    /// rows that move a joint, weights relative to the largest, `r_c` the velocity a row asks
    /// for: Sugihara's Levenberg–Marquardt damping, IEEE T-RO 27(5), 2011), `ψ` rising from 0
    /// to 1 as the previous command leaves 5 % to 20 % of the weighted demand unmet (an
    /// unreachable target, the velocity limits). Besides, the demands are filtered along the
    /// directions of the weighted stacked task Jacobian whose singular value is below
    /// [`damping_threshold`](Self::damping_threshold), as damped least squares with
    /// `ν = (1 − σ²/ε²)² ν₀` ([`damping_floor`](Self::damping_floor)) solves them. A
    /// well-conditioned task whose steps are achieved is not damped at all. With several
    /// priority levels each level is damped by its own rows (`damping.rs`, docs/control.md).
    /// 0 turns both off.
    pub damping: f64,
    /// ε: the singular value of the weighted stacked task Jacobian below which a direction is
    /// damped (in the rows' units: metres and radians for a pose, with weight 1 on the
    /// strongest row).
    pub damping_threshold: f64,
    /// ν₀: the damping of a direction at σ = 0, which bounds the speed along a direction
    /// through a singularity by `|demand| / (2 √ν₀)`.
    pub damping_floor: f64,
}

impl Default for ControllerSettings {
    fn default() -> Self {
        ControllerSettings {
            regularization: 1e-4,
            solver: SolverSettings::default(),
            period: 1e-3,
            damping: DEFAULT_DAMPING,
            damping_threshold: DEFAULT_DAMPING_THRESHOLD,
            damping_floor: DEFAULT_DAMPING_FLOOR,
        }
    }
}

/// Default of [`ControllerSettings::damping`].
pub(crate) const DEFAULT_DAMPING: f64 = 1e-2;

/// Default of [`ControllerSettings::damping_threshold`]: a pose task of weight 1 is damped
/// within about 0.05 of a singular value of its Jacobian (a UR5e's or a Panda's smallest is
/// 0.2 at ordinary poses).
pub const DEFAULT_DAMPING_THRESHOLD: f64 = 0.05;

/// Default of [`ControllerSettings::damping_floor`]: `√ν₀ = 0.1`, so a demand of 0.1 (m/s or
/// rad/s) along a singular direction moves the joints at most 0.5 rad/s.
pub const DEFAULT_DAMPING_FLOOR: f64 = 1e-2;

/// The last tick's QP, for inspection and tests.
#[derive(Clone, Copy, Debug)]
pub struct QpSnapshot<'a> {
    /// Diagonal of P.
    pub p: &'a [f64],
    /// Values of A in the structure's order.
    pub a: &'a [f64],
    /// Right-hand side b.
    pub b: &'a [f64],
    /// Primal solution.
    pub x: &'a [f64],
    /// Multipliers (`P x + Aᵀ z = 0`).
    pub z: &'a [f64],
}

/// A compiled task: evaluator, row layout, QP structure and backend.
///
/// The backend is a type parameter ([`DefaultQp`] by default: the active-set fast path with
/// Clarabel as fallback, or Clarabel alone, as [`SolverSettings::backend`] selects) rather
/// than a boxed trait object:
/// the solve is called every tick, and a concrete type keeps it a direct call while
/// `Controller` (without parameters) still names the usual controller.
#[derive(Debug)]
pub struct Controller<B: QpBackend = DefaultQp> {
    task: Task,
    eval: Evaluator,
    layout: Layout,
    rows: Vec<Row>,
    boxes: BoxRows,
    slacks: Vec<SlackWeight>,
    structure: QpStructure,
    /// Source of each structural nonzero of `A`.
    nz: Vec<Nz>,
    /// Constraint row (index into `rows`) of each nonzero, for error messages.
    nz_row: Vec<usize>,
    p: Vec<f64>,
    a: Vec<f64>,
    b: Vec<f64>,
    x: Vec<f64>,
    qp: B,
    /// The strict priority levels, when the task has more than one soft level.
    levels: Option<levels::Levels<B>>,
    /// The variables' regularization weights (the first columns of `P`, before damping).
    base_regularization: Vec<f64>,
    velocities: Vec<f64>,
    /// Time of the last tick, for the acceleration rows' dt.
    last_time: Option<f64>,
    period: f64,
    /// The singularity-robust damping of each group of soft rows: one for the single QP, one
    /// per priority level (empty when the damping is off).
    damping: Vec<damping::GroupDamping>,
    /// Each group's joint damping this tick (term 2 of `damping.rs`).
    joint_damping: Vec<f64>,
    /// The joint columns, which the joint damping weighs.
    joint_columns: Vec<usize>,
    /// The joint damping now in the joint columns of `P` (single QP).
    joint_damping_in_p: f64,
    invalid_inputs: Vec<Option<String>>,
    monitor_inside: Vec<bool>,
    report: TickReport,
    /// Solves since compiling in which the fast path fell back to Clarabel.
    solver_fallbacks: u64,
    /// The largest [`TickReport::box_projection`] since compiling.
    max_box_projection: f64,
    /// The phase machine, when the task has phases.
    phases: Option<phases::PhaseMachine>,
}

impl Controller<DefaultQp> {
    /// Compiles a task with the default backend ([`DefaultQp`]) and the built-in limit sources
    /// (URDF joint limits and the task's velocity bounds).
    pub fn new(task: Task, settings: &ControllerSettings) -> Result<Controller, CompileError> {
        Controller::with_backend(task, settings)
    }
}

/// The built-in limit sources of a task: its URDF joint limits and its velocity bounds.
pub(crate) fn task_limit_sources(task: &Task) -> Vec<Box<dyn LimitSource>> {
    vec![
        Box::new(JointLimits::from_task(task)),
        Box::new(TaskVelocityBounds::from_task(task)),
    ]
}

impl<B: QpBackend> Controller<B> {
    /// Compiles a task for backend `B` with the built-in limit sources.
    pub fn with_backend(task: Task, settings: &ControllerSettings) -> Result<Self, CompileError> {
        Self::with_limit_sources(task, settings, Vec::new())
    }

    /// Compiles a task for backend `B` with the built-in limit sources and `extra` ones, all
    /// intersected into one velocity box row per variable.
    pub fn with_limit_sources(
        mut task: Task,
        settings: &ControllerSettings,
        extra: Vec<Box<dyn LimitSource>>,
    ) -> Result<Self, CompileError> {
        check_settings(settings)?;
        let mut layout = Layout::new(task.graph());
        let mut roots = Vec::new();
        let specs = rows::expand(&mut task, &mut roots);
        let eval = Evaluator::new(task.graph(), &evaluation_roots(&task, roots));
        let mut builder = RowBuilder::default();
        let (mut rows, slacks) = rows::build(&specs, &task, &eval, &mut layout, &mut builder);
        let mut sources = task_limit_sources(&task);
        sources.extend(extra);
        let mut boxes = BoxRows::new(&task, sources, &layout, &mut builder);
        let assembled = builder.finish(layout.columns(), layout.variables());
        let structure = assembled.structure;
        rows.iter_mut()
            .for_each(|r| r.shift_inequalities(structure.n_eq));
        boxes.shift_inequalities(structure.n_eq);
        let nz_row = nonzero_rows(&structure, &rows);
        let phases = phases::PhaseMachine::new(&task, &rows, &assembled.nz, &nz_row);
        let p = regularization(&task, &layout, settings.regularization);
        let qp = B::new(&structure, &settings.solver)?;
        let levels = levels::Levels::new(
            &task,
            &rows,
            &structure,
            layout.variables(),
            settings.regularization,
            &settings.solver,
        )?;
        let damping = damping_groups(settings, &rows, levels.as_ref(), &structure, &layout);
        let joint_columns = task
            .graph()
            .variables()
            .iter()
            .enumerate()
            .filter(|(_, info)| info.kind == VarKind::Joint)
            .map(|(i, _)| layout.column(i))
            .collect();
        Ok(Controller {
            joint_damping: vec![0.0; damping.len()],
            joint_columns,
            joint_damping_in_p: 0.0,
            levels,
            base_regularization: p[..layout.variables()].to_vec(),
            last_time: None,
            period: settings.period,
            damping,
            a: vec![0.0; structure.nnz()],
            b: vec![0.0; structure.rows()],
            x: vec![0.0; layout.columns()],
            velocities: vec![0.0; layout.variables()],
            invalid_inputs: vec![None; task.graph().inputs().len()],
            monitor_inside: vec![true; task.monitors().len()],
            report: TickReport {
                // Filled every tick without allocating.
                acceleration_shaped: Vec::with_capacity(layout.variables()),
                ..TickReport::default()
            },
            solver_fallbacks: 0,
            max_box_projection: 0.0,
            phases,
            nz: assembled.nz,
            task,
            eval,
            layout,
            rows,
            boxes,
            slacks,
            structure,
            nz_row,
            p,
            qp,
        })
    }

    /// Number of soft priority levels the tick solves in sequence: 0 when the task has at most
    /// one soft level (the single weighted QP), otherwise 2 or more (see `priority N` in
    /// docs/language.md).
    pub fn priority_levels(&self) -> usize {
        self.levels.as_ref().map_or(0, |l| l.count())
    }

    /// The compiled task.
    pub fn task(&self) -> &Task {
        &self.task
    }

    /// Current positions, one per variable.
    pub fn positions(&self) -> &[f64] {
        self.eval.positions()
    }

    /// The current positions of `joints` (name and variable, in the robot's order), e.g. where a
    /// robot should start.
    pub fn joint_positions(&self, joints: &[(String, VarId)]) -> Vec<f64> {
        joints
            .iter()
            .map(|(_, v)| self.positions()[v.index()])
            .collect()
    }

    /// Sets a variable's position (joint measurement, or a reset).
    pub fn set_position(&mut self, v: VarId, x: f64) {
        self.eval.set_position(v, x);
    }

    /// Sets an input channel. A non-finite value (a sensor dropout) is refused and makes every
    /// following tick fail, commanding zero velocity, until a finite value arrives.
    pub fn set_input(&mut self, i: InputId, value: Value) -> Result<(), TickError> {
        if !value.is_finite() {
            return Err(self.refuse_input(i, "value is not finite"));
        }
        match self.eval.set_input(self.task.graph(), i, &value) {
            Ok(()) => {
                self.invalid_inputs[i.index()] = None;
                Ok(())
            }
            Err(e) => Err(self.input_error(i, e.to_string())),
        }
    }

    /// Marks input `i` invalid with `reason` and returns the matching error.
    fn refuse_input(&mut self, i: InputId, reason: &str) -> TickError {
        self.invalid_inputs[i.index()] = Some(reason.into());
        self.input_error(i, reason.into())
    }

    /// The error for input `i`. Built only on failure: the name is copied, and drivers set
    /// inputs every tick.
    fn input_error(&self, i: InputId, reason: String) -> TickError {
        TickError::InvalidInput {
            input: self.task.graph().inputs()[i.index()].name.clone(),
            reason,
        }
    }

    /// Marks an input channel as unusable (a watchdog saw no fresh sample, a driver lost the
    /// sensor): every following tick fails with `reason`, commanding zero velocity, until
    /// [`set_input`](Self::set_input) receives a valid value.
    pub fn invalidate_input(&mut self, i: InputId, reason: impl Into<String>) {
        self.invalid_inputs[i.index()] = Some(reason.into());
    }

    /// Sets an input channel's Jacobian (see [`Evaluator::set_input_jacobian`]).
    pub fn set_input_jacobian(&mut self, i: InputId, jacobian: &[f64]) -> Result<(), TickError> {
        if jacobian.iter().any(|x| !x.is_finite()) {
            return Err(self.refuse_input(i, "Jacobian is not finite"));
        }
        self.eval
            .set_input_jacobian(self.task.graph(), i, jacobian)
            .map_err(|e| self.input_error(i, e.to_string()))
    }

    /// Velocities commanded by the last tick, one per variable (all zero after a failed tick).
    pub fn velocities(&self) -> &[f64] {
        &self.velocities
    }

    /// Forgets the previous command and tick time, as for a robot at rest: the next tick's
    /// acceleration rows start from zero velocity over [`ControllerSettings::period`]. Call it
    /// when a run restarts with the same controller. A task with phases starts again in its
    /// initial phase.
    pub fn reset_motion(&mut self) {
        self.velocities.iter_mut().for_each(|v| *v = 0.0);
        self.x.iter_mut().for_each(|v| *v = 0.0);
        self.last_time = None;
        self.damping.iter_mut().for_each(|d| d.reset());
        if let Some(p) = &mut self.phases {
            p.reset(&self.task);
        }
    }

    /// The active phase (index into the task's [`Phases`](crate::task::Phases)), or `None`
    /// when the task has no phases.
    pub fn phase(&self) -> Option<usize> {
        self.phases.as_ref().map(|p| p.active())
    }

    /// The name of the active phase, or `None` when the task has no phases.
    pub(crate) fn phase_name(&self) -> Option<&str> {
        let p = self.phases.as_ref()?.active();
        Some(self.task.phases()?.phases[p].name.as_str())
    }

    /// Time (s) the active phase was entered; `None` without phases or before the first tick.
    pub(crate) fn phase_entered_at(&self) -> Option<f64> {
        self.phases.as_ref().and_then(|p| p.entered_at())
    }

    /// Whether constraint `c` (index into the task's constraints) takes part in the QP in the
    /// active phase: always for a common constraint or a task without phases.
    pub fn constraint_active(&self, c: usize) -> bool {
        self.phases.as_ref().is_none_or(|p| p.constraint_on(c))
    }

    /// Whether output `o` (index into the task's outputs) is recorded in the active phase:
    /// always for a common output or a task without phases.
    pub fn output_active(&self, o: usize) -> bool {
        self.phases.as_ref().is_none_or(|p| p.output_on(o))
    }

    /// Solves since compiling in which the fast path failed and Clarabel solved instead (with
    /// priority levels each level's QP is one solve).
    pub fn solver_fallbacks(&self) -> u64 {
        self.solver_fallbacks
    }

    /// The largest distance the final projection onto the velocity boxes moved a command since
    /// compiling (how far the solver's answers were outside their bounds).
    pub fn max_box_projection(&self) -> f64 {
        self.max_box_projection
    }

    /// The QP backend (for what it reports about itself, e.g.
    /// [`DefaultQp::fast_path_declined`]).
    pub fn backend(&self) -> &B {
        &self.qp
    }

    /// The report of the last tick.
    pub fn report(&self) -> &TickReport {
        &self.report
    }

    /// Value of an expression at the last tick.
    pub fn value(&self, e: AnyExpr) -> Value {
        self.eval.value(e)
    }

    /// Value of a scalar expression at the last tick.
    pub fn scalar(&self, s: Scalar) -> f64 {
        self.eval.scalar(s)
    }

    /// The evaluator (values and derivatives of the last tick).
    pub fn evaluator(&self) -> &Evaluator {
        &self.eval
    }

    /// The QP structure fixed at compile time.
    pub fn qp_structure(&self) -> &QpStructure {
        &self.structure
    }

    /// The last tick's QP data and solution.
    pub fn qp_data(&self) -> QpSnapshot<'_> {
        QpSnapshot {
            p: &self.p,
            a: &self.a,
            b: &self.b,
            x: &self.x,
            z: self.qp.duals(),
        }
    }

    /// The decision-vector column of a variable.
    pub fn column(&self, v: VarId) -> usize {
        self.layout.column(v.index())
    }

    /// Explicit Euler on every variable: `x += dt · ẋ` (simulation).
    pub fn integrate(&mut self, dt: f64) {
        self.integrate_kind(dt, None);
    }

    /// Explicit Euler on the feature variables only (joints are measured on a real arm).
    pub fn integrate_features(&mut self, dt: f64) {
        self.integrate_kind(dt, Some(VarKind::Feature));
    }

    fn integrate_kind(&mut self, dt: f64, only: Option<VarKind>) {
        for i in 0..self.velocities.len() {
            if only.is_some_and(|k| self.task.graph().variables()[i].kind != k) {
                continue;
            }
            let x = self.eval.positions()[i] + dt * self.velocities[i];
            self.eval.set_position(VarId(i as u32), x);
        }
    }
}

/// The regularization weight must be a number ≥ 0 (a NaN or negative one is clamped to 0, as
/// it always was, so only an infinite one is refused).
fn check_settings(settings: &ControllerSettings) -> Result<(), CompileError> {
    if settings.regularization == f64::INFINITY {
        return Err(CompileError::Settings {
            name: "regularization",
            rule: "finite",
            value: settings.regularization,
        });
    }
    if !(settings.period.is_finite() && settings.period > 0.0) {
        return Err(CompileError::Settings {
            name: "period",
            rule: "positive and finite",
            value: settings.period,
        });
    }
    for (name, value) in [
        ("damping", settings.damping),
        ("damping_threshold", settings.damping_threshold),
        ("damping_floor", settings.damping_floor),
    ] {
        if !(value.is_finite() && value >= 0.0) {
            return Err(CompileError::Settings {
                name,
                rule: "finite and not negative",
                value,
            });
        }
    }
    Ok(())
}

/// The groups of soft rows damped together: every soft row of the single QP, or each
/// priority level's; none when the damping is off.
fn damping_groups<B: QpBackend>(
    settings: &ControllerSettings,
    rows: &[Row],
    levels: Option<&levels::Levels<B>>,
    structure: &QpStructure,
    layout: &Layout,
) -> Vec<damping::GroupDamping> {
    if settings.damping == 0.0 || settings.damping_threshold == 0.0 {
        return Vec::new();
    }
    let parameters = damping::DampingParameters {
        lambda: settings.damping,
        threshold: settings.damping_threshold,
        floor: settings.damping_floor,
    };
    let all = [(0..rows.len()).collect::<Vec<_>>()];
    let groups = levels.map_or(&all[..], |l| l.soft_rows());
    groups
        .iter()
        .map(|group| {
            damping::GroupDamping::new(
                parameters,
                rows,
                group,
                &structure.a_colptr,
                &structure.a_rowval,
                layout.variables(),
            )
        })
        .collect()
}

/// The nodes the evaluator computes: the constraint rows' (already in `roots`), then every
/// monitor, output and variable.
fn evaluation_roots(task: &Task, mut roots: Vec<ExprId>) -> Vec<ExprId> {
    roots.extend(task.monitors().iter().map(|m| m.expr.id()));
    roots.extend(task.outputs().iter().map(|o| o.expr.id()));
    let g = task.graph();
    roots.extend((0..g.variables().len()).map(|v| g.variable(VarId(v as u32)).id()));
    roots
}

/// The constraint row (index into `rows`) of each structural nonzero of `A`; `usize::MAX`
/// for box rows, whose entries are constants.
fn nonzero_rows(structure: &QpStructure, rows: &[Row]) -> Vec<usize> {
    let mut owner = vec![usize::MAX; structure.rows()];
    for (li, r) in rows.iter().enumerate() {
        for q in r.qp_rows() {
            owner[q] = li;
        }
    }
    structure.a_rowval.iter().map(|r| owner[*r]).collect()
}

/// Diagonal of `P`: each variable's regularization weight (slack weights are set per tick).
fn regularization(task: &Task, layout: &Layout, default: f64) -> Vec<f64> {
    let mut p = vec![0.0; layout.columns()];
    for (i, info) in task.graph().variables().iter().enumerate() {
        p[layout.column(i)] = info.weight.unwrap_or(default).max(0.0);
    }
    p
}
