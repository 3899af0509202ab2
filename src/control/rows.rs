//! The constraint rows of seed 002, eqs. (11)–(13), and their bounds.
//!
//! For a row with value `e`, Jacobian row `J` and partial time derivative `e_t`:
//!
//! | constraint | equality | band `[lo, hi]` |
//! |---|---|---|
//! | (11) error, gain K | `J ẋ = −K e − e_t` | `K(lo − e) − e_t ≤ J ẋ ≤ K(hi − e) − e_t` |
//! | (12) velocity | `J ẋ = v − e_t` | `lo − e_t ≤ J ẋ ≤ hi − e_t` |
//! | (13) measurement, gain K | `J_m ẋ = −K (h − h*) − m_t` | `K(lo − h) − m_t ≤ J_m ẋ ≤ K(hi − h) − m_t` |
//!
//! A soft row gets one slack column ε (`J ẋ − ε`); a hard row has none.

use super::assembly::{negate, Nz, RowBuilder};
use super::layout::Layout;
use crate::expr::{Evaluator, ExprId, Scalar, Type};
use crate::task::{ConstraintKind, Priority, Target, Task};

/// A scalar taken from a node: (node, its type, component).
type Source = (ExprId, Type, usize);

/// A constraint row before the evaluator exists: where its Jacobian and value come from.
pub(crate) struct RowSpec {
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

/// Expands the task's constraints into scalar rows and appends to `roots` the nodes the
/// evaluator must compute for them (each kept row's Jacobian and value source, then each
/// constraint's weight). The task is valid, so every target difference exists.
pub(crate) fn expand(task: &mut Task, roots: &mut Vec<ExprId>) -> Vec<RowSpec> {
    let mut specs = Vec::new();
    let constraints = task.constraints().to_vec();
    for (ci, c) in constraints.iter().enumerate() {
        let g = task.graph_mut();
        // The rows of `e ⊖ t` (of `e` without a target).
        let rows = |g: &mut crate::expr::ExprGraph, e, t: Option<&crate::expr::AnyExpr>| {
            let components = match t {
                Some(t) => g
                    .difference_components(e, *t)
                    .expect("Constraint::new checked that the target has the expression's type"),
                None => g.error_components(e),
            };
            components
                .iter()
                .map(|(e, k)| (e.id(), e.ty(), *k))
                .collect::<Vec<Source>>()
        };
        // (Jacobian sources, value sources), one of each per row.
        let (jacs, values): (Vec<Source>, Vec<Option<Source>>) = match c.kind() {
            ConstraintKind::Error { expr, .. } => {
                let src = match c.target() {
                    Target::Equal(t) => rows(g, *expr, Some(t)),
                    _ => rows(g, *expr, None),
                };
                (src.clone(), src.into_iter().map(Some).collect())
            }
            ConstraintKind::Velocity { expr } => {
                let n = expr.ty().tangent_len();
                let jac = (0..n).map(|k| (expr.id(), expr.ty(), k)).collect();
                let values = match c.target() {
                    Target::Equal(v) => (0..n).map(|k| Some((v.id(), v.ty(), k))).collect(),
                    _ => vec![None; n],
                };
                (jac, values)
            }
            ConstraintKind::Measurement {
                model, measurement, ..
            } => {
                let h = match c.target() {
                    Target::Equal(t) => rows(g, *measurement, Some(t)),
                    _ => rows(g, *measurement, None),
                };
                let values = h.into_iter().map(Some).collect();
                let jac = (0..model.ty().tangent_len())
                    .map(|k| (model.id(), model.ty(), k))
                    .collect();
                (jac, values)
            }
        };
        let n = jacs.len();
        let (lower, upper, equality) = match c.target() {
            Target::Band { lower, upper } => (lower.clone(), upper.clone(), false),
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
            specs.push(RowSpec {
                constraint: ci,
                row: k,
                jac: jacs[k],
                value: values[k],
                gain: c.gain(),
                equality,
                lower: lo,
                upper: hi,
                soft: c.priority() == Priority::Soft,
            });
        }
        roots.push(c.weight().id());
    }
    specs
}

/// A compiled constraint row: where its numbers are in the evaluator and which QP rows it
/// fills.
#[derive(Clone, Debug)]
pub(crate) struct Row {
    /// Index of the constraint in the task.
    pub(crate) constraint: usize,
    /// Row within the constraint.
    pub(crate) row: usize,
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
    /// The slack column of a soft row.
    pub(crate) slack: Option<usize>,
    /// Whether the row's Jacobian has a joint column: only such rows are the robot's task
    /// error in the singularity-robust damping (a row on feature variables alone, such as
    /// ξ̇ = ξ̇_f, asks nothing of the joints).
    pub(crate) moves_joints: bool,
}

/// The slack weight of one soft row: its column of `P` takes the constraint's weight.
#[derive(Clone, Debug)]
pub(crate) struct SlackWeight {
    /// Index of the constraint in the task.
    pub(crate) constraint: usize,
    /// The weight expression.
    pub(crate) weight: Scalar,
    /// The slack's column.
    pub(crate) column: usize,
}

/// Why a row's bounds cannot be formed this tick.
pub(crate) enum RowFault {
    /// The value is not finite.
    Value,
    /// ∂/∂t is not finite.
    TimeDerivative,
}

impl RowFault {
    /// What was not finite, for [`TickError::NonFinite`](super::TickError::NonFinite).
    pub(crate) fn what(&self) -> &'static str {
        match self {
            RowFault::Value => "the value",
            RowFault::TimeDerivative => "the time derivative",
        }
    }
}

/// Makes the QP rows of every spec: the Jacobian entries of `A` (with a slack column for a
/// soft row), an equality row or one inequality row per finite band end.
pub(crate) fn build(
    specs: &[RowSpec],
    task: &Task,
    eval: &Evaluator,
    layout: &mut Layout,
    builder: &mut RowBuilder,
) -> (Vec<Row>, Vec<SlackWeight>) {
    let nvars = layout.variables();
    let tcol = eval.time_column();
    let mut rows = Vec::new();
    let mut slacks = Vec::new();
    for p in specs {
        let (id, ty, comp) = p.jac;
        let mut entries: Vec<(usize, Nz)> = eval
            .dependencies(id)
            .iter()
            .filter(|&&c| (c as usize) < nvars)
            .map(|&c| {
                let c = c as usize;
                (
                    layout.column(c),
                    Nz::Tangent(eval.tangent_index(id, ty, c) + comp, 1.0),
                )
            })
            .collect();
        let moves_joints = eval.dependencies(id).iter().any(|&c| {
            (c as usize) < nvars
                && task.graph().variables()[c as usize].kind == crate::expr::VarKind::Joint
        });
        let mut slack = None;
        if p.soft {
            let column = layout.add_slack();
            slack = Some(column);
            slacks.push(SlackWeight {
                constraint: p.constraint,
                weight: task.constraints()[p.constraint].weight(),
                column,
            });
            entries.push((column, Nz::Const(-1.0)));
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
            slack,
            moves_joints,
        };
        if p.equality {
            row.eq_row = Some(builder.push_eq(entries));
        } else {
            if p.upper.is_some() {
                row.ub_row = Some(builder.push_ineq(entries.clone()));
            }
            if p.lower.is_some() {
                row.lb_row = Some(builder.push_ineq(negate(&entries)));
            }
        }
        rows.push(row);
    }
    (rows, slacks)
}

impl Row {
    /// Moves the provisional inequality rows after the `n_eq` equalities.
    pub(crate) fn shift_inequalities(&mut self, n_eq: usize) {
        self.ub_row = self.ub_row.map(|r| r + n_eq);
        self.lb_row = self.lb_row.map(|r| r + n_eq);
    }

    /// The equality QP row, if the row is an equality.
    pub(crate) fn eq_row(&self) -> Option<usize> {
        self.eq_row
    }

    /// The upper and lower inequality QP rows of a band row.
    pub(crate) fn band_rows(&self) -> (Option<usize>, Option<usize>) {
        (self.ub_row, self.lb_row)
    }

    /// The QP rows this row fills.
    pub(crate) fn qp_rows(&self) -> impl Iterator<Item = usize> {
        [self.eq_row, self.ub_row, self.lb_row]
            .into_iter()
            .flatten()
    }

    /// The velocity `J ẋ` this row asks for once `b` is filled: the equality's right-hand
    /// side, or for a band the distance of 0 from it (0 inside).
    pub(crate) fn demand(&self, b: &[f64]) -> f64 {
        if let Some(q) = self.eq_row {
            return b[q];
        }
        let hi = self.ub_row.map_or(f64::INFINITY, |q| b[q]);
        let lo = self.lb_row.map_or(f64::NEG_INFINITY, |q| -b[q]);
        if hi < 0.0 {
            hi
        } else if lo > 0.0 {
            lo
        } else {
            0.0
        }
    }

    /// Writes this row's entries of `b` from the tick's values and tangents (table above).
    #[inline]
    /// The rows of `b` (and of `A`) this constraint row writes.
    pub(crate) fn b_rows(&self) -> impl Iterator<Item = usize> {
        [self.eq_row, self.ub_row, self.lb_row]
            .into_iter()
            .flatten()
    }

    pub(crate) fn fill_b(
        &self,
        values: &[f64],
        tangents: &[f64],
        b: &mut [f64],
    ) -> Result<(), RowFault> {
        let e_t = tangents[self.time_index];
        let value = self.value_index.map(|i| values[i]);
        if !e_t.is_finite() {
            return Err(RowFault::TimeDerivative);
        }
        if value.is_some_and(|v| !v.is_finite()) {
            return Err(RowFault::Value);
        }
        let (lo, hi) = match self.gain {
            Some(k) => {
                let e = value.unwrap_or(0.0);
                if self.equality {
                    (Some(-k * e), Some(-k * e))
                } else {
                    (
                        self.lower.map(|l| k * (l - e)),
                        self.upper.map(|u| k * (u - e)),
                    )
                }
            }
            None => {
                if self.equality {
                    let v = value.unwrap_or(0.0);
                    (Some(v), Some(v))
                } else {
                    (self.lower, self.upper)
                }
            }
        };
        if let Some(q) = self.eq_row {
            b[q] = lo.unwrap_or(0.0) - e_t;
        }
        if let (Some(q), Some(u)) = (self.ub_row, hi) {
            b[q] = u - e_t;
        }
        if let (Some(q), Some(l)) = (self.lb_row, lo) {
            b[q] = -(l - e_t);
        }
        Ok(())
    }
}
