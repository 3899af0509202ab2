//! Strict priorities among least-squares levels, as a sequence of warm-started QPs.
//!
//! Level 0 is the hard rows (equalities and inequalities, e.g. joint limits). Level `k ≥ 1` is a
//! set of rows `J_k x ≈ r_k` with weights: it is optimized, in the weighted least-squares sense,
//! without worsening any level above it. Each level is one QP of the fast path
//! ([`ActiveSetQp`]): minimize `½ Σ w ‖J_k x − r_k‖² + ½ μ ‖x‖²` subject to the hard rows and to
//! every higher level's rows held at the values that level reached, `J_j x = J_j x*_j` (j < k).
//! The residual of a level's optimum is unique (the objective is strictly convex in `J_k x`), so
//! holding `J_j x` is exactly "not worsening level j". The regularization `μ` only makes each
//! QP strictly convex; it biases each level's optimum by O(μ).
//!
//! This is the hierarchy of Kanoun, Lamiraux and Wieber (IEEE T-RO 27(4), 2011), solved as a
//! sequence of QPs rather than by null-space projection because the hard inequalities (limits)
//! then stay exact constraints at every level; the rows held from higher levels are
//! often linearly dependent, which the dual method's dependent-equality rule handles. Each
//! level's solver keeps its active set, so the next tick's solve of that level is warm.

use super::{ActiveSetQp, QpBackend, QpError, QpStructure, SolverSettings};

/// Dense rows `A x (= or ≤) b`, row-major.
#[derive(Clone, Debug, Default)]
pub struct DenseRows {
    /// Row-major coefficients, `rows × n`.
    pub a: Vec<f64>,
    /// Right-hand sides, one per row.
    pub b: Vec<f64>,
}

/// One priority level: rows `J x ≈ r` with a weight per row.
#[derive(Clone, Debug, Default)]
pub struct PriorityLevel {
    /// `J` and `r`.
    pub rows: DenseRows,
    /// Weight of each row (≥ 0).
    pub weights: Vec<f64>,
}

/// One level's QP.
#[derive(Debug)]
struct LevelQp {
    structure: QpStructure,
    qp: ActiveSetQp,
    p: Vec<f64>,
    a: Vec<f64>,
    b: Vec<f64>,
}

/// The lexicographic solver for fixed dimensions (see the module documentation).
#[derive(Debug)]
pub struct LexicographicQp {
    n: usize,
    hard_eq: usize,
    hard_ineq: usize,
    level_rows: Vec<usize>,
    levels: Vec<LevelQp>,
    /// `J_j x*` of every level so far, concatenated.
    held: Vec<f64>,
    /// The regularization of each variable (`μ` for all unless set).
    column_regularization: Vec<f64>,
    x: Vec<f64>,
}

impl LexicographicQp {
    /// A solver for `n` variables, `hard_eq` hard equalities, `hard_ineq` hard inequalities and
    /// levels of `level_rows[k]` rows each; `regularization` is `μ` (> 0).
    pub fn new(
        n: usize,
        hard_eq: usize,
        hard_ineq: usize,
        level_rows: &[usize],
        regularization: f64,
        settings: &SolverSettings,
    ) -> Result<LexicographicQp, QpError> {
        if !(regularization.is_finite() && regularization > 0.0) {
            return Err(QpError::Settings {
                name: "regularization",
                rule: "positive and finite",
                value: regularization,
            });
        }
        let mut levels = Vec::new();
        let mut above = 0;
        for &mk in level_rows {
            // Columns: x, then one slack per row of this level. Rows: this level's soft rows,
            // the rows held from above, the hard equalities; then the hard inequalities.
            let n_eq = mk + above + hard_eq;
            let rows = n_eq + hard_ineq;
            let nx = n + mk;
            let mut a_colptr = vec![0];
            let mut a_rowval = Vec::new();
            for _ in 0..n {
                a_rowval.extend(0..rows);
                a_colptr.push(a_rowval.len());
            }
            for s in 0..mk {
                a_rowval.push(s);
                a_colptr.push(a_rowval.len());
            }
            let structure = QpStructure {
                nx,
                n_eq,
                n_ineq: hard_ineq,
                a_colptr,
                a_rowval,
                slacks: (n..nx).collect(),
            };
            let qp = ActiveSetQp::new(&structure, settings)?;
            levels.push(LevelQp {
                p: vec![regularization; nx],
                a: vec![0.0; structure.nnz()],
                b: vec![0.0; rows],
                structure,
                qp,
            });
            above += mk;
        }
        Ok(LexicographicQp {
            n,
            hard_eq,
            hard_ineq,
            level_rows: level_rows.to_vec(),
            levels,
            held: vec![0.0; above],
            column_regularization: vec![regularization; n],
            x: vec![0.0; n],
        })
    }

    /// Sets the regularization of each variable (`n` values, each ≥ 0 and finite) for the
    /// next solves, in place of the uniform `μ`: the controller's own diagonal of `P`.
    pub fn set_regularization(&mut self, diagonal: &[f64]) -> Result<(), QpError> {
        if diagonal.len() != self.n {
            return Err(QpError::Update(
                "regularization does not match the dimensions".to_string(),
            ));
        }
        if let Some(w) = diagonal.iter().find(|w| !(w.is_finite() && **w >= 0.0)) {
            return Err(QpError::Update(format!("regularization {w}")));
        }
        self.column_regularization.copy_from_slice(diagonal);
        Ok(())
    }

    /// Solves the levels in order; returns `x` of the last one.
    pub fn solve(
        &mut self,
        hard_eq: &DenseRows,
        hard_ineq: &DenseRows,
        levels: &[PriorityLevel],
    ) -> Result<&[f64], QpError> {
        let n = self.n;
        let bad = |what: &str| QpError::Update(format!("{what} do not match the dimensions"));
        if hard_eq.a.len() != self.hard_eq * n
            || hard_eq.b.len() != self.hard_eq
            || hard_ineq.a.len() != self.hard_ineq * n
            || hard_ineq.b.len() != self.hard_ineq
        {
            return Err(bad("hard rows"));
        }
        if levels.len() != self.level_rows.len()
            || levels.iter().zip(&self.level_rows).any(|(l, &m)| {
                l.rows.a.len() != m * n || l.rows.b.len() != m || l.weights.len() != m
            })
        {
            return Err(bad("levels"));
        }
        let mut above = 0;
        for (k, level) in levels.iter().enumerate() {
            let mk = self.level_rows[k];
            let lq = &mut self.levels[k];
            let rows = lq.structure.rows();
            // Row q of the dense system, as (coefficients, rhs).
            let row_of = |q: usize| -> (&[f64], f64) {
                if q < mk {
                    (&level.rows.a[q * n..(q + 1) * n], level.rows.b[q])
                } else if q < mk + above {
                    let (j, i) = locate(&self.level_rows, q - mk);
                    (&levels[j].rows.a[i * n..(i + 1) * n], self.held[q - mk])
                } else if q < mk + above + self.hard_eq {
                    let i = q - mk - above;
                    (&hard_eq.a[i * n..(i + 1) * n], hard_eq.b[i])
                } else {
                    let i = q - mk - above - self.hard_eq;
                    (&hard_ineq.a[i * n..(i + 1) * n], hard_ineq.b[i])
                }
            };
            for c in 0..n {
                for q in 0..rows {
                    lq.a[c * rows + q] = row_of(q).0[c];
                }
            }
            for s in 0..mk {
                lq.a[n * rows + s] = -1.0;
            }
            for (q, bq) in lq.b.iter_mut().enumerate() {
                *bq = row_of(q).1;
            }
            for (s, w) in level.weights.iter().enumerate() {
                // A zero weight leaves the row out of its level (as in the single QP).
                if !(w.is_finite() && *w >= 0.0) {
                    return Err(QpError::Update(format!("level {} weight {w}", k + 1)));
                }
                lq.p[n + s] = *w;
            }
            lq.p[..n].copy_from_slice(&self.column_regularization);
            let x = lq.qp.solve(&lq.p, &lq.a, &lq.b)?;
            self.x.copy_from_slice(&x[..n]);
            // Hold this level's rows where they are now.
            for i in 0..mk {
                let r = &level.rows.a[i * n..(i + 1) * n];
                self.held[above + i] = r.iter().zip(&self.x).map(|(a, x)| a * x).sum();
            }
            above += mk;
        }
        Ok(&self.x)
    }
}

/// Level and row within it of row `i` of the concatenated levels.
fn locate(level_rows: &[usize], mut i: usize) -> (usize, usize) {
    for (j, &m) in level_rows.iter().enumerate() {
        if i < m {
            return (j, i);
        }
        i -= m;
    }
    (level_rows.len(), 0)
}
