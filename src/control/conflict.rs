//! Which hard constraints make a tick's QP infeasible.
//!
//! A solver's verdict "primal infeasible" names no constraint. On a tick that ends so, the
//! controller finds an irreducible infeasible subset of the task's hard constraints with the
//! deletion filter (Chinneck and Dravnieks, "Locating minimal infeasible constraint sets in
//! linear programs", ORSA J. Computing 3(2), 1991): drop each hard constraint in turn, and
//! keep it out when the rest is still infeasible. What remains cannot hold together, and
//! each of its members is needed for the conflict. The velocity and position limits stay in
//! throughout (they are feasible on their own: [`super::TickError::InfeasibleBounds`] is
//! checked before the solve), so the subset is the one that conflicts *within* the limits.
//!
//! This costs one QP solve per hard constraint, on failed ticks only. A constraint is
//! dropped by zeroing its rows (`0 · x = 0`, `0 · x ≤ 0`), so the QP structure is unchanged.

use super::Controller;
use crate::solver::{QpBackend, QpError, QpStatus};
use crate::task::Priority;

impl<B: QpBackend> Controller<B> {
    /// The names of an irreducible infeasible set of hard constraints for this tick's `A`
    /// and `b`, or empty when the hard constraints are not the cause (dropping all of them
    /// does not make the QP feasible) or the solver cannot tell.
    pub(super) fn conflicting_hard_constraints(&mut self) -> Vec<String> {
        let constraints = self.task.constraints();
        let all_hard: Vec<usize> = (0..constraints.len())
            .filter(|&c| constraints[c].priority() == Priority::Hard)
            .filter(|&c| self.rows.iter().any(|r| r.constraint == c))
            .collect();
        let names: Vec<String> = constraints.iter().map(|c| c.name().to_string()).collect();
        if all_hard.is_empty() {
            return Vec::new();
        }
        let (a0, b0) = (self.a.clone(), self.b.clone());
        let mut conflict = Vec::new();
        if self.feasible_without(&a0, &b0, &all_hard) == Some(true) {
            // `kept`: the constraints still in; each is tested by dropping it with the ones
            // already found unnecessary.
            let mut kept = all_hard.clone();
            let mut k = 0;
            while k < kept.len() {
                let c = kept.remove(k);
                let dropped: Vec<usize> = all_hard
                    .iter()
                    .copied()
                    .filter(|i| !kept.contains(i))
                    .collect();
                if self.feasible_without(&a0, &b0, &dropped) == Some(false) {
                    // Still infeasible without `c`: it is not needed for the conflict.
                    continue;
                }
                // Feasible without it (or undecided): `c` belongs to the conflict.
                kept.insert(k, c);
                k += 1;
            }
            conflict = kept.iter().map(|&c| names[c].clone()).collect();
        }
        self.a.copy_from_slice(&a0);
        self.b.copy_from_slice(&b0);
        conflict
    }

    /// Whether the QP with the rows of `dropped` constraints zeroed is feasible: `Some(true)`
    /// when it solves, `Some(false)` when the solver proves it infeasible, `None` otherwise.
    fn feasible_without(&mut self, a0: &[f64], b0: &[f64], dropped: &[usize]) -> Option<bool> {
        self.a.copy_from_slice(a0);
        self.b.copy_from_slice(b0);
        // Nonzeros outside the constraint rows (the limits' box rows) have no row here.
        for (k, &r) in self.nz_row.iter().enumerate() {
            if self
                .rows
                .get(r)
                .is_some_and(|r| dropped.contains(&r.constraint))
            {
                self.a[k] = 0.0;
            }
        }
        for r in self.rows.iter().filter(|r| dropped.contains(&r.constraint)) {
            for q in r.b_rows() {
                self.b[q] = 0.0;
            }
        }
        match self.qp.solve(&self.p, &self.a, &self.b) {
            Ok(_) => Some(true),
            Err(QpError::Status(QpStatus::Infeasible { .. })) => Some(false),
            Err(_) => None,
        }
    }
}
