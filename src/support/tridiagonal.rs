//! The Thomas algorithm: LU factorization of a tridiagonal matrix without pivoting, factored
//! once and solved for any number of right-hand sides.
//!
//! Written here rather than taken from faer or nalgebra: both factor dense or general sparse
//! matrices, which costs an allocation and O(n²) or a symbolic analysis per knot vector, while
//! the splines need the O(n) sweep on systems that are diagonally dominant by construction
//! (so no pivoting is needed and none is done).

/// The factored matrix with rows `lower[k]·x[k−1] + diag[k]·x[k] + upper[k]·x[k+1]`.
#[derive(Clone, Debug, Default)]
pub(crate) struct Tridiagonal {
    /// The sub-diagonal as given (`lower[0]` unused).
    lower: Vec<f64>,
    /// The modified super-diagonal `c′[k] = upper[k] / pivot[k]`.
    c_prime: Vec<f64>,
    /// The pivots `diag[k] − lower[k]·c′[k−1]`.
    pivot: Vec<f64>,
}

impl Tridiagonal {
    /// Factor the matrix (the forward sweep). The three slices have one length, `n ≥ 1`;
    /// `lower[0]` and `upper[n−1]` are outside the matrix and ignored. The caller guarantees
    /// diagonal dominance, which keeps every pivot away from zero.
    pub(crate) fn factor(lower: Vec<f64>, diag: &[f64], upper: &[f64]) -> Self {
        let n = diag.len();
        debug_assert!(n >= 1 && lower.len() == n && upper.len() == n);
        let mut c_prime = vec![0.0; n];
        let mut pivot = vec![0.0; n];
        pivot[0] = diag[0];
        c_prime[0] = upper[0] / pivot[0];
        for k in 1..n {
            pivot[k] = diag[k] - lower[k] * c_prime[k - 1];
            c_prime[k] = upper[k] / pivot[k];
        }
        Tridiagonal {
            lower,
            c_prime,
            pivot,
        }
    }

    /// Solve in place: `d` holds the right-hand side on entry and the solution on return.
    pub(crate) fn solve_in_place(&self, d: &mut [f64]) {
        let n = self.pivot.len();
        debug_assert_eq!(d.len(), n);
        d[0] /= self.pivot[0];
        for k in 1..n {
            d[k] = (d[k] - self.lower[k] * d[k - 1]) / self.pivot[k];
        }
        for k in (0..n - 1).rev() {
            d[k] -= self.c_prime[k] * d[k + 1];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Tridiagonal;

    /// Against the dense solve of the same matrix (nalgebra's LU with partial pivoting).
    #[test]
    fn agrees_with_a_dense_lu_solve() {
        let n = 7;
        let lower: Vec<f64> = (0..n).map(|k| 0.3 + 0.1 * k as f64).collect();
        let upper: Vec<f64> = (0..n).map(|k| 0.7 - 0.05 * k as f64).collect();
        let diag: Vec<f64> = (0..n).map(|k| 2.5 + 0.2 * (k as f64).sin()).collect();
        let rhs: Vec<f64> = (0..n).map(|k| (k as f64 * 1.3).cos()).collect();
        let mut dense = nalgebra::DMatrix::<f64>::zeros(n, n);
        for k in 0..n {
            dense[(k, k)] = diag[k];
            if k > 0 {
                dense[(k, k - 1)] = lower[k];
            }
            if k + 1 < n {
                dense[(k, k + 1)] = upper[k];
            }
        }
        let expected = dense.lu().solve(&nalgebra::DVector::from_vec(rhs.clone()));
        let mut x = rhs;
        Tridiagonal::factor(lower, &diag, &upper).solve_in_place(&mut x);
        for (a, b) in x.iter().zip(expected.unwrap().iter()) {
            assert!((a - b).abs() < 1e-14, "{a} vs {b}");
        }
    }

    #[test]
    fn one_unknown_is_a_division() {
        let mut x = [3.0];
        Tridiagonal::factor(vec![9.0], &[2.0], &[9.0]).solve_in_place(&mut x);
        assert_eq!(x, [1.5]);
    }
}
