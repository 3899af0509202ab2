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
//! ([`QpStatus::Infeasible`]). Cycling cannot occur: the chosen constraint is violated by
//! more than the tolerance, so every full step strictly increases the dual objective, and
//! between full steps at most `n` constraints are dropped; the iteration limit
//! ([`SolverSettings::active_set_max_iter`]) bounds the work in any case.

use super::{QpBackend, QpError, QpStatus, QpStructure, SolverSettings, Trouble};

/// Below this, `a² + b²` may have lost precision to underflow (its squares' absolute error,
/// 2⁻¹⁰⁷⁵ at most, is then no longer far below an ulp of the sum).
const GIVENS_TINY: f64 = 1e-300;

/// `√(a² + b²)`, the length a Givens rotation of `(a, b)` leaves: the plain formula where the
/// squares can neither overflow nor underflow, `hypot` only outside that range. This is what
/// LAPACK's `dlartg` does (E. Anderson, "Algorithm 978: Safe scaling in the Level 1 BLAS",
/// ACM TOMS 44(1), 2017); the plain formula is within 1.5 ulp, and costs a tenth of `hypot`.
#[inline]
fn givens_norm(a: f64, b: f64) -> f64 {
    let s = a * a + b * b;
    if (GIVENS_TINY..=f64::MAX).contains(&s) {
        s.sqrt()
    } else {
        a.hypot(b)
    }
}

/// `x ← R⁻¹ x` by back substitution, `R` the leading `x.len()` square of the upper triangular
/// row-major `ra` (row length `n`).
fn back_substitute(ra: &[f64], n: usize, x: &mut [f64]) {
    let iq = x.len();
    for i in (0..iq).rev() {
        let row = &ra[i * n..i * n + iq];
        let (head, tail) = x.split_at_mut(i + 1);
        let mut s = head[i];
        for (a, r) in row[i + 1..].iter().zip(tail.iter()) {
            s -= a * r;
        }
        head[i] = s / row[i];
    }
}

/// `x ← R⁻ᵀ x` by forward substitution, `R` as in [`back_substitute`].
fn forward_substitute_t(ra: &[f64], n: usize, x: &mut [f64]) {
    for i in 0..x.len() {
        let (head, tail) = x.split_at_mut(i);
        let mut s = tail[0];
        for (a, v) in ra[i..].iter().step_by(n).zip(head.iter()) {
            s -= a * v;
        }
        tail[0] = s / ra[i * n + i];
    }
}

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
    /// Per row of `A`: the span `first..end` of its kept columns in `y` (empty: `(0, 0)`).
    row_span: Vec<(usize, usize)>,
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
    /// Per row k of `R`: entries from `r_end[k]` on are zero (built with `R`).
    r_end: Vec<usize>,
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

    /// Builds the reduced problem: `R`, the right-hand side and the constraint rows. (This and
    /// the other phases are kept out of line so that a profile shows what each costs.)
    #[inline(never)]
    fn build(&mut self, p: &[f64], a: &[f64], b: &[f64]) -> Result<(), QpError> {
        let n = self.n;
        // One fill each (not one per row: a short fill is a call to `memset`). The sweep
        // leaves `row` all zero after each soft row, so it is cleared once per build.
        self.rh.fill(0.0);
        self.row.fill(0.0);
        // Zero-weight kept slacks: their rows can always be met, so they are left out and the
        // slack gets a unit weight (its value is set afterwards).
        for (k, (&c, (pw, rk))) in self
            .y_cols
            .iter()
            .zip(self.pw.iter_mut().zip(self.rh.chunks_exact_mut(n)))
            .enumerate()
        {
            let w = p[c];
            if !(w.is_finite() && w >= 0.0) {
                return Err(QpError::Status(QpStatus::Numerical(Trouble::BadData)));
            }
            let w = if self.kept_slack[c] && w == 0.0 {
                1.0
            } else {
                w
            };
            *pw = w;
            rk[k] = w.sqrt();
            self.r_end[k] = k + 1;
        }
        self.rhs.fill(0.0);
        // Soft equality rows, rotated into R one by one.
        for si in 0..self.soft_rows.len() {
            let q = self.soft_rows[si];
            let (sc, sk) = self.row_slack[q].expect("soft rows have an eliminated slack");
            let c = a[sk];
            let w = p[sc];
            if !(w.is_finite() && w >= 0.0 && c.is_finite() && b[q].is_finite()) {
                return Err(QpError::Status(QpStatus::Numerical(Trouble::BadData)));
            }
            if w == 0.0 {
                continue;
            }
            if c == 0.0 {
                return Err(QpError::Status(QpStatus::Numerical(Trouble::BadData)));
            }
            let s = w.sqrt() / c.abs();
            for &(yi, k) in &self.row_entries[self.row_ptr[q]..self.row_ptr[q + 1]] {
                self.row[yi] += s * a[k];
            }
            let mut t = s * b[q];
            // The row is zero before its first structural column and from `end` on; row k of
            // R is zero from `r_end[k]` on. A rotation fills both up to the larger end, so the
            // sweep touches only what can be nonzero (the skipped entries would stay +0).
            let (first, mut end) = self.row_span[q];
            for k in first..n {
                if k >= end {
                    break;
                }
                let (head, tail) = self.row.split_at_mut(k + 1);
                let mk = head[k];
                if mk == 0.0 {
                    // (a −0 would survive into the next row's scatter)
                    head[k] = 0.0;
                    continue;
                }
                let rk = &mut self.rh[k * n..(k + 1) * n];
                let rkk = rk[k];
                let h = givens_norm(rkk, mk);
                let (cs, sn) = (rkk / h, mk / h);
                rk[k] = h;
                head[k] = 0.0;
                end = end.max(self.r_end[k]);
                self.r_end[k] = end;
                for (r, m) in rk[k + 1..end].iter_mut().zip(&mut tail[..end - k - 1]) {
                    let (rv, mv) = (*r, *m);
                    *r = cs * rv + sn * mv;
                    *m = cs * mv - sn * rv;
                }
                let dk = &mut self.rhs[k];
                let d = *dk;
                *dk = cs * d + sn * t;
                t = cs * t - sn * d;
            }
        }
        self.build_constraints(p, a, b)
    }

    /// The constraint rows in G–I form, normalized, written straight into `cn` (a skipped
    /// row's entries are never read).
    #[inline(never)]
    fn build_constraints(&mut self, p: &[f64], a: &[f64], b: &[f64]) -> Result<(), QpError> {
        let n = self.n;
        self.cn.fill(0.0);
        for (ci, ((cn, (kind, cnorm)), cb)) in self
            .cn
            .chunks_exact_mut(n)
            .zip(self.ckind.iter_mut().zip(self.cnorm.iter_mut()))
            .zip(self.cb.iter_mut())
            .enumerate()
        {
            let q = self.con_rows[ci];
            let equality = q < self.n_eq;
            let sign = if equality { 1.0 } else { -1.0 };
            // A kept slack of zero weight makes the row always satisfiable.
            let mut frees_slack = false;
            for &(yi, k) in &self.row_entries[self.row_ptr[q]..self.row_ptr[q + 1]] {
                cn[yi] += a[k];
                let c = self.y_cols[yi];
                if self.kept_slack[c] && p[c] == 0.0 && a[k] != 0.0 {
                    frees_slack = true;
                }
            }
            let nrm = cn.iter().map(|v| v * v).sum::<f64>().sqrt();
            let bq = b[q];
            if bq.is_nan() {
                return Err(QpError::Status(QpStatus::Numerical(Trouble::BadData)));
            }
            *kind = if frees_slack || (!equality && bq == f64::INFINITY) {
                RowKind::Skipped
            } else if nrm == 0.0 {
                // 0 = b or 0 ≤ b: holds or is infeasible on its own.
                let holds = if equality {
                    bq.abs() <= FEAS_TOL
                } else {
                    bq >= -FEAS_TOL
                };
                if !holds {
                    return Err(QpError::Status(QpStatus::Infeasible { proved: true }));
                }
                RowKind::Skipped
            } else if !bq.is_finite() {
                return Err(QpError::Status(QpStatus::Infeasible { proved: true }));
            } else if equality {
                RowKind::Equality
            } else {
                RowKind::Inequality
            };
            *cnorm = nrm;
            if *kind != RowKind::Skipped {
                let f = sign / nrm;
                cn.iter_mut().for_each(|v| *v *= f);
                *cb = f * bq;
            }
        }
        Ok(())
    }

    /// `J = R⁻¹` and the unconstrained minimizer `x0 = R⁻¹ rhs`. Fails if `R` is singular.
    #[inline(never)]
    fn factor(&mut self) -> Result<(), QpError> {
        let n = self.n;
        let max_diag = (0..n).map(|k| self.rh[k * n + k]).fold(0.0f64, f64::max);
        for k in 0..n {
            let rkk = self.rh[k * n + k];
            if !(rkk.is_finite() && rkk > 1e-15 * max_diag && rkk > 0.0) {
                return Err(QpError::Status(QpStatus::Numerical(Trouble::Factorization)));
            }
        }
        // Column jc of R⁻¹ solves R v = e_jc; v is zero below jc. Row i of R is zero from
        // `r_end[i]` on, so the products left out are +0 (a diagonal R costs n divisions).
        self.j.fill(0.0);
        for jc in 0..n {
            for i in (0..=jc).rev() {
                let mut s = if i == jc { 1.0 } else { 0.0 };
                for k in i + 1..self.r_end[i].min(jc + 1) {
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

    /// `d = Jᵀ n_c`. Returns `(‖d₂‖, ‖d‖)`, `d₂ = d[iq..]` (the part of `n_c` outside the
    /// active normals' span, in `H`'s metric).
    fn project(&mut self, c: usize) -> (f64, f64) {
        let n = self.n;
        let iq = self.iq;
        let nc = &self.cn[c * n..(c + 1) * n];
        let mut full = 0.0;
        let mut tail = 0.0;
        for (k, (dk, col)) in self.d.iter_mut().zip(self.j.chunks_exact(n)).enumerate() {
            let s: f64 = col.iter().zip(nc).map(|(a, b)| a * b).sum();
            *dk = s;
            full += s * s;
            if k >= iq {
                tail += s * s;
            }
        }
        (tail.sqrt(), full.sqrt())
    }

    /// `d = Jᵀ n_c`, then `z = J₂ d₂` (the primal step direction) and `r = R⁻¹ d₁` (the dual
    /// one). Returns `(‖d₂‖, ‖d‖)`.
    #[inline(never)]
    fn directions(&mut self, c: usize) -> (f64, f64) {
        let n = self.n;
        let iq = self.iq;
        let norms = self.project(c);
        self.z.fill(0.0);
        for (&dk, col) in self.d[iq..].iter().zip(self.j.chunks_exact(n).skip(iq)) {
            if dk != 0.0 {
                for (z, jv) in self.z.iter_mut().zip(col) {
                    *z += dk * jv;
                }
            }
        }
        self.r[..iq].copy_from_slice(&self.d[..iq]);
        back_substitute(&self.ra, n, &mut self.r[..iq]);
        norms
    }

    /// Adds constraint `c` to the active set, with `d = Jᵀ n_c` from [`Self::project`]:
    /// Givens rotations zero `d[iq+1..]`, applied to `J`'s columns; `d[..=iq]` becomes the new
    /// column of the active set's `R`.
    #[inline(never)]
    fn add(&mut self, c: usize) {
        let n = self.n;
        let iq = self.iq;
        for jj in (iq + 1..n).rev() {
            let (cc0, ss0) = (self.d[jj - 1], self.d[jj]);
            let h = givens_norm(cc0, ss0);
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
            for (a, b) in a_col.iter_mut().zip(&mut hi[..n]) {
                let (t1, t2) = (*a, *b);
                *a = t1 * cc + t2 * ss;
                *b = xny * (t1 + *a) - t2;
            }
        }
        for (i, row) in self.ra.chunks_exact_mut(n).enumerate() {
            row[iq] = if i <= iq { self.d[i] } else { 0.0 };
        }
        self.r_norm = self.r_norm.max(self.d[iq].abs());
        self.active[iq] = c;
        self.in_active[c] = true;
        self.iq += 1;
    }

    /// Removes the active constraint at position `pos` (its multiplier goes with it) and
    /// restores the triangular factor with Givens rotations, applied to `J` as well.
    #[inline(never)]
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
            let h = givens_norm(cc0, ss0);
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
    #[inline(never)]
    fn recompute(&mut self) {
        let n = self.n;
        let iq = self.iq;
        for (v, &c) in self.v.iter_mut().zip(&self.active[..iq]) {
            let nc = &self.cn[c * n..(c + 1) * n];
            *v = self.cb[c] - nc.iter().zip(&self.x0).map(|(a, b)| a * b).sum::<f64>();
        }
        forward_substitute_t(&self.ra, n, &mut self.v[..iq]);
        self.y.copy_from_slice(&self.x0);
        for (&vk, col) in self.v[..iq].iter().zip(self.j.chunks_exact(n)) {
            for (y, jv) in self.y.iter_mut().zip(col) {
                *y += vk * jv;
            }
        }
        self.u[..iq].copy_from_slice(&self.v[..iq]);
        back_substitute(&self.ra, n, &mut self.u[..iq]);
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
            return Err(QpError::Status(QpStatus::IterationLimit));
        }
        Ok(())
    }

    /// The dual method from the current state (an S-pair: `y` minimizes over the active set
    /// with non-negative inequality multipliers).
    #[inline(never)]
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
                    return Err(QpError::Status(QpStatus::Infeasible { proved: true }));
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
                for (y, z) in self.y.iter_mut().zip(&self.z) {
                    *y += t * z;
                }
                for (u, r) in self.u[..self.iq].iter_mut().zip(&self.r) {
                    *u -= t * r;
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

    #[inline(never)]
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
            // Only `d` is needed to add it (`z` and `r` are for the dual steps).
            let (tail, full) = self.project(c);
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
                    return Err(QpError::Status(QpStatus::Infeasible { proved: true }));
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
            let (tail, full) = self.project(c);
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
    #[inline(never)]
    fn refine(&mut self, p: &[f64], a: &[f64], b: &[f64]) {
        let n = self.n;
        let iq = self.iq;
        for ((r, w), y) in self.res.iter_mut().zip(&self.pw).zip(&self.y) {
            *r = w * y;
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
            for &(yi, k) in &self.row_entries[self.row_ptr[q]..self.row_ptr[q + 1]] {
                self.res[yi] += f * a[k];
            }
        }
        for (&c, &uk) in self.active[..iq].iter().zip(&self.u) {
            for (r, nc) in self.res.iter_mut().zip(&self.cn[c * n..(c + 1) * n]) {
                *r -= uk * nc;
            }
        }
        // t = Jᵀ r_d into d; v = R⁻ᵀ r_p.
        for (dk, col) in self.d.iter_mut().zip(self.j.chunks_exact(n)) {
            *dk = col.iter().zip(&self.res).map(|(x, y)| x * y).sum();
        }
        for i in 0..iq {
            self.v[i] = -self.slack(self.active[i]);
        }
        forward_substitute_t(&self.ra, n, &mut self.v[..iq]);
        for (k, col) in self.j.chunks_exact(n).enumerate() {
            let coef = if k < iq { self.v[k] } else { -self.d[k] };
            if coef != 0.0 {
                for (y, jv) in self.y.iter_mut().zip(col) {
                    *y += coef * jv;
                }
            }
        }
        for ((r, v), d) in self.r[..iq].iter_mut().zip(&self.v).zip(&self.d) {
            *r = v + d;
        }
        back_substitute(&self.ra, n, &mut self.r[..iq]);
        for (u, r) in self.u[..iq].iter_mut().zip(&self.r) {
            *u += r;
        }
    }

    /// Writes the full `x` and the multipliers `z` (`P x + Aᵀ z = 0`) from `y` and `u`.
    #[inline(never)]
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
    #[allow(unsafe_code)]
    fn row_dot_y(&self, q: usize, a: &[f64]) -> f64 {
        debug_assert_eq!(a.len(), self.rowval.len());
        debug_assert_eq!(self.y.len(), self.n);
        let mut s = 0.0;
        for &(yi, k) in &self.row_entries[self.row_ptr[q]..self.row_ptr[q + 1]] {
            debug_assert!(k < a.len() && yi < self.y.len());
            // SAFETY: every `(yi, k)` of `row_entries` was made in `new` from an entry
            // `k < nnz` of the structure in a kept column `yi < n`; `solve` has checked that
            // `a.len() == nnz`, and `y` has length `n`.
            s += unsafe { a.get_unchecked(k) * self.y.get_unchecked(yi) };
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
        let mut row_span = Vec::with_capacity(rows);
        for r in by_row {
            let first = r.iter().map(|e| e.0).min();
            let last = r.iter().map(|e| e.0).max();
            row_span.push(first.zip(last).map_or((0, 0), |(f, l)| (f, l + 1)));
            row_entries.extend(r);
            row_ptr.push(row_entries.len());
        }
        // Rows with fewer kept columns are rotated into R first: a row of one column (a
        // posture or joint row) then meets a diagonal R and fills nothing, where after a
        // dense row it would take a rotation per column from its own on.
        let mut soft_rows: Vec<usize> = (0..rows).filter(|q| row_slack[*q].is_some()).collect();
        soft_rows.sort_by_key(|&q| row_ptr[q + 1] - row_ptr[q]);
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
            row_span,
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
            r_end: vec![0; n],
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

#[cfg(test)]
mod tests {
    use super::givens_norm;

    /// `givens_norm` against `hypot` (within 1 ulp ± its own 1.5): in range, where the squares
    /// would overflow or underflow (the `hypot` branch), and with zeros and subnormals.
    #[test]
    fn givens_norm_is_hypot_to_rounding_across_the_whole_range() {
        let mut rng = crate::support::random::SplitMix64::new(7);
        let mut pairs = vec![
            (3e200, 4e200),
            (3e-200, 4e-200),
            (1e308, 1e308),
            (5e-324, 5e-324),
            (0.0, 0.0),
            (0.0, -2.5),
            (-1e-170, 1e-140),
            (1e150, 1e-150),
        ];
        for _ in 0..100_000 {
            let a = 10f64.powf(rng.range(-320.0, 308.0)) * rng.range(-1.0, 1.0);
            let b = 10f64.powf(rng.range(-320.0, 308.0)) * rng.range(-1.0, 1.0);
            pairs.push((a, b));
            // Close magnitudes, as the sweep's diagonal against a row entry.
            pairs.push((a, a * rng.range(-3.0, 3.0)));
        }
        for (a, b) in pairs {
            let h = a.hypot(b);
            let g = givens_norm(a, b);
            if h.is_infinite() {
                // The length itself is above f64::MAX.
                assert_eq!(g, h, "{a:e} {b:e}");
                continue;
            }
            assert!(g >= 0.0, "{a:e} {b:e}: {g:e}");
            assert!(
                (g - h).abs() <= 4.0 * f64::EPSILON * h,
                "{a:e} {b:e}: {g:e} vs {h:e}"
            );
        }
    }
}
