//! What one node's evaluation reads: its operands' values and derivatives, and the walk over
//! its own slots. The operation families (`crate::expr::ops`) evaluate through this.

use super::columns::{slot_of, Columns, Piece, PIECE_OPERANDS};
use crate::expr::graph::{Entry, ExprId};
use nalgebra::{Matrix3, Vector3};

/// Where the evaluation is inside a node's pieces: the node's slot, its column, and each
/// resolved operand's tangent offset.
#[derive(Clone, Copy, Debug)]
pub(crate) struct At {
    pub(crate) slot: usize,
    pub(crate) col: usize,
    src: [usize; PIECE_OPERANDS],
}

/// The operands of the node being evaluated (node `i`), read from the evaluator's storage.
///
/// SAFETY (every raw read below): `voff` is a prefix sum over all nodes, so node `a`'s
/// values `voff[a]..voff[a + 1]` lie inside the values and are disjoint from every other
/// node's; operands have smaller indices than `i`, so no operand's values are node `i`'s,
/// which the evaluation writes. `toff`/`tlen` come from the block planner, which gives a node
/// a block inside the tangents, above the zero block, that no live operand's block overlaps
/// (`plan_is_valid` checks it in debug builds), and pieces only point into operands' blocks
/// or the zero block, which no node writes. So what these reads return aliases nothing that
/// node `i`'s evaluation writes (its values and its block, `own..own + own_len`) while they
/// live; the base pointers are those the evaluator took of its storage for this evaluation.
pub(crate) struct Operands<'a> {
    pub(super) i: usize,
    pub(super) ids: &'a [ExprId],
    /// The node's own tangent length.
    pub(super) tl: usize,
    pub(super) pieces: &'a [Piece],
    /// Tangent length of the first [`PIECE_OPERANDS`] operands.
    pub(super) tk: [u8; PIECE_OPERANDS],
    pub(super) nodes: &'a [Entry],
    pub(super) voff: &'a [usize],
    pub(super) toff: &'a [usize],
    pub(super) columns: &'a Columns,
    pub(super) vbase: *const f64,
    pub(super) tbase: *const f64,
    pub(super) tsum: usize,
    pub(super) own: usize,
    pub(super) own_len: usize,
}

impl<'a> Operands<'a> {
    /// The node's index.
    #[inline(always)]
    pub(crate) fn node(&self) -> usize {
        self.i
    }

    /// The node's operands, in the order its operation reads them.
    #[inline(always)]
    pub(crate) fn ids(&self) -> &'a [ExprId] {
        self.ids
    }

    /// The first N operands, by reference (the builder fixes each operation's operand count).
    #[inline(always)]
    pub(crate) fn refs<const N: usize>(&self) -> [&'a ExprId; N] {
        std::array::from_fn(|k| &self.ids[k])
    }

    /// The node's own tangent length.
    #[inline(always)]
    pub(crate) fn tangent_len(&self) -> usize {
        self.tl
    }

    /// Operand `a`'s value.
    #[inline(always)]
    #[allow(unsafe_code)]
    pub(crate) fn val(&self, a: ExprId) -> &[f64] {
        let a = a.index();
        debug_assert!(a < self.i);
        // SAFETY: see the type's documentation.
        unsafe {
            std::slice::from_raw_parts(
                self.vbase.add(self.voff[a]),
                self.voff[a + 1] - self.voff[a],
            )
        }
    }

    /// A scalar operand's value.
    #[inline(always)]
    pub(crate) fn s(&self, a: ExprId) -> f64 {
        self.val(a)[0]
    }

    /// `t` numbers of the tangents from offset `o`: an operand's block or the zero block.
    #[inline(always)]
    #[allow(unsafe_code)]
    pub(crate) fn read(&self, o: usize, t: usize) -> &[f64] {
        debug_assert!(o + t <= self.tsum && (o + t <= self.own || o >= self.own + self.own_len));
        // SAFETY: see the type's documentation.
        unsafe { std::slice::from_raw_parts(self.tbase.add(o), t) }
    }

    /// Operand `k`'s derivative at a position of the node's pieces.
    #[inline(always)]
    pub(crate) fn tan(&self, k: usize, at: &At) -> &[f64] {
        self.read(at.src[k], self.tk[k] as usize)
    }

    /// A scalar operand `k`'s derivative at a position of the node's pieces.
    #[inline(always)]
    pub(crate) fn ts(&self, k: usize, at: &At) -> f64 {
        self.read(at.src[k], 1)[0]
    }

    /// Operand `a`'s derivative for column `c`, looked up (for the operations with more
    /// operands than a piece resolves).
    #[inline(always)]
    pub(crate) fn tan_col(&self, a: ExprId, c: usize) -> &[f64] {
        let t = self.nodes[a.index()].ty.tangent_len();
        match slot_of(self.columns.of(a.index()), c) {
            Some(k) => self.read(self.toff[a.index()] + k * t, t),
            // The zero block, below every node's block.
            None => self.read(0, t),
        }
    }

    /// Where operand `a`'s derivative block starts.
    #[inline(always)]
    pub(crate) fn block(&self, a: ExprId) -> usize {
        self.toff[a.index()]
    }

    /// Runs `body` for every slot of the node, with its position and, for each operand `k`,
    /// whether it has derivatives in this piece (where it has none its tangent is the zero
    /// block, and the terms it enters drop out).
    #[inline(always)]
    pub(crate) fn each_slot(&self, mut body: impl FnMut(&At, [bool; PIECE_OPERANDS])) {
        for piece in self.pieces {
            let present = piece.present;
            let mut at = At {
                slot: piece.slot as usize,
                col: piece.col as usize,
                src: piece.src,
            };
            for _ in 0..piece.len {
                body(&at, present);
                at.slot += 1;
                at.col += 1;
                for k in 0..PIECE_OPERANDS {
                    at.src[k] += piece.stride[k] as usize;
                }
            }
        }
    }
}

/// A vector from its three numbers.
#[inline]
pub(crate) fn v3(s: &[f64]) -> Vector3<f64> {
    Vector3::new(s[0], s[1], s[2])
}

/// A rotation matrix from its nine numbers, column-major.
#[inline]
pub(crate) fn m3(s: &[f64]) -> Matrix3<f64> {
    Matrix3::from_column_slice(&s[..9])
}

/// Writes a vector's three numbers.
#[inline]
pub(crate) fn put3(out: &mut [f64], v: &Vector3<f64>) {
    out[0] = v.x;
    out[1] = v.y;
    out[2] = v.z;
}

/// A constant axis from its bits.
#[inline]
pub(crate) fn axis_of(bits: &[u64; 3]) -> Vector3<f64> {
    Vector3::new(
        f64::from_bits(bits[0]),
        f64::from_bits(bits[1]),
        f64::from_bits(bits[2]),
    )
}
