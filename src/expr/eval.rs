//! Forward-mode evaluation: every node's value, its derivative with respect to every variable
//! and its partial derivative with respect to time, in one pass over the arena.
//!
//! Each node's derivative with respect to one column (a variable, or time in the last column)
//! has [`Type::tangent_len`] numbers. Only the columns a node structurally depends on are
//! computed; the others stay zero from the allocation on, so a tick allocates nothing.

use super::graph::{AnyExpr, ExprGraph, ExprId, InputId, Op, Scalar, VarId};
use super::node::{NodeInputs, NodeOutputs};
use super::so3;
use super::value::{Type, Value};
use nalgebra::{Matrix3, Vector3};
use std::ops::Range;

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

/// A run of consecutive columns `start..end` a node depends on; its derivatives for these
/// columns are stored from slot `slot` on (a node's slots count its columns in order).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct ColRange {
    start: u32,
    end: u32,
    slot: u32,
}

/// Operands whose derivative reads a [`Piece`] resolves in advance (every operation has at
/// most this many, except function calls and user nodes, which look their columns up).
const PIECE_OPERANDS: usize = 4;

/// A stretch of a node's own slots over which each operand's derivative is either stored
/// contiguously or zero, so that the evaluation walks it without looking columns up.
///
/// For `j < len`, the node's slot `slot + j` is column `col + j`, and operand `k`'s tangent
/// for it starts at `tangents[src[k] + j * stride[k]]` (the zero block when `stride[k]` is
/// zero). `src` is absolute: blocks are placed once, at construction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Piece {
    slot: u32,
    len: u32,
    col: u32,
    stride: [u32; PIECE_OPERANDS],
    /// `stride[k] != 0`: operand `k` has derivatives here.
    present: [bool; PIECE_OPERANDS],
    src: [usize; PIECE_OPERANDS],
}

/// Where the evaluation is inside a node's pieces: the node's slot, its column, and each
/// resolved operand's tangent offset.
#[derive(Clone, Copy, Debug)]
struct At {
    slot: usize,
    col: usize,
    src: [usize; PIECE_OPERANDS],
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
    ncols: usize,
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
    /// Each node's column runs, in `col_ranges`.
    col_span: Vec<Range<usize>>,
    col_ranges: Vec<ColRange>,
    /// Each node's pieces, in `pieces`.
    piece_span: Vec<Range<usize>>,
    pieces: Vec<Piece>,
    /// Tangent length of each node's first [`PIECE_OPERANDS`] operands (0 past the last).
    operand_tlen: Vec<[u8; PIECE_OPERANDS]>,
    /// `[a]×` and `[a]×²` of the constant axis `a` of each needed rotation about one, in
    /// node order; `axis_index` gives a node's entry.
    axis_skew: Vec<(Matrix3<f64>, Matrix3<f64>)>,
    axis_index: Vec<u32>,
    /// Whether a node's derivatives survive the evaluation (roots, variables and time).
    retained: Vec<bool>,
    /// What the derivatives would take without reuse: the structural nonzeros' numbers.
    structural_len: usize,
    values: Vec<f64>,
    /// The zero block (`0..zero_len`) followed by the nodes' blocks.
    tangents: Vec<f64>,
    positions: Vec<f64>,
    input_voff: Vec<usize>,
    input_values: Vec<f64>,
    input_toff: Vec<usize>,
    input_tangents: Vec<f64>,
    latched: Vec<bool>,
    scratch_args: Vec<f64>,
    scratch_grad: Vec<f64>,
    /// A user node's input values, gathered.
    scratch_node_values: Vec<f64>,
    /// A user node's input tangents for one column, gathered.
    scratch_node_tangents: Vec<f64>,
    /// A user node's Jacobian.
    scratch_jacobian: Vec<f64>,
}

#[inline]
fn v3(s: &[f64]) -> Vector3<f64> {
    Vector3::new(s[0], s[1], s[2])
}
#[inline]
fn m3(s: &[f64]) -> Matrix3<f64> {
    Matrix3::from_column_slice(&s[..9])
}
#[inline]
fn put3(out: &mut [f64], v: &Vector3<f64>) {
    out[0] = v.x;
    out[1] = v.y;
    out[2] = v.z;
}

/// A constant axis from its bits.
#[inline]
fn axis_of(bits: &[u64; 3]) -> Vector3<f64> {
    Vector3::new(
        f64::from_bits(bits[0]),
        f64::from_bits(bits[1]),
        f64::from_bits(bits[2]),
    )
}

/// The first N operands, by reference (the builder fixes each operation's operand count).
#[inline(always)]
fn refs<const N: usize>(operands: &[ExprId]) -> [&ExprId; N] {
    std::array::from_fn(|k| &operands[k])
}

/// The slot of column `c` in a node's runs, if the node depends on it.
#[inline(always)]
fn slot_of(ranges: &[ColRange], c: usize) -> Option<usize> {
    // Runs are few (one per branch of a kinematic tree, plus time): a scan beats a search.
    for r in ranges {
        if c < r.start as usize {
            return None;
        }
        if c < r.end as usize {
            return Some(r.slot as usize + c - r.start as usize);
        }
    }
    None
}

/// The union of two sorted lists of disjoint, non-adjacent runs (`slot` is filled later).
fn merge_runs(a: &[ColRange], b: &[ColRange], out: &mut Vec<ColRange>) {
    out.clear();
    let (mut i, mut j) = (0, 0);
    while i < a.len() || j < b.len() {
        let next = match (a.get(i), b.get(j)) {
            (Some(x), Some(y)) if x.start <= y.start => {
                i += 1;
                *x
            }
            (_, Some(y)) => {
                j += 1;
                *y
            }
            (Some(x), None) => {
                i += 1;
                *x
            }
            (None, None) => unreachable!(),
        };
        match out.last_mut() {
            Some(last) if next.start <= last.end => last.end = last.end.max(next.end),
            _ => out.push(next),
        }
    }
}

/// Runs of a sorted, deduplicated column list.
fn runs_of(cols: &[u32], out: &mut Vec<ColRange>) {
    out.clear();
    for &c in cols {
        match out.last_mut() {
            Some(last) if last.end == c => last.end += 1,
            _ => out.push(ColRange {
                start: c,
                end: c + 1,
                slot: 0,
            }),
        }
    }
}

/// First-fit placement of derivative blocks whose lifetimes are known in advance.
struct BlockPlanner {
    /// Free blocks (start, len), sorted by start, never adjacent.
    free: Vec<(usize, usize)>,
    top: usize,
}

impl BlockPlanner {
    fn alloc(&mut self, len: usize) -> usize {
        if let Some(k) = self.free.iter().position(|&(_, l)| l >= len) {
            let (start, l) = self.free[k];
            if l == len {
                self.free.remove(k);
            } else {
                self.free[k] = (start + len, l - len);
            }
            return start;
        }
        // Grow the last free block if it ends at the top, else take fresh space.
        match self.free.last() {
            Some(&(start, l)) if start + l == self.top => {
                self.free.pop();
                self.top = start + len;
                start
            }
            _ => {
                self.top += len;
                self.top - len
            }
        }
    }

    fn release(&mut self, start: usize, len: usize) {
        let k = self.free.partition_point(|&(s, _)| s < start);
        self.free.insert(k, (start, len));
        // Coalesce with the next, then with the previous block.
        if k + 1 < self.free.len() && start + len == self.free[k + 1].0 {
            self.free[k].1 += self.free[k + 1].1;
            self.free.remove(k + 1);
        }
        if k > 0 && self.free[k - 1].0 + self.free[k - 1].1 == start {
            self.free[k - 1].1 += self.free[k].1;
            self.free.remove(k);
        }
    }
}

/// Whether no block is written while another live block holds the same numbers.
fn plan_is_valid(
    order: &[u32],
    toff: &[usize],
    tlen: &[usize],
    last_use: &[usize],
    retained: &[bool],
    tsum: usize,
) -> bool {
    let mut owner = vec![usize::MAX; tsum];
    for &i in order {
        let i = i as usize;
        for cell in &mut owner[toff[i]..toff[i] + tlen[i]] {
            let o = *cell;
            if o != usize::MAX && (retained[o] || last_use[o] >= i) {
                return false;
            }
            *cell = i;
        }
    }
    true
}

impl Evaluator {
    /// An evaluator for the nodes `roots` depend on. Nodes outside that set are never
    /// computed, and only the roots' derivatives are kept after an evaluation.
    pub fn new(graph: &ExprGraph, roots: &[ExprId]) -> Evaluator {
        let n = graph.nodes.len();
        let nvars = graph.variables.len();
        let ncols = nvars + 1;
        let mut needed = vec![false; n];
        let mut retained = vec![false; n];
        for r in roots {
            needed[r.index()] = true;
            retained[r.index()] = true;
        }
        for i in (0..n).rev() {
            if needed[i] {
                for c in graph.operands(ExprId(i as u32)) {
                    needed[c.index()] = true;
                }
            }
        }
        // One extra offset at the end, so every node's values are `voff[i]..voff[i + 1]`.
        let mut voff = Vec::with_capacity(n + 1);
        let mut vsum = 0;
        let tangent_len = |node: &super::graph::Entry| match node.op {
            Op::Node(k) => {
                let l = &graph.user_node(k).layout;
                (l.output_value_len(), l.output_tangent_len())
            }
            _ => (node.ty.value_len(), node.ty.tangent_len()),
        };
        let mut zero_len = 1;
        for node in &graph.nodes {
            voff.push(vsum);
            let (vl, tl) = tangent_len(node);
            vsum += vl;
            zero_len = zero_len.max(tl);
        }
        voff.push(vsum);
        // Structural dependencies of the needed nodes, children before parents.
        let mut col_span: Vec<Range<usize>> = vec![0..0; n];
        let mut col_ranges: Vec<ColRange> = Vec::new();
        let mut tlen = vec![0; n];
        let (mut tmp, mut merged, mut cols) = (Vec::new(), Vec::new(), Vec::new());
        for (i, node) in graph.nodes.iter().enumerate() {
            if !needed[i] {
                continue;
            }
            tmp.clear();
            match &node.op {
                Op::Var(v) => runs_of(&[v.0], &mut tmp),
                Op::Time => runs_of(&[nvars as u32], &mut tmp),
                Op::Input(k) => {
                    let info = &graph.inputs[k.index()];
                    cols.clear();
                    cols.extend(info.jacobian_vars.iter().map(|v| v.0));
                    if info.has_time_derivative {
                        cols.push(nvars as u32);
                    }
                    cols.sort_unstable();
                    cols.dedup();
                    runs_of(&cols, &mut tmp);
                }
                op => {
                    // The union of the differentiated operands' columns.
                    for c in op.differentiated(graph.operands(ExprId(i as u32))) {
                        merge_runs(&tmp, &col_ranges[col_span[c.index()].clone()], &mut merged);
                        std::mem::swap(&mut tmp, &mut merged);
                    }
                }
            }
            let mut slot = 0;
            for r in &mut tmp {
                r.slot = slot;
                slot += r.end - r.start;
            }
            let start = col_ranges.len();
            col_ranges.extend_from_slice(&tmp);
            col_span[i] = start..col_ranges.len();
            tlen[i] = slot as usize * tangent_len(node).1;
            // Variables and time stay readable (the controller reads them as roots anyway).
            if matches!(node.op, Op::Var(_) | Op::Time) {
                retained[i] = true;
            }
        }
        let order: Vec<u32> = (0..n as u32).filter(|&i| needed[i as usize]).collect();
        // Place the blocks: a block is freed after its last consumer is evaluated.
        let mut last_use = vec![usize::MAX; n];
        for &i in &order {
            for c in graph.operands(ExprId(i)) {
                last_use[c.index()] = i as usize;
            }
        }
        let mut planner = BlockPlanner {
            free: Vec::new(),
            top: zero_len,
        };
        let mut toff = vec![zero_len; n];
        let mut structural_len = 0;
        // Variables and time first: their blocks are never shared, so their unit derivative
        // is written once, below, and the tick only sets their values.
        let is_leaf = |i: usize| matches!(graph.nodes[i].op, Op::Var(_) | Op::Time);
        for &i in &order {
            let i = i as usize;
            if is_leaf(i) {
                toff[i] = planner.alloc(tlen[i]);
            }
        }
        for &i in &order {
            let i = i as usize;
            structural_len += tlen[i];
            if tlen[i] > 0 && !is_leaf(i) {
                toff[i] = planner.alloc(tlen[i]);
            }
            let operands = graph.operands(ExprId(i as u32));
            for (k, c) in operands.iter().enumerate() {
                let c = c.index();
                let first = !operands[..k].iter().any(|o| o.index() == c);
                if first && last_use[c] == i && !retained[c] && tlen[c] > 0 {
                    planner.release(toff[c], tlen[c]);
                }
            }
        }
        let tsum = planner.top;
        debug_assert!(
            plan_is_valid(&order, &toff, &tlen, &last_use, &retained, tsum),
            "derivative blocks of live nodes overlap"
        );
        // Each node's slots cut where an operand's runs begin or end (see `Piece`).
        let mut piece_span: Vec<Range<usize>> = vec![0..0; n];
        let mut pieces = Vec::new();
        for &i in &order {
            let i = i as usize;
            let operands = graph.operands(ExprId(i as u32));
            let resolved = if operands.len() <= PIECE_OPERANDS {
                operands
            } else {
                &[]
            };
            let start = pieces.len();
            for run in &col_ranges[col_span[i].clone()] {
                let mut col = run.start;
                while col < run.end {
                    let mut piece = Piece {
                        slot: run.slot + (col - run.start),
                        len: 0,
                        col,
                        stride: [0; PIECE_OPERANDS],
                        present: [false; PIECE_OPERANDS],
                        src: [0; PIECE_OPERANDS],
                    };
                    let mut end = run.end;
                    for (k, a) in resolved.iter().enumerate() {
                        let a = a.index();
                        let t = tangent_len(&graph.nodes[a]).1;
                        let a_runs = &col_ranges[col_span[a].clone()];
                        match a_runs.iter().find(|r| col < r.end) {
                            Some(r) if r.start <= col => {
                                end = end.min(r.end);
                                piece.stride[k] = t as u32;
                                piece.present[k] = true;
                                piece.src[k] = toff[a] + (r.slot + col - r.start) as usize * t;
                            }
                            Some(r) => end = end.min(r.start),
                            None => {}
                        }
                    }
                    piece.len = end - col;
                    pieces.push(piece);
                    col = end;
                }
            }
            piece_span[i] = start..pieces.len();
        }
        let mut input_voff = Vec::new();
        let mut input_toff = Vec::new();
        let (mut iv, mut it) = (0, 0);
        for info in &graph.inputs {
            input_voff.push(iv);
            input_toff.push(it);
            iv += info.default.ty().value_len();
            it += info.default.ty().tangent_len() * ncols;
        }
        let max_arity = graph.functions.iter().map(|f| f.arity()).max().unwrap_or(0);
        let (mut node_in, mut node_jac) = (0, 0);
        for u in &graph.user_nodes {
            let l = &u.layout;
            node_in = node_in.max(l.input_value_len()).max(l.input_tangent_len());
            node_jac = node_jac.max(l.input_tangent_len() * l.output_tangent_len());
        }
        let operand_tlen = (0..n)
            .map(|i| {
                let operands = graph.operands(ExprId(i as u32));
                std::array::from_fn(|k| {
                    operands
                        .get(k)
                        .map_or(0, |a| graph.nodes[a.index()].ty.tangent_len() as u8)
                })
            })
            .collect();
        // Nodes whose value depends on constants alone (a constant goal's rotation, its
        // inverse) are computed once, here; the tick skips them, and the constants.
        let mut constant = vec![false; n];
        let mut folded = Vec::new();
        let mut live = Vec::with_capacity(order.len());
        let mut leaves = Vec::new();
        for &i in &order {
            let i = i as usize;
            let node = &graph.nodes[i];
            match node.op {
                Op::Var(v) => leaves.push((voff[i], v.index())),
                Op::Time => leaves.push((voff[i], usize::MAX)),
                _ => {}
            }
            constant[i] = match node.op {
                Op::Const(_) => true,
                // Leaves that vary, and operations defined outside the engine (which may keep
                // state or read the clock).
                Op::Var(_)
                | Op::Time
                | Op::Input(_)
                | Op::Call(_)
                | Op::Node(_)
                | Op::Output(_) => false,
                _ => graph
                    .operands(ExprId(i as u32))
                    .iter()
                    .all(|a| constant[a.index()]),
            };
            match (constant[i], &node.op) {
                (true, Op::Const(_)) | (false, Op::Var(_) | Op::Time) => {}
                (true, _) => folded.push(i as u32),
                (false, _) => live.push(i as u32),
            }
        }
        let (mut axis_skew, mut axis_index) = (Vec::new(), vec![0; n]);
        for &i in &order {
            let i = i as usize;
            if let Op::RotAxisConst(a) | Op::FrameRotAxis(a) = &graph.nodes[i].op {
                let k = so3::skew(&axis_of(a));
                axis_index[i] = axis_skew.len() as u32;
                axis_skew.push((k, k * k));
            }
        }
        let mut ev = Evaluator {
            nvars,
            ncols,
            order: folded,
            leaves,
            voff,
            toff,
            tlen,
            col_span,
            col_ranges,
            piece_span,
            pieces,
            operand_tlen,
            axis_skew,
            axis_index,
            retained,
            structural_len,
            values: vec![0.0; vsum],
            tangents: vec![0.0; tsum],
            positions: graph.variables.iter().map(|v| v.initial).collect(),
            input_voff,
            input_values: vec![0.0; iv],
            input_toff,
            input_tangents: vec![0.0; it],
            latched: vec![false; n],
            scratch_args: vec![0.0; max_arity],
            scratch_grad: vec![0.0; max_arity],
            scratch_node_values: vec![0.0; node_in],
            scratch_node_tangents: vec![0.0; node_in],
            scratch_jacobian: vec![0.0; node_jac],
        };
        for (k, info) in graph.inputs.iter().enumerate() {
            let o = ev.input_voff[k];
            info.default.write_to(&mut ev.input_values[o..]);
        }
        // Constants' values never change: written once.
        for (i, node) in graph.nodes.iter().enumerate() {
            if let Op::Const(b) = &node.op {
                for (k, bits) in b.iter().enumerate() {
                    ev.values[ev.voff[i] + k] = f64::from_bits(*bits);
                }
            }
        }
        for &i in &order {
            if is_leaf(i as usize) {
                ev.tangents[ev.toff[i as usize]] = 1.0;
            }
        }
        ev.evaluate(graph, 0.0);
        ev.order = live;
        ev
    }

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
        let info = &graph.inputs[id.index()];
        if info.default.ty() != value.ty() {
            return Err(InputError::TypeMismatch {
                name: info.name.clone(),
                expected: info.default.ty(),
                found: value.ty(),
            });
        }
        let o = self.input_voff[id.index()];
        value.write_to(&mut self.input_values[o..]);
        Ok(())
    }

    /// Sets an input channel's Jacobian: `tangent_len × (variables + 1)` numbers, column-major,
    /// the last column being ∂/∂t. Only the columns declared with the input are used.
    pub fn set_input_jacobian(
        &mut self,
        graph: &ExprGraph,
        id: InputId,
        jacobian: &[f64],
    ) -> Result<(), InputError> {
        let info = &graph.inputs[id.index()];
        let expected = info.default.ty().tangent_len() * self.ncols;
        if jacobian.len() != expected {
            return Err(InputError::JacobianShape {
                name: info.name.clone(),
                expected,
                found: jacobian.len(),
            });
        }
        let o = self.input_toff[id.index()];
        self.input_tangents[o..o + expected].copy_from_slice(jacobian);
        Ok(())
    }

    /// Forgets latched `initial_value`s; they latch again at the next evaluation.
    pub fn reset_latches(&mut self) {
        self.latched.iter_mut().for_each(|l| *l = false);
    }

    /// Forgets the values latched on event `event` (an index of [`ExprGraph::latch_events`]);
    /// they are taken again at the next evaluation. Scans the graph: events are rare.
    pub fn relatch(&mut self, graph: &ExprGraph, event: usize) {
        for (i, node) in graph.nodes.iter().enumerate() {
            if node.op == Op::LatchOn(event as u32) {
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
    pub fn tangent_index(&self, id: ExprId, ty: Type, col: usize) -> usize {
        let i = id.index();
        assert!(
            self.retained[i],
            "the derivatives of node {i} are not kept: it is not a root of this evaluator"
        );
        match slot_of(&self.col_ranges[self.col_span[i].clone()], col) {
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
    pub fn tangent_data(&self) -> &[f64] {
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
    pub fn value_index(&self, id: ExprId) -> usize {
        self.voff[id.index()]
    }

    /// Every node's value, flat (see [`value_index`](Self::value_index)).
    pub fn value_data(&self) -> &[f64] {
        &self.values
    }

    /// The columns a needed node structurally depends on, ascending (time last, if
    /// present); empty for nodes this evaluator does not compute. Allocates.
    pub fn dependencies(&self, id: ExprId) -> Vec<u32> {
        self.col_ranges[self.col_span[id.index()].clone()]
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

    /// Evaluates every needed node at the current positions, time `t` and inputs.
    #[allow(unsafe_code)]
    pub fn evaluate(&mut self, graph: &ExprGraph, t: f64) {
        let Evaluator {
            order,
            voff,
            toff,
            tlen,
            col_span,
            col_ranges,
            piece_span,
            pieces,
            operand_tlen,
            axis_skew,
            axis_index,
            leaves,
            values,
            tangents,
            positions,
            input_voff,
            input_values,
            input_toff,
            input_tangents,
            latched,
            scratch_args,
            scratch_grad,
            scratch_node_values,
            scratch_node_tangents,
            scratch_jacobian,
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
            let operands = graph.operands(ExprId(i as u32));
            // SAFETY (every raw access below): `voff` is a prefix sum over all nodes, so
            // node `i`'s values `voff[i]..voff[i + 1]` lie inside `values` and are disjoint
            // from every other node's; operands have smaller indices. `toff`/`tlen` come from
            // the block planner, which gives a node a block inside `tangents`, above the zero
            // block, that no live operand's block overlaps (`plan_is_valid` checks it in debug
            // builds), and pieces only point into operands' blocks or the zero block, which no
            // node writes. So `out` and `dt` alias nothing that is read while they live.
            let (vo, vn) = (voff[i], voff[i + 1] - voff[i]);
            let out: &mut [f64] = unsafe { std::slice::from_raw_parts_mut(vbase.add(vo), vn) };
            let (ti, len) = (toff[i], tlen[i]);
            debug_assert!(ti + len <= tsum);
            let dt: &mut [f64] = unsafe { std::slice::from_raw_parts_mut(tbase.add(ti), len) };
            let read = |o: usize, t: usize| -> &[f64] {
                debug_assert!(o + t <= tsum && (o + t <= ti || o >= ti + len));
                unsafe { std::slice::from_raw_parts(tbase.add(o), t) }
            };
            let tl = node.ty.tangent_len();
            let piece_list = &pieces[piece_span[i].clone()];
            let ty_of = |a: ExprId| graph.nodes[a.index()].ty;
            let val = |a: ExprId| -> &[f64] {
                let a = a.index();
                debug_assert!(a < i);
                unsafe { std::slice::from_raw_parts(vbase.add(voff[a]), voff[a + 1] - voff[a]) }
            };
            // Operand `k`'s derivative at a position of the node's pieces.
            let tk = operand_tlen[i];
            let tan = |k: usize, at: &At| read(at.src[k], tk[k] as usize);
            let ts = |k: usize, at: &At| read(at.src[k], 1)[0];
            // By column, for the operations with more operands than a piece resolves.
            let tan_col = |a: ExprId, c: usize| {
                let t = ty_of(a).tangent_len();
                match slot_of(&col_ranges[col_span[a.index()].clone()], c) {
                    Some(k) => read(toff[a.index()] + k * t, t),
                    // The zero block, below every node's block.
                    None => read(0, t),
                }
            };
            let s = |a: ExprId| val(a)[0];

            // Runs `$body` for every slot of the node, with `$at` its position.
            macro_rules! each_slot {
                (|$at:ident| $body:block) => {
                    each_slot!(|$at, _present| $body)
                };
                // `$present[k]`: whether operand `k` has derivatives in this piece (where it
                // has none its tangent is the zero block, and the terms it enters drop out).
                (|$at:ident, $present:ident| $body:block) => {
                    for piece in piece_list {
                        let $present = piece.present;
                        let mut $at = At {
                            slot: piece.slot as usize,
                            col: piece.col as usize,
                            src: piece.src,
                        };
                        for _ in 0..piece.len {
                            $body
                            $at.slot += 1;
                            $at.col += 1;
                            for k in 0..PIECE_OPERANDS {
                                $at.src[k] += piece.stride[k] as usize;
                            }
                        }
                    }
                };
            }

            macro_rules! scalar_binary {
                ($a:expr, $b:expr, |$x:ident, $y:ident| $v:expr, |$dx:ident, $dy:ident, $r:ident| $d:expr) => {{
                    let ($x, $y) = (s($a), s($b));
                    let $r = $v;
                    out[0] = $r;
                    each_slot!(|at| {
                        let ($dx, $dy) = (ts(0, &at), ts(1, &at));
                        dt[at.slot] = $d;
                    });
                }};
            }
            macro_rules! scalar_unary {
                ($a:expr, |$x:ident| $v:expr, |$r:ident| $f:expr) => {{
                    let $x = s($a);
                    let $r = $v;
                    out[0] = $r;
                    let factor = $f;
                    each_slot!(|at| {
                        dt[at.slot] = factor * ts(0, &at);
                    });
                }};
            }

            match &node.op {
                // Set before the loop (leaves), or at construction (constants).
                Op::Const(_) | Op::Time | Op::Var(_) => {}
                Op::Input(k) => {
                    let k = k.index();
                    let n = node.ty.value_len();
                    out.copy_from_slice(&input_values[input_voff[k]..input_voff[k] + n]);
                    each_slot!(|at| {
                        let o = input_toff[k] + at.col * tl;
                        dt[at.slot * tl..(at.slot + 1) * tl]
                            .copy_from_slice(&input_tangents[o..o + tl]);
                    });
                }
                Op::Add => {
                    let [a, b] = refs(operands);
                    scalar_binary!(*a, *b, |x, y| x + y, |dx, dy, _r| dx + dy)
                }
                Op::Sub => {
                    let [a, b] = refs(operands);
                    scalar_binary!(*a, *b, |x, y| x - y, |dx, dy, _r| dx - dy)
                }
                Op::Mul => {
                    let [a, b] = refs(operands);
                    scalar_binary!(*a, *b, |x, y| x * y, |dx, dy, _r| dx * y + x * dy)
                }
                Op::Div => {
                    let [a, b] = refs(operands);
                    scalar_binary!(*a, *b, |x, y| x / y, |dx, dy, r| (dx - r * dy) / y)
                }
                Op::Pow => {
                    let [a, b] = refs(operands);
                    scalar_binary!(*a, *b, |x, y| x.powf(y), |dx, dy, r| {
                        let base = if dx != 0.0 {
                            y * x.powf(y - 1.0) * dx
                        } else {
                            0.0
                        };
                        // The ln term only where the exponent actually varies.
                        base + if dy != 0.0 { r * x.ln() * dy } else { 0.0 }
                    })
                }
                Op::Atan2 => {
                    let [a, b] = refs(operands);
                    scalar_binary!(*a, *b, |y, x| y.atan2(x), |dy, dx, _r| {
                        let (y, x) = (s(*a), s(*b));
                        let n = x * x + y * y;
                        if n > 0.0 {
                            (x * dy - y * dx) / n
                        } else {
                            0.0
                        }
                    })
                }
                Op::Min => {
                    let [a, b] = refs(operands);
                    let pick = if s(*a) <= s(*b) { 0 } else { 1 };
                    out[0] = s(operands[pick]);
                    each_slot!(|at| {
                        dt[at.slot] = ts(pick, &at);
                    });
                }
                Op::Max => {
                    let [a, b] = refs(operands);
                    let pick = if s(*a) >= s(*b) { 0 } else { 1 };
                    out[0] = s(operands[pick]);
                    each_slot!(|at| {
                        dt[at.slot] = ts(pick, &at);
                    });
                }
                Op::Neg => {
                    let [a] = refs(operands);
                    scalar_unary!(*a, |x| -x, |_r| -1.0)
                }
                Op::Sin => {
                    let [a] = refs(operands);
                    scalar_unary!(*a, |x| x.sin(), |_r| s(*a).cos())
                }
                Op::Cos => {
                    let [a] = refs(operands);
                    scalar_unary!(*a, |x| x.cos(), |_r| -s(*a).sin())
                }
                Op::Tan => {
                    let [a] = refs(operands);
                    scalar_unary!(*a, |x| x.tan(), |r| 1.0 + r * r)
                }
                Op::Asin => {
                    let [a] = refs(operands);
                    scalar_unary!(*a, |x| x.asin(), |_r| 1.0 / (1.0 - s(*a) * s(*a)).sqrt())
                }
                Op::Acos => {
                    let [a] = refs(operands);
                    scalar_unary!(*a, |x| x.acos(), |_r| -1.0 / (1.0 - s(*a) * s(*a)).sqrt())
                }
                Op::Exp => {
                    let [a] = refs(operands);
                    scalar_unary!(*a, |x| x.exp(), |r| r)
                }
                Op::Log => {
                    let [a] = refs(operands);
                    scalar_unary!(*a, |x| x.ln(), |_r| 1.0 / s(*a))
                }
                Op::Sqrt => {
                    let [a] = refs(operands);
                    scalar_unary!(*a, |x| x.sqrt(), |r| 0.5 / r)
                }
                Op::Abs => {
                    let [a] = refs(operands);
                    scalar_unary!(*a, |x| x.abs(), |_r| {
                        let x = s(*a);
                        if x > 0.0 {
                            1.0
                        } else if x < 0.0 {
                            -1.0
                        } else {
                            0.0
                        }
                    })
                }
                Op::Saturate => {
                    let [x, lo, hi] = refs(operands);
                    let pick = if s(*x) < s(*lo) {
                        1
                    } else if s(*x) > s(*hi) {
                        2
                    } else {
                        0
                    };
                    out[0] = s(operands[pick]);
                    each_slot!(|at| {
                        dt[at.slot] = ts(pick, &at);
                    });
                }
                Op::Conditional => {
                    let [cond, _, _] = refs(operands);
                    let pick = if s(*cond) >= 0.0 { 1 } else { 2 };
                    out.copy_from_slice(val(operands[pick]));
                    each_slot!(|at| {
                        dt[at.slot * tl..(at.slot + 1) * tl].copy_from_slice(tan(pick, &at));
                    });
                }
                Op::Call(f) => {
                    let args = operands;
                    let f = graph.function(*f);
                    let n = args.len();
                    for (k, a) in args.iter().enumerate() {
                        scratch_args[k] = s(*a);
                    }
                    out[0] = f.eval(&scratch_args[..n], &mut scratch_grad[..n]);
                    each_slot!(|at| {
                        dt[at.slot] = args
                            .iter()
                            .zip(scratch_grad.iter())
                            .map(|(a, g)| g * tan_col(*a, at.col)[0])
                            .sum();
                    });
                }
                Op::Vector => {
                    let [x, y, z] = refs(operands);
                    out[0] = s(*x);
                    out[1] = s(*y);
                    out[2] = s(*z);
                    each_slot!(|at| {
                        dt[3 * at.slot] = ts(0, &at);
                        dt[3 * at.slot + 1] = ts(1, &at);
                        dt[3 * at.slot + 2] = ts(2, &at);
                    });
                }
                Op::Coord(k) => {
                    let [v] = refs(operands);
                    let k = *k as usize;
                    out[0] = val(*v)[k];
                    each_slot!(|at| {
                        dt[at.slot] = tan(0, &at)[k];
                    });
                }
                Op::VAdd | Op::VSub => {
                    let [a, b] = refs(operands);
                    let sign = if matches!(node.op, Op::VAdd) {
                        1.0
                    } else {
                        -1.0
                    };
                    let (x, y) = (v3(val(*a)), v3(val(*b)));
                    put3(out, &(x + y * sign));
                    each_slot!(|at, present| {
                        let d = match present {
                            [true, false, ..] => v3(tan(0, &at)),
                            [false, true, ..] => v3(tan(1, &at)) * sign,
                            _ => v3(tan(0, &at)) + v3(tan(1, &at)) * sign,
                        };
                        put3(&mut dt[3 * at.slot..], &d);
                    });
                }
                Op::VNeg => {
                    let [a] = refs(operands);
                    put3(out, &-v3(val(*a)));
                    each_slot!(|at| {
                        put3(&mut dt[3 * at.slot..], &-v3(tan(0, &at)));
                    });
                }
                Op::VScale => {
                    let [k, v] = refs(operands);
                    let (k_, x) = (s(*k), v3(val(*v)));
                    put3(out, &(x * k_));
                    each_slot!(|at| {
                        let d = x * ts(0, &at) + v3(tan(1, &at)) * k_;
                        put3(&mut dt[3 * at.slot..], &d);
                    });
                }
                Op::Dot => {
                    let [a, b] = refs(operands);
                    let (x, y) = (v3(val(*a)), v3(val(*b)));
                    out[0] = x.dot(&y);
                    each_slot!(|at| {
                        dt[at.slot] = v3(tan(0, &at)).dot(&y) + x.dot(&v3(tan(1, &at)));
                    });
                }
                Op::Cross => {
                    let [a, b] = refs(operands);
                    let (x, y) = (v3(val(*a)), v3(val(*b)));
                    put3(out, &x.cross(&y));
                    each_slot!(|at| {
                        let d = v3(tan(0, &at)).cross(&y) + x.cross(&v3(tan(1, &at)));
                        put3(&mut dt[3 * at.slot..], &d);
                    });
                }
                Op::Norm => {
                    let [a] = refs(operands);
                    let x = v3(val(*a));
                    let n = x.norm();
                    out[0] = n;
                    each_slot!(|at| {
                        dt[at.slot] = if n > 0.0 {
                            x.dot(&v3(tan(0, &at))) / n
                        } else {
                            0.0
                        };
                    });
                }
                Op::RotAxisConst(axis) => {
                    let [angle] = refs(operands);
                    let axis = axis_of(axis);
                    let (k, kk) = &axis_skew[axis_index[i] as usize];
                    let r = so3::axis_angle_skew(k, kk, s(*angle));
                    out.copy_from_slice(r.as_slice());
                    each_slot!(|at| {
                        put3(&mut dt[3 * at.slot..], &(axis * ts(0, &at)));
                    });
                }
                Op::RotQuaternion => {
                    let [x, y, z, w] = refs(operands);
                    let q = nalgebra::Vector4::new(s(*x), s(*y), s(*z), s(*w));
                    let n = q.norm();
                    let u = q / n;
                    let uq = nalgebra::UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(
                        u[3], u[0], u[1], u[2],
                    ));
                    out.copy_from_slice(uq.to_rotation_matrix().matrix().as_slice());
                    let uv = Vector3::new(u[0], u[1], u[2]);
                    each_slot!(|at| {
                        let dq =
                            nalgebra::Vector4::new(ts(0, &at), ts(1, &at), ts(2, &at), ts(3, &at));
                        let du = (dq - u * u.dot(&dq)) / n;
                        let dv = Vector3::new(du[0], du[1], du[2]);
                        // ω = 2 (w v̇ − ẇ v + v × v̇) for the unit quaternion (w, v).
                        let omega = (dv * u[3] - uv * du[3] + uv.cross(&dv)) * 2.0;
                        put3(&mut dt[3 * at.slot..], &omega);
                    });
                }
                Op::RotFromRotvec => {
                    let [v] = refs(operands);
                    let phi = v3(val(*v));
                    out.copy_from_slice(so3::exp(&phi).as_slice());
                    let jl = so3::left_jacobian(&phi);
                    each_slot!(|at| {
                        put3(&mut dt[3 * at.slot..], &(jl * v3(tan(0, &at))));
                    });
                }
                Op::Rotvec => {
                    let [r] = refs(operands);
                    let phi = so3::log(&m3(val(*r)));
                    put3(out, &phi);
                    let jinv = so3::left_jacobian_inverse(&phi);
                    each_slot!(|at| {
                        put3(&mut dt[3 * at.slot..], &(jinv * v3(tan(0, &at))));
                    });
                }
                Op::RotCompose => {
                    let [a, b] = refs(operands);
                    let (ra, rb) = (m3(val(*a)), m3(val(*b)));
                    out.copy_from_slice((ra * rb).as_slice());
                    each_slot!(|at, present| {
                        let w = match present {
                            [true, false, ..] => v3(tan(0, &at)),
                            [false, true, ..] => ra * v3(tan(1, &at)),
                            _ => v3(tan(0, &at)) + ra * v3(tan(1, &at)),
                        };
                        put3(&mut dt[3 * at.slot..], &w);
                    });
                }
                Op::RotInverse => {
                    let [a] = refs(operands);
                    let rt = m3(val(*a)).transpose();
                    out.copy_from_slice(rt.as_slice());
                    each_slot!(|at| {
                        put3(&mut dt[3 * at.slot..], &-(rt * v3(tan(0, &at))));
                    });
                }
                Op::RotApply => {
                    let [r, v] = refs(operands);
                    let rv = m3(val(*r)) * v3(val(*v));
                    let rm = m3(val(*r));
                    put3(out, &rv);
                    each_slot!(|at| {
                        let d = v3(tan(0, &at)).cross(&rv) + rm * v3(tan(1, &at));
                        put3(&mut dt[3 * at.slot..], &d);
                    });
                }
                Op::Frame => {
                    let [r, p] = refs(operands);
                    out[..9].copy_from_slice(val(*r));
                    out[9..12].copy_from_slice(val(*p));
                    each_slot!(|at| {
                        dt[6 * at.slot..6 * at.slot + 3].copy_from_slice(tan(1, &at));
                        dt[6 * at.slot + 3..6 * at.slot + 6].copy_from_slice(tan(0, &at));
                    });
                }
                Op::Origin => {
                    let [f] = refs(operands);
                    out.copy_from_slice(&val(*f)[9..12]);
                    each_slot!(|at| {
                        dt[3 * at.slot..3 * at.slot + 3].copy_from_slice(&tan(0, &at)[..3]);
                    });
                }
                Op::FrameRotation => {
                    let [f] = refs(operands);
                    out.copy_from_slice(&val(*f)[..9]);
                    each_slot!(|at| {
                        dt[3 * at.slot..3 * at.slot + 3].copy_from_slice(&tan(0, &at)[3..6]);
                    });
                }
                Op::FrameCompose => {
                    let [a, b] = refs(operands);
                    let (fa, fb) = (val(*a), val(*b));
                    let (ra, pa, rb, pb) = (m3(fa), v3(&fa[9..]), m3(fb), v3(&fb[9..]));
                    let rpb = ra * pb;
                    out[..9].copy_from_slice((ra * rb).as_slice());
                    put3(&mut out[9..], &(pa + rpb));
                    each_slot!(|at, present| {
                        let (ta, tb) = (tan(0, &at), tan(1, &at));
                        let (dp, w) = match present {
                            // A constant right factor (a link offset): the most common case.
                            [true, false, ..] => {
                                let wa = v3(&ta[3..]);
                                (v3(ta) + wa.cross(&rpb), wa)
                            }
                            [false, true, ..] => (ra * v3(tb), ra * v3(&tb[3..])),
                            _ => {
                                let wa = v3(&ta[3..]);
                                let dp = v3(ta) + wa.cross(&rpb) + ra * v3(tb);
                                (dp, wa + ra * v3(&tb[3..]))
                            }
                        };
                        put3(&mut dt[6 * at.slot..], &dp);
                        put3(&mut dt[6 * at.slot + 3..], &w);
                    });
                }
                Op::FrameRotAxis(axis) => {
                    let [f, angle] = refs(operands);
                    let axis = axis_of(axis);
                    let (k, kk) = &axis_skew[axis_index[i] as usize];
                    let fv = val(*f);
                    let rb = m3(fv);
                    let rm = so3::axis_angle_skew(k, kk, s(*angle));
                    out[..9].copy_from_slice((rb * rm).as_slice());
                    out[9..12].copy_from_slice(&fv[9..12]);
                    // The origin moves with the frame only; ω = ω_f + R_f axis θ̇.
                    each_slot!(|at, present| {
                        let o = 6 * at.slot;
                        let turn = || rb * (axis * ts(1, &at));
                        match present {
                            [true, false, ..] => dt[o..o + 6].copy_from_slice(tan(0, &at)),
                            [false, true, ..] => {
                                dt[o..o + 3].fill(0.0);
                                put3(&mut dt[o + 3..], &turn());
                            }
                            _ => {
                                let tf = tan(0, &at);
                                dt[o..o + 3].copy_from_slice(&tf[..3]);
                                put3(&mut dt[o + 3..], &(v3(&tf[3..]) + turn()));
                            }
                        }
                    });
                }
                Op::FrameInverse => {
                    let [f] = refs(operands);
                    let fv = val(*f);
                    let (r, p) = (m3(fv), v3(&fv[9..]));
                    let rt = r.transpose();
                    out[..9].copy_from_slice(rt.as_slice());
                    put3(&mut out[9..], &-(rt * p));
                    each_slot!(|at| {
                        let tf = tan(0, &at);
                        let (dp, w) = (v3(tf), v3(&tf[3..]));
                        put3(&mut dt[6 * at.slot..], &(rt * (w.cross(&p) - dp)));
                        put3(&mut dt[6 * at.slot + 3..], &-(rt * w));
                    });
                }
                Op::FrameApply => {
                    let [f, p] = refs(operands);
                    let fv = val(*f);
                    let (r, o) = (m3(fv), v3(&fv[9..]));
                    let rp = r * v3(val(*p));
                    put3(out, &(rp + o));
                    each_slot!(|at| {
                        let tf = tan(0, &at);
                        let d = v3(tf) + v3(&tf[3..]).cross(&rp) + r * v3(tan(1, &at));
                        put3(&mut dt[3 * at.slot..], &d);
                    });
                }
                Op::Pair => {
                    let [a, b] = refs(operands);
                    out[..3].copy_from_slice(val(*a));
                    out[3..].copy_from_slice(val(*b));
                    each_slot!(|at| {
                        dt[6 * at.slot..6 * at.slot + 3].copy_from_slice(tan(0, &at));
                        dt[6 * at.slot + 3..6 * at.slot + 6].copy_from_slice(tan(1, &at));
                    });
                }
                Op::First | Op::Second => {
                    let [x] = refs(operands);
                    let o = if matches!(node.op, Op::First) { 0 } else { 3 };
                    out.copy_from_slice(&val(*x)[o..o + 3]);
                    each_slot!(|at| {
                        dt[3 * at.slot..3 * at.slot + 3].copy_from_slice(&tan(0, &at)[o..o + 3]);
                    });
                }
                Op::TwistRefPoint | Op::WrenchRefPoint => {
                    let [x, d] = refs(operands);
                    let twist = matches!(node.op, Op::TwistRefPoint);
                    let xv = val(*x);
                    let (a, b, dv) = (v3(xv), v3(&xv[3..]), v3(val(*d)));
                    // twist: (v + ω × d, ω); wrench: (f, m + f × d)
                    if twist {
                        put3(out, &(a + b.cross(&dv)));
                        put3(&mut out[3..], &b);
                    } else {
                        put3(out, &a);
                        put3(&mut out[3..], &(b + a.cross(&dv)));
                    }
                    each_slot!(|at| {
                        let tx = tan(0, &at);
                        let (da, db, dd) = (v3(tx), v3(&tx[3..]), v3(tan(1, &at)));
                        if twist {
                            put3(&mut dt[6 * at.slot..], &(da + db.cross(&dv) + b.cross(&dd)));
                            put3(&mut dt[6 * at.slot + 3..], &db);
                        } else {
                            put3(&mut dt[6 * at.slot..], &da);
                            put3(
                                &mut dt[6 * at.slot + 3..],
                                &(db + da.cross(&dv) + a.cross(&dd)),
                            );
                        }
                    });
                }
                Op::Rotate6 => {
                    let [r, x] = refs(operands);
                    let rm = m3(val(*r));
                    let xv = val(*x);
                    let (ra, rb) = (rm * v3(xv), rm * v3(&xv[3..]));
                    put3(out, &ra);
                    put3(&mut out[3..], &rb);
                    each_slot!(|at| {
                        let w = v3(tan(0, &at));
                        let tx = tan(1, &at);
                        put3(&mut dt[6 * at.slot..], &(w.cross(&ra) + rm * v3(tx)));
                        put3(
                            &mut dt[6 * at.slot + 3..],
                            &(w.cross(&rb) + rm * v3(&tx[3..])),
                        );
                    });
                }
                Op::PoseError => {
                    let [a, b] = refs(operands);
                    let (fa, fb) = (val(*a), val(*b));
                    // As difference() and error_rows() build it: VSub, RotInverse, RotCompose
                    // and Rotvec, with the same operations in the same order.
                    let (ra, rbt) = (m3(fa), m3(fb).transpose());
                    put3(out, &(v3(&fa[9..]) + v3(&fb[9..]) * -1.0));
                    let phi = so3::log(&(ra * rbt));
                    put3(&mut out[3..], &phi);
                    let jinv = so3::left_jacobian_inverse(&phi);
                    each_slot!(|at, present| {
                        let (ta, tb) = (tan(0, &at), tan(1, &at));
                        let (dp, w) = match present {
                            // A constant goal: the most common case.
                            [true, false, ..] => (v3(ta), v3(&ta[3..])),
                            [false, true, ..] => (v3(tb) * -1.0, ra * -(rbt * v3(&tb[3..]))),
                            _ => (
                                v3(ta) + v3(tb) * -1.0,
                                v3(&ta[3..]) + ra * -(rbt * v3(&tb[3..])),
                            ),
                        };
                        put3(&mut dt[6 * at.slot..], &dp);
                        put3(&mut dt[6 * at.slot + 3..], &(jinv * w));
                    });
                }
                Op::Node(k) => {
                    let user = graph.user_node(*k);
                    let l = &user.layout;
                    for (j, a) in operands.iter().enumerate() {
                        scratch_node_values[l.input_values[j]..l.input_values[j + 1]]
                            .copy_from_slice(val(*a));
                    }
                    let (width, height) = (l.input_tangent_len(), l.output_tangent_len());
                    let jac = &mut scratch_jacobian[..width * height];
                    jac.fill(0.0);
                    user.node.eval(
                        NodeInputs::new(l, &scratch_node_values[..l.input_value_len()]),
                        NodeOutputs::new(l, out, jac),
                    );
                    // Chain rule per column: (output tangents) = J · (input tangents).
                    let x = &mut scratch_node_tangents[..width];
                    each_slot!(|at| {
                        for (j, a) in operands.iter().enumerate() {
                            x[l.input_tangents[j]..l.input_tangents[j + 1]]
                                .copy_from_slice(tan_col(*a, at.col));
                        }
                        for (r, d) in dt[at.slot * height..(at.slot + 1) * height]
                            .iter_mut()
                            .enumerate()
                        {
                            *d = jac[r * width..(r + 1) * width]
                                .iter()
                                .zip(x.iter())
                                .map(|(j, x)| j * x)
                                .sum();
                        }
                    });
                }
                Op::Output(k) => {
                    let [e] = refs(operands);
                    let Op::Node(u) = graph.nodes[e.index()].op else {
                        unreachable!("an output's operand is a node evaluation")
                    };
                    let l = &graph.user_node(u).layout;
                    let k = *k as usize;
                    let (v0, t0) = (l.output_values[k], l.output_tangents[k]);
                    let height = l.output_tangent_len();
                    let et = toff[e.index()];
                    out.copy_from_slice(&val(*e)[v0..v0 + out.len()]);
                    // An output depends on exactly its node's columns: the slots agree.
                    each_slot!(|at| {
                        let from = et + at.slot * height + t0;
                        dt[at.slot * tl..(at.slot + 1) * tl].copy_from_slice(read(from, tl));
                    });
                }
                Op::MakeConstant => {
                    let [a] = refs(operands);
                    out.copy_from_slice(val(*a))
                }
                Op::InitialValue | Op::LatchOn(_) => {
                    let [a] = refs(operands);
                    if !latched[i] {
                        out.copy_from_slice(val(*a));
                        latched[i] = true;
                    }
                }
            }
        }
    }
}
