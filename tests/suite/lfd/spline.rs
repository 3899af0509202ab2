//! Cubic splines: exact at the knots, C² across them, cubic-exact (not-a-knot).
use tasl::lfd::spline::CubicSpline;
use tasl::support::random::SplitMix64 as Rng;

fn random_knots(rng: &mut Rng, n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0];
    for _ in 1..n {
        let last = *x.last().unwrap();
        x.push(last + rng.range(0.01, 1.0));
    }
    let y = (0..n).map(|_| rng.normal()).collect();
    (x, y)
}

#[test]
fn exact_at_knots_and_c2_across_them() {
    let mut rng = Rng::new(3);
    for n in [4usize, 5, 8, 50, 400] {
        let (x, y) = random_knots(&mut rng, n);
        let s = CubicSpline::new(&x, &y).unwrap();
        for i in 0..n {
            assert!(
                (s.eval(x[i]) - y[i]).abs() < 1e-12 * (1.0 + y[i].abs()),
                "n={n} i={i}"
            );
        }
        let scale = y.iter().map(|v| v.abs()).fold(1.0, f64::max);
        for i in 1..n - 1 {
            let ((d1l, d2l), (d1r, d2r)) = s.knot_derivatives(i);
            assert!(
                (d1l - d1r).abs() < 1e-9 * scale * (1.0 + d1l.abs()),
                "C1 n={n} i={i}: {d1l} vs {d1r}"
            );
            assert!(
                (d2l - d2r).abs() < 1e-8 * scale * (1.0 + d2l.abs()),
                "C2 n={n} i={i}: {d2l} vs {d2r}"
            );
        }
        // Not-a-knot: third derivative continuous at the second and second-to-last knots.
        let (a, b) = (s.third_derivative(0), s.third_derivative(1));
        assert!(
            (a - b).abs() < 1e-7 * (1.0 + a.abs()),
            "not-a-knot left n={n}: {a} vs {b}"
        );
        let (a, b) = (s.third_derivative(n - 3), s.third_derivative(n - 2));
        assert!(
            (a - b).abs() < 1e-7 * (1.0 + a.abs()),
            "not-a-knot right n={n}: {a} vs {b}"
        );
    }
}

#[test]
fn reproduces_cubic_polynomials_and_derivatives() {
    let mut rng = Rng::new(5);
    let (x, _) = random_knots(&mut rng, 12);
    let f = |t: f64| 0.3 - 1.2 * t + 0.7 * t * t - 0.11 * t * t * t;
    let df = |t: f64| -1.2 + 1.4 * t - 0.33 * t * t;
    let y: Vec<f64> = x.iter().map(|&t| f(t)).collect();
    let s = CubicSpline::new(&x, &y).unwrap();
    let hi = *x.last().unwrap();
    for k in 0..=200 {
        let t = hi * k as f64 / 200.0;
        let (v, d) = s.eval_d(t.min(hi - 1e-12));
        assert!((v - f(t)).abs() < 1e-9 * (1.0 + f(t).abs()), "t={t}");
        assert!(
            (d - df(t)).abs() < 1e-8 * (1.0 + df(t).abs()),
            "t={t}: {d} vs {}",
            df(t)
        );
    }
}

#[test]
fn derivative_matches_finite_differences() {
    let mut rng = Rng::new(9);
    let (x, y) = random_knots(&mut rng, 30);
    let s = CubicSpline::new(&x, &y).unwrap();
    for k in 1..100 {
        let t = x[0] + (x[29] - x[0]) * k as f64 / 100.0;
        let h = 1e-6;
        let fd = (s.eval(t + h) - s.eval(t - h)) / (2.0 * h);
        let (_, d) = s.eval_d(t);
        assert!(
            (fd - d).abs() < 1e-5 * (1.0 + d.abs()),
            "t={t}: {d} vs {fd}"
        );
    }
}

#[test]
fn small_cases_and_clamping() {
    let s = CubicSpline::new(&[0.0, 1.0, 3.0], &[1.0, 2.0, 0.0]).unwrap();
    for (x, y) in [(0.0, 1.0), (1.0, 2.0), (3.0, 0.0)] {
        assert!((s.eval(x) - y).abs() < 1e-14);
    }
    let l = CubicSpline::new(&[0.0, 2.0], &[1.0, 3.0]).unwrap();
    assert!((l.eval(0.5) - 1.5).abs() < 1e-14);
    assert_eq!(l.eval_d(-1.0), (1.0, 0.0));
    assert_eq!(l.eval_d(5.0), (3.0, 0.0));
    assert!(CubicSpline::new(&[0.0, 0.0, 1.0], &[1.0, 2.0, 3.0]).is_none());
    assert!(CubicSpline::new(&[0.0, f64::NAN], &[1.0, 2.0]).is_none());
}
