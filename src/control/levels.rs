//! Strict priority levels of a task with more than one soft level (`priority N`): the tick's
//! QP rows, split into the hard rows and one level per soft priority (its equalities and its
//! bands), solved with [`LexicographicQp`] on the controller's backend `B` (a sequence of
//! warm-started QPs, each level optimized with the levels above held at their optimum). A task
//! with one soft level never gets here: it is the single weighted QP of seed 002, eq. 10.
//!
//! The split is fixed at compile time; each tick copies the values of the compressed `A`
//! (joint and feature columns only: the slacks are the lexicographic solver's own) and `b`
//! into the dense rows, so the tick allocates nothing.
//!
//! **Damping per level.** Each level is damped along the ill-conditioned directions of its
//! own rows (`damping.rs`): the controller filters level k's demands in `b` before they are
//! copied here, so a level is damped by its own task error and never by the errors of the
//! levels below it, and level 1 is exactly the single damped QP of its rows.

use super::rows::Row;
use super::CompileError;
use crate::solver::{
    BandRows, BandSides, DenseRows, LevelShape, LevelsInfo, LexicographicQp, PriorityLevel,
    QpBackend, QpError, QpStructure, SolverSettings,
};
use crate::task::Task;

/// What a QP row of the controller becomes.
#[derive(Copy, Clone, Debug)]
enum Role {
    HardEq(usize),
    HardIneq(usize),
    /// Equality row `i` of level `k` (0 = the highest soft level).
    Soft(usize, usize),
    /// The upper side `J ẋ − ε ≤ hi` of band row `i` of level `k`.
    BandUpper(usize, usize),
    /// The lower side `−J ẋ + ε ≤ −lo` of band row `i` of level `k`.
    BandLower(usize, usize),
}

/// The lexicographic form of the controller's QP.
#[derive(Debug)]
pub(crate) struct Levels<B: QpBackend> {
    /// Joint and feature columns (the first columns of the controller's `x`).
    n: usize,
    role: Vec<Role>,
    hard_eq: DenseRows,
    hard_ineq: DenseRows,
    levels: Vec<PriorityLevel>,
    /// The controller's slack column of each equality row, per level.
    slack_columns: Vec<Vec<usize>>,
    /// The controller's slack column of each band row, per level.
    band_columns: Vec<Vec<usize>>,
    /// Each level's soft rows (indices into the controller's rows).
    soft_rows: Vec<Vec<usize>>,
    /// Scratch: one level's regularization.
    diagonal: Vec<f64>,
    solver: LexicographicQp<B>,
}

impl<B: QpBackend> Levels<B> {
    /// The levels of a compiled task, or `None` when it has at most one soft level.
    pub(crate) fn new(
        task: &Task,
        rows: &[Row],
        structure: &QpStructure,
        n: usize,
        regularization: f64,
        settings: &SolverSettings,
    ) -> Result<Option<Levels<B>>, CompileError> {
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
        let levels = numbers.len();
        let mut role: Vec<Option<Role>> = vec![None; structure.rows()];
        let mut shapes = vec![LevelShape::default(); levels];
        let mut slack_columns = vec![Vec::new(); levels];
        let mut band_columns = vec![Vec::new(); levels];
        let mut soft_rows = vec![Vec::new(); levels];
        for (ri, r) in rows.iter().enumerate() {
            let Some(slack) = r.slack else { continue };
            let c = &constraints[r.constraint];
            let k = numbers.binary_search(&c.level()).unwrap_or(0);
            soft_rows[k].push(ri);
            let shape = &mut shapes[k];
            if let Some(q) = r.eq_row() {
                role[q] = Some(Role::Soft(k, shape.equalities));
                shape.equalities += 1;
                slack_columns[k].push(slack);
                continue;
            }
            let i = shape.bands.len();
            let (upper, lower) = r.band_rows();
            if let Some(q) = upper {
                role[q] = Some(Role::BandUpper(k, i));
            }
            if let Some(q) = lower {
                role[q] = Some(Role::BandLower(k, i));
            }
            shape.bands.push(BandSides {
                lower: lower.is_some(),
                upper: upper.is_some(),
            });
            band_columns[k].push(slack);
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
        let solver = LexicographicQp::with_shapes(
            n,
            n_eq,
            n_ineq,
            &shapes,
            regularization.max(1e-12),
            settings,
        )?;
        Ok(Some(Levels {
            n,
            role,
            hard_eq: dense(n_eq),
            hard_ineq: dense(n_ineq),
            levels: shapes
                .iter()
                .map(|s| {
                    let (me, mb) = (s.equalities, s.bands.len());
                    PriorityLevel {
                        rows: dense(me),
                        weights: vec![0.0; me],
                        bands: BandRows {
                            a: vec![0.0; mb * n],
                            lower: vec![f64::NEG_INFINITY; mb],
                            upper: vec![f64::INFINITY; mb],
                        },
                        band_weights: vec![0.0; mb],
                    }
                })
                .collect(),
            slack_columns,
            band_columns,
            soft_rows,
            diagonal: vec![0.0; n],
            solver,
        }))
    }

    /// Each level's soft rows (indices into the controller's rows), highest level first.
    pub(crate) fn soft_rows(&self) -> &[Vec<usize>] {
        &self.soft_rows
    }

    /// Number of soft levels.
    pub(crate) fn count(&self) -> usize {
        self.levels.len()
    }

    /// Iterations and fallbacks of the last solve.
    pub(crate) fn info(&self) -> LevelsInfo {
        self.solver.info()
    }

    /// Solves the levels for the variables' regularization `regularization` (each level's
    /// joint columns grown by its joint damping, `joint_damping`), the slack weights in `p`,
    /// `A` (values in `structure`'s pattern) and `b`; writes the joint and feature columns of `x` and each level row's slack (`J ẋ
    /// − b` for an equality, the distance of `J ẋ` from its band for a band).
    pub(crate) fn solve(
        &mut self,
        structure: &QpStructure,
        regularization: &[f64],
        joint_damping: (&[f64], &[usize]),
        qp: QpValues<'_>,
        x: &mut [f64],
    ) -> Result<(), QpError> {
        let QpValues { p, a, b } = qp;
        let n = self.n;
        self.hard_eq.a.fill(0.0);
        self.hard_ineq.a.fill(0.0);
        for l in &mut self.levels {
            l.rows.a.fill(0.0);
            l.bands.a.fill(0.0);
        }
        for c in 0..n {
            let span = structure.a_colptr[c]..structure.a_colptr[c + 1];
            for (&q, &value) in structure.a_rowval[span.clone()].iter().zip(&a[span]) {
                let (target, value) = match self.role[q] {
                    Role::HardEq(i) => (&mut self.hard_eq.a[i * n + c], value),
                    Role::HardIneq(i) => (&mut self.hard_ineq.a[i * n + c], value),
                    Role::Soft(k, i) => (&mut self.levels[k].rows.a[i * n + c], value),
                    // Both sides of a band carry J (the lower one negated).
                    Role::BandUpper(k, i) => (&mut self.levels[k].bands.a[i * n + c], value),
                    Role::BandLower(k, i) => (&mut self.levels[k].bands.a[i * n + c], -value),
                };
                *target = value;
            }
        }
        for (q, &bq) in b.iter().enumerate() {
            match self.role[q] {
                Role::HardEq(i) => self.hard_eq.b[i] = bq,
                Role::HardIneq(i) => self.hard_ineq.b[i] = bq,
                Role::Soft(k, i) => self.levels[k].rows.b[i] = bq,
                Role::BandUpper(k, i) => self.levels[k].bands.upper[i] = bq,
                Role::BandLower(k, i) => self.levels[k].bands.lower[i] = -bq,
            }
        }
        for (k, l) in self.levels.iter_mut().enumerate() {
            for (w, &col) in l.weights.iter_mut().zip(&self.slack_columns[k]) {
                *w = p[col];
            }
            for (w, &col) in l.band_weights.iter_mut().zip(&self.band_columns[k]) {
                *w = p[col];
            }
        }
        let (damping, joint_columns) = joint_damping;
        for k in 0..self.levels.len() {
            self.diagonal.copy_from_slice(regularization);
            let extra = damping.get(k).copied().unwrap_or(0.0);
            for &c in joint_columns {
                self.diagonal[c] += extra;
            }
            self.solver.set_level_regularization(k, &self.diagonal)?;
        }
        let solution = self
            .solver
            .solve(&self.hard_eq, &self.hard_ineq, &self.levels)?;
        x[..n].copy_from_slice(solution);
        let dot = |a: &[f64], i: usize, x: &[f64]| -> f64 {
            a[i * n..(i + 1) * n]
                .iter()
                .zip(x)
                .map(|(a, v)| a * v)
                .sum()
        };
        for (k, l) in self.levels.iter().enumerate() {
            for (i, &col) in self.slack_columns[k].iter().enumerate() {
                x[col] = dot(&l.rows.a, i, &x[..n]) - l.rows.b[i];
            }
            for (i, &col) in self.band_columns[k].iter().enumerate() {
                let v = dot(&l.bands.a, i, &x[..n]);
                x[col] = v - v.max(l.bands.lower[i]).min(l.bands.upper[i]);
            }
        }
        Ok(())
    }
}

/// The single QP's values this tick: the slack weights `p`, `A`'s values and `b`.
#[derive(Clone, Copy)]
pub(crate) struct QpValues<'a> {
    pub(crate) p: &'a [f64],
    pub(crate) a: &'a [f64],
    pub(crate) b: &'a [f64],
}
