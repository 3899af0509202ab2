//! Typed expression graphs with forward-mode automatic differentiation.
//!
//! A task's expressions live in one [`ExprGraph`] arena. Leaves are the robot's joint variables,
//! feature variables, the time variable, constants and input channels. An [`Evaluator`] computes,
//! in one forward pass, every needed node's value, its derivative with respect to every variable
//! and its partial time derivative.
//!
//! Derivative conventions (as in eTaSL): a rotation's derivative is its angular velocity in the
//! base frame (`Ṙ = [ω]× R`); a frame's is the derivative of its origin followed by that angular
//! velocity. Jacobians are therefore geometric, linear rows first, reference point at the frame
//! origin, base-frame axes (Pinocchio's `LOCAL_WORLD_ALIGNED`).
//!
//! Operations from outside the engine come in two forms: a [`ScalarFunction`] (scalars in, one
//! scalar out, its gradient) through [`ExprGraph::call`], and a [`Node`] (several typed inputs
//! and outputs, frames with their twist tangents included, and the Jacobian blocks between
//! them) through [`ExprGraph::node`]. See [`Node`] for the conventions.
//!
//! Built-in operations come in families (`ops/`: scalar arithmetic, selection, vectors,
//! rotations, frames, twists and wrenches, operations defined outside the engine, time
//! behaviour), each an enum that holds only non-node parameters; the operands of every node
//! are stored uniformly by the graph (`graph.rs`). A family's file holds its operations, their
//! builder methods on [`ExprGraph`] and their forward-mode evaluation, so adding an operation
//! to a family touches that file only: the operand walk, the dependency columns and the
//! storage plan (`eval/`) are derived from the operand list.

mod eval;
mod graph;
mod node;
mod ops;
pub(crate) mod profiles;
pub mod rounding;
pub mod so3;
pub mod spline;
mod value;

pub use eval::{Evaluator, InputError};
pub use graph::{
    AnyExpr, ExprGraph, ExprId, Frame, InputId, InputInfo, Rotation, Scalar, ScalarFunction, Twist,
    VarId, VarInfo, VarKind, Vector, Wrench,
};
pub use node::{JacobianBlock, Node, NodeError, NodeInputs, NodeOutputs};
pub use value::{Type, Value};
