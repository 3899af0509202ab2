//! The layout of the decision vector `x = [q̇; χ̇_f; ε]` (seed 002, eq. 10).

use crate::expr::{ExprGraph, VarKind};

/// Columns of `x`: joint velocities first, then feature velocities, each in declaration order,
/// then one slack per soft row in the order the rows are made.
#[derive(Clone, Debug)]
pub(crate) struct Layout {
    /// Column of each variable, by variable index.
    var_columns: Vec<usize>,
    /// Columns so far (variables and slacks).
    columns: usize,
}

impl Layout {
    /// The variable columns of `graph`; no slacks yet.
    pub(crate) fn new(graph: &ExprGraph) -> Layout {
        let vars = graph.variables();
        let mut var_columns = vec![0; vars.len()];
        let mut next = 0;
        for kind in [VarKind::Joint, VarKind::Feature] {
            for (i, v) in vars.iter().enumerate() {
                if v.kind == kind {
                    var_columns[i] = next;
                    next += 1;
                }
            }
        }
        Layout {
            columns: vars.len(),
            var_columns,
        }
    }

    /// Number of variables (joints and features).
    pub(crate) fn variables(&self) -> usize {
        self.var_columns.len()
    }

    /// The column of variable `var` (by index).
    pub(crate) fn column(&self, var: usize) -> usize {
        self.var_columns[var]
    }

    /// The columns of every variable, by variable index.
    pub(crate) fn var_columns(&self) -> &[usize] {
        &self.var_columns
    }

    /// Appends a slack column and returns it.
    pub(crate) fn add_slack(&mut self) -> usize {
        self.columns += 1;
        self.columns - 1
    }

    /// Length of `x`.
    pub(crate) fn columns(&self) -> usize {
        self.columns
    }
}
