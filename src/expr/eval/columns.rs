//! Which columns each node's derivatives occupy, and the pieces that let a tick read its
//! operands' derivatives without looking columns up.

use crate::expr::graph::{Entry, ExprGraph, ExprId};
use crate::expr::ops::leaf;
use std::ops::Range;

/// A run of consecutive columns `start..end` a node depends on; its derivatives for these
/// columns are stored from slot `slot` on (a node's slots count its columns in order).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct ColRange {
    pub(super) start: u32,
    pub(super) end: u32,
    pub(super) slot: u32,
}

/// Every node's column runs, in node order (empty for nodes the evaluator does not compute).
#[derive(Clone, Debug)]
pub(super) struct Columns {
    span: Vec<Range<usize>>,
    ranges: Vec<ColRange>,
}

impl Columns {
    /// Node `i`'s runs.
    #[inline(always)]
    pub(super) fn of(&self, i: usize) -> &[ColRange] {
        &self.ranges[self.span[i].clone()]
    }

    /// The structural columns of the needed nodes, children before parents, and each node's
    /// derivative block length (slots × tangent length, from `tangent_len`).
    pub(super) fn new(
        graph: &ExprGraph,
        needed: &[bool],
        tangent_len: impl Fn(&Entry) -> usize,
    ) -> (Columns, Vec<usize>) {
        let n = graph.nodes.len();
        let nvars = graph.variables.len();
        let mut columns = Columns {
            span: vec![0..0; n],
            ranges: Vec::new(),
        };
        let mut tlen = vec![0; n];
        let (mut tmp, mut merged, mut cols) = (Vec::new(), Vec::new(), Vec::new());
        for (i, node) in graph.nodes.iter().enumerate() {
            if !needed[i] {
                continue;
            }
            tmp.clear();
            if leaf::columns(&node.op, graph, nvars, &mut cols) {
                runs_of(&cols, &mut tmp);
            } else {
                // The union of the differentiated operands' columns.
                for c in node.op.differentiated(graph.operands(ExprId(i as u32))) {
                    merge_runs(&tmp, columns.of(c.index()), &mut merged);
                    std::mem::swap(&mut tmp, &mut merged);
                }
            }
            let mut slot = 0;
            for r in &mut tmp {
                r.slot = slot;
                slot += r.end - r.start;
            }
            let start = columns.ranges.len();
            columns.ranges.extend_from_slice(&tmp);
            columns.span[i] = start..columns.ranges.len();
            tlen[i] = slot as usize * tangent_len(node);
        }
        (columns, tlen)
    }
}

/// The slot of column `c` in a node's runs, if the node depends on it.
#[inline(always)]
pub(super) fn slot_of(ranges: &[ColRange], c: usize) -> Option<usize> {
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

/// Operands whose derivative reads a [`Piece`] resolves in advance (every operation has at
/// most this many, except function calls and user nodes, which look their columns up).
pub(crate) const PIECE_OPERANDS: usize = 4;

/// A stretch of a node's own slots over which each operand's derivative is either stored
/// contiguously or zero, so that the evaluation walks it without looking columns up.
///
/// For `j < len`, the node's slot `slot + j` is column `col + j`, and operand `k`'s tangent
/// for it starts at `tangents[src[k] + j * stride[k]]` (the zero block when `stride[k]` is
/// zero). `src` is absolute: blocks are placed once, at construction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Piece {
    pub(super) slot: u32,
    pub(super) len: u32,
    pub(super) col: u32,
    pub(super) stride: [u32; PIECE_OPERANDS],
    /// `stride[k] != 0`: operand `k` has derivatives here.
    pub(super) present: [bool; PIECE_OPERANDS],
    pub(super) src: [usize; PIECE_OPERANDS],
}

/// Every evaluated node's pieces, in node order.
#[derive(Clone, Debug)]
pub(super) struct Pieces {
    span: Vec<Range<usize>>,
    list: Vec<Piece>,
}

impl Pieces {
    /// Node `i`'s pieces.
    #[inline(always)]
    pub(super) fn of(&self, i: usize) -> &[Piece] {
        &self.list[self.span[i].clone()]
    }

    /// Each node of `order` has its slots cut where an operand's runs begin or end (see
    /// [`Piece`]); `toff` is where each node's block starts.
    pub(super) fn new(
        graph: &ExprGraph,
        order: &[u32],
        columns: &Columns,
        toff: &[usize],
        tangent_len: impl Fn(&Entry) -> usize,
    ) -> Pieces {
        let mut pieces = Pieces {
            span: vec![0..0; graph.nodes.len()],
            list: Vec::new(),
        };
        for &i in order {
            let i = i as usize;
            let operands = graph.operands(ExprId(i as u32));
            let resolved = if operands.len() <= PIECE_OPERANDS {
                operands
            } else {
                &[]
            };
            let start = pieces.list.len();
            for run in columns.of(i) {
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
                        let t = tangent_len(&graph.nodes[a]);
                        match columns.of(a).iter().find(|r| col < r.end) {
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
                    pieces.list.push(piece);
                    col = end;
                }
            }
            pieces.span[i] = start..pieces.list.len();
        }
        pieces
    }
}
