//! Strict priority levels of a task with more than one soft level (`priority N`): the tick's
//! QP rows, split into the hard rows and one least-squares level per soft priority, solved
//! with [`LexicographicQp`] (a sequence of warm-started fast-path QPs, level k held at its
//! optimum while level k + 1 is optimized). A task with one soft level never gets here: it is
//! the single weighted QP of seed 002, eq. 10.
//!
//! The split is fixed at compile time; each tick copies the values of the compressed `A`
//! (joint and feature columns only: the slacks are the lexicographic solver's own) and `b`
//! into the dense rows, so the tick allocates nothing.

use super::rows::Row;
use super::CompileError;
use crate::solver::{
    DenseRows, LexicographicQp, PriorityLevel, QpError, QpStructure, SolverSettings,
};
use crate::task::Task;

/// What a QP row of the controller becomes.
#[derive(Copy, Clone, Debug)]
enum Role {
    HardEq(usize),
    HardIneq(usize),
    /// Row `i` of level `k` (0 = the highest soft level).
    Soft(usize, usize),
}

/// The lexicographic form of the controller's QP.
#[derive(Debug)]
pub(crate) struct Levels {
    /// Joint and feature columns (the first columns of the controller's `x`).
    n: usize,
    role: Vec<Role>,
    hard_eq: DenseRows,
    hard_ineq: DenseRows,
    levels: Vec<PriorityLevel>,
    /// The controller's slack column of each level row, per level.
    slack_columns: Vec<Vec<usize>>,
    solver: LexicographicQp,
}

// The singularity-robust damping of the single QP (joint weights grown by λ·E) is not used
// here: E sums the residuals of every level, so it would trade level 1 for the lower levels'
// errors. Every level gets the task's fixed regularization instead, which biases level k by
// O(μ) only.

impl Levels {
    /// The levels of a compiled task, or `None` when it has at most one soft level. A soft
    /// band (inequality) in a task with several levels is refused: the levels are
    /// least-squares equalities.
    pub(crate) fn new(
        task: &Task,
        rows: &[Row],
        structure: &QpStructure,
        n: usize,
        regularization: f64,
        settings: &SolverSettings,
    ) -> Result<Option<Levels>, CompileError> {
        let constraints = task.constraints();
        let mut numbers: Vec<u32> = rows
            .iter()
            .filter(|r| r.slack.is_some())
            .map(|r| constraints[r.constraint].level())
            .collect();
        numbers.sort_unstable();
        numbers.dedup();
        if numbers.len() <= 1 {
            return Ok(None);
        }
        let mut role: Vec<Option<Role>> = vec![None; structure.rows()];
        let mut level_rows = vec![0; numbers.len()];
        let mut slack_columns = vec![Vec::new(); numbers.len()];
        for r in rows {
            let Some(slack) = r.slack else { continue };
            let c = &constraints[r.constraint];
            let Some(q) = r.eq_row() else {
                return Err(CompileError::SoftBandWithLevels {
                    constraint: c.name().to_string(),
                });
            };
            let k = numbers.binary_search(&c.level()).unwrap_or(0);
            role[q] = Some(Role::Soft(k, level_rows[k]));
            level_rows[k] += 1;
            slack_columns[k].push(slack);
        }
        let (mut n_eq, mut n_ineq) = (0, 0);
        let role: Vec<Role> = role
            .into_iter()
            .enumerate()
            .map(|(q, r)| {
                r.unwrap_or_else(|| {
                    if q < structure.n_eq {
                        n_eq += 1;
                        Role::HardEq(n_eq - 1)
                    } else {
                        n_ineq += 1;
                        Role::HardIneq(n_ineq - 1)
                    }
                })
            })
            .collect();
        let dense = |m: usize| DenseRows {
            a: vec![0.0; m * n],
            b: vec![0.0; m],
        };
        let solver = LexicographicQp::new(
            n,
            n_eq,
            n_ineq,
            &level_rows,
            regularization.max(1e-12),
            settings,
        )?;
        Ok(Some(Levels {
            n,
            role,
            hard_eq: dense(n_eq),
            hard_ineq: dense(n_ineq),
            levels: level_rows
                .iter()
                .map(|&m| PriorityLevel {
                    rows: dense(m),
                    weights: vec![0.0; m],
                })
                .collect(),
            slack_columns,
            solver,
        }))
    }

    /// Number of soft levels.
    pub(crate) fn count(&self) -> usize {
        self.levels.len()
    }

    /// Solves the levels for the variables' regularization `regularization`, the slack
    /// weights in `p`, `A` (values in `structure`'s pattern) and `b`; writes the joint and feature columns of `x` and each level row's slack
    /// (`J ẋ − b`).
    pub(crate) fn solve(
        &mut self,
        structure: &QpStructure,
        regularization: &[f64],
        p: &[f64],
        a: &[f64],
        b: &[f64],
        x: &mut [f64],
    ) -> Result<(), QpError> {
        let n = self.n;
        self.hard_eq.a.fill(0.0);
        self.hard_ineq.a.fill(0.0);
        for l in &mut self.levels {
            l.rows.a.fill(0.0);
        }
        for c in 0..n {
            let span = structure.a_colptr[c]..structure.a_colptr[c + 1];
            for (&q, &value) in structure.a_rowval[span.clone()].iter().zip(&a[span]) {
                let target = match self.role[q] {
                    Role::HardEq(i) => &mut self.hard_eq.a[i * n + c],
                    Role::HardIneq(i) => &mut self.hard_ineq.a[i * n + c],
                    Role::Soft(k, i) => &mut self.levels[k].rows.a[i * n + c],
                };
                *target = value;
            }
        }
        for (q, &bq) in b.iter().enumerate() {
            match self.role[q] {
                Role::HardEq(i) => self.hard_eq.b[i] = bq,
                Role::HardIneq(i) => self.hard_ineq.b[i] = bq,
                Role::Soft(k, i) => self.levels[k].rows.b[i] = bq,
            }
        }
        for (l, columns) in self.levels.iter_mut().zip(&self.slack_columns) {
            for (w, &col) in l.weights.iter_mut().zip(columns) {
                *w = p[col];
            }
        }
        self.solver.set_regularization(regularization)?;
        let solution = self
            .solver
            .solve(&self.hard_eq, &self.hard_ineq, &self.levels)?;
        x[..n].copy_from_slice(solution);
        for (l, columns) in self.levels.iter().zip(&self.slack_columns) {
            for (i, &col) in columns.iter().enumerate() {
                let row = &l.rows.a[i * n..(i + 1) * n];
                let jx: f64 = row.iter().zip(&x[..n]).map(|(a, v)| a * v).sum();
                x[col] = jx - l.rows.b[i];
            }
        }
        Ok(())
    }
}
