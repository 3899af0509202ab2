//! The weighted empirical CDF and a weighted histogram on common bins.

use super::WeightedSample;

/// The weighted ECDF as its steps: `(x, F(x))` at each distinct value, ascending, where
/// `F(x)` is the total weight of the values ≤ x (the last step is 1 up to rounding).
pub fn ecdf(sample: &WeightedSample) -> Vec<(f64, f64)> {
    let mut steps: Vec<(f64, f64)> = Vec::new();
    let mut cum = 0.0;
    for (x, w) in sample.values().iter().zip(sample.weights()) {
        cum += w;
        match steps.last_mut() {
            Some(last) if last.0 == *x => last.1 = cum,
            _ => steps.push((*x, cum)),
        }
    }
    steps
}

/// Weighted histograms of several samples on the same bins.
#[derive(Clone, Debug, PartialEq)]
pub struct Histogram {
    /// `bins + 1` ascending bin edges spanning all samples.
    pub edges: Vec<f64>,
    /// Per sample, the weight in each bin (each row sums to 1): the last bin includes its
    /// upper edge.
    pub mass: Vec<Vec<f64>>,
}

/// Histograms of `samples` on `bins` equal bins from the smallest to the largest value of
/// all of them (a single value gets a bin of width 1 around it). `bins` of 0 counts as 1.
pub fn histogram(samples: &[&WeightedSample], bins: usize) -> Histogram {
    let bins = bins.max(1);
    let lo = samples
        .iter()
        .map(|s| s.values()[0])
        .fold(f64::INFINITY, f64::min);
    let hi = samples
        .iter()
        .map(|s| *s.values().last().expect("a sample is never empty"))
        .fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5, lo + 0.5)
    };
    let width = (hi - lo) / bins as f64;
    let edges = (0..=bins).map(|k| lo + width * k as f64).collect();
    let mass = samples
        .iter()
        .map(|s| {
            let mut m = vec![0.0; bins];
            for (x, w) in s.values().iter().zip(s.weights()) {
                let k = (((x - lo) / width) as usize).min(bins - 1);
                m[k] += w;
            }
            m
        })
        .collect();
    Histogram { edges, mass }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ecdf_merges_ties_and_ends_at_one() {
        let s = WeightedSample::new(&[2.0, 1.0, 2.0], &[1.0, 2.0, 1.0]).unwrap();
        assert_eq!(ecdf(&s), vec![(1.0, 0.5), (2.0, 1.0)]);
        let h = histogram(&[&s], 2);
        assert_eq!(h.edges, vec![1.0, 1.5, 2.0]);
        assert_eq!(h.mass, vec![vec![0.5, 0.5]]);
    }
}
