//! Equal-mass weighting of episodes (seed 001, eq. 5.1) and the weighted summaries
//! (eqs. 5.2–5.3, the weighted median, the minimum).

use super::MetricsError;
use serde::Serialize;

/// A weighted empirical distribution of one signal: values sorted ascending, with weights that
/// sum to 1.
#[derive(Clone, Debug, PartialEq)]
pub struct WeightedSample {
    values: Vec<f64>,
    weights: Vec<f64>,
}

/// The weighted summaries of seed 001, section 5.1.3.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// Weighted mean `μ = Σ w_i x_i` (eq. 5.2).
    pub mean: f64,
    /// Weighted standard deviation `σ = √(Σ w_i x_i² − μ²)` (eq. 5.3).
    pub std: f64,
    /// Weighted median: the smallest value at which the cumulative weight reaches 1/2.
    pub median: f64,
    /// The smallest value, whatever its weight.
    pub min: f64,
    /// The largest value, whatever its weight.
    pub max: f64,
}

/// Cumulative weights within this of 1/2 count as reaching it: equal weights of an even
/// number of samples sum to 1/2 only up to rounding.
const MEDIAN_TOLERANCE: f64 = 1e-12;

impl WeightedSample {
    /// A sample from values and weights (any positive scale; normalized to sum 1).
    pub fn new(values: &[f64], weights: &[f64]) -> Result<Self, MetricsError> {
        if values.len() != weights.len() {
            return Err(MetricsError::BadSample("as many weights as values"));
        }
        if values.is_empty() {
            return Err(MetricsError::BadSample("no values"));
        }
        if values.iter().any(|v| !v.is_finite()) {
            return Err(MetricsError::BadSample("a value is not finite"));
        }
        if weights.iter().any(|w| !w.is_finite() || *w <= 0.0) {
            return Err(MetricsError::BadSample("a weight is not finite and > 0"));
        }
        let total: f64 = weights.iter().sum();
        let mut order: Vec<usize> = (0..values.len()).collect();
        order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
        Ok(WeightedSample {
            values: order.iter().map(|&i| values[i]).collect(),
            weights: order.iter().map(|&i| weights[i] / total).collect(),
        })
    }

    /// The equal-mass sample of `episodes` (eq. 5.1): each of the M episodes weighs 1/M in
    /// total, each of its `n_m` samples `1 / (M n_m)`.
    pub fn equal_mass<E: AsRef<[f64]>>(episodes: &[E]) -> Result<Self, MetricsError> {
        let m = episodes.len() as f64;
        let mut values = Vec::new();
        let mut weights = Vec::new();
        for e in episodes {
            let e = e.as_ref();
            if e.is_empty() {
                return Err(MetricsError::BadSample("an episode has no samples"));
            }
            let w = 1.0 / (m * e.len() as f64);
            values.extend_from_slice(e);
            weights.extend(std::iter::repeat_n(w, e.len()));
        }
        Self::new(&values, &weights)
    }

    /// The values, ascending.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// The weights of [`values`](Self::values), summing to 1.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Weighted mean.
    pub fn mean(&self) -> f64 {
        self.values
            .iter()
            .zip(&self.weights)
            .map(|(x, w)| w * x)
            .sum()
    }

    /// Weighted standard deviation, computed as `√(Σ w_i (x_i − μ)²)`: eq. 5.3 without its
    /// cancellation when |μ| ≫ σ.
    pub fn std(&self) -> f64 {
        let mu = self.mean();
        self.values
            .iter()
            .zip(&self.weights)
            .map(|(x, w)| w * (x - mu) * (x - mu))
            .sum::<f64>()
            .sqrt()
    }

    /// The weighted quantile `p` ∈ [0, 1]: the smallest value whose cumulative weight reaches
    /// `p` (the inverse of the ECDF, numpy's `inverted_cdf`).
    pub(crate) fn quantile(&self, p: f64) -> f64 {
        let mut cum = 0.0;
        for (x, w) in self.values.iter().zip(&self.weights) {
            cum += w;
            if cum >= p - MEDIAN_TOLERANCE {
                return *x;
            }
        }
        *self.values.last().expect("a sample is never empty")
    }

    /// Weighted median: [`quantile`](Self::quantile) at 1/2.
    pub fn median(&self) -> f64 {
        self.quantile(0.5)
    }

    /// All summaries at once.
    pub fn summary(&self) -> Summary {
        Summary {
            mean: self.mean(),
            std: self.std(),
            median: self.median(),
            min: self.values[0],
            max: *self.values.last().expect("a sample is never empty"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_mass_gives_each_episode_the_same_total() {
        let s = WeightedSample::equal_mass(&[vec![1.0], vec![3.0, 3.0, 3.0]]).unwrap();
        // Pooled, the mean would be 2.5; with equal mass each episode counts half.
        assert!((s.mean() - 2.0).abs() < 1e-15);
        assert!((s.std() - 1.0).abs() < 1e-15);
        assert_eq!(s.median(), 1.0);
        assert!((s.weights().iter().sum::<f64>() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn bad_samples_are_refused() {
        assert!(WeightedSample::new(&[], &[]).is_err());
        assert!(WeightedSample::new(&[1.0], &[0.0]).is_err());
        assert!(WeightedSample::new(&[f64::NAN], &[1.0]).is_err());
        assert!(WeightedSample::new(&[1.0, 2.0], &[1.0]).is_err());
        assert!(WeightedSample::equal_mass(&[Vec::<f64>::new()]).is_err());
    }
}
