//! Assembly of the tick QP: rows are collected while compiling, the compressed-column pattern
//! of `A` is built once, and each tick only fills values into it.

use crate::solver::QpStructure;

/// Where the value of a structural nonzero of `A` comes from.
#[derive(Copy, Clone, Debug)]
pub(crate) enum Nz {
    /// `sign ×` an entry of the evaluator's derivative storage.
    Tangent(usize, f64),
    /// A constant (slack coefficients, bound rows).
    Const(f64),
}

impl Nz {
    /// The value at this tick, from the evaluator's derivative storage.
    #[inline]
    pub(crate) fn value(self, tangents: &[f64]) -> f64 {
        match self {
            Nz::Tangent(i, s) => s * tangents[i],
            Nz::Const(c) => c,
        }
    }
}

/// The entries `(column, source)` of one row of `A`.
pub(crate) type RowEntries = Vec<(usize, Nz)>;

/// The rows of `A` collected while compiling, equalities and inequalities apart. A row's
/// provisional index is its position in its own list; [`RowBuilder::finish`] puts the
/// equalities first.
#[derive(Default)]
pub(crate) struct RowBuilder {
    eq: Vec<RowEntries>,
    ineq: Vec<RowEntries>,
}

/// The assembled pattern.
pub(crate) struct Assembled {
    /// The CSC structure handed to the backend.
    pub(crate) structure: QpStructure,
    /// Source of each structural nonzero, in the structure's order.
    pub(crate) nz: Vec<Nz>,
}

impl RowBuilder {
    /// Adds an equality row; returns its provisional index.
    pub(crate) fn push_eq(&mut self, entries: RowEntries) -> usize {
        self.eq.push(entries);
        self.eq.len() - 1
    }

    /// Adds an inequality row `a x ≤ b`; returns its provisional index, which becomes
    /// `index + n_eq` once every row is known.
    pub(crate) fn push_ineq(&mut self, entries: RowEntries) -> usize {
        self.ineq.push(entries);
        self.ineq.len() - 1
    }

    /// Compressed columns of all rows over `columns` columns, equalities first; the columns
    /// from `first_slack` on are slacks.
    pub(crate) fn finish(self, columns: usize, first_slack: usize) -> Assembled {
        let n_eq = self.eq.len();
        let n_ineq = self.ineq.len();
        let mut by_col: Vec<Vec<(usize, Nz)>> = vec![Vec::new(); columns];
        for (r, entries) in self.eq.iter().chain(self.ineq.iter()).enumerate() {
            for (c, nz) in entries {
                by_col[*c].push((r, *nz));
            }
        }
        let mut a_colptr = vec![0];
        let mut a_rowval = Vec::new();
        let mut nz = Vec::new();
        for col in &mut by_col {
            col.sort_by_key(|(r, _)| *r);
            for (r, v) in col.iter() {
                a_rowval.push(*r);
                nz.push(*v);
            }
            a_colptr.push(a_rowval.len());
        }
        Assembled {
            structure: QpStructure {
                nx: columns,
                n_eq,
                n_ineq,
                a_colptr,
                a_rowval,
                slacks: (first_slack..columns).collect(),
            },
            nz,
        }
    }
}

/// The row `−a` of a row `a` (a lower bound written as `−a x ≤ −l`).
pub(crate) fn negate(entries: &[(usize, Nz)]) -> RowEntries {
    entries
        .iter()
        .map(|(c, nz)| {
            let nz = match *nz {
                Nz::Tangent(i, s) => Nz::Tangent(i, -s),
                Nz::Const(v) => Nz::Const(-v),
            };
            (*c, nz)
        })
        .collect()
}
