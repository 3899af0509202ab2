//! Closed forms: W₁ of point masses, of shifted and of scaled samples, of two-point
//! distributions; equal-mass statistics by hand.

use tasl::metrics::{ecdf, wasserstein1, WeightedSample};

fn sample(x: &[f64]) -> WeightedSample {
    WeightedSample::new(x, &vec![1.0; x.len()]).unwrap()
}

#[test]
fn point_masses_are_their_distance_apart() {
    for (a, b) in [(0.0, 1.0), (-3.5, 2.25), (10.0, 10.0), (1e6, -1e6)] {
        let d = wasserstein1(&sample(&[a]), &sample(&[b]));
        assert!(
            (d - (a - b).abs()).abs() <= 1e-12 * (a - b).abs().max(1.0),
            "{a} {b}: {d}"
        );
    }
}

#[test]
fn a_shifted_sample_is_the_shift_away() {
    // Any sample moved rigidly by s is exactly |s| away in W₁, whatever its weights.
    let x: Vec<f64> = (0..97)
        .map(|k| ((k * 37) % 101) as f64 * 0.173 - 4.0)
        .collect();
    let w: Vec<f64> = (0..97).map(|k| 1.0 + (k % 7) as f64).collect();
    let u = WeightedSample::new(&x, &w).unwrap();
    for s in [0.5, -2.0, 13.25] {
        let shifted: Vec<f64> = x.iter().map(|v| v + s).collect();
        let v = WeightedSample::new(&shifted, &w).unwrap();
        let d = wasserstein1(&u, &v);
        assert!((d - s.abs()).abs() < 1e-9, "shift {s}: {d}");
    }
}

#[test]
fn two_point_distributions() {
    // u = ½δ₀ + ½δ₁, v = δ₀: half the mass moves 1, so W₁ = ½. With weights ¼, ¾ on 0, 1
    // against ¾, ¼: ½ of the mass moves 1.
    assert_eq!(wasserstein1(&sample(&[0.0, 1.0]), &sample(&[0.0])), 0.5);
    let u = WeightedSample::new(&[0.0, 1.0], &[1.0, 3.0]).unwrap();
    let v = WeightedSample::new(&[0.0, 1.0], &[3.0, 1.0]).unwrap();
    assert!((wasserstein1(&u, &v) - 0.5).abs() < 1e-15);
    // Uniform on {0..n-1} against the same on {0..n-1} scaled by 2: mean |k − 2k| = (n−1)/2.
    let n = 50;
    let a: Vec<f64> = (0..n).map(|k| k as f64).collect();
    let b: Vec<f64> = (0..n).map(|k| 2.0 * k as f64).collect();
    let d = wasserstein1(&sample(&a), &sample(&b));
    assert!((d - (n - 1) as f64 / 2.0).abs() < 1e-12, "{d}");
}

#[test]
fn equal_mass_statistics_by_hand() {
    // Episodes [1, 1, 1, 1] and [5]: each weighs ½, so the mean is 3, σ = 2, and the median
    // is 1 (the cumulative weight reaches ½ at the last 1); pooled the mean would be 1.8.
    let s = WeightedSample::equal_mass(&[vec![1.0; 4], vec![5.0]]).unwrap();
    let got = s.summary();
    assert!((got.mean - 3.0).abs() < 1e-15);
    assert!((got.std - 2.0).abs() < 1e-15);
    assert_eq!((got.median, got.min, got.max), (1.0, 1.0, 5.0));
    // The ECDF steps at 1 (½) and 5 (1).
    let steps = ecdf(&s);
    assert_eq!(steps.len(), 2);
    assert!((steps[0].1 - 0.5).abs() < 1e-15 && (steps[1].1 - 1.0).abs() < 1e-15);
    // Repeating an episode's samples does not change its weight.
    let t = WeightedSample::equal_mass(&[vec![1.0; 400], vec![5.0]]).unwrap();
    assert!((t.mean() - 3.0).abs() < 1e-12);
    assert!(wasserstein1(&s, &t) < 1e-12);
}
