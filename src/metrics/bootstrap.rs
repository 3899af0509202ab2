//! A percentile bootstrap confidence interval of the Wasserstein-1 distance, resampling
//! episodes.
//!
//! The unit of independence is the episode (samples within one are strongly correlated), so
//! each resample draws M demonstrations and K executions with replacement from the given ones
//! and rebuilds the equal-mass weights over the drawn episodes (an episode drawn twice weighs
//! twice). The interval is the 2.5 % and 97.5 % percentiles of W₁ over the resamples, as seed
//! 001 reports it (1000 resamples).

use super::{wasserstein1, MetricsError, WeightedSample};
use crate::support::random::SplitMix64 as Rng;
use serde::Serialize;

/// How to resample.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BootstrapSettings {
    /// Number of resamples.
    pub resamples: usize,
    /// Confidence level, in (0, 1).
    pub level: f64,
    /// Seed of the resampling; the same seed gives the same interval.
    pub seed: u64,
}

impl Default for BootstrapSettings {
    fn default() -> Self {
        BootstrapSettings {
            resamples: 1000,
            level: 0.95,
            seed: 0,
        }
    }
}

/// The bootstrap interval and the settings that made it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Bootstrap {
    /// Lower end of the interval.
    pub lower: f64,
    /// Upper end of the interval.
    pub upper: f64,
    /// The settings.
    pub settings: BootstrapSettings,
}

/// The bootstrap interval of `W₁` between the equal-mass samples of episodes `u` and `v`.
pub fn bootstrap_wasserstein1<E: AsRef<[f64]>>(
    u: &[E],
    v: &[E],
    settings: &BootstrapSettings,
) -> Result<Bootstrap, MetricsError> {
    if settings.resamples < 2 {
        return Err(MetricsError::BadBootstrap("at least 2 resamples"));
    }
    if !(settings.level > 0.0 && settings.level < 1.0) {
        return Err(MetricsError::BadBootstrap("the level must be in (0, 1)"));
    }
    if u.is_empty() || v.is_empty() {
        return Err(MetricsError::NoEpisodes("episodes to resample"));
    }
    let mut rng = Rng::new(settings.seed);
    let mut distances = Vec::with_capacity(settings.resamples);
    for _ in 0..settings.resamples {
        let a = WeightedSample::equal_mass(&draw(&mut rng, u))?;
        let b = WeightedSample::equal_mass(&draw(&mut rng, v))?;
        distances.push(wasserstein1(&a, &b));
    }
    distances.sort_by(f64::total_cmp);
    let tail = (1.0 - settings.level) / 2.0;
    Ok(Bootstrap {
        lower: percentile(&distances, tail),
        upper: percentile(&distances, 1.0 - tail),
        settings: *settings,
    })
}

/// `from.len()` episodes drawn from `from` with replacement.
fn draw<'a, E: AsRef<[f64]>>(rng: &mut Rng, from: &'a [E]) -> Vec<&'a [f64]> {
    let n = from.len();
    (0..n)
        .map(|_| from[((rng.uniform() * n as f64) as usize).min(n - 1)].as_ref())
        .collect()
}

/// The `p` percentile of sorted `x`, interpolated linearly between order statistics (numpy's
/// default).
fn percentile(x: &[f64], p: f64) -> f64 {
    let h = p * (x.len() - 1) as f64;
    let k = h.floor() as usize;
    let frac = h - k as f64;
    match x.get(k + 1) {
        Some(next) => x[k] + frac * (next - x[k]),
        None => x[k],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentile_interpolates() {
        assert_eq!(percentile(&[0.0, 1.0, 2.0, 3.0], 0.5), 1.5);
        assert_eq!(percentile(&[0.0, 1.0, 2.0, 3.0], 1.0), 3.0);
        assert_eq!(percentile(&[5.0], 0.3), 5.0);
    }

    #[test]
    fn bad_settings_are_refused() {
        let e = [vec![1.0]];
        let s = BootstrapSettings {
            resamples: 1,
            ..Default::default()
        };
        assert!(bootstrap_wasserstein1(&e, &e, &s).is_err());
        let s = BootstrapSettings {
            level: 1.0,
            ..Default::default()
        };
        assert!(bootstrap_wasserstein1(&e, &e, &s).is_err());
    }
}
