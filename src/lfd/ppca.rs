//! Maximum-likelihood probabilistic PCA (Tipping & Bishop 1999, section 3.2).
//!
//! For N observations of dimension d (rows of `x`): mean `b = (1/N) Σ x_n`; sample covariance
//! `S = (1/N) Σ (x_n − b)(x_n − b)ᵀ` (the ML estimate, 1/N not 1/(N−1)); eigenvalues
//! `λ_1 ≥ … ≥ λ_d` of S, of which at most N−1 are non-zero; `σ² = (1/(d−M)) Σ_{j>M} λ_j`;
//! `W = U_M (Λ_M − σ² I)^{1/2}` (rotation R = I). S is never formed: `λ_j = s_j² / N` and `U_M`
//! are taken from the thin SVD of the centred N × d matrix (faer).

use super::error::LfdError;
use nalgebra::DMatrix;

/// How the latent dimension M is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LatentChoice {
    /// M given.
    Fixed(usize),
    /// Smallest M whose components explain at least this fraction of the variance (capped at
    /// N − 1).
    Variance(f64),
    /// The M (1 ≤ M ≤ N − 2) that maximizes the log-likelihood of each demonstration under
    /// the model fitted to the others (leave-one-out), summed over the demonstrations, with
    /// noise per signal group; see [`held_out_log_likelihood`]. Needs N ≥ 3.
    HeldOut,
}

/// Leave-one-out log-likelihood of PPCA with `m` components: `Σ_n log N(x_n; b₋ₙ, C₋ₙ)` with
/// the model fitted to the rows other than n. Components that model noise particular to the
/// training rows do not help the held-out row, so this peaks at the dimension that generalizes.
/// `x` is N × d; needs 1 ≤ m ≤ N − 2; `groups` partitions the columns (ranges).
///
/// W = U_M (Λ_M − σ² I)^{1/2} is the ML fit; the noise is taken per column group,
/// `C = W Wᵀ + Ψ` with `Ψ_g` the mean residual variance `S_cc − (W Wᵀ)_cc` over the group's
/// columns: a group that carries only noise (e.g. a tracker's orientation noise scaled up to
/// unit weight) then has a large Ψ_g of its own instead of inflating the single isotropic σ²
/// that the other, far less noisy groups are judged by. With one group this is PPCA's own
/// likelihood. Evaluated with the Woodbury identity:
/// `log|C| = log|Ψ| + log|I + Wᵀ Ψ⁻¹ W|`, `rᵀ C⁻¹ r = rᵀ Ψ⁻¹ r − zᵀ (I + Wᵀ Ψ⁻¹ W)⁻¹ z`,
/// `z = Wᵀ Ψ⁻¹ r`.
pub(crate) fn held_out_log_likelihood(
    x: &DMatrix<f64>,
    m: usize,
    groups: &[std::ops::Range<usize>],
) -> Result<f64, LfdError> {
    let (n, d) = x.shape();
    if m == 0 || m + 2 > n || m >= d {
        return Err(LfdError::InvalidOption(format!(
            "held-out likelihood needs 1 <= M <= N - 2 (N = {n}, M = {m})"
        )));
    }
    let mut total = 0.0;
    for out in 0..n {
        let rows: Vec<usize> = (0..n).filter(|&i| i != out).collect();
        let k = rows.len();
        let mean: Vec<f64> = (0..d)
            .map(|j| rows.iter().map(|&i| x[(i, j)]).sum::<f64>() / k as f64)
            .collect();
        let centred = faer::Mat::<f64>::from_fn(k, d, |i, j| x[(rows[i], j)] - mean[j]);
        let svd = centred.thin_svd().map_err(|_| LfdError::Svd)?;
        let s = svd.S().column_vector();
        let lambda: Vec<f64> = (0..k.min(d)).map(|i| s[i] * s[i] / k as f64).collect();
        let sigma2 = lambda[m..].iter().sum::<f64>() / (d - m) as f64;
        let v = svd.V();
        let w = DMatrix::from_fn(d, m, |j, c| {
            v[(j, c)] * (lambda[c] - sigma2).max(0.0).sqrt()
        });
        // Per-column residual variance S_cc − (W Wᵀ)_cc, averaged per group.
        let floor = 1e-12 * lambda[0].max(f64::MIN_POSITIVE);
        let mut psi = vec![0.0; d];
        for g in groups {
            let mut acc = 0.0;
            for j in g.clone() {
                let scc = (0..k).map(|i| centred[(i, j)].powi(2)).sum::<f64>() / k as f64;
                let wwt: f64 = (0..m).map(|c| w[(j, c)].powi(2)).sum();
                psi[j] = (scc - wwt).max(0.0);
                acc += psi[j];
            }
            // Per column, shrunk towards the group's mean: a column's residual variance from
            // N − 1 rows is too uncertain to be trusted alone.
            let pg = acc / g.len().max(1) as f64;
            psi[g.clone()]
                .iter_mut()
                .for_each(|p| *p = p.max(PSI_SHRINK * pg).max(floor));
        }
        let r: Vec<f64> = (0..d).map(|j| x[(out, j)] - mean[j]).collect();
        let mut inner = DMatrix::<f64>::identity(m, m);
        let mut z = nalgebra::DVector::<f64>::zeros(m);
        let mut quad = 0.0;
        let mut logdet = 0.0;
        for j in 0..d {
            let ip = 1.0 / psi[j];
            quad += r[j] * r[j] * ip;
            logdet += psi[j].ln();
            for a in 0..m {
                z[a] += w[(j, a)] * ip * r[j];
                for b in 0..=a {
                    inner[(a, b)] += w[(j, a)] * ip * w[(j, b)];
                }
            }
        }
        for a in 0..m {
            for b in 0..a {
                inner[(b, a)] = inner[(a, b)];
            }
        }
        let chol = nalgebra::Cholesky::new(inner).ok_or(LfdError::Svd)?;
        logdet += 2.0 * chol.l().diagonal().iter().map(|v| v.ln()).sum::<f64>();
        quad -= z.dot(&chol.solve(&z));
        total += -0.5 * (d as f64 * (2.0 * std::f64::consts::PI).ln() + logdet + quad);
    }
    Ok(total)
}

/// In [`held_out_log_likelihood`], a column's noise variance is at least this fraction of its
/// group's mean.
pub(crate) const PSI_SHRINK: f64 = 0.5;

/// Result of a PPCA fit.
#[derive(Clone, Debug)]
pub struct PpcaFit {
    /// Mean b (length d).
    pub mean: Vec<f64>,
    /// Principal directions U_M (d × M, orthonormal columns). Sign: the largest-magnitude entry
    /// of each column is positive, so results are reproducible.
    pub directions: DMatrix<f64>,
    /// W = U_M (Λ_M − σ² I)^{1/2} (d × M).
    pub w: DMatrix<f64>,
    /// σ².
    pub sigma2: f64,
    /// The non-trivial eigenvalues of S, λ_1 … λ_{min(N,d)} (the rest are zero).
    pub eigenvalues: Vec<f64>,
    /// Fraction of the total variance per eigenvalue.
    pub variance_explained: Vec<f64>,
    /// Posterior means E[χ | x_n] of the training rows (N × M).
    pub latent: DMatrix<f64>,
}

/// Fit PPCA to the rows of `x` (N × d); one noise group for [`LatentChoice::HeldOut`].
pub fn fit(x: &DMatrix<f64>, choice: LatentChoice) -> Result<PpcaFit, LfdError> {
    fit_grouped(x, choice, std::slice::from_ref(&(0..x.ncols())))
}

/// Fit PPCA to the rows of `x` (N × d); `groups` (column ranges) are the noise groups of
/// [`held_out_log_likelihood`] when M is [`LatentChoice::HeldOut`], unused otherwise.
pub(crate) fn fit_grouped(
    x: &DMatrix<f64>,
    choice: LatentChoice,
    groups: &[std::ops::Range<usize>],
) -> Result<PpcaFit, LfdError> {
    let (n, d) = x.shape();
    if n < 2 {
        return Err(LfdError::TooFewDemonstrations {
            found: n,
            latent: 1,
            needed: 2,
        });
    }
    let mean: Vec<f64> = (0..d).map(|j| x.column(j).sum() / n as f64).collect();
    let centred = faer::Mat::<f64>::from_fn(n, d, |i, j| x[(i, j)] - mean[j]);
    let svd = centred.thin_svd().map_err(|_| LfdError::Svd)?;
    let k = n.min(d);
    let s = svd.S().column_vector();
    let eigenvalues: Vec<f64> = (0..k).map(|i| s[i] * s[i] / n as f64).collect();
    let total: f64 = eigenvalues.iter().sum();
    // Written so that a NaN total is rejected too.
    if total.is_nan() || total <= 0.0 {
        return Err(LfdError::NoVariability);
    }
    let variance_explained: Vec<f64> = eigenvalues.iter().map(|l| l / total).collect();
    let max_m = (n - 1).min(d - 1);
    let m = match choice {
        LatentChoice::Fixed(m) => {
            if m + 1 > n {
                return Err(LfdError::TooFewDemonstrations {
                    found: n,
                    latent: m,
                    needed: m + 1,
                });
            }
            if m >= d {
                return Err(LfdError::InvalidOption(format!(
                    "latent dimension {m} must be below the data dimension {d}"
                )));
            }
            m
        }
        LatentChoice::Variance(f) => {
            if !(f > 0.0 && f <= 1.0) {
                return Err(LfdError::InvalidOption(format!(
                    "--variance must be in (0, 1], got {f}"
                )));
            }
            let mut cum = 0.0;
            let mut m = max_m;
            for (i, v) in variance_explained.iter().enumerate() {
                cum += v;
                // Small slack so 1.0 is reachable despite rounding.
                if cum >= f - 1e-12 {
                    m = i + 1;
                    break;
                }
            }
            m.min(max_m).max(1)
        }
        LatentChoice::HeldOut => {
            if n < 3 {
                return Err(LfdError::TooFewDemonstrations {
                    found: n,
                    latent: 1,
                    needed: 3,
                });
            }
            let mut best = (1, f64::NEG_INFINITY);
            for m in 1..=(n - 2).min(d - 1) {
                let ll = held_out_log_likelihood(x, m, groups)?;
                if ll > best.1 {
                    best = (m, ll);
                }
            }
            best.0
        }
    };
    let discarded: f64 = eigenvalues[m.min(k)..].iter().sum();
    let sigma2 = discarded / (d - m) as f64;
    let v = svd.V();
    let u = svd.U();
    let mut directions = DMatrix::<f64>::zeros(d, m);
    let mut w = DMatrix::<f64>::zeros(d, m);
    let mut latent = DMatrix::<f64>::zeros(n, m);
    for c in 0..m {
        let mut best = 0usize;
        for r in 0..d {
            if v[(r, c)].abs() > v[(best, c)].abs() {
                best = r;
            }
        }
        let sign = if v[(best, c)] < 0.0 { -1.0 } else { 1.0 };
        let lam = eigenvalues[c];
        let scale = (lam - sigma2).max(0.0).sqrt();
        for r in 0..d {
            directions[(r, c)] = sign * v[(r, c)];
            w[(r, c)] = sign * v[(r, c)] * scale;
        }
        // E[χ|x] = (WᵀW + σ²I)⁻¹ Wᵀ (x − b); WᵀW + σ²I = diag(λ_m), and
        // v_mᵀ (x_n − b) = u_nm s_m.
        for i in 0..n {
            let proj = sign * u[(i, c)] * s[c];
            latent[(i, c)] = if lam > 0.0 { scale * proj / lam } else { 0.0 };
        }
    }
    Ok(PpcaFit {
        mean,
        directions,
        w,
        sigma2,
        eigenvalues,
        variance_explained,
        latent,
    })
}
