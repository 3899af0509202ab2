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
}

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

/// Fit PPCA to the rows of `x` (N × d).
pub fn fit(x: &DMatrix<f64>, choice: LatentChoice) -> Result<PpcaFit, LfdError> {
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
