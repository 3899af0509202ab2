//! The built-in operations, one file per family. Each family file holds the family's
//! operations (an enum of their non-node parameters), the [`ExprGraph`](super::ExprGraph)
//! builder methods that make them and their forward-mode evaluation; the evaluator
//! (`super::eval`) dispatches a node to its family and knows nothing of the operations.
//!
//! | family | file | operations |
//! |---|---|---|
//! | leaves | `leaf.rs` | constants, variables, time, input channels |
//! | scalar arithmetic | `scalar.rs` | + − · / ^, atan2, elementary functions |
//! | selection | `select.rs` | min, max, saturate, conditional: one operand's value and derivative |
//! | vectors | `vector.rs` | make, coordinate, + −, scale, dot, cross, norm |
//! | rotations | `rotation.rs` | about a constant axis, quaternion, exp/log, compose, inverse, apply |
//! | frames | `frame.rs` | make, origin, rotation, compose, inverse, apply, turn about an axis, pose error |
//! | twists and wrenches | `screw.rs` | make, parts, change of reference point, rotation |
//! | defined outside the engine | `external.rs` | [`ScalarFunction`](super::ScalarFunction) calls (splines, learned models), user [`Node`](super::Node)s (geometry queries) and their outputs |
//! | time behaviour | `hold.rs` | make_constant, initial_value, latched_on |
//!
//! Every operation's operands are stored by the graph, in the order its evaluation reads
//! them, so the operand walk, the derivative columns and the storage plan are derived from
//! the operand list. A new operation of an existing family is its variant, its builder
//! method and its evaluation arm, all in the family's file; a new family is a file, a
//! variant of [`Op`] and one arm in `Evaluator::evaluate`.

pub(crate) mod external;
pub(crate) mod frame;
pub(crate) mod hold;
pub(crate) mod leaf;
pub(crate) mod rotation;
pub(crate) mod scalar;
pub(crate) mod screw;
pub(crate) mod select;
pub(crate) mod vector;

use super::graph::{ExprId, InputId, VarId};
pub(crate) use frame::FrameOp;
pub(crate) use hold::HoldOp;
pub(crate) use rotation::RotationOp;
pub(crate) use scalar::ScalarOp;
pub(crate) use screw::ScrewOp;
pub(crate) use select::SelectOp;
pub(crate) use vector::VectorOp;

/// Operations, by family. An operation holds only its non-node parameters; its operands
/// (other nodes) are stored uniformly in the graph and always have smaller indices than the
/// node itself.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Op {
    /// A constant's value, as bits (so that the operation can be hashed).
    Const(Box<[u64]>),
    Var(VarId),
    Time,
    Input(InputId),
    Scalar(ScalarOp),
    Select(SelectOp),
    Vector(VectorOp),
    Rotation(RotationOp),
    Frame(FrameOp),
    /// Twists and wrenches, which share the 6-number layout.
    Screw(ScrewOp),
    /// A registered [`ScalarFunction`](super::ScalarFunction); operands: its arguments.
    Call(u32),
    /// One evaluation of the registered [`Node`](super::Node) at this index; operands: its
    /// inputs. Its storage holds every output, concatenated (see `NodeLayout`).
    Node(u32),
    /// Output `index` of the [`Op::Node`] that is the only operand.
    Output(u16),
    Hold(HoldOp),
}

impl Op {
    /// The operands whose derivatives flow into this node's derivative: all of them, except
    /// where the operation says otherwise. Leaves (variables, time, inputs) have no operands
    /// and their own columns, set by the evaluator.
    pub(crate) fn differentiated<'a>(&self, operands: &'a [ExprId]) -> &'a [ExprId] {
        match self {
            Op::Select(op) => op.differentiated(operands),
            // Held values have zero derivatives.
            Op::Hold(_) => &[],
            _ => operands,
        }
    }

    /// Whether the node's value can change while its operands' values do not: the leaves
    /// that vary, and operations defined outside the engine (which may keep state or read the
    /// clock). Every other node of constant operands is computed once, at construction.
    pub(crate) fn varies(&self) -> bool {
        matches!(
            self,
            Op::Var(_) | Op::Time | Op::Input(_) | Op::Call(_) | Op::Node(_) | Op::Output(_)
        )
    }

    /// The constant unit axis (its bits) of a turn about one, whose skew matrices the
    /// evaluator computes once, at construction.
    pub(crate) fn const_axis(&self) -> Option<&[u64; 3]> {
        match self {
            Op::Rotation(RotationOp::AxisConst(a)) | Op::Frame(FrameOp::RotAxis(a)) => Some(a),
            _ => None,
        }
    }
}
