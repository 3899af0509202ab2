//! Singularity-robust damping that acts only where the task is not well posed: along the
//! ill-conditioned directions of the task, and while a step is not achieved.
//!
//! The soft equality rows that move a joint (one group for the single weighted QP, one per
//! level with priorities) are stacked, each row scaled by `√(w_c / w_max)` (so the damping
//! depends on the ratios of the weights only), into `J̃` (m rows over the n variable columns
//! they touch), with `r̃` their demands scaled alike. Two terms:
//!
//! 1. **Along singular directions.** With `J̃ = Σ σ_i ũ_i ṽ_iᵀ`, damped least squares along
//!    direction i gives `σ_i / (σ_i² + ν_i) · ũ_iᵀ r̃`; the undamped solution of the demand
//!    filtered to `r̃' = r̃ − Σ_i ν_i / (σ_i² + ν_i) · ũ_i ũ_iᵀ r̃` is exactly that
//!    (Maciejewski and Klein's numerical filtering, IEEE T-RA 4(6), 1988), and the QP keeps
//!    its diagonal `P` and its structure. `ν_i = (1 − σ_i²/ε²)² ν₀` below ε and 0 above (the
//!    variable damping of Nakamura and Hanafusa, ASME JDSMC 108, 1986, and Chiaverini, IEEE
//!    T-RA 13(3), 1997, made C¹): the speed along a direction through a singularity is at
//!    most `|ũᵀ r̃| / (2 √ν₀)`, and `r̃'` is a spectral function of `J̃ J̃ᵀ`, continuous through
//!    a singularity and through crossings of singular values.
//! 2. **While a step is not achieved.** Every joint's weight grows by `ψ(ρ) λ E`, with
//!    `E = ½ Σ (w_c / w_max) r_c²` over the group's rows that move a joint (bands by the
//!    distance of 0 from them; Sugihara's Levenberg–Marquardt damping, IEEE T-RO 27(5), 2011)
//!    and `ρ` the fraction of the (filtered) weighted demand the previous tick's command left
//!    unmet, `ψ` following a C¹ step from 0 at `ρ = 0.05` to 1 at `ρ = 0.2` with a time
//!    constant of 50 ms (the damping raises `ρ` itself, which must not switch it in a tick). At an unreachable
//!    target or against the velocity limits most of the demand is unmet, and the damping gives
//!    the null space and the saturated directions the curvature that keeps the command from
//!    jumping between the corners of the velocity box; a feasible task meets its demand (to the
//!    regularization's `μ/σ²`) and is not damped.
//!
//! A well-conditioned task whose steps are achieved is thus solved undamped. Most ticks are
//! certified well-conditioned without a decomposition: when the group has more rows than
//! columns and its one-column rows (a posture) alone give every column `Σ ŵ a² ≥ ε²`
//! (`J̃ᵀJ̃` is at least that diagonal); or when `J̃` is within `δ` (Frobenius) of a `J̃_ref`
//! whose smallest singular value was shown to be at least `ε + δ` (Weyl's inequality), by a
//! Cholesky factorization of its Gram matrix less `(ε + δ)²` (which exists exactly when every
//! singular value is above `ε + δ`). Only below ε is the Gram matrix decomposed (cyclic
//! Jacobi).

use super::rows::Row;

/// The time constant (s) with which the joint damping follows how much of the demand is
/// unmet.
pub(crate) const JOINT_DAMPING_TIME: f64 = 0.05;

/// The damping's parameters (see [`ControllerSettings`](super::ControllerSettings)).
#[derive(Copy, Clone, Debug, PartialEq)]
pub(crate) struct DampingParameters {
    /// λ, the factor of the task error `E`.
    pub(crate) lambda: f64,
    /// ε, the singular value below which a direction is damped.
    pub(crate) threshold: f64,
    /// ν₀, the damping of a direction at σ = 0.
    pub(crate) floor: f64,
}

/// One soft equality row of a group.
#[derive(Clone, Debug)]
struct GroupRow {
    /// Its QP row (an equality), whose entry of `b` is its demand.
    b_row: usize,
    /// Its slack column (its weight in `P`).
    slack: usize,
    /// Its constraint (inactive phases leave it out).
    constraint: usize,
    /// Its entries: `(index into A's values, column of J̃)`.
    entries: std::ops::Range<usize>,
}

/// What the certificate of the last decomposition allows.
#[derive(Clone, Debug)]
struct Certificate {
    /// `J̃_ref`, dense, by group row.
    reference: Vec<f64>,
    /// The active rows it was made with.
    active: Vec<usize>,
    /// A lower bound of σ_min(J̃_ref): σ_min(J̃) ≥ bound − ‖J̃ − J̃_ref‖_F. Negative: none.
    bound: f64,
}

/// The damping of one group of soft rows.
#[derive(Clone, Debug)]
pub(crate) struct GroupDamping {
    parameters: DampingParameters,
    rows: Vec<GroupRow>,
    /// Entries of all rows (see [`GroupRow::entries`]).
    entries: Vec<(usize, usize)>,
    /// The rows (indices into the controller's rows) whose demands make `E`.
    energy_rows: Vec<usize>,
    /// Columns of `J̃`.
    n: usize,
    // Per-tick storage, allocated once.
    active: Vec<usize>,
    scale: Vec<f64>,
    jt: Vec<f64>,
    diagonal: Vec<f64>,
    gram: Vec<f64>,
    factor: Vec<f64>,
    vectors: Vec<f64>,
    values: Vec<f64>,
    demand: Vec<f64>,
    direction: Vec<f64>,
    certificate: Certificate,
    /// The fraction of the weighted demand the last command left unmet (0 before any).
    unmet: f64,
    /// ψ, following `ψ(unmet)` with a time constant of [`JOINT_DAMPING_TIME`] (s).
    psi: f64,
}

impl GroupDamping {
    /// The damping of the soft rows `group` (indices into `rows`) of a QP whose `A` has the
    /// compressed columns `(colptr, rowval)` over `variables` variable columns.
    pub(crate) fn new(
        parameters: DampingParameters,
        rows: &[Row],
        group: &[usize],
        colptr: &[usize],
        rowval: &[usize],
        variables: usize,
    ) -> GroupDamping {
        let energy_rows: Vec<usize> = group
            .iter()
            .copied()
            .filter(|&i| rows[i].moves_joints && rows[i].slack.is_some())
            .collect();
        // The QP row of each equality row of the group, and its position in the group.
        let mut position = std::collections::HashMap::new();
        let mut group_rows = Vec::new();
        for &i in &energy_rows {
            let r = &rows[i];
            if let (Some(q), Some(slack)) = (r.eq_row(), r.slack) {
                position.insert(q, group_rows.len());
                group_rows.push((q, slack, r.constraint, Vec::new()));
            }
        }
        let mut column_of = vec![usize::MAX; variables];
        let mut n = 0;
        for c in 0..variables {
            for (k, row) in rowval
                .iter()
                .enumerate()
                .take(colptr[c + 1])
                .skip(colptr[c])
            {
                if let Some(&g) = position.get(row) {
                    if column_of[c] == usize::MAX {
                        column_of[c] = n;
                        n += 1;
                    }
                    group_rows[g].3.push((k, column_of[c]));
                }
            }
        }
        let mut entries = Vec::new();
        let rows_out = group_rows
            .into_iter()
            .map(|(b_row, slack, constraint, e)| {
                let start = entries.len();
                entries.extend(e);
                GroupRow {
                    b_row,
                    slack,
                    constraint,
                    entries: start..entries.len(),
                }
            })
            .collect::<Vec<_>>();
        let m = rows_out.len();
        let k = m.min(n).max(1);
        GroupDamping {
            parameters,
            energy_rows,
            n,
            active: Vec::with_capacity(m),
            scale: vec![0.0; m],
            jt: vec![0.0; m * n],
            diagonal: vec![0.0; n],
            gram: vec![0.0; k * k],
            factor: vec![0.0; k * k],
            vectors: vec![0.0; k * k],
            values: vec![0.0; k],
            demand: vec![0.0; m],
            direction: vec![0.0; m],
            certificate: Certificate {
                reference: vec![0.0; m * n],
                active: Vec::with_capacity(m),
                bound: -1.0,
            },
            unmet: 0.0,
            psi: 0.0,
            rows: rows_out,
            entries,
        }
    }

    /// Forgets the last command (a robot at rest, or a failed tick).
    pub(crate) fn reset(&mut self) {
        self.unmet = 0.0;
        self.psi = 0.0;
    }

    /// The damping `ψ λ E` every joint's weight grows by this tick, `dt` after the last (term 2
    /// of the module documentation), from the demands in `b` before they are filtered.
    pub(crate) fn joint_damping(&mut self, rows: &[Row], p: &[f64], b: &[f64], dt: f64) -> f64 {
        // ψ(ρ): 0 up to 5 % unmet, 1 from 20 %, C¹ between; ψ follows it with a time constant,
        // so that the damping's own effect on ρ cannot switch it from one tick to the next.
        let x = ((self.unmet - 0.05) / 0.15).clamp(0.0, 1.0);
        let target = x * x * (3.0 - 2.0 * x);
        let alpha = (dt / JOINT_DAMPING_TIME).min(1.0);
        self.psi += alpha * (target - self.psi);
        if self.psi < 1e-12 {
            self.psi = 0.0;
            return 0.0;
        }
        let w_max = self
            .energy_rows
            .iter()
            .filter_map(|&i| rows[i].slack.map(|s| p[s]))
            .fold(0.0, f64::max);
        if !(w_max > 0.0 && w_max.is_finite()) {
            return 0.0;
        }
        let energy: f64 = self
            .energy_rows
            .iter()
            .map(|&i| {
                let r = &rows[i];
                let w = r.slack.map_or(0.0, |s| p[s]) / w_max;
                0.5 * w * r.demand(b).powi(2)
            })
            .sum();
        self.psi * self.parameters.lambda * energy
    }

    /// Records how much of this tick's (filtered) weighted demand the solution `x` left unmet,
    /// from the slacks of the group's rows (`J ẋ − b`), for the next tick's joint damping.
    pub(crate) fn observe(&mut self, x: &[f64], b: &[f64]) {
        let (mut unmet, mut asked) = (0.0, 0.0);
        for &g in &self.active {
            let r = &self.rows[g];
            let s2 = self.scale[g] * self.scale[g];
            unmet += s2 * x[r.slack] * x[r.slack];
            asked += s2 * b[r.b_row] * b[r.b_row];
        }
        self.unmet = if asked > 0.0 {
            (unmet / asked).sqrt()
        } else {
            0.0
        };
    }

    /// Filters this tick's demands of the group's equality rows in `b` along the directions
    /// below ε (term 1 of the module documentation), from the slack weights in `p` and the
    /// Jacobian values in `a`; `on` says whether a constraint takes part in this tick. Returns
    /// the largest damping `ν_i` applied, 0 when the group is well-conditioned (and `b`
    /// untouched).
    pub(crate) fn filter(
        &mut self,
        a: &[f64],
        p: &[f64],
        b: &mut [f64],
        on: impl Fn(usize) -> bool,
    ) -> f64 {
        let mut w_max: f64 = 0.0;
        self.active.clear();
        for (g, r) in self.rows.iter().enumerate() {
            let w = p[r.slack];
            if w > 0.0 && on(r.constraint) {
                self.active.push(g);
                w_max = w_max.max(w);
            }
        }
        if self.active.is_empty() || !w_max.is_finite() {
            self.active.clear();
            return 0.0;
        }
        for &g in &self.active {
            self.scale[g] = (p[self.rows[g].slack] / w_max).sqrt();
        }
        let eps = self.parameters.threshold;
        if self.active.len() > self.n && self.one_column_rows_suffice(a, p, w_max, eps * eps) {
            return 0.0;
        }
        self.fill_jt(a);
        if self.certified(eps) {
            return 0.0;
        }
        let k = self.fill_gram();
        if self.certify(k, eps) {
            return 0.0;
        }
        self.damp(k, b, eps * eps)
    }

    /// Whether the group's one-column rows give every column `Σ ŵ a² ≥ ε²` (with more rows
    /// than columns, `J̃ᵀJ̃` is at least that diagonal).
    fn one_column_rows_suffice(&mut self, a: &[f64], p: &[f64], w_max: f64, eps2: f64) -> bool {
        self.diagonal.fill(0.0);
        for &g in &self.active {
            let r = &self.rows[g];
            if r.entries.len() == 1 {
                let (k, c) = self.entries[r.entries.start];
                self.diagonal[c] += p[r.slack] / w_max * a[k] * a[k];
            }
        }
        self.diagonal.iter().all(|d| *d >= eps2)
    }

    /// `J̃` of the active rows (the others' rows are left as they were and not read).
    fn fill_jt(&mut self, a: &[f64]) {
        let n = self.n;
        for &g in &self.active {
            let r = &self.rows[g];
            let s = self.scale[g];
            let row = &mut self.jt[g * n..(g + 1) * n];
            row.fill(0.0);
            for &(k, c) in &self.entries[r.entries.clone()] {
                row[c] = s * a[k];
            }
        }
    }

    /// Whether the certificate of an earlier decomposition still shows σ_min(J̃) ≥ `eps`
    /// (Weyl: σ_min moves by at most the change of `J̃` in the spectral norm, which the
    /// Frobenius norm bounds).
    fn certified(&self, eps: f64) -> bool {
        let c = &self.certificate;
        if c.bound < eps || c.active != self.active {
            return false;
        }
        let n = self.n;
        let mut distance = 0.0;
        for &g in &self.active {
            let (now, then) = (
                &self.jt[g * n..(g + 1) * n],
                &c.reference[g * n..(g + 1) * n],
            );
            distance += now
                .iter()
                .zip(then)
                .map(|(x, y)| (x - y) * (x - y))
                .sum::<f64>();
        }
        let margin = c.bound - eps;
        distance <= margin * margin
    }

    /// The Gram matrix of `J̃` into `gram` (k × k, the smaller side): `J̃ J̃ᵀ` of the active
    /// rows with at most as many rows as columns, `J̃ᵀ J̃` otherwise. Returns k.
    fn fill_gram(&mut self) -> usize {
        let (m, n) = (self.active.len(), self.n);
        if m <= n {
            for (i, &gi) in self.active.iter().enumerate() {
                for (j, &gj) in self.active.iter().enumerate().take(i + 1) {
                    let (ri, rj) = (
                        &self.jt[gi * n..(gi + 1) * n],
                        &self.jt[gj * n..(gj + 1) * n],
                    );
                    let v: f64 = ri.iter().zip(rj).map(|(x, y)| x * y).sum();
                    self.gram[i * m + j] = v;
                    self.gram[j * m + i] = v;
                }
            }
            m
        } else {
            self.gram[..n * n].fill(0.0);
            for &g in &self.active {
                let r = &self.rows[g];
                let row = &self.jt[g * n..(g + 1) * n];
                for &(_, ci) in &self.entries[r.entries.clone()] {
                    for &(_, cj) in &self.entries[r.entries.clone()] {
                        self.gram[ci * n + cj] += row[ci] * row[cj];
                    }
                }
            }
            n
        }
    }

    /// Whether every singular value of `J̃` is at least `eps`, shown by a Cholesky
    /// factorization of the Gram matrix less a shift; keeps the largest bound shown.
    fn certify(&mut self, k: usize, eps: f64) -> bool {
        for bound in [2.0 * eps, 1.5 * eps, eps] {
            if positive_definite(&self.gram[..k * k], bound * bound, k, &mut self.factor) {
                let c = &mut self.certificate;
                c.bound = bound;
                c.active.clone_from(&self.active);
                c.reference.copy_from_slice(&self.jt);
                return true;
            }
        }
        self.certificate.bound = -1.0;
        false
    }

    /// Decomposes the Gram matrix and filters the demands along the directions whose squared
    /// singular value is below `eps2`.
    fn damp(&mut self, k: usize, b: &mut [f64], eps2: f64) -> f64 {
        let nu_zero = self.parameters.floor;
        symmetric_eigen(
            &mut self.gram[..k * k],
            k,
            &mut self.vectors[..k * k],
            &mut self.values[..k],
        );
        let (m, n) = (self.active.len(), self.n);
        for (i, &g) in self.active.iter().enumerate() {
            self.demand[i] = self.scale[g] * b[self.rows[g].b_row];
        }
        let mut largest: f64 = 0.0;
        for i in 0..k {
            if self.values[i] >= eps2 {
                continue;
            }
            // ũ_i, the direction in the rows' space, and σ_i².
            let u = &mut self.direction[..m];
            let sigma2 = if m <= n {
                for (j, u) in u.iter_mut().enumerate() {
                    *u = self.vectors[j * k + i];
                }
                self.values[i].max(0.0)
            } else {
                // ũ_i = J̃ ṽ_i / σ_i.
                for (j, &g) in self.active.iter().enumerate() {
                    let row = &self.jt[g * n..(g + 1) * n];
                    u[j] = (0..n).map(|c| row[c] * self.vectors[c * k + i]).sum();
                }
                let norm2 = u.iter().map(|x| x * x).sum::<f64>();
                // A direction J̃ does not reach carries no demand the solver could meet.
                if norm2 <= f64::MIN_POSITIVE {
                    continue;
                }
                let norm = norm2.sqrt();
                u.iter_mut().for_each(|x| *x /= norm);
                norm2
            };
            let nu = (1.0 - sigma2 / eps2).max(0.0).powi(2) * nu_zero;
            if nu <= 0.0 {
                continue;
            }
            let shrink = nu / (sigma2 + nu);
            let c: f64 = u.iter().zip(&self.demand[..m]).map(|(u, r)| u * r).sum();
            for (r, u) in self.demand[..m].iter_mut().zip(u.iter()) {
                *r -= shrink * c * u;
            }
            largest = largest.max(nu);
        }
        for (i, &g) in self.active.iter().enumerate() {
            b[self.rows[g].b_row] = self.demand[i] / self.scale[g];
        }
        largest
    }
}

/// Whether `G − shift·I` (k × k, row-major, symmetric) is positive definite: its Cholesky
/// factorization, into `factor`, has positive pivots.
fn positive_definite(g: &[f64], shift: f64, k: usize, factor: &mut [f64]) -> bool {
    for i in 0..k {
        for j in 0..=i {
            let mut s = g[i * k + j] - if i == j { shift } else { 0.0 };
            for l in 0..j {
                s -= factor[i * k + l] * factor[j * k + l];
            }
            if i == j {
                // Not positive, or NaN: no factor.
                if s.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                    return false;
                }
                factor[i * k + i] = s.sqrt();
            } else {
                factor[i * k + j] = s / factor[j * k + j];
            }
        }
    }
    true
}

/// Eigenvalues and eigenvectors of the symmetric `a` (k × k, row-major, destroyed) by the
/// cyclic Jacobi method: `values[i]` with the eigenvector in column i of `vectors`.
fn symmetric_eigen(a: &mut [f64], k: usize, vectors: &mut [f64], values: &mut [f64]) {
    vectors.fill(0.0);
    for i in 0..k {
        vectors[i * k + i] = 1.0;
    }
    let scale: f64 = a.iter().map(|x| x * x).sum::<f64>().sqrt();
    for _sweep in 0..50 {
        let off: f64 = (0..k)
            .flat_map(|i| (0..k).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i * k + j] * a[i * k + j])
            .sum::<f64>()
            .sqrt();
        if off <= 1e-15 * scale || off == 0.0 {
            break;
        }
        for p in 0..k {
            for q in p + 1..k {
                let apq = a[p * k + q];
                if apq == 0.0 {
                    continue;
                }
                // The rotation that zeroes a[p][q] (Golub and Van Loan, Algorithm 8.5.1).
                let tau = (a[q * k + q] - a[p * k + p]) / (2.0 * apq);
                let t = tau.signum() / (tau.abs() + (1.0 + tau * tau).sqrt());
                let t = if tau == 0.0 { 1.0 } else { t };
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = t * c;
                for r in 0..k {
                    let (arp, arq) = (a[r * k + p], a[r * k + q]);
                    a[r * k + p] = c * arp - s * arq;
                    a[r * k + q] = s * arp + c * arq;
                }
                for r in 0..k {
                    let (apr, aqr) = (a[p * k + r], a[q * k + r]);
                    a[p * k + r] = c * apr - s * aqr;
                    a[q * k + r] = s * apr + c * aqr;
                }
                for r in 0..k {
                    let (vrp, vrq) = (vectors[r * k + p], vectors[r * k + q]);
                    vectors[r * k + p] = c * vrp - s * vrq;
                    vectors[r * k + q] = s * vrp + c * vrq;
                }
            }
        }
    }
    for i in 0..k {
        values[i] = a[i * k + i];
    }
}
