//! The dense active-set fast path: the dual method of Goldfarb and Idnani (D. Goldfarb,
//! A. Idnani, "A numerically stable dual method for solving strictly convex quadratic
//! programs", Mathematical Programming 27, 1983, pp. 1–33), warm-started from the previous
//! solve's active set.
//!
//! It is written here because no well-kept, permissively licensed Rust crate implements a dense
//! dual active-set QP solver (quadprog-rs is GPL; the C++ ones, qpmad, eiquadprog, DAQP, are not
//! Rust). The update formulas follow the paper and Powell's and Di Gaspero's implementations.
//!
//! # The problem it solves
//!
//! The controller's QP (`½ xᵀ P x` with `P` diagonal, `A x + s = b`) carries one slack column
//! per soft row. The slack `ε` of a soft *equality* row `a_y y + c ε = b` (listed in
//! [`QpStructure::slacks`]) is eliminated, `ε = (b − a_y y) / c`, which moves its weight into a
//! dense Hessian over the remaining columns `y`:
//!
//! ```text
//! minimize ½ yᵀ H y + gᵀ y,   H = P_y + Σ (w/c²) a_yᵀ a_y,   g = −Σ (w/c²) b a_yᵀ
//! subject to E y = e (hard equalities),   C y ≤ d (inequalities, soft ones with their slack)
//! ```
//!
//! `H` is never formed: its upper-triangular square root `R` (`H = Rᵀ R`) is built by Givens
//! rotations of the weighted rows `√w/|c| · a_y` into `R = diag(√P_y)` (a sequential QR,
//! row-wise stable whatever the order of rows). Its condition number is the square root of
//! `H`'s, which keeps weights spanning 1e-8 to 1e8 solvable to the accuracy of the data.
//! Goldfarb–Idnani then start from `J = R⁻¹` (their `L⁻ᵀ`).
//!
//! # Warm start, degeneracy, cycling
//!
//! The hard equalities are added first and never dropped. The previous solve's active
//! inequalities are then added as if they were equalities; any with a negative multiplier are
//! dropped (most negative first) until the multipliers are dual feasible: the pair is then the
//! solution of a subproblem, the state the dual method starts from. In a steady control loop
//! this is the final active set and the solve ends after one check of the constraints.
//!
//! Constraint rows are normalized to unit length, so the feasibility tolerance is a distance.
//! A constraint whose normal is (numerically) in the span of the active ones cannot be added:
//! the method takes a step in the dual space only and drops a blocking constraint, as the paper
//! prescribes; a dependent equality is skipped if consistent and reported infeasible if not.
//! When no step can make the chosen violated constraint feasible the hard set is infeasible
//! ([`QpStatus::PrimalInfeasible`]). Cycling cannot occur: the chosen constraint is violated by
//! more than the tolerance, so every full step strictly increases the dual objective, and
//! between full steps at most `n` constraints are dropped; the iteration limit
//! ([`SolverSettings::active_set_max_iter`]) bounds the work in any case.

use super::{QpBackend, QpError, QpStatus, QpStructure, SolverSettings};

/// Feasibility tolerance on a normalized constraint row (a distance, relative to `1 + |b|`).
const FEAS_TOL: f64 = 1e-12;
/// A constraint normal whose component outside the active span is below this fraction of its
/// length counts as linearly dependent.
const DEP_TOL: f64 = 1e-11;

/// What a constraint row of the reduced problem is this tick.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
enum RowKind {
    /// A hard equality `nᵀ y = b`.
    Equality,
    /// An inequality `nᵀ y ≥ b`.
    Inequality,
    /// Not part of this tick's problem (an infinite bound, a zero row that holds, or a row of
    /// a slack whose weight is zero).
    Skipped,
}

/// The Goldfarb–Idnani dual active-set backend (see the module documentation). All buffers
/// are made in [`QpBackend::new`]; a solve allocates nothing.
#[derive(Debug)]
pub struct ActiveSetQp {
    nx: usize,
    n_eq: usize,
    rows: usize,
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    /// Per row of `A`: the eliminated slack column and its entry index, if any.
    row_slack: Vec<Option<(usize, usize)>>,
    /// Row-wise index of the kept columns' entries: row `q`'s `(index in y, entry of A)` are
    /// `row_entries[row_ptr[q]..row_ptr[q + 1]]`.
    row_ptr: Vec<usize>,
    row_entries: Vec<(usize, usize)>,
    /// Per column: whether it is a slack kept in `y` (of a soft inequality row).
    kept_slack: Vec<bool>,
    /// Columns of `y`, in order.
    y_cols: Vec<usize>,
    /// Rows of `A` that are eliminated soft equalities.
    soft_rows: Vec<usize>,
    /// Rows of `A` that stay constraints (hard equalities and all inequalities).
    con_rows: Vec<usize>,
    /// Per row of `A`: its index in `con_rows`, or `usize::MAX`.
    con_of_row: Vec<usize>,
    n: usize,
    max_iter: u32,
    // Per-solve data, all sized in `new`.
    /// Normalized constraint normals in G–I form (rows of length n).
    cn: Vec<f64>,
    cb: Vec<f64>,
    cnorm: Vec<f64>,
    ckind: Vec<RowKind>,
    /// Dense scratch row of length n.
    row: Vec<f64>,
    /// `R` (upper triangular, row-major n × n) of `H = Rᵀ R`, then reused for the active set's R.
    rh: Vec<f64>,
    rhs: Vec<f64>,
    /// The diagonal weights of `y` this solve.
    pw: Vec<f64>,
    /// Residual scratch of length n.
    res: Vec<f64>,
    /// G–I's `J` (column-major n × n).
    j: Vec<f64>,
    /// Active set's triangular factor (row-major n × n).
    ra: Vec<f64>,
    x0: Vec<f64>,
    y: Vec<f64>,
    u: Vec<f64>,
    active: Vec<usize>,
    d: Vec<f64>,
    z: Vec<f64>,
    r: Vec<f64>,
    v: Vec<f64>,
    /// Whether constraint `k` is in the active set.
    in_active: Vec<bool>,
    /// Active inequality rows of `A` at the end of the last successful solve.
    warm: Vec<usize>,
    iq: usize,
    n_eq_active: usize,
    r_norm: f64,
    iterations: u32,
    x: Vec<f64>,
    zdual: Vec<f64>,
}

impl ActiveSetQp {
    /// Iterations (active-set changes) of the last solve.
    pub fn iterations(&self) -> u32 {
        self.iterations
    }

    /// Rows of `A` active at the end of the last successful solve (inequalities only).
    pub fn active_inequalities(&self) -> &[usize] {
        &self.warm
    }

    /// The multipliers and the primal solution of the last successful solve.
    pub(crate) fn duals_and_x(&self) -> (&[f64], &[f64]) {
        (&self.zdual, &self.x)
    }

    /// Forgets the warm start: the next solve starts from the unconstrained minimum.
    pub fn reset_warm_start(&mut self) {
        self.warm.clear();
    }

    /// Builds the reduced problem: `R`, the right-hand side and the constraint rows.
    fn build(&mut self, p: &[f64], a: &[f64], b: &[f64]) -> Result<(), QpError> {
        let n = self.n;
        // Zero-weight kept slacks: their rows can always be met, so they are left out and the
        // slack gets a unit weight (its value is set afterwards).
        for (k, &c) in self.y_cols.iter().enumerate() {
            let w = p[c];
            if !(w.is_finite() && w >= 0.0) {
                return Err(QpError::Status(QpStatus::NumericalError));
            }
            let w = if self.kept_slack[c] && w == 0.0 {
                1.0
            } else {
                w
            };
            self.pw[k] = w;
            self.rh[k * n..(k + 1) * n].fill(0.0);
            self.rh[k * n + k] = w.sqrt();
        }
        self.rhs.fill(0.0);
        // Soft equality rows, rotated into R one by one.
        for si in 0..self.soft_rows.len() {
            let q = self.soft_rows[si];
            let (sc, sk) = self.row_slack[q].expect("soft rows have an eliminated slack");
            let c = a[sk];
            let w = p[sc];
            if !(w.is_finite() && w >= 0.0 && c.is_finite() && b[q].is_finite()) {
                return Err(QpError::Status(QpStatus::NumericalError));
            }
            if w == 0.0 {
                continue;
            }
            if c == 0.0 {
                return Err(QpError::Status(QpStatus::NumericalError));
            }
            let s = w.sqrt() / c.abs();
            self.row.fill(0.0);
            self.scatter_row(q, a, s);
            let mut t = s * b[q];
            // Row k of R against the row's tail, as slices: no index checks in the sweep.
            for (k, (rk, dk)) in self
                .rh
                .chunks_exact_mut(n)
                .zip(self.rhs.iter_mut())
                .enumerate()
            {
                let (head, tail) = self.row.split_at_mut(k + 1);
                let mk = head[k];
                if mk == 0.0 {
                    continue;
                }
                let rkk = rk[k];
                let h = rkk.hypot(mk);
                let (cs, sn) = (rkk / h, mk / h);
                rk[k] = h;
                head[k] = 0.0;
                for (r, m) in rk[k + 1..].iter_mut().zip(tail.iter_mut()) {
                    let (rv, mv) = (*r, *m);
                    *r = cs * rv + sn * mv;
                    *m = cs * mv - sn * rv;
                }
                let d = *dk;
                *dk = cs * d + sn * t;
                t = cs * t - sn * d;
            }
        }
        // Constraint rows in G–I form, normalized.
        for ci in 0..self.con_rows.len() {
            let q = self.con_rows[ci];
            self.row.fill(0.0);
            let equality = q < self.n_eq;
            let sign = if equality { 1.0 } else { -1.0 };
            let frees_slack = self.scatter_con(q, a, p);
            let nrm = self.row.iter().map(|v| v * v).sum::<f64>().sqrt();
            let bq = b[q];
            if bq.is_nan() {
                return Err(QpError::Status(QpStatus::NumericalError));
            }
            let kind = if frees_slack || (!equality && bq == f64::INFINITY) {
                RowKind::Skipped
            } else if nrm == 0.0 {
                // 0 = b or 0 ≤ b: holds or is infeasible on its own.
                let holds = if equality {
                    bq.abs() <= FEAS_TOL
                } else {
                    bq >= -FEAS_TOL
                };
                if !holds {
                    return Err(QpError::Status(QpStatus::PrimalInfeasible));
                }
                RowKind::Skipped
            } else if !bq.is_finite() {
                return Err(QpError::Status(QpStatus::PrimalInfeasible));
            } else if equality {
                RowKind::Equality
            } else {
                RowKind::Inequality
            };
            self.ckind[ci] = kind;
            self.cnorm[ci] = nrm;
            if kind != RowKind::Skipped {
                let f = sign / nrm;
                for k in 0..n {
                    self.cn[ci * n + k] = f * self.row[k];
                }
                self.cb[ci] = f * bq;
            }
        }
        Ok(())
    }

    /// Adds `scale ×` the `y` part of row `q` of `A` into `self.row`.
    fn scatter_row(&mut self, q: usize, a: &[f64], scale: f64) {
        for e in self.row_ptr[q]..self.row_ptr[q + 1] {
            let (yi, k) = self.row_entries[e];
            self.row[yi] += scale * a[k];
        }
    }

    /// Writes the `y` part of constraint row `q` into `self.row`; returns whether the row
    /// holds a kept slack of zero weight (which makes it always satisfiable).
    fn scatter_con(&mut self, q: usize, a: &[f64], p: &[f64]) -> bool {
        let mut frees = false;
        for e in self.row_ptr[q]..self.row_ptr[q + 1] {
            let (yi, k) = self.row_entries[e];
            self.row[yi] += a[k];
            let c = self.y_cols[yi];
            if self.kept_slack[c] && p[c] == 0.0 && a[k] != 0.0 {
                frees = true;
            }
        }
        frees
    }

    /// `J = R⁻¹` and the unconstrained minimizer `x0 = R⁻¹ rhs`. Fails if `R` is singular.
    fn factor(&mut self) -> Result<(), QpError> {
        let n = self.n;
        let max_diag = (0..n).map(|k| self.rh[k * n + k]).fold(0.0f64, f64::max);
        for k in 0..n {
            let rkk = self.rh[k * n + k];
            if !(rkk.is_finite() && rkk > 1e-15 * max_diag && rkk > 0.0) {
                return Err(QpError::Status(QpStatus::NumericalError));
            }
        }
        // Column jc of R⁻¹ solves R v = e_jc; v is zero below jc.
        self.j.fill(0.0);
        for jc in 0..n {
            for i in (0..=jc).rev() {
                let mut s = if i == jc { 1.0 } else { 0.0 };
                for k in i + 1..=jc {
                    s -= self.rh[i * n + k] * self.j[jc * n + k];
                }
                self.j[jc * n + i] = s / self.rh[i * n + i];
            }
        }
        for i in 0..n {
            let mut s = 0.0;
            for k in i..n {
                s += self.j[k * n + i] * self.rhs[k];
            }
            self.x0[i] = s;
        }
        Ok(())
    }

    /// `d = Jᵀ n_c`, then `z = J₂ d₂` (the primal step direction) and `r = R⁻¹ d₁` (the dual
    /// one). Returns `(‖d₂‖, ‖d‖)`.
    fn directions(&mut self, c: usize) -> (f64, f64) {
        let n = self.n;
        let iq = self.iq;
        let nc = &self.cn[c * n..(c + 1) * n];
        let mut full = 0.0;
        let mut tail = 0.0;
        for k in 0..n {
            let col = &self.j[k * n..(k + 1) * n];
            let s: f64 = col.iter().zip(nc).map(|(a, b)| a * b).sum();
            self.d[k] = s;
            full += s * s;
            if k >= iq {
                tail += s * s;
            }
        }
        self.z.fill(0.0);
        for k in iq..n {
            let dk = self.d[k];
            if dk != 0.0 {
                for i in 0..n {
                    self.z[i] += dk * self.j[k * n + i];
                }
            }
        }
        for i in (0..iq).rev() {
            let mut s = self.d[i];
            for k in i + 1..iq {
                s -= self.ra[i * n + k] * self.r[k];
            }
            self.r[i] = s / self.ra[i * n + i];
        }
        (tail.sqrt(), full.sqrt())
    }

    /// Adds constraint `c` to the active set, with `d = Jᵀ n_c` from [`Self::directions`]:
    /// Givens rotations zero `d[iq+1..]`, applied to `J`'s columns; `d[..=iq]` becomes the new
    /// column of the active set's `R`.
    fn add(&mut self, c: usize) {
        let n = self.n;
        let iq = self.iq;
        for jj in (iq + 1..n).rev() {
            let (cc0, ss0) = (self.d[jj - 1], self.d[jj]);
            let h = cc0.hypot(ss0);
            if h == 0.0 {
                continue;
            }
            self.d[jj] = 0.0;
            let (mut cc, mut ss) = (cc0 / h, ss0 / h);
            if cc < 0.0 {
                cc = -cc;
                ss = -ss;
                self.d[jj - 1] = -h;
            } else {
                self.d[jj - 1] = h;
            }
            let xny = ss / (1.0 + cc);
            let (lo, hi) = self.j.split_at_mut(jj * n);
            let a_col = &mut lo[(jj - 1) * n..];
            let b_col = &mut hi[..n];
            for k in 0..n {
                let (t1, t2) = (a_col[k], b_col[k]);
                a_col[k] = t1 * cc + t2 * ss;
                b_col[k] = xny * (t1 + a_col[k]) - t2;
            }
        }
        for i in 0..=iq {
            self.ra[i * n + iq] = self.d[i];
        }
        for i in iq + 1..n {
            self.ra[i * n + iq] = 0.0;
        }
        self.r_norm = self.r_norm.max(self.d[iq].abs());
        self.active[iq] = c;
        self.in_active[c] = true;
        self.iq += 1;
    }

    /// Removes the active constraint at position `pos` (its multiplier goes with it) and
    /// restores the triangular factor with Givens rotations, applied to `J` as well.
    fn drop_at(&mut self, pos: usize) {
        let n = self.n;
        let iq = self.iq;
        self.in_active[self.active[pos]] = false;
        for i in pos..iq - 1 {
            self.active[i] = self.active[i + 1];
            self.u[i] = self.u[i + 1];
            for jj in 0..n {
                self.ra[jj * n + i] = self.ra[jj * n + i + 1];
            }
        }
        for jj in 0..n {
            self.ra[jj * n + iq - 1] = 0.0;
        }
        self.iq -= 1;
        let iq = self.iq;
        for jj in pos..iq {
            let (cc0, ss0) = (self.ra[jj * n + jj], self.ra[(jj + 1) * n + jj]);
            let h = cc0.hypot(ss0);
            if h == 0.0 {
                continue;
            }
            let (mut cc, mut ss) = (cc0 / h, ss0 / h);
            self.ra[(jj + 1) * n + jj] = 0.0;
            if cc < 0.0 {
                self.ra[jj * n + jj] = -h;
                cc = -cc;
                ss = -ss;
            } else {
                self.ra[jj * n + jj] = h;
            }
            let xny = ss / (1.0 + cc);
            for k in jj + 1..iq {
                let (t1, t2) = (self.ra[jj * n + k], self.ra[(jj + 1) * n + k]);
                self.ra[jj * n + k] = t1 * cc + t2 * ss;
                self.ra[(jj + 1) * n + k] = xny * (t1 + self.ra[jj * n + k]) - t2;
            }
            let (lo, hi) = self.j.split_at_mut((jj + 1) * n);
            let a_col = &mut lo[jj * n..];
            let b_col = &mut hi[..n];
            for k in 0..n {
                let (t1, t2) = (a_col[k], b_col[k]);
                a_col[k] = t1 * cc + t2 * ss;
                b_col[k] = xny * (a_col[k] + t1) - t2;
            }
        }
    }

    /// The minimizer over the active constraints as equalities and its multipliers:
    /// `v = R⁻ᵀ (b_A − Nᵀ x0)`, `y = x0 + J₁ v`, `u = R⁻¹ v`.
    fn recompute(&mut self) {
        let n = self.n;
        let iq = self.iq;
        for i in 0..iq {
            let c = self.active[i];
            let nc = &self.cn[c * n..(c + 1) * n];
            let mut s = self.cb[c] - nc.iter().zip(&self.x0).map(|(a, b)| a * b).sum::<f64>();
            for k in 0..i {
                s -= self.ra[k * n + i] * self.v[k];
            }
            self.v[i] = s / self.ra[i * n + i];
        }
        self.y.copy_from_slice(&self.x0);
        for k in 0..iq {
            let vk = self.v[k];
            for i in 0..n {
                self.y[i] += vk * self.j[k * n + i];
            }
        }
        for i in (0..iq).rev() {
            let mut s = self.v[i];
            for k in i + 1..iq {
                s -= self.ra[i * n + k] * self.u[k];
            }
            self.u[i] = s / self.ra[i * n + i];
        }
    }

    /// `n_cᵀ y − b_c`.
    #[inline]
    fn slack(&self, c: usize) -> f64 {
        let n = self.n;
        let nc = &self.cn[c * n..(c + 1) * n];
        nc.iter().zip(&self.y).map(|(a, b)| a * b).sum::<f64>() - self.cb[c]
    }

    fn tolerance(&self, c: usize) -> f64 {
        FEAS_TOL * (1.0 + self.cb[c].abs())
    }

    fn count_iteration(&mut self) -> Result<(), QpError> {
        self.iterations += 1;
        if self.iterations > self.max_iter {
            return Err(QpError::Status(QpStatus::MaxIterations));
        }
        Ok(())
    }

    /// The dual method from the current state (an S-pair: `y` minimizes over the active set
    /// with non-negative inequality multipliers).
    fn iterate(&mut self) -> Result<(), QpError> {
        let m = self.con_rows.len();
        loop {
            // The most violated inequality (rows are normalized: a distance).
            let mut worst = 0.0;
            let mut p = usize::MAX;
            for c in 0..m {
                if self.ckind[c] != RowKind::Inequality || self.in_active[c] {
                    continue;
                }
                let s = self.slack(c);
                if s < -self.tolerance(c) && s < worst {
                    worst = s;
                    p = c;
                }
            }
            if p == usize::MAX {
                return Ok(());
            }
            let mut u_p = 0.0;
            loop {
                self.count_iteration()?;
                let (tail, full) = self.directions(p);
                let dependent = tail <= DEP_TOL * full;
                // Partial step: the largest dual step keeping active multipliers ≥ 0.
                let mut t1 = f64::INFINITY;
                let mut blocking = usize::MAX;
                for k in self.n_eq_active..self.iq {
                    if self.r[k] > 0.0 {
                        let t = self.u[k] / self.r[k];
                        if t < t1 {
                            t1 = t;
                            blocking = k;
                        }
                    }
                }
                // zᵀ n_p = ‖d₂‖², the curvature along the step.
                let s_p = self.slack(p);
                let t2 = if dependent {
                    f64::INFINITY
                } else {
                    (-s_p / (tail * tail)).max(0.0)
                };
                if t1 == f64::INFINITY && t2 == f64::INFINITY {
                    return Err(QpError::Status(QpStatus::PrimalInfeasible));
                }
                if t2 == f64::INFINITY {
                    // Step in the dual space only, then drop the blocking constraint.
                    for k in 0..self.iq {
                        self.u[k] -= t1 * self.r[k];
                    }
                    u_p += t1;
                    self.drop_at(blocking);
                    continue;
                }
                let t = t1.min(t2);
                for i in 0..self.n {
                    self.y[i] += t * self.z[i];
                }
                for k in 0..self.iq {
                    self.u[k] -= t * self.r[k];
                }
                u_p += t;
                if t2 <= t1 {
                    self.u[self.iq] = u_p;
                    self.add(p);
                    break;
                }
                self.drop_at(blocking);
            }
        }
    }

    fn solve_reduced(&mut self, p: &[f64], a: &[f64], b: &[f64]) -> Result<(), QpError> {
        self.iterations = 0;
        self.build(p, a, b)?;
        self.factor()?;
        let m = self.con_rows.len();
        self.in_active[..m].fill(false);
        self.iq = 0;
        self.r_norm = 1.0;
        self.y.copy_from_slice(&self.x0);
        // Hard equalities first; a dependent one is checked for consistency afterwards.
        let mut skipped_equality = false;
        for c in 0..m {
            if self.ckind[c] != RowKind::Equality {
                continue;
            }
            let (tail, full) = self.directions(c);
            if tail <= DEP_TOL * full || self.iq == self.n {
                skipped_equality = true;
                continue;
            }
            self.add(c);
        }
        self.n_eq_active = self.iq;
        self.recompute();
        if skipped_equality {
            for c in 0..m {
                if self.ckind[c] == RowKind::Equality
                    && !self.in_active[c]
                    && self.slack(c).abs() > 1e3 * self.tolerance(c)
                {
                    return Err(QpError::Status(QpStatus::PrimalInfeasible));
                }
            }
        }
        // Warm start: last solve's active inequalities, then drop negative multipliers.
        let mut warmed = false;
        for wi in 0..self.warm.len() {
            let q = self.warm[wi];
            let c = self.con_of_row[q];
            if c == usize::MAX || self.ckind[c] != RowKind::Inequality || self.in_active[c] {
                continue;
            }
            if self.iq == self.n {
                break;
            }
            let (tail, full) = self.directions(c);
            if tail <= DEP_TOL * full {
                continue;
            }
            self.add(c);
            warmed = true;
        }
        if warmed {
            loop {
                self.recompute();
                // Strictly negative: a relative tolerance would let a small multiplier of a
                // lightly weighted row hide behind the large ones of heavy rows.
                let mut worst = 0.0;
                let mut pos = usize::MAX;
                for k in self.n_eq_active..self.iq {
                    if self.u[k] < worst {
                        worst = self.u[k];
                        pos = k;
                    }
                }
                if pos == usize::MAX {
                    break;
                }
                self.count_iteration()?;
                self.drop_at(pos);
            }
        }
        self.iterate()
    }

    /// One step of iterative refinement on the final active set. The dual residual
    /// `r_d = H y + g − N u` is evaluated from the rows themselves (`H` is never squared), the
    /// primal one `r_p = b_A − Nᵀ y` directly; with `t = Jᵀ r_d` and `v = R⁻ᵀ r_p` the
    /// correction of the equality-constrained problem is `δy = J₁ v − J₂ t₂`,
    /// `δu = R⁻¹ (v + t₁)` (since `Jᵀ N = [R; 0]` and `Lᵀ J = Q`).
    fn refine(&mut self, p: &[f64], a: &[f64], b: &[f64]) {
        let n = self.n;
        let iq = self.iq;
        for k in 0..n {
            self.res[k] = self.pw[k] * self.y[k];
        }
        for si in 0..self.soft_rows.len() {
            let q = self.soft_rows[si];
            let Some((sc, sk)) = self.row_slack[q] else {
                continue;
            };
            let (w, c) = (p[sc], a[sk]);
            if w == 0.0 || c == 0.0 {
                continue;
            }
            let f = w / (c * c) * (self.row_dot_y(q, a) - b[q]);
            for e in self.row_ptr[q]..self.row_ptr[q + 1] {
                let (yi, k) = self.row_entries[e];
                self.res[yi] += f * a[k];
            }
        }
        for k in 0..iq {
            let c = self.active[k];
            let uk = self.u[k];
            for i in 0..n {
                self.res[i] -= uk * self.cn[c * n + i];
            }
        }
        // t = Jᵀ r_d into d; v = R⁻ᵀ r_p.
        for k in 0..n {
            let col = &self.j[k * n..(k + 1) * n];
            self.d[k] = col.iter().zip(&self.res).map(|(x, y)| x * y).sum();
        }
        for i in 0..iq {
            let mut s = -self.slack(self.active[i]);
            for k in 0..i {
                s -= self.ra[k * n + i] * self.v[k];
            }
            self.v[i] = s / self.ra[i * n + i];
        }
        for k in 0..n {
            let coef = if k < iq { self.v[k] } else { -self.d[k] };
            if coef != 0.0 {
                for i in 0..n {
                    self.y[i] += coef * self.j[k * n + i];
                }
            }
        }
        for i in (0..iq).rev() {
            let mut s = self.v[i] + self.d[i];
            for k in i + 1..iq {
                s -= self.ra[i * n + k] * self.r[k];
            }
            self.r[i] = s / self.ra[i * n + i];
        }
        for k in 0..iq {
            self.u[k] += self.r[k];
        }
    }

    /// Writes the full `x` and the multipliers `z` (`P x + Aᵀ z = 0`) from `y` and `u`.
    fn expand(&mut self, p: &[f64], a: &[f64], b: &[f64]) -> Result<(), QpError> {
        for (k, &c) in self.y_cols.iter().enumerate() {
            self.x[c] = self.y[k];
        }
        self.zdual.fill(0.0);
        for k in 0..self.iq {
            let c = self.active[k];
            let q = self.con_rows[c];
            let sign = if q < self.n_eq { -1.0 } else { 1.0 };
            self.zdual[q] = sign * self.u[k] / self.cnorm[c];
        }
        // Eliminated slacks: ε = (b − a_y y)/c; multiplier from the slack's stationarity.
        for si in 0..self.soft_rows.len() {
            let q = self.soft_rows[si];
            let (sc, sk) = self.row_slack[q].expect("soft rows have an eliminated slack");
            let ay = self.row_dot_y(q, a);
            let c = a[sk];
            let eps = if c == 0.0 { 0.0 } else { (b[q] - ay) / c };
            self.x[sc] = eps;
            self.zdual[q] = if c == 0.0 { 0.0 } else { -p[sc] * eps / c };
        }
        // Zero-weight kept slacks: the smallest |ε| that meets their rows.
        for (ci, &c) in self.y_cols.iter().enumerate() {
            if !(self.kept_slack[c] && p[c] == 0.0) {
                continue;
            }
            let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
            for k in self.colptr[c]..self.colptr[c + 1] {
                let q = self.rowval[k];
                let coef = a[k];
                if coef == 0.0 {
                    continue;
                }
                let rest = self.row_dot_y(q, a) - coef * self.y[ci];
                let bound = (b[q] - rest) / coef;
                if q < self.n_eq {
                    (lo, hi) = (bound, bound);
                } else if coef > 0.0 {
                    hi = hi.min(bound);
                } else {
                    lo = lo.max(bound);
                }
            }
            let eps = if lo > hi { lo } else { 0.0f64.clamp(lo, hi) };
            self.x[c] = eps;
        }
        if self.x.iter().any(|v| !v.is_finite()) {
            return Err(QpError::NonFinite);
        }
        Ok(())
    }

    /// `a_q · x` over the kept columns (the current `y`).
    fn row_dot_y(&self, q: usize, a: &[f64]) -> f64 {
        let mut s = 0.0;
        for e in self.row_ptr[q]..self.row_ptr[q + 1] {
            let (yi, k) = self.row_entries[e];
            s += a[k] * self.y[yi];
        }
        s
    }
}

impl QpBackend for ActiveSetQp {
    fn new(structure: &QpStructure, settings: &SolverSettings) -> Result<ActiveSetQp, QpError> {
        settings.validate()?;
        let nx = structure.nx;
        let rows = structure.rows();
        if structure.a_colptr.len() != nx + 1
            || structure.a_colptr.last() != Some(&structure.nnz())
            || structure.a_rowval.iter().any(|&r| r >= rows)
        {
            return Err(QpError::Setup(
                "malformed compressed-column structure".into(),
            ));
        }
        let mut row_slack = vec![None; rows];
        let mut reduced = vec![0usize; nx];
        let mut kept_slack = vec![false; nx];
        let mut is_slack = vec![false; nx];
        for &c in &structure.slacks {
            if c >= nx {
                return Err(QpError::Setup(format!("slack column {c} out of range")));
            }
            is_slack[c] = true;
        }
        for c in 0..nx {
            let (s, e) = (structure.a_colptr[c], structure.a_colptr[c + 1]);
            if is_slack[c] && e == s + 1 && structure.a_rowval[s] < structure.n_eq {
                let q = structure.a_rowval[s];
                if row_slack[q].is_none() {
                    row_slack[q] = Some((c, s));
                    reduced[c] = usize::MAX;
                    continue;
                }
            }
            kept_slack[c] = is_slack[c];
        }
        let mut y_cols = Vec::new();
        for (c, yi) in reduced.iter_mut().enumerate() {
            if *yi != usize::MAX {
                *yi = y_cols.len();
                y_cols.push(c);
            }
        }
        let mut by_row: Vec<Vec<(usize, usize)>> = vec![Vec::new(); rows];
        for (c, &yi) in reduced.iter().enumerate() {
            if yi == usize::MAX {
                continue;
            }
            for k in structure.a_colptr[c]..structure.a_colptr[c + 1] {
                by_row[structure.a_rowval[k]].push((yi, k));
            }
        }
        let mut row_ptr = vec![0];
        let mut row_entries = Vec::new();
        for r in by_row {
            row_entries.extend(r);
            row_ptr.push(row_entries.len());
        }
        let soft_rows: Vec<usize> = (0..rows).filter(|q| row_slack[*q].is_some()).collect();
        let con_rows: Vec<usize> = (0..rows).filter(|q| row_slack[*q].is_none()).collect();
        let mut con_of_row = vec![usize::MAX; rows];
        for (i, &q) in con_rows.iter().enumerate() {
            con_of_row[q] = i;
        }
        let n = y_cols.len();
        let m = con_rows.len();
        Ok(ActiveSetQp {
            nx,
            n_eq: structure.n_eq,
            rows,
            colptr: structure.a_colptr.clone(),
            rowval: structure.a_rowval.clone(),
            row_slack,
            row_ptr,
            row_entries,
            kept_slack,
            y_cols,
            soft_rows,
            con_rows,
            con_of_row,
            n,
            max_iter: settings.active_set_max_iter,
            cn: vec![0.0; m * n],
            cb: vec![0.0; m],
            cnorm: vec![0.0; m],
            ckind: vec![RowKind::Skipped; m],
            row: vec![0.0; n],
            rh: vec![0.0; n * n],
            rhs: vec![0.0; n],
            pw: vec![0.0; n],
            res: vec![0.0; n],
            j: vec![0.0; n * n],
            ra: vec![0.0; n * n],
            x0: vec![0.0; n],
            y: vec![0.0; n],
            u: vec![0.0; n + 1],
            active: vec![0; n + 1],
            d: vec![0.0; n],
            z: vec![0.0; n],
            r: vec![0.0; n + 1],
            v: vec![0.0; n + 1],
            in_active: vec![false; m],
            warm: Vec::with_capacity(n),
            iq: 0,
            n_eq_active: 0,
            r_norm: 1.0,
            iterations: 0,
            x: vec![0.0; nx],
            zdual: Vec::with_capacity(rows),
        })
    }

    fn solve(&mut self, p: &[f64], a: &[f64], b: &[f64]) -> Result<&[f64], QpError> {
        if p.len() != self.nx || a.len() != self.rowval.len() || b.len() != self.rows {
            return Err(QpError::Update(
                "data lengths do not match the structure".into(),
            ));
        }
        if self.zdual.len() != self.rows {
            // Sized once; `duals` is empty before the first solve, as Clarabel's.
            self.zdual.resize(self.rows, 0.0);
        }
        match self.solve_reduced(p, a, b) {
            Ok(()) => {
                self.refine(p, a, b);
                self.expand(p, a, b)?;
                self.warm.clear();
                for k in self.n_eq_active..self.iq {
                    self.warm.push(self.con_rows[self.active[k]]);
                }
                Ok(&self.x)
            }
            Err(e) => Err(e),
        }
    }

    fn duals(&self) -> &[f64] {
        &self.zdual
    }

    fn info(&self) -> super::SolveInfo {
        super::SolveInfo {
            iterations: self.iterations,
            fallback: false,
        }
    }
}
