//! The exact Wasserstein-1 distance between two weighted samples on the real line.

use super::WeightedSample;

/// `W₁(u, v) = ∫ |U(x) − V(x)| dx`, with U and V the cumulative distribution functions of the
/// weighted samples (in one dimension the optimal transport cost equals the area between the
/// CDFs). Both CDFs are step functions, so the integral is an exact sum over the merged sorted
/// values: O((n + m) log(n + m)) for the sort, nothing approximated.
pub fn wasserstein1(u: &WeightedSample, v: &WeightedSample) -> f64 {
    let (uv, uw) = (u.values(), u.weights());
    let (vv, vw) = (v.values(), v.weights());
    let (mut i, mut j) = (0, 0);
    let (mut cu, mut cv) = (0.0_f64, 0.0_f64);
    let mut total = 0.0;
    let mut x = uv[0].min(vv[0]);
    // Walk the merged values; between consecutive ones both CDFs are constant.
    while i < uv.len() || j < vv.len() {
        let next = match (uv.get(i), vv.get(j)) {
            (Some(a), Some(b)) => a.min(*b),
            (Some(a), None) => *a,
            (None, Some(b)) => *b,
            (None, None) => unreachable!(),
        };
        total += (cu - cv).abs() * (next - x);
        x = next;
        while i < uv.len() && uv[i] == x {
            cu += uw[i];
            i += 1;
        }
        while j < vv.len() && vv[j] == x {
            cv += vw[j];
            j += 1;
        }
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_masses_are_their_distance_apart() {
        let a = WeightedSample::new(&[1.5], &[1.0]).unwrap();
        let b = WeightedSample::new(&[-2.0], &[3.0]).unwrap();
        assert_eq!(wasserstein1(&a, &b), 3.5);
        assert_eq!(wasserstein1(&a, &a), 0.0);
    }
}
