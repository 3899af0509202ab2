//! Forward-mode evaluation: every node's value, its derivative with respect to every variable
//! and its partial derivative with respect to time, in one pass over the arena.
//!
//! Each node's derivative with respect to one column (a variable, or time in the last column)
//! has [`Type::tangent_len`] numbers. Only the columns a node structurally depends on are
//! computed; the others stay zero from the allocation on, so a tick allocates nothing.
//!
//! This module holds the machinery, which knows no operation: where each node's values and
//! derivatives live (`columns.rs`, `blocks.rs`, built by `build.rs`) and what a node's
//! evaluation reads (`operands.rs`). The operations themselves are evaluated by their
//! families in `crate::expr::ops`, to which [`Evaluator::evaluate`] dispatches.

mod blocks;
mod build;
mod columns;
mod operands;

pub(crate) use operands::{axis_of, m3, put3, v3, Operands};

use super::graph::{AnyExpr, ExprGraph, ExprId, InputId, Scalar, VarId};
use super::ops::external::{self, Scratch};
use super::ops::leaf::InputStore;
use super::ops::rotation::AxisSkews;
use super::ops::{HoldOp, Op};
use super::value::{Type, Value};
use columns::{slot_of, Columns, Pieces, PIECE_OPERANDS};

/// Errors when feeding values into an evaluator.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InputError {
    /// The value's type differs from the channel's.
    #[error("input '{name}' expects a {expected}, got a {found}")]
    TypeMismatch {
        /// The channel.
        name: String,
        /// Declared type.
        expected: Type,
        /// Given type.
        found: Type,
    },
    /// A Jacobian has the wrong number of entries.
    #[error("input '{name}': Jacobian must have {expected} entries, got {found}")]
    JacobianShape {
        /// The channel.
        name: String,
        /// Expected entries.
        expected: usize,
        /// Given entries.
        found: usize,
    },
}

/// Values and derivatives of a graph's nodes, recomputed by [`Evaluator::evaluate`].
///
/// Storage follows the structure, not nodes × columns: a node stores derivatives only for
/// the columns it structurally depends on, and a column it does not depend on reads a shared
/// zero block. The derivatives of a node that is not a root are needed only until its last
/// consumer has been evaluated, so its storage is reused by later nodes (a serial chain of n
/// links then needs O(n) numbers, not O(n²)); only the roots' derivatives can be read after
/// [`evaluate`](Self::evaluate). Values are kept for every node.
#[derive(Clone, Debug)]
pub struct Evaluator {
    nvars: usize,
    /// The nodes a tick evaluates, in order (not constants, constant subgraphs, variables or
    /// time).
    order: Vec<u32>,
    /// Value index and variable (`usize::MAX` for time) of the variable and time nodes.
    leaves: Vec<(usize, usize)>,
    voff: Vec<usize>,
    /// Start of each node's derivative block in `tangents`.
    toff: Vec<usize>,
    /// Length of each node's derivative block (slots × tangent length).
    tlen: Vec<usize>,
    columns: Columns,
    pieces: Pieces,
    /// Tangent length of each node's first [`PIECE_OPERANDS`] operands (0 past the last).
    operand_tlen: Vec<[u8; PIECE_OPERANDS]>,
    axes: AxisSkews,
    /// Whether a node's derivatives survive the evaluation (roots, variables and time).
    retained: Vec<bool>,
    /// What the derivatives would take without reuse: the structural nonzeros' numbers.
    structural_len: usize,
    values: Vec<f64>,
    /// The zero block (`0..zero_len`) followed by the nodes' blocks.
    tangents: Vec<f64>,
    positions: Vec<f64>,
    inputs: InputStore,
    latched: Vec<bool>,
    scratch: Scratch,
}

impl Evaluator {
    /// An evaluator for every node of the graph (convenient in tests and tools).
    pub fn for_all(graph: &ExprGraph) -> Evaluator {
        let roots: Vec<ExprId> = (0..graph.nodes.len() as u32).map(ExprId).collect();
        Evaluator::new(graph, &roots)
    }

    /// Number of variables (Jacobian columns before the time column).
    pub fn num_variables(&self) -> usize {
        self.nvars
    }

    /// The column holding ∂/∂t.
    pub fn time_column(&self) -> usize {
        self.nvars
    }

    /// Current variable positions.
    pub fn positions(&self) -> &[f64] {
        &self.positions
    }

    /// Sets a variable's position for the next evaluation.
    pub fn set_position(&mut self, v: VarId, x: f64) {
        self.positions[v.index()] = x;
    }

    /// Sets every variable's position.
    pub fn set_positions(&mut self, x: &[f64]) {
        self.positions.copy_from_slice(x);
    }

    /// Sets an input channel's value.
    pub fn set_input(
        &mut self,
        graph: &ExprGraph,
        id: InputId,
        value: &Value,
    ) -> Result<(), InputError> {
        self.inputs.set(graph, id, value)
    }

    /// Sets an input channel's Jacobian: `tangent_len × (variables + 1)` numbers, column-major,
    /// the last column being ∂/∂t. Only the columns declared with the input are used.
    pub fn set_input_jacobian(
        &mut self,
        graph: &ExprGraph,
        id: InputId,
        jacobian: &[f64],
    ) -> Result<(), InputError> {
        self.inputs.set_jacobian(graph, id, jacobian)
    }

    /// Forgets latched `initial_value`s; they latch again at the next evaluation.
    pub fn reset_latches(&mut self) {
        self.latched.iter_mut().for_each(|l| *l = false);
    }

    /// Forgets the values latched on event `event` (an index of [`ExprGraph::latch_events`]);
    /// they are taken again at the next evaluation. Scans the graph: events are rare.
    pub(crate) fn relatch(&mut self, graph: &ExprGraph, event: usize) {
        for (i, node) in graph.nodes.iter().enumerate() {
            if node.op == Op::Hold(HoldOp::LatchOn(event as u32)) {
                self.latched[i] = false;
            }
        }
    }

    /// The raw flat value of a node (see [`Type::value_len`]).
    pub fn raw_value(&self, id: ExprId, ty: Type) -> &[f64] {
        &self.values[self.voff[id.index()]..self.voff[id.index()] + ty.value_len()]
    }

    /// The value of an expression at the last evaluation.
    pub fn value(&self, e: AnyExpr) -> Value {
        Value::read_from(e.ty(), self.raw_value(e.id(), e.ty()))
    }

    /// The value of a scalar at the last evaluation.
    pub fn scalar(&self, s: Scalar) -> f64 {
        self.values[self.voff[s.id().index()]]
    }

    /// Where a node's derivative with respect to column `col` is in
    /// [`tangent_data`](Self::tangent_data): its own block, or the shared zero block when the
    /// node does not depend on `col`.
    ///
    /// # Panics
    ///
    /// If `id` is not a root of this evaluator (its derivatives are not kept).
    pub(crate) fn tangent_index(&self, id: ExprId, ty: Type, col: usize) -> usize {
        let i = id.index();
        assert!(
            self.retained[i],
            "the derivatives of node {i} are not kept: it is not a root of this evaluator"
        );
        match slot_of(self.columns.of(i), col) {
            Some(k) => self.toff[i] + k * ty.tangent_len(),
            None => 0,
        }
    }

    /// The derivative of a root with respect to column `col` (a variable index, or
    /// [`time_column`](Self::time_column)).
    ///
    /// # Panics
    ///
    /// If `id` is not a root of this evaluator.
    pub fn tangent(&self, id: ExprId, ty: Type, col: usize) -> &[f64] {
        let o = self.tangent_index(id, ty, col);
        &self.tangents[o..o + ty.tangent_len()]
    }

    /// Every kept derivative, flat (see [`tangent_index`](Self::tangent_index)).
    pub(crate) fn tangent_data(&self) -> &[f64] {
        &self.tangents
    }

    /// Numbers held for derivatives: the zero block and every node's block, blocks of nodes
    /// that are not roots sharing storage once their consumers are done.
    pub fn storage_len(&self) -> usize {
        self.tangents.len()
    }

    /// Numbers the needed nodes' derivatives take without sharing: the sum over nodes of
    /// structural columns × tangent length.
    pub fn structural_len(&self) -> usize {
        self.structural_len
    }

    /// Index of a node's value in [`value_data`](Self::value_data).
    pub(crate) fn value_index(&self, id: ExprId) -> usize {
        self.voff[id.index()]
    }

    /// Every node's value, flat (see [`value_index`](Self::value_index)).
    pub(crate) fn value_data(&self) -> &[f64] {
        &self.values
    }

    /// The columns a needed node structurally depends on, ascending (time last, if
    /// present); empty for nodes this evaluator does not compute. Allocates.
    pub fn dependencies(&self, id: ExprId) -> Vec<u32> {
        self.columns
            .of(id.index())
            .iter()
            .flat_map(|r| r.start..r.end)
            .collect()
    }

    /// The Jacobian of an expression: `tangent_len × variables` (allocates; for tools and tests).
    pub fn jacobian(&self, e: AnyExpr) -> nalgebra::DMatrix<f64> {
        let t = e.ty().tangent_len();
        nalgebra::DMatrix::from_fn(t, self.nvars, |r, c| self.tangent(e.id(), e.ty(), c)[r])
    }

    /// The partial time derivative of an expression.
    pub fn time_derivative(&self, e: AnyExpr) -> Vec<f64> {
        self.tangent(e.id(), e.ty(), self.nvars).to_vec()
    }

    /// Evaluates every needed node at the current positions, time `t` and inputs: each node
    /// by its operation's family (`crate::expr::ops`), on its slice of the storage.
    #[allow(unsafe_code)]
    pub fn evaluate(&mut self, graph: &ExprGraph, t: f64) {
        let Evaluator {
            order,
            voff,
            toff,
            tlen,
            columns,
            pieces,
            operand_tlen,
            axes,
            leaves,
            values,
            tangents,
            positions,
            inputs,
            latched,
            scratch,
            ..
        } = self;
        for &(o, v) in leaves.iter() {
            values[o] = if v == usize::MAX { t } else { positions[v] };
        }
        let tsum = tangents.len();
        let (vbase, tbase) = (values.as_mut_ptr(), tangents.as_mut_ptr());
        for &i in order.iter() {
            let i = i as usize;
            let node = &graph.nodes[i];
            // SAFETY (both raw slices below, and the reads of `Operands`): `voff` is a prefix
            // sum over all nodes, so node `i`'s values `voff[i]..voff[i + 1]` lie inside
            // `values` and are disjoint from every other node's; operands have smaller
            // indices. `toff`/`tlen` come from the block planner, which gives a node a block
            // inside `tangents`, above the zero block, that no live operand's block overlaps
            // (`plan_is_valid` checks it in debug builds), and pieces only point into
            // operands' blocks or the zero block, which no node writes. So `out` and `dt`
            // alias nothing that is read while they live.
            let (vo, vn) = (voff[i], voff[i + 1] - voff[i]);
            let out: &mut [f64] = unsafe { std::slice::from_raw_parts_mut(vbase.add(vo), vn) };
            let (ti, len) = (toff[i], tlen[i]);
            debug_assert!(ti + len <= tsum);
            let dt: &mut [f64] = unsafe { std::slice::from_raw_parts_mut(tbase.add(ti), len) };
            let arg = Operands {
                i,
                ids: graph.operands(ExprId(i as u32)),
                tl: node.ty.tangent_len(),
                pieces: pieces.of(i),
                tk: operand_tlen[i],
                nodes: &graph.nodes,
                voff,
                toff,
                columns,
                vbase,
                tbase,
                tsum,
                own: ti,
                own_len: len,
            };
            match &node.op {
                // Set before the loop (leaves), or at construction (constants).
                Op::Const(_) | Op::Time | Op::Var(_) => {}
                Op::Input(k) => inputs.eval(*k, &arg, out, dt),
                Op::Scalar(op) => op.eval(&arg, out, dt),
                Op::Select(op) => op.eval(&arg, out, dt),
                Op::Vector(op) => op.eval(&arg, out, dt),
                Op::Rotation(op) => op.eval(&arg, axes, out, dt),
                Op::Frame(op) => op.eval(&arg, axes, out, dt),
                Op::Screw(op) => op.eval(&arg, out, dt),
                Op::Call(f) => external::call(&**graph.function(*f), &arg, scratch, out, dt),
                Op::Node(k) => external::node(graph.user_node(*k), &arg, scratch, out, dt),
                Op::Output(k) => external::output(graph, *k, &arg, out, dt),
                Op::Hold(op) => op.eval(&arg, out, &mut latched[i]),
            }
        }
    }
}
