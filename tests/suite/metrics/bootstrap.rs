//! The bootstrap interval of W₁: it contains the estimate, narrows with more episodes, is
//! reproducible from its seed, and covers the true distance.

use tasl::metrics::{bootstrap_wasserstein1, wasserstein1, BootstrapSettings, WeightedSample};
use tasl::support::random::SplitMix64 as Rng;

/// `count` episodes of random length, normal with mean `mu` (plus a per-episode offset of
/// spread 0.3, as repeated executions differ) and σ = 1.
fn episodes(rng: &mut Rng, count: usize, mu: f64) -> Vec<Vec<f64>> {
    (0..count)
        .map(|_| {
            let n = 20 + (rng.uniform() * 80.0) as usize;
            let offset = 0.3 * rng.normal();
            (0..n).map(|_| mu + offset + rng.normal()).collect()
        })
        .collect()
}

fn w1(u: &[Vec<f64>], v: &[Vec<f64>]) -> f64 {
    wasserstein1(
        &WeightedSample::equal_mass(u).unwrap(),
        &WeightedSample::equal_mass(v).unwrap(),
    )
}

#[test]
fn the_interval_contains_the_estimate_and_narrows_with_more_episodes() {
    let mut rng = Rng::new(7);
    let settings = BootstrapSettings {
        resamples: 400,
        ..Default::default()
    };
    let mut widths = Vec::new();
    for count in [4, 16, 64] {
        let u = episodes(&mut rng, count, 0.0);
        let v = episodes(&mut rng, count, 1.5);
        let d = w1(&u, &v);
        let ci = bootstrap_wasserstein1(&u, &v, &settings).unwrap();
        assert!(
            ci.lower <= d && d <= ci.upper,
            "{count}: {d} not in [{}, {}]",
            ci.lower,
            ci.upper
        );
        widths.push(ci.upper - ci.lower);
    }
    // The width falls about as 1/√episodes: 4× the episodes, about half the width.
    assert!(
        widths[1] < 0.8 * widths[0] && widths[2] < 0.8 * widths[1],
        "{widths:?}"
    );
}

#[test]
fn the_same_seed_gives_the_same_interval() {
    let mut rng = Rng::new(3);
    let u = episodes(&mut rng, 6, 0.0);
    let v = episodes(&mut rng, 5, 1.0);
    let s = BootstrapSettings {
        resamples: 200,
        ..Default::default()
    };
    let a = bootstrap_wasserstein1(&u, &v, &s).unwrap();
    let b = bootstrap_wasserstein1(&u, &v, &s).unwrap();
    assert_eq!(a, b);
    let c = bootstrap_wasserstein1(&u, &v, &BootstrapSettings { seed: 1, ..s }).unwrap();
    assert_ne!((a.lower, a.upper), (c.lower, c.upper));
}

#[test]
fn the_interval_covers_the_true_distance_most_of_the_time() {
    // Two normals with σ = 1 (plus the episode offsets, the same on both sides) differ in W₁
    // by their mean shift exactly: the true distance is 1. Over 40 independent experiments
    // a 95 % interval should cover it nearly always; W₁'s upward bias at finite samples
    // makes percentile intervals a little conservative below, so ask for 80 %.
    let mut rng = Rng::new(11);
    let settings = BootstrapSettings {
        resamples: 200,
        ..Default::default()
    };
    let mut covered = 0;
    for _ in 0..40 {
        let u = episodes(&mut rng, 12, 0.0);
        let v = episodes(&mut rng, 12, 1.0);
        let ci = bootstrap_wasserstein1(&u, &v, &settings).unwrap();
        covered += usize::from(ci.lower <= 1.0 && 1.0 <= ci.upper);
    }
    assert!(covered >= 32, "covered {covered} of 40");
}
