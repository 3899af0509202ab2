//! Building an evaluator: which nodes are needed, where their values and derivatives live,
//! which nodes are constant (computed once, here), and the first evaluation.

use super::blocks;
use super::columns::{Columns, Pieces, PIECE_OPERANDS};
use super::Evaluator;
use crate::expr::graph::{Entry, ExprGraph, ExprId};
use crate::expr::ops::external::{self, Scratch};
use crate::expr::ops::leaf::InputStore;
use crate::expr::ops::rotation::AxisSkews;
use crate::expr::ops::Op;

impl Evaluator {
    /// An evaluator for the nodes `roots` depend on. Nodes outside that set are never
    /// computed, and only the roots' derivatives are kept after an evaluation.
    pub fn new(graph: &ExprGraph, roots: &[ExprId]) -> Evaluator {
        let n = graph.nodes.len();
        let nvars = graph.variables.len();
        let (needed, mut retained) = needed_nodes(graph, roots);
        let storage = |node: &Entry| external::storage_lens(graph, node);
        let (voff, zero_len) = value_offsets(graph, storage);
        let (columns, tlen) = Columns::new(graph, &needed, |node| storage(node).1);
        let order: Vec<u32> = (0..n as u32).filter(|&i| needed[i as usize]).collect();
        // Variables and time stay readable (the controller reads them as roots anyway).
        for &i in &order {
            if is_leaf(graph, i as usize) {
                retained[i as usize] = true;
            }
        }
        let blocks = blocks::place(graph, &order, &tlen, &retained, zero_len);
        let pieces = Pieces::new(graph, &order, &columns, &blocks.toff, |node| {
            storage(node).1
        });
        let (folded, live, leaves) = split_constants(graph, &order, &voff);
        let vsum = voff[n];
        let mut ev = Evaluator {
            nvars,
            order: folded,
            leaves,
            voff,
            toff: blocks.toff,
            tlen,
            columns,
            pieces,
            operand_tlen: operand_tangent_lens(graph),
            axes: AxisSkews::new(graph, &order),
            retained,
            structural_len: blocks.structural_len,
            values: vec![0.0; vsum],
            tangents: vec![0.0; blocks.tsum],
            positions: graph.variables.iter().map(|v| v.initial).collect(),
            inputs: InputStore::new(graph, nvars + 1),
            latched: vec![false; n],
            scratch: Scratch::new(graph),
        };
        ev.write_constants(graph, &order);
        ev.evaluate(graph, 0.0);
        ev.order = live;
        ev
    }

    /// Writes what never changes: the constants' values and the variables' and time's unit
    /// derivatives (their blocks are never shared).
    fn write_constants(&mut self, graph: &ExprGraph, order: &[u32]) {
        for (i, node) in graph.nodes.iter().enumerate() {
            if let Op::Const(b) = &node.op {
                for (k, bits) in b.iter().enumerate() {
                    self.values[self.voff[i] + k] = f64::from_bits(*bits);
                }
            }
        }
        for &i in order {
            if is_leaf(graph, i as usize) {
                self.tangents[self.toff[i as usize]] = 1.0;
            }
        }
    }
}

/// Variables and time: their values are set before each pass, their derivatives once.
fn is_leaf(graph: &ExprGraph, i: usize) -> bool {
    matches!(graph.nodes[i].op, Op::Var(_) | Op::Time)
}

/// The nodes the roots depend on (operands have smaller indices), and the roots.
fn needed_nodes(graph: &ExprGraph, roots: &[ExprId]) -> (Vec<bool>, Vec<bool>) {
    let n = graph.nodes.len();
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
    (needed, retained)
}

/// Each node's value offset, with one extra at the end, so every node's values are
/// `voff[i]..voff[i + 1]`; and the zero block's length, the longest tangent.
fn value_offsets(
    graph: &ExprGraph,
    storage: impl Fn(&Entry) -> (usize, usize),
) -> (Vec<usize>, usize) {
    let mut voff = Vec::with_capacity(graph.nodes.len() + 1);
    let mut vsum = 0;
    let mut zero_len = 1;
    for node in &graph.nodes {
        voff.push(vsum);
        let (vl, tl) = storage(node);
        vsum += vl;
        zero_len = zero_len.max(tl);
    }
    voff.push(vsum);
    (voff, zero_len)
}

/// Tangent length of each node's first [`PIECE_OPERANDS`] operands (0 past the last).
fn operand_tangent_lens(graph: &ExprGraph) -> Vec<[u8; PIECE_OPERANDS]> {
    (0..graph.nodes.len())
        .map(|i| {
            let operands = graph.operands(ExprId(i as u32));
            std::array::from_fn(|k| {
                operands
                    .get(k)
                    .map_or(0, |a| graph.nodes[a.index()].ty.tangent_len() as u8)
            })
        })
        .collect()
}

/// The nodes of `order` whose value depends on constants alone (a constant goal's rotation,
/// its inverse), computed once, at construction; the nodes a tick evaluates (neither those,
/// nor constants, variables or time); and the value offsets and variables (`usize::MAX` for
/// time) of the variable and time nodes.
#[allow(clippy::type_complexity)]
fn split_constants(
    graph: &ExprGraph,
    order: &[u32],
    voff: &[usize],
) -> (Vec<u32>, Vec<u32>, Vec<(usize, usize)>) {
    let mut constant = vec![false; graph.nodes.len()];
    let mut folded = Vec::new();
    let mut live = Vec::with_capacity(order.len());
    let mut leaves = Vec::new();
    for &i in order {
        let i = i as usize;
        let node = &graph.nodes[i];
        match node.op {
            Op::Var(v) => leaves.push((voff[i], v.index())),
            Op::Time => leaves.push((voff[i], usize::MAX)),
            _ => {}
        }
        constant[i] = match node.op {
            Op::Const(_) => true,
            _ if node.op.varies() => false,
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
    (folded, live, leaves)
}
