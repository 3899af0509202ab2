//! The compiled controller and its tick.
//!
//! Compiling a [`Task`] fixes the row layout and the QP sparsity pattern. Each
//! [`Controller::tick`] evaluates the expression graph (values, Jacobians, ∂/∂t in one forward
//! pass), fills `H`, `A`, `L_A ≤ A x ≤ U_A` in place and solves one weighted QP for
//! `x = [q̇; χ̇_f; ε]` (seed 002, eqs. 10–13). A tick allocates nothing unless a monitor fires.
//!
//! Row formulas, for a row with value `e`, Jacobian row `J` and partial time derivative `e_t`:
//!
//! | constraint | equality | band `[lo, hi]` |
//! |---|---|---|
//! | (11) error, gain K | `J ẋ = −K e − e_t` | `K(lo − e) − e_t ≤ J ẋ ≤ K(hi − e) − e_t` |
//! | (12) velocity | `J ẋ = v − e_t` | `lo − e_t ≤ J ẋ ≤ hi − e_t` |
//! | (13) measurement, gain K | `J_m ẋ = −K (h − h*) − m_t` | `K(lo − h) − m_t ≤ J_m ẋ ≤ K(hi − h) − m_t` |
//!
//! A soft row gets one slack ε (`J ẋ − ε`), weighted in `H` by the constraint's weight; a hard
//! row has none. Every variable's velocity carries a regularization weight (default
//! [`ControllerSettings::default`]'s `1e-4`, as eTaSL's default regularization factor).

use crate::expr::{AnyExpr, Evaluator, ExprId, InputId, Scalar, Type, Value, VarId, VarKind};
use crate::solver::{ClarabelQp, QpError, QpSolver, QpStructure};
use crate::task::{ConstraintKind, MonitorAction, Priority, Target, Task};
use std::time::Instant;

/// Controller options.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerSettings {
    /// Regularization weight on every variable's velocity unless the variable sets its own.
    pub regularization: f64,
}

impl Default for ControllerSettings {
    fn default() -> Self {
        ControllerSettings {
            regularization: 1e-4,
        }
    }
}

/// A task that cannot be compiled.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CompileError {
    /// K ≤ 0 or not finite.
    #[error("constraint '{name}': the gain K must be positive and finite, got {gain}")]
    BadGain {
        /// Constraint.
        name: String,
        /// The gain.
        gain: f64,
    },
    /// A band with the wrong number of entries.
    #[error(
        "constraint '{name}': the band has {found} entries but the constraint has {expected} rows"
    )]
    BandShape {
        /// Constraint.
        name: String,
        /// Rows.
        expected: usize,
        /// Entries given.
        found: usize,
    },
    /// target_lower > target_upper.
    #[error(
        "constraint '{name}', row {row}: empty band, target_lower {lower} > target_upper {upper}"
    )]
    EmptyBand {
        /// Constraint.
        name: String,
        /// Row (0-based).
        row: usize,
        /// Lower end.
        lower: f64,
        /// Upper end.
        upper: f64,
    },
    /// A band end that is NaN.
    #[error("constraint '{name}', row {row}: a band end is NaN")]
    NanBand {
        /// Constraint.
        name: String,
        /// Row.
        row: usize,
    },
    /// The target's type doesn't fit the constraint.
    #[error("constraint '{name}': expected a {expected} target, found a {found}")]
    TargetType {
        /// Constraint.
        name: String,
        /// Needed type.
        expected: Type,
        /// Given type.
        found: Type,
    },
    /// Model and measurement row counts differ.
    #[error("constraint '{name}': the measurement has {rows} rows but the model's Jacobian has {model_rows}")]
    MeasurementShape {
        /// Constraint.
        name: String,
        /// Measurement rows.
        rows: usize,
        /// Model Jacobian rows.
        model_rows: usize,
    },
    /// A bound that can never be met.
    #[error("variable '{var}': {what}")]
    BadBound {
        /// Variable.
        var: String,
        /// Explanation.
        what: String,
    },
}

/// Why a tick produced no motion. After any of these the commanded velocities are all zero.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TickError {
    /// A value, Jacobian entry or time derivative of a constraint row is NaN or infinite.
    #[error("constraint '{constraint}', row {row}: {what} is not finite")]
    NonFinite {
        /// Constraint (or bound) name.
        constraint: String,
        /// Row.
        row: usize,
        /// What was not finite.
        what: &'static str,
    },
    /// A weight evaluated negative or non-finite.
    #[error("constraint '{constraint}': weight {weight} is negative or not finite")]
    BadWeight {
        /// Constraint.
        constraint: String,
        /// Its value.
        weight: f64,
    },
    /// A variable's position is NaN or infinite.
    #[error("variable '{var}': position {value} is not finite")]
    NonFinitePosition {
        /// Variable.
        var: String,
        /// The value.
        value: f64,
    },
    /// An input channel was given an unusable value.
    #[error("input '{input}': {reason}")]
    InvalidInput {
        /// Channel.
        input: String,
        /// Why.
        reason: String,
    },
    /// Limits and bounds of a variable contradict each other at this position.
    #[error("variable '{var}': bounds cannot be met, velocity must be ≥ {lower} and ≤ {upper} (position {position})")]
    InfeasibleBounds {
        /// Variable.
        var: String,
        /// Lowest allowed velocity.
        lower: f64,
        /// Highest allowed velocity.
        upper: f64,
        /// Current position.
        position: f64,
    },
    /// The QP solver failed (infeasible hard constraints, iteration limit, numerical trouble).
    #[error(transparent)]
    Qp(#[from] QpError),
}

/// Wall-clock time of the phases of one tick, in nanoseconds.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct TickTiming {
    /// Graph evaluation.
    pub evaluate_ns: u64,
    /// Filling H, A and the bounds.
    pub assemble_ns: u64,
    /// The QP solve.
    pub solve_ns: u64,
}

/// What a tick observed besides the velocities.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TickReport {
    /// Names of event monitors that fired.
    pub events: Vec<String>,
    /// Name of the exit monitor that fired, if any.
    pub exit: Option<String>,
    /// Phase timings.
    pub timing: TickTiming,
    /// Whether this tick got as far as evaluating the expressions. When false (a non-finite
    /// position or time, an invalid input), [`Controller::value`] still shows the last
    /// evaluated tick, which a recorder should not present as this tick's.
    pub evaluated: bool,
}

/// A scalar taken from a node: (node, its type, component).
type Source = (ExprId, Type, usize);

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

/// Where the value of a structural nonzero of `A` comes from.
#[derive(Copy, Clone, Debug)]
enum Nz {
    /// `sign ×` an entry of the evaluator's derivative storage.
    Tangent(usize, f64),
    /// A constant (slack coefficients, bound rows).
    Const(f64),
}

#[derive(Clone, Debug)]
struct Row {
    constraint: usize,
    row: usize,
    /// Index of ∂/∂t of the Jacobian source in the tangent data.
    time_index: usize,
    /// Value source (e, h ⊖ h*, or the target velocity), index into the value data.
    value_index: Option<usize>,
    gain: Option<f64>,
    equality: bool,
    lower: Option<f64>,
    upper: Option<f64>,
    eq_row: Option<usize>,
    ub_row: Option<usize>,
    lb_row: Option<usize>,
}

#[derive(Clone, Debug)]
struct BoxRow {
    var: usize,
    position: Option<(f64, f64)>,
    lower: Option<f64>,
    upper: Option<f64>,
    ub_row: Option<usize>,
    lb_row: Option<usize>,
}

#[derive(Clone, Debug)]
struct SlackWeight {
    constraint: usize,
    weight: Scalar,
    xcol: usize,
}

/// A compiled task: evaluator, row layout, QP structure and solver.
#[derive(Debug)]
pub struct Controller {
    task: Task,
    eval: Evaluator,
    xcol: Vec<usize>,
    rows: Vec<Row>,
    boxes: Vec<BoxRow>,
    slacks: Vec<SlackWeight>,
    structure: QpStructure,
    nz: Vec<Nz>,
    nz_row: Vec<usize>,
    p: Vec<f64>,
    a: Vec<f64>,
    b: Vec<f64>,
    x: Vec<f64>,
    qp: ClarabelQp,
    velocities: Vec<f64>,
    invalid_inputs: Vec<Option<String>>,
    monitor_inside: Vec<bool>,
    report: TickReport,
    limit_gain: f64,
    limit_margin: f64,
}

/// Builder of the QP rows during compilation.
struct RowBuilder {
    eq: Vec<Vec<(usize, Nz)>>,
    ineq: Vec<Vec<(usize, Nz)>>,
}

impl RowBuilder {
    /// Adds a row and returns its provisional index (equalities and inequalities apart).
    fn push(&mut self, equality: bool, entries: Vec<(usize, Nz)>) -> usize {
        let list = if equality {
            &mut self.eq
        } else {
            &mut self.ineq
        };
        list.push(entries);
        list.len() - 1
    }
}

fn negate(entries: &[(usize, Nz)]) -> Vec<(usize, Nz)> {
    entries
        .iter()
        .map(|(c, nz)| {
            let nz = match *nz {
                Nz::Tangent(i, s) => Nz::Tangent(i, -s),
                Nz::Const(v) => Nz::Const(-v),
            };
            (*c, nz)
        })
        .collect()
}

impl Controller {
    /// Compiles a task.
    pub fn new(task: Task, settings: &ControllerSettings) -> Result<Controller, CompileError> {
        let mut task = task;
        let nvars = task.graph.variables().len();
        // Decision vector [q̇; χ̇_f; ε]: joints first, then features, in declaration order.
        let mut xcol = vec![0; nvars];
        let mut next = 0;
        for kind in [VarKind::Joint, VarKind::Feature] {
            for (i, v) in task.graph.variables().iter().enumerate() {
                if v.kind == kind {
                    xcol[i] = next;
                    next += 1;
                }
            }
        }

        // Expand constraints into scalar rows (sources in the graph).
        struct Pending {
            constraint: usize,
            row: usize,
            jac: Source,
            value: Option<Source>,
            gain: Option<f64>,
            equality: bool,
            lower: Option<f64>,
            upper: Option<f64>,
            soft: bool,
        }
        let mut pending = Vec::new();
        let mut roots: Vec<ExprId> = Vec::new();
        let constraints = task.constraints.clone();
        for (ci, c) in constraints.iter().enumerate() {
            let name = &c.name;
            let gain = match &c.kind {
                ConstraintKind::Error { gain, .. } | ConstraintKind::Measurement { gain, .. } => {
                    if !(gain.is_finite() && *gain > 0.0) {
                        return Err(CompileError::BadGain {
                            name: name.clone(),
                            gain: *gain,
                        });
                    }
                    Some(*gain)
                }
                ConstraintKind::Velocity { .. } => None,
            };
            let g = &mut task.graph;
            // (jacobian sources, value sources)
            let (jacs, values): (Vec<Source>, Vec<Option<Source>>) = match &c.kind {
                ConstraintKind::Error { expr, .. } => {
                    let e = match &c.target {
                        Target::Equal(t) => {
                            g.difference(*expr, *t)
                                .ok_or_else(|| CompileError::TargetType {
                                    name: name.clone(),
                                    expected: expr.ty(),
                                    found: t.ty(),
                                })?
                        }
                        _ => *expr,
                    };
                    let rows = g.error_rows(e);
                    let src: Vec<_> = rows.iter().map(|s| (s.id(), Type::Scalar, 0)).collect();
                    (src.clone(), src.into_iter().map(Some).collect())
                }
                ConstraintKind::Velocity { expr } => {
                    let n = expr.ty().tangent_len();
                    let jac: Vec<_> = (0..n).map(|k| (expr.id(), expr.ty(), k)).collect();
                    let values = match &c.target {
                        Target::Equal(v) => {
                            let expected = match expr.ty() {
                                Type::Scalar => Type::Scalar,
                                Type::Vector | Type::Rotation => Type::Vector,
                                Type::Frame | Type::Twist => Type::Twist,
                                Type::Wrench => Type::Wrench,
                            };
                            if v.ty() != expected {
                                return Err(CompileError::TargetType {
                                    name: name.clone(),
                                    expected,
                                    found: v.ty(),
                                });
                            }
                            (0..n).map(|k| Some((v.id(), v.ty(), k))).collect()
                        }
                        _ => vec![None; n],
                    };
                    (jac, values)
                }
                ConstraintKind::Measurement {
                    model, measurement, ..
                } => {
                    let h = match &c.target {
                        Target::Equal(t) => g.difference(*measurement, *t).ok_or_else(|| {
                            CompileError::TargetType {
                                name: name.clone(),
                                expected: measurement.ty(),
                                found: t.ty(),
                            }
                        })?,
                        _ => *measurement,
                    };
                    let rows = g.error_rows(h);
                    let model_rows = model.ty().tangent_len();
                    if rows.len() != model_rows {
                        return Err(CompileError::MeasurementShape {
                            name: name.clone(),
                            rows: rows.len(),
                            model_rows,
                        });
                    }
                    let jac = (0..model_rows)
                        .map(|k| (model.id(), model.ty(), k))
                        .collect();
                    let values = rows
                        .iter()
                        .map(|s| Some((s.id(), Type::Scalar, 0)))
                        .collect();
                    (jac, values)
                }
            };
            let n = jacs.len();
            let (lower, upper, equality) = match &c.target {
                Target::Band { lower, upper } => {
                    for side in [lower, upper] {
                        if side.len() != n {
                            return Err(CompileError::BandShape {
                                name: name.clone(),
                                expected: n,
                                found: side.len(),
                            });
                        }
                    }
                    for k in 0..n {
                        if lower[k].is_some_and(f64::is_nan) || upper[k].is_some_and(f64::is_nan) {
                            return Err(CompileError::NanBand {
                                name: name.clone(),
                                row: k,
                            });
                        }
                        if let (Some(l), Some(u)) = (lower[k], upper[k]) {
                            if l > u {
                                return Err(CompileError::EmptyBand {
                                    name: name.clone(),
                                    row: k,
                                    lower: l,
                                    upper: u,
                                });
                            }
                        }
                    }
                    (lower.clone(), upper.clone(), false)
                }
                _ => (vec![None; n], vec![None; n], true),
            };
            for k in 0..n {
                // Infinite band ends mean "open"; the QP never sees them.
                let finite = |x: Option<f64>| x.filter(|v| v.is_finite());
                let (lo, hi) = (finite(lower[k]), finite(upper[k]));
                if !equality && lo.is_none() && hi.is_none() {
                    continue;
                }
                roots.push(jacs[k].0);
                if let Some(v) = values[k] {
                    roots.push(v.0);
                }
                pending.push(Pending {
                    constraint: ci,
                    row: k,
                    jac: jacs[k],
                    value: values[k],
                    gain,
                    equality,
                    lower: lo,
                    upper: hi,
                    soft: c.priority == Priority::Soft,
                });
            }
            roots.push(c.weight.id());
        }
        for m in &task.monitors {
            roots.push(m.expr.id());
        }
        for o in &task.outputs {
            roots.push(o.expr.id());
        }
        for v in 0..nvars {
            roots.push(task.graph.variable(VarId(v as u32)).id());
        }
        let eval = Evaluator::new(&task.graph, &roots);
        let tcol = eval.time_column();

        // Slack columns follow the variables; one per soft row.
        let mut slacks = Vec::new();
        let mut builder = RowBuilder {
            eq: Vec::new(),
            ineq: Vec::new(),
        };
        let mut rows = Vec::new();
        let mut ncols = nvars;
        for p in &pending {
            let (id, ty, comp) = p.jac;
            let mut entries: Vec<(usize, Nz)> = eval
                .dependencies(id)
                .iter()
                .filter(|&&c| (c as usize) < nvars)
                .map(|&c| {
                    let c = c as usize;
                    (
                        xcol[c],
                        Nz::Tangent(eval.tangent_index(id, ty, c) + comp, 1.0),
                    )
                })
                .collect();
            if p.soft {
                slacks.push(SlackWeight {
                    constraint: p.constraint,
                    weight: constraints[p.constraint].weight,
                    xcol: ncols,
                });
                entries.push((ncols, Nz::Const(-1.0)));
                ncols += 1;
            }
            let mut row = Row {
                constraint: p.constraint,
                row: p.row,
                time_index: eval.tangent_index(id, ty, tcol) + comp,
                value_index: p.value.map(|(vid, _, k)| eval.value_index(vid) + k),
                gain: p.gain,
                equality: p.equality,
                lower: p.lower,
                upper: p.upper,
                eq_row: None,
                ub_row: None,
                lb_row: None,
            };
            if p.equality {
                row.eq_row = Some(builder.push(true, entries));
            } else {
                if p.upper.is_some() {
                    row.ub_row = Some(builder.push(false, entries.clone()));
                }
                if p.lower.is_some() {
                    row.lb_row = Some(builder.push(false, negate(&entries)));
                }
            }
            rows.push(row);
        }

        // Box rows: URDF limits and velocity bounds, one pair per variable.
        let mut boxes = Vec::new();
        for (i, info) in task.graph.variables().iter().enumerate() {
            let mut position = None;
            let (mut lower, mut upper): (Option<f64>, Option<f64>) = (None, None);
            if info.kind == VarKind::Joint {
                if task.limits.position {
                    if let Some((lo, hi)) = info.position_limits {
                        let m = task.limits.margin;
                        if !(lo.is_finite() && hi.is_finite()) || lo + m > hi - m {
                            return Err(CompileError::BadBound {
                                var: info.name.clone(),
                                what: format!(
                                    "position limits [{lo}, {hi}] with margin {m} leave no room"
                                ),
                            });
                        }
                        position = Some((lo, hi));
                    }
                }
                if task.limits.velocity {
                    if let Some(v) = info.velocity_limit.filter(|v| v.is_finite() && *v > 0.0) {
                        lower = Some(-v);
                        upper = Some(v);
                    }
                }
            }
            for b in task.velocity_bounds.iter().filter(|b| b.var.index() == i) {
                if let Some(l) = b.lower.filter(|x| x.is_finite()) {
                    lower = Some(lower.map_or(l, |x| x.max(l)));
                }
                if let Some(u) = b.upper.filter(|x| x.is_finite()) {
                    upper = Some(upper.map_or(u, |x| x.min(u)));
                }
                if b.lower.is_some_and(f64::is_nan) || b.upper.is_some_and(f64::is_nan) {
                    return Err(CompileError::BadBound {
                        var: info.name.clone(),
                        what: "a velocity bound is NaN".into(),
                    });
                }
            }
            if let (Some(l), Some(u)) = (lower, upper) {
                if l > u {
                    return Err(CompileError::BadBound {
                        var: info.name.clone(),
                        what: format!("velocity bounds are empty: lower {l} > upper {u}"),
                    });
                }
            }
            if position.is_none() && lower.is_none() && upper.is_none() {
                continue;
            }
            let entry = vec![(xcol[i], Nz::Const(1.0))];
            let ub_row =
                (position.is_some() || upper.is_some()).then(|| builder.push(false, entry.clone()));
            let lb_row = (position.is_some() || lower.is_some())
                .then(|| builder.push(false, negate(&entry)));
            boxes.push(BoxRow {
                var: i,
                position,
                lower,
                upper,
                ub_row,
                lb_row,
            });
        }

        // Equalities first, then inequalities; then compressed columns.
        let n_eq = builder.eq.len();
        let n_ineq = builder.ineq.len();
        let shift = |r: Option<usize>| r.map(|r| r + n_eq);
        for r in &mut rows {
            r.ub_row = shift(r.ub_row);
            r.lb_row = shift(r.lb_row);
        }
        for b in &mut boxes {
            b.ub_row = shift(b.ub_row);
            b.lb_row = shift(b.lb_row);
        }
        let mut by_col: Vec<Vec<(usize, Nz)>> = vec![Vec::new(); ncols];
        for (r, entries) in builder.eq.iter().chain(builder.ineq.iter()).enumerate() {
            for (c, nz) in entries {
                by_col[*c].push((r, *nz));
            }
        }
        let mut a_colptr = vec![0];
        let mut a_rowval = Vec::new();
        let mut nz = Vec::new();
        for col in &mut by_col {
            col.sort_by_key(|(r, _)| *r);
            for (r, v) in col.iter() {
                a_rowval.push(*r);
                nz.push(*v);
            }
            a_colptr.push(a_rowval.len());
        }
        let structure = QpStructure {
            nx: ncols,
            n_eq,
            n_ineq,
            a_colptr,
            a_rowval,
        };
        // Row of each nonzero back to its constraint, for error messages.
        let mut qp_row_owner = vec![usize::MAX; n_eq + n_ineq];
        for (li, r) in rows.iter().enumerate() {
            for q in [r.eq_row, r.ub_row, r.lb_row].into_iter().flatten() {
                qp_row_owner[q] = li;
            }
        }
        let nz_row = structure
            .a_rowval
            .iter()
            .map(|r| qp_row_owner[*r])
            .collect();
        let mut p = vec![0.0; ncols];
        for (i, info) in task.graph.variables().iter().enumerate() {
            p[xcol[i]] = info.weight.unwrap_or(settings.regularization).max(0.0);
        }
        let nnz = structure.nnz();
        let nrows = structure.rows();
        let n_inputs = task.graph.inputs().len();
        let n_monitors = task.monitors.len();
        let limit_gain = task.limits.gain;
        let limit_margin = task.limits.margin;
        Ok(Controller {
            qp: ClarabelQp::new(structure.clone()),
            task,
            eval,
            xcol,
            rows,
            boxes,
            slacks,
            structure,
            nz,
            nz_row,
            p,
            a: vec![0.0; nnz],
            b: vec![0.0; nrows],
            x: vec![0.0; ncols],
            velocities: vec![0.0; nvars],
            invalid_inputs: vec![None; n_inputs],
            monitor_inside: vec![true; n_monitors],
            report: TickReport::default(),
            limit_gain,
            limit_margin,
        })
    }

    /// The compiled task.
    pub fn task(&self) -> &Task {
        &self.task
    }

    /// Current positions, one per variable.
    pub fn positions(&self) -> &[f64] {
        self.eval.positions()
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
        match self.eval.set_input(&self.task.graph, i, &value) {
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
            input: self.task.graph.inputs()[i.index()].name.clone(),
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
            .set_input_jacobian(&self.task.graph, i, jacobian)
            .map_err(|e| self.input_error(i, e.to_string()))
    }

    /// Velocities commanded by the last tick, one per variable (all zero after a failed tick).
    pub fn velocities(&self) -> &[f64] {
        &self.velocities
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
        self.xcol[v.index()]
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
            if only.is_some_and(|k| self.task.graph.variables()[i].kind != k) {
                continue;
            }
            let x = self.eval.positions()[i] + dt * self.velocities[i];
            self.eval.set_position(VarId(i as u32), x);
        }
    }

    /// One control tick at time `t`: evaluate, assemble, solve. On any failure the commanded
    /// velocities are all zero and the error says why.
    pub fn tick(&mut self, t: f64) -> Result<&TickReport, TickError> {
        self.report.events.clear();
        self.report.exit = None;
        self.report.evaluated = false;
        match self.tick_inner(t) {
            Ok(()) => Ok(&self.report),
            Err(e) => {
                self.velocities.iter_mut().for_each(|v| *v = 0.0);
                self.x.iter_mut().for_each(|v| *v = 0.0);
                Err(e)
            }
        }
    }

    fn constraint_name(&self, li: usize) -> String {
        self.task.constraints[self.rows[li].constraint].name.clone()
    }

    fn tick_inner(&mut self, t: f64) -> Result<(), TickError> {
        let start = Instant::now();
        for (i, x) in self.eval.positions().iter().enumerate() {
            if !x.is_finite() {
                return Err(TickError::NonFinitePosition {
                    var: self.task.graph.variables()[i].name.clone(),
                    value: *x,
                });
            }
        }
        if let Some((i, reason)) = self
            .invalid_inputs
            .iter()
            .enumerate()
            .find_map(|(i, r)| r.as_ref().map(|r| (i, r)))
        {
            return Err(TickError::InvalidInput {
                input: self.task.graph.inputs()[i].name.clone(),
                reason: reason.clone(),
            });
        }
        if !t.is_finite() {
            return Err(TickError::InvalidInput {
                input: "time".into(),
                reason: format!("time {t} is not finite"),
            });
        }
        self.eval.evaluate(&self.task.graph, t);
        self.report.evaluated = true;
        let evaluated = Instant::now();

        // Monitors see this tick's values whatever the solver does.
        for (k, m) in self.task.monitors.iter().enumerate() {
            let v = self.eval.scalar(m.expr);
            let inside = m.lower.is_none_or(|l| v >= l) && m.upper.is_none_or(|u| v <= u);
            if self.monitor_inside[k] && !inside {
                match &m.action {
                    MonitorAction::Exit => {
                        if self.report.exit.is_none() {
                            self.report.exit = Some(m.name.clone());
                        }
                    }
                    MonitorAction::Event(name) => self.report.events.push(name.clone()),
                }
            }
            self.monitor_inside[k] = inside;
        }

        // H: slack weights.
        for s in &self.slacks {
            let w = self.eval.scalar(s.weight);
            if !(w.is_finite() && w >= 0.0) {
                return Err(TickError::BadWeight {
                    constraint: self.task.constraints[s.constraint].name.clone(),
                    weight: w,
                });
            }
            self.p[s.xcol] = w;
        }
        // A.
        let tangents = self.eval.tangent_data();
        for (k, nz) in self.nz.iter().enumerate() {
            let v = match *nz {
                Nz::Tangent(i, s) => s * tangents[i],
                Nz::Const(c) => c,
            };
            if !v.is_finite() {
                let li = self.nz_row[k];
                return Err(TickError::NonFinite {
                    constraint: self.constraint_name(li),
                    row: self.rows[li].row,
                    what: "a Jacobian entry",
                });
            }
            self.a[k] = v;
        }
        // Bounds of the constraint rows.
        let values = self.eval.value_data();
        for (li, r) in self.rows.iter().enumerate() {
            let e_t = tangents[r.time_index];
            let value = r.value_index.map(|i| values[i]);
            if !e_t.is_finite() || value.is_some_and(|v| !v.is_finite()) {
                return Err(TickError::NonFinite {
                    constraint: self.task.constraints[r.constraint].name.clone(),
                    row: self.rows[li].row,
                    what: if e_t.is_finite() {
                        "the value"
                    } else {
                        "the time derivative"
                    },
                });
            }
            let (lo, hi) = match r.gain {
                Some(k) => {
                    let e = value.unwrap_or(0.0);
                    if r.equality {
                        (Some(-k * e), Some(-k * e))
                    } else {
                        (r.lower.map(|l| k * (l - e)), r.upper.map(|u| k * (u - e)))
                    }
                }
                None => {
                    if r.equality {
                        let v = value.unwrap_or(0.0);
                        (Some(v), Some(v))
                    } else {
                        (r.lower, r.upper)
                    }
                }
            };
            if let Some(q) = r.eq_row {
                self.b[q] = lo.unwrap_or(0.0) - e_t;
            }
            if let (Some(q), Some(u)) = (r.ub_row, hi) {
                self.b[q] = u - e_t;
            }
            if let (Some(q), Some(l)) = (r.lb_row, lo) {
                self.b[q] = -(l - e_t);
            }
        }
        // Box rows.
        let positions = self.eval.positions();
        for bx in &self.boxes {
            let q = positions[bx.var];
            let (mut lo, mut hi) = (
                bx.lower.unwrap_or(f64::NEG_INFINITY),
                bx.upper.unwrap_or(f64::INFINITY),
            );
            if let Some((pl, pu)) = bx.position {
                lo = lo.max(self.limit_gain * (pl + self.limit_margin - q));
                hi = hi.min(self.limit_gain * (pu - self.limit_margin - q));
            }
            if lo > hi {
                return Err(TickError::InfeasibleBounds {
                    var: self.task.graph.variables()[bx.var].name.clone(),
                    lower: lo,
                    upper: hi,
                    position: q,
                });
            }
            if let Some(r) = bx.ub_row {
                self.b[r] = hi;
            }
            if let Some(r) = bx.lb_row {
                self.b[r] = -lo;
            }
        }
        let assembled = Instant::now();
        if self.structure.rows() == 0 {
            // Nothing constrains the motion: the minimizer of ½ xᵀ H x is x = 0.
            self.x.iter_mut().for_each(|v| *v = 0.0);
        } else {
            let x = self.qp.solve(&self.p, &self.a, &self.b)?;
            self.x.copy_from_slice(x);
        }
        for (i, v) in self.velocities.iter_mut().enumerate() {
            *v = self.x[self.xcol[i]];
        }
        let solved = Instant::now();
        self.report.timing = TickTiming {
            evaluate_ns: (evaluated - start).as_nanos() as u64,
            assemble_ns: (assembled - evaluated).as_nanos() as u64,
            solve_ns: (solved - assembled).as_nanos() as u64,
        };
        Ok(())
    }
}
