//! Statistics of per-tick wall-clock times.

use super::runner::{Observer, RecordError};
use super::stepper::{Step, Stepper};
use serde::Serialize;

/// Median, 99th percentile and maximum of a set of durations, in microseconds.
///
/// The median of an even number of samples is the mean of the two middle ones; the 99th
/// percentile uses the nearest-rank definition (the smallest sample with at least 99 % of
/// the samples at or below it), so it is always one of the measured values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TimingStats {
    /// Median tick time (µs).
    pub median: f64,
    /// 99th percentile tick time (µs), nearest rank.
    pub p99: f64,
    /// Largest tick time (µs).
    pub max: f64,
}

impl TimingStats {
    /// Statistics of `samples_us`. Non-finite samples are ignored (a clock cannot produce
    /// them; this keeps NaN out of the summary regardless). `None` if nothing is left.
    pub(crate) fn from_samples(samples_us: &[f64]) -> Option<TimingStats> {
        let mut s: Vec<f64> = samples_us
            .iter()
            .copied()
            .filter(|x| x.is_finite())
            .collect();
        if s.is_empty() {
            return None;
        }
        s.sort_by(f64::total_cmp);
        let n = s.len();
        let median = if n % 2 == 1 {
            s[n / 2]
        } else {
            0.5 * (s[n / 2 - 1] + s[n / 2])
        };
        // Nearest rank: ceil(0.99 n), 1-based. Integer arithmetic avoids 0.99·n rounding up
        // spuriously (e.g. 0.99·100 = 99.00000000000001 in floating point).
        let rank = (99 * n).div_ceil(100).max(1);
        Some(TimingStats {
            median,
            p99: s[rank - 1],
            max: s[n - 1],
        })
    }
}

/// Observer collecting the wall-clock time of every controller tick.
#[derive(Debug, Clone, Default)]
pub(crate) struct TickTimes {
    samples_us: Vec<f64>,
}

impl TickTimes {
    /// An empty collection with room for `ticks` samples.
    pub fn with_capacity(ticks: usize) -> TickTimes {
        TickTimes {
            samples_us: Vec::with_capacity(ticks),
        }
    }

    /// Statistics of the ticks seen so far.
    pub fn stats(&self) -> Option<TimingStats> {
        TimingStats::from_samples(&self.samples_us)
    }
}

impl<B: crate::solver::QpBackend> Observer<B> for TickTimes {
    fn step(&mut self, _: &Stepper<B>, step: &Step) -> Result<(), RecordError> {
        if let Some(d) = step.tick_time {
            self.samples_us.push(d.as_secs_f64() * 1e6);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn odd_and_even_medians() {
        let t = TimingStats::from_samples(&[5.0, 1.0, 3.0]).unwrap();
        assert_eq!(t.median, 3.0);
        assert_eq!(t.max, 5.0);
        let t = TimingStats::from_samples(&[4.0, 1.0, 3.0, 2.0]).unwrap();
        assert_eq!(t.median, 2.5);
    }

    #[test]
    fn p99_nearest_rank() {
        // 1..=100: the 99th value is 99, not the max.
        let v: Vec<f64> = (1..=100).rev().map(f64::from).collect();
        let t = TimingStats::from_samples(&v).unwrap();
        assert_eq!(t.p99, 99.0);
        assert_eq!(t.max, 100.0);
        assert_eq!(t.median, 50.5);
        // 1..=1000: rank ceil(990) = 990.
        let v: Vec<f64> = (1..=1000).map(f64::from).collect();
        assert_eq!(TimingStats::from_samples(&v).unwrap().p99, 990.0);
        // 1..=10: rank ceil(9.9) = 10, the max.
        let v: Vec<f64> = (1..=10).map(f64::from).collect();
        assert_eq!(TimingStats::from_samples(&v).unwrap().p99, 10.0);
        // A single sample is every statistic.
        let t = TimingStats::from_samples(&[7.0]).unwrap();
        assert_eq!((t.median, t.p99, t.max), (7.0, 7.0, 7.0));
    }

    #[test]
    fn ignores_non_finite_and_empty() {
        assert!(TimingStats::from_samples(&[]).is_none());
        assert!(TimingStats::from_samples(&[f64::NAN]).is_none());
        let t = TimingStats::from_samples(&[f64::NAN, 2.0, f64::INFINITY]).unwrap();
        assert_eq!((t.median, t.p99, t.max), (2.0, 2.0, 2.0));
    }
}
