//! Equal-mass statistics and W₁ against numpy and scipy (`scipy.stats.wasserstein_distance`
//! with weights), precomputed by scripts/metrics_fixtures.py.

use serde_json::Value;
use tasl::metrics::{wasserstein1, WeightedSample};

fn fixtures() -> Value {
    let path = concat!(env!("TASL_ROOT"), "/tests/data/metrics/scipy_fixtures.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn episodes(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|e| {
            e.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect()
}

fn close(a: f64, b: f64, what: &str) {
    assert!(
        (a - b).abs() <= 1e-12 * (1.0 + b.abs()),
        "{what}: tasl {a}, numpy/scipy {b}"
    );
}

#[test]
fn weighted_statistics_match_numpy() {
    let doc = fixtures();
    let cases = doc["cases"].as_array().unwrap();
    assert!(cases.len() >= 5);
    for c in cases {
        let name = c["name"].as_str().unwrap();
        for side in ["u", "v"] {
            let s = WeightedSample::equal_mass(&episodes(&c[side])).unwrap();
            let want = &c[format!("{side}_stats")];
            let got = s.summary();
            close(
                got.mean,
                want["mean"].as_f64().unwrap(),
                &format!("{name} {side} mean"),
            );
            close(
                got.std,
                want["std"].as_f64().unwrap(),
                &format!("{name} {side} std"),
            );
            // The median and the minimum are sample values: exactly equal.
            assert_eq!(
                got.median,
                want["median"].as_f64().unwrap(),
                "{name} {side} median"
            );
            assert_eq!(got.min, want["min"].as_f64().unwrap(), "{name} {side} min");
        }
    }
}

#[test]
fn wasserstein1_matches_scipy() {
    let doc = fixtures();
    for c in doc["cases"].as_array().unwrap() {
        let name = c["name"].as_str().unwrap();
        let (u, v) = (episodes(&c["u"]), episodes(&c["v"]));
        let su = WeightedSample::equal_mass(&u).unwrap();
        let sv = WeightedSample::equal_mass(&v).unwrap();
        close(wasserstein1(&su, &sv), c["w1"].as_f64().unwrap(), name);
        close(wasserstein1(&sv, &su), c["w1"].as_f64().unwrap(), name);
        // Pooling every sample with one weight is scipy's unweighted call.
        let pool = |e: &[Vec<f64>]| {
            let x: Vec<f64> = e.concat();
            WeightedSample::new(&x, &vec![1.0; x.len()]).unwrap()
        };
        close(
            wasserstein1(&pool(&u), &pool(&v)),
            c["w1_pooled"].as_f64().unwrap(),
            &format!("{name} pooled"),
        );
    }
}

#[test]
fn the_weighting_matters_in_the_length_dependent_case() {
    // A guard on the fixture itself: it must tell equal mass from pooling.
    let doc = fixtures();
    let c = doc["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "length_dependent")
        .unwrap();
    let (w, pooled) = (c["w1"].as_f64().unwrap(), c["w1_pooled"].as_f64().unwrap());
    assert!((w - pooled).abs() > 0.5, "{w} vs {pooled}");
}
