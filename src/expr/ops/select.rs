//! Selections: operations whose value and derivative are those of one of their operands,
//! picked by the operands' values (min, max, saturate, conditional).

use super::Op;
use crate::expr::eval::Operands;
use crate::expr::graph::{AnyExpr, ExprGraph, ExprId, Scalar};

/// Operations that pass one operand through.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(crate) enum SelectOp {
    Min,
    Max,
    /// Operands: x, lo, hi.
    Saturate,
    /// Operands: condition, then, else (of any type, the node's).
    Conditional,
}

impl ExprGraph {
    /// min(a, b)
    pub fn min(&mut self, a: Scalar, b: Scalar) -> Scalar {
        self.s(Op::Select(SelectOp::Min), &[a.0, b.0])
    }
    /// max(a, b)
    pub fn max(&mut self, a: Scalar, b: Scalar) -> Scalar {
        self.s(Op::Select(SelectOp::Max), &[a.0, b.0])
    }
    /// x clamped to \[lo, hi\]; the derivative is zero where clamped.
    pub fn saturate(&mut self, x: Scalar, lo: Scalar, hi: Scalar) -> Scalar {
        self.s(Op::Select(SelectOp::Saturate), &[x.0, lo.0, hi.0])
    }
    /// `a` where `c ≥ 0`, else `b`. Returns `None` when `a` and `b` differ in type.
    pub fn conditional(&mut self, c: Scalar, a: AnyExpr, b: AnyExpr) -> Option<AnyExpr> {
        if a.ty() != b.ty() {
            return None;
        }
        let op = Op::Select(SelectOp::Conditional);
        let id = self.push(op, a.ty(), &[c.0, a.id(), b.id()]);
        Some(AnyExpr::from_id(a.ty(), id))
    }
}

impl SelectOp {
    /// See [`Op::differentiated`].
    pub(crate) fn differentiated<'a>(&self, operands: &'a [ExprId]) -> &'a [ExprId] {
        match self {
            // The condition only selects a branch (it may also be a branch itself).
            SelectOp::Conditional => &operands[1..],
            _ => operands,
        }
    }

    /// Evaluates the node: its value into `out`, its derivatives into `dt`.
    #[inline(always)]
    pub(crate) fn eval(&self, arg: &Operands<'_>, out: &mut [f64], dt: &mut [f64]) {
        let s = |a: ExprId| arg.s(a);
        let operands = arg.ids();
        match self {
            SelectOp::Min => {
                let [a, b] = arg.refs();
                let pick = if s(*a) <= s(*b) { 0 } else { 1 };
                out[0] = s(operands[pick]);
                arg.each_slot(|at, _| {
                    dt[at.slot] = arg.ts(pick, at);
                });
            }
            SelectOp::Max => {
                let [a, b] = arg.refs();
                let pick = if s(*a) >= s(*b) { 0 } else { 1 };
                out[0] = s(operands[pick]);
                arg.each_slot(|at, _| {
                    dt[at.slot] = arg.ts(pick, at);
                });
            }
            SelectOp::Saturate => {
                let [x, lo, hi] = arg.refs();
                let pick = if s(*x) < s(*lo) {
                    1
                } else if s(*x) > s(*hi) {
                    2
                } else {
                    0
                };
                out[0] = s(operands[pick]);
                arg.each_slot(|at, _| {
                    dt[at.slot] = arg.ts(pick, at);
                });
            }
            SelectOp::Conditional => {
                let [cond, _, _] = arg.refs();
                let pick = if s(*cond) >= 0.0 { 1 } else { 2 };
                out.copy_from_slice(arg.val(operands[pick]));
                let tl = arg.tangent_len();
                arg.each_slot(|at, _| {
                    dt[at.slot * tl..(at.slot + 1) * tl].copy_from_slice(arg.tan(pick, at));
                });
            }
        }
    }
}
