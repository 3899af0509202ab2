//! PPCA against independent computations: an EM-PPCA loop (Tipping & Bishop 1999, eqs. 29–30)
//! on the explicit d × d covariance, and nalgebra's symmetric eigendecomposition.
use nalgebra::{DMatrix, SymmetricEigen};
use tasl::lfd::ppca::{fit, LatentChoice};
use tasl::support::random::SplitMix64 as Rng;

fn data(seed: u64, n: usize, d: usize) -> DMatrix<f64> {
    // Three strong latent directions, a mean, and isotropic noise.
    let mut rng = Rng::new(seed);
    let strengths = [3.0, 2.0, 1.2];
    let dirs = DMatrix::from_fn(d, 3, |_, _| rng.normal());
    let mean: Vec<f64> = (0..d).map(|_| rng.normal() * 5.0).collect();
    let z = DMatrix::from_fn(n, 3, |_, k| rng.normal() * strengths[k]);
    let signal = z * dirs.transpose();
    DMatrix::from_fn(n, d, |i, j| mean[j] + signal[(i, j)] + rng.normal() * 0.3)
}

fn covariance(x: &DMatrix<f64>) -> (DMatrix<f64>, Vec<f64>) {
    let (n, d) = x.shape();
    let mean: Vec<f64> = (0..d).map(|j| x.column(j).mean()).collect();
    let c = DMatrix::from_fn(n, d, |i, j| x[(i, j)] - mean[j]);
    (c.transpose() * &c / n as f64, mean)
}

#[test]
fn matches_em_ppca() {
    let (n, d, m) = (12, 30, 3);
    let x = data(11, n, d);
    let ours = fit(&x, LatentChoice::Fixed(m)).unwrap();
    let (s, mean) = covariance(&x);
    // EM iterations from a deterministic start.
    let mut rng = Rng::new(99);
    let mut w = DMatrix::from_fn(d, m, |_, _| rng.normal());
    let mut sigma2 = 1.0;
    let eye = DMatrix::<f64>::identity(m, m);
    // EM converges linearly; 80k iterations reach ~1e-12 here (20k leave ~1e-3).
    for _ in 0..80000 {
        let mm = w.transpose() * &w + &eye * sigma2;
        let minv = mm.try_inverse().unwrap();
        let sw = &s * &w;
        let inner = &eye * sigma2 + &minv * w.transpose() * &sw;
        let w_new = &sw * inner.try_inverse().unwrap();
        sigma2 = (s.trace() - (&sw * &minv * w_new.transpose()).trace()) / d as f64;
        w = w_new;
    }
    let wwt_em = &w * w.transpose();
    let wwt = &ours.w * ours.w.transpose();
    let err = (&wwt - &wwt_em).abs().max();
    assert!(err < 1e-6 * wwt_em.abs().max(), "W Wᵀ differs by {err}");
    assert!(
        (ours.sigma2 - sigma2).abs() < 1e-8 * sigma2,
        "σ² {} vs EM {}",
        ours.sigma2,
        sigma2
    );
    for (a, b) in ours.mean.iter().zip(&mean) {
        assert!((a - b).abs() < 1e-12 * (1.0 + b.abs()));
    }
}

#[test]
fn matches_covariance_eigendecomposition() {
    let (n, d) = (9, 25);
    let x = data(21, n, d);
    let (s, _) = covariance(&x);
    let eig = SymmetricEigen::new(s);
    let mut lam: Vec<f64> = eig.eigenvalues.iter().cloned().collect();
    lam.sort_by(|a, b| b.total_cmp(a));
    for m in 1..n {
        let ours = fit(&x, LatentChoice::Fixed(m)).unwrap();
        let sigma2 = lam[m..].iter().map(|v| v.max(0.0)).sum::<f64>() / (d - m) as f64;
        assert!(
            (ours.sigma2 - sigma2).abs() < 1e-10 * (1.0 + sigma2),
            "m={m}"
        );
        for k in 0..n {
            assert!(
                (ours.eigenvalues[k] - lam[k].max(0.0)).abs() < 1e-9 * (1.0 + lam[0]),
                "k={k}"
            );
        }
        // Columns of W: norm² = λ_k − σ², mutually orthogonal.
        let wtw = ours.w.transpose() * &ours.w;
        for a in 0..m {
            for b in 0..m {
                let expect = if a == b { lam[a] - sigma2 } else { 0.0 };
                assert!(
                    (wtw[(a, b)] - expect).abs() < 1e-8 * lam[0],
                    "m={m} ({a},{b})"
                );
            }
        }
    }
    // Variance threshold picks the smallest M reaching it.
    let total: f64 = lam.iter().map(|v| v.max(0.0)).sum();
    let ours = fit(&x, LatentChoice::Variance(0.9)).unwrap();
    let m = ours.w.ncols();
    let cum = |k: usize| lam[..k].iter().sum::<f64>() / total;
    assert!(
        cum(m) >= 0.9 - 1e-12 && (m == 1 || cum(m - 1) < 0.9),
        "m={m}"
    );
}

#[test]
fn latent_coordinates_are_posterior_means() {
    let (n, d, m) = (10, 20, 4);
    let x = data(31, n, d);
    let ours = fit(&x, LatentChoice::Fixed(m)).unwrap();
    let mm = ours.w.transpose() * &ours.w + DMatrix::<f64>::identity(m, m) * ours.sigma2;
    let minv = mm.try_inverse().unwrap();
    for i in 0..n {
        let c = DMatrix::from_fn(d, 1, |j, _| x[(i, j)] - ours.mean[j]);
        let z = &minv * ours.w.transpose() * c;
        for k in 0..m {
            assert!(
                (z[(k, 0)] - ours.latent[(i, k)]).abs() < 1e-9,
                "row {i} comp {k}"
            );
        }
    }
}
