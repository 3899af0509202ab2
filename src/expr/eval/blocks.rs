//! Where each node's derivative block lies: placed once, at construction, with the blocks'
//! lifetimes known, so that a node that is not a root gives its block back after its last
//! consumer and later nodes reuse it.

use crate::expr::graph::{ExprGraph, ExprId};
use crate::expr::ops::Op;

/// The placed blocks.
pub(super) struct Blocks {
    /// Start of each node's derivative block in the tangents.
    pub(super) toff: Vec<usize>,
    /// Numbers the tangents hold: the zero block and every block.
    pub(super) tsum: usize,
    /// What the derivatives would take without reuse: the structural nonzeros' numbers.
    pub(super) structural_len: usize,
}

/// Places the blocks of lengths `tlen` of the nodes of `order` above the zero block
/// (`0..zero_len`): a block is freed after its last consumer is evaluated, unless its node
/// is `retained`.
pub(super) fn place(
    graph: &ExprGraph,
    order: &[u32],
    tlen: &[usize],
    retained: &[bool],
    zero_len: usize,
) -> Blocks {
    let n = graph.nodes.len();
    let mut last_use = vec![usize::MAX; n];
    for &i in order {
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
    // is written once, at construction, and the tick only sets their values.
    let is_leaf = |i: usize| matches!(graph.nodes[i].op, Op::Var(_) | Op::Time);
    for &i in order {
        let i = i as usize;
        if is_leaf(i) {
            toff[i] = planner.alloc(tlen[i]);
        }
    }
    for &i in order {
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
        plan_is_valid(order, &toff, tlen, &last_use, retained, tsum),
        "derivative blocks of live nodes overlap"
    );
    Blocks {
        toff,
        tsum,
        structural_len,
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
