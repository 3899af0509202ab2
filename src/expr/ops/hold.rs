//! Time behaviour: values held with zero derivatives (eTaSL's `make_constant`,
//! `initial_value`, and `latched_on`, which takes its value again on an event).

use super::Op;
use crate::expr::eval::Operands;
use crate::expr::graph::{AnyExpr, ExprGraph};

/// Operations holding their operand's value, with zero derivatives.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(crate) enum HoldOp {
    /// The operand's value now.
    MakeConstant,
    /// The operand's value at the first evaluation.
    InitialValue,
    /// Like [`HoldOp::InitialValue`], and taken again at the next evaluation after each
    /// firing of the event at this index of [`ExprGraph::latch_events`] (a tare on command).
    LatchOn(u32),
}

impl ExprGraph {
    fn hold(&mut self, op: HoldOp, e: AnyExpr) -> AnyExpr {
        let id = self.push(Op::Hold(op), e.ty(), &[e.id()]);
        AnyExpr::from_id(e.ty(), id)
    }

    /// The value of `e` now, with zero derivatives (eTaSL's `make_constant`).
    pub fn make_constant(&mut self, e: AnyExpr) -> AnyExpr {
        self.hold(HoldOp::MakeConstant, e)
    }
    /// The value of `e` at the first tick, held afterwards, with zero derivatives.
    pub fn initial_value(&mut self, e: AnyExpr) -> AnyExpr {
        self.hold(HoldOp::InitialValue, e)
    }

    /// The value of `e` at the first tick, held, and taken again at the evaluation after each
    /// firing of the event `event` (a monitor's `event NAME`); zero derivatives.
    pub(crate) fn latched_on(&mut self, e: AnyExpr, event: &str) -> AnyExpr {
        let k = match self.latch_events.iter().position(|n| n == event) {
            Some(k) => k,
            None => {
                self.latch_events.push(event.to_string());
                self.latch_events.len() - 1
            }
        };
        self.hold(HoldOp::LatchOn(k as u32), e)
    }

    /// The events that re-take [`latched_on`](Self::latched_on) values, by index.
    pub(crate) fn latch_events(&self) -> &[String] {
        &self.latch_events
    }
}

impl HoldOp {
    /// Evaluates the node: its value into `out` unless it is `latched` (its derivatives are
    /// zero: it has no columns).
    #[inline(always)]
    pub(crate) fn eval(&self, arg: &Operands<'_>, out: &mut [f64], latched: &mut bool) {
        let [a] = arg.refs();
        match self {
            HoldOp::MakeConstant => out.copy_from_slice(arg.val(*a)),
            HoldOp::InitialValue | HoldOp::LatchOn(_) => {
                if !*latched {
                    out.copy_from_slice(arg.val(*a));
                    *latched = true;
                }
            }
        }
    }
}
