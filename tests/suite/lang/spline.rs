//! `spline("file.csv", s)`: the natural cubic spline of a CSV table, against the closed form of
//! a three-point natural spline and against an independent solve of the full piecewise-cubic
//! system; exact at the knots, C² across them, its derivative against finite differences; and
//! the diagnostics of bad tables.

use nalgebra::{DMatrix, DVector};
use std::path::Path;
use tasl::expr::Evaluator;
use tasl::lang::{load_source, LoadedTask};

fn load(src: &str) -> Result<LoadedTask, String> {
    load_source(
        Path::new("case.task"),
        src,
        Path::new("tests/lang_fixtures/splines"),
        &[],
    )
    .map_err(|d| d.render(false))
}

/// The value and ∂/∂time of the first output at `time` (the spline's argument is `time`).
fn at(t: &LoadedTask, time: f64) -> (f64, f64) {
    let e = t.task.outputs()[0].expr;
    let mut ev = Evaluator::for_all(t.task.graph());
    ev.evaluate(t.task.graph(), time);
    (ev.raw_value(e.id(), e.ty())[0], ev.time_derivative(e)[0])
}

#[test]
fn three_point_spline_is_the_closed_form_natural_spline() {
    // Through (0, 0), (1, 1), (2, 0) with zero end curvature: m₁ = −3, so on [0, 1]
    // S = −u³/2 + 3u/2, and the mirror image on [1, 2]; straight lines of slope ±3/2 outside.
    let t = load("output y = spline(\"hat.csv\", time)\n").unwrap();
    for x in [0.0, 0.2, 0.5, 0.9, 1.0, 1.3, 1.75, 2.0] {
        let (u, sign) = if x <= 1.0 { (x, 1.0) } else { (2.0 - x, -1.0) };
        let (value, slope) = at(&t, x);
        assert!(
            (value - (-u * u * u / 2.0 + 1.5 * u)).abs() < 1e-14,
            "S({x}) = {value}"
        );
        assert!(
            (slope - sign * (1.5 - 1.5 * u * u)).abs() < 1e-14,
            "S'({x}) = {slope}"
        );
    }
    assert!((at(&t, -1.0).0 + 1.5).abs() < 1e-14);
    assert!((at(&t, 3.0).0 + 1.5).abs() < 1e-14);
}

/// The natural spline by solving for all 4(n−1) coefficients of the pieces at once (value at
/// both ends of each piece, first and second derivative continuous, zero curvature at the
/// ends): a different method from the second-derivative recursion of the engine.
fn reference_spline(x: &[f64], y: &[f64]) -> impl Fn(f64) -> f64 {
    let pieces = x.len() - 1;
    let n = 4 * pieces;
    let (mut a, mut b) = (DMatrix::<f64>::zeros(n, n), DVector::<f64>::zeros(n));
    let mut row = 0;
    let powers = |t: f64, order: usize| -> [f64; 4] {
        match order {
            0 => [1.0, t, t * t, t * t * t],
            1 => [0.0, 1.0, 2.0 * t, 3.0 * t * t],
            _ => [0.0, 0.0, 2.0, 6.0 * t],
        }
    };
    for k in 0..pieces {
        let h = x[k + 1] - x[k];
        for (t, v) in [(0.0, y[k]), (h, y[k + 1])] {
            for (j, p) in powers(t, 0).iter().enumerate() {
                a[(row, 4 * k + j)] = *p;
            }
            b[row] = v;
            row += 1;
        }
        if k + 1 < pieces {
            for order in [1, 2] {
                for j in 0..4 {
                    a[(row, 4 * k + j)] = powers(h, order)[j];
                    a[(row, 4 * (k + 1) + j)] = -powers(0.0, order)[j];
                }
                row += 1;
            }
        }
    }
    for j in 0..4 {
        a[(row, j)] = powers(0.0, 2)[j];
        a[(row + 1, 4 * (pieces - 1) + j)] = powers(x[pieces] - x[pieces - 1], 2)[j];
    }
    let c = a.lu().solve(&b).expect("regular system");
    let (x, c) = (x.to_vec(), c);
    move |s: f64| {
        let k = (0..pieces).rev().find(|&k| s >= x[k]).unwrap_or(0);
        let t = s - x[k];
        (0..4).map(|j| c[4 * k + j] * t.powi(j as i32)).sum()
    }
}

const IRREGULAR_X: [f64; 5] = [-1.0, 0.0, 0.5, 2.0, 3.5];

#[test]
fn spline_matches_an_independent_solve_and_is_exact_at_its_knots() {
    let columns = [
        ("", [0.5, 2.0, 1.5, -1.0, 0.25]),
        (", \"z\"", [1.0, 0.0, 0.0, 4.0, 2.0]),
    ];
    for (column, y) in columns {
        let t = load(&format!(
            "output y = spline(\"irregular.csv\", time{column})\n"
        ))
        .unwrap();
        let reference = reference_spline(&IRREGULAR_X, &y);
        for (xk, yk) in IRREGULAR_X.iter().zip(y) {
            assert!((at(&t, *xk).0 - yk).abs() < 1e-13, "knot {xk}");
        }
        for i in 0..=90 {
            let s = -1.0 + 4.5 * i as f64 / 90.0;
            let (value, _) = at(&t, s);
            assert!(
                (value - reference(s)).abs() < 1e-12,
                "S({s}) = {value} vs {}",
                reference(s)
            );
        }
    }
}

#[test]
fn spline_derivative_matches_finite_differences_and_is_c2_across_knots() {
    let t = load("output y = spline(\"irregular.csv\", time)\n").unwrap();
    let h = 1e-6;
    for s in [-0.7, 0.25, 0.8, 1.9, 3.0, -2.0, 4.0] {
        let fd = (at(&t, s + h).0 - at(&t, s - h).0) / (2.0 * h);
        assert!(
            (at(&t, s).1 - fd).abs() < 1e-7,
            "S'({s}): {} vs {fd}",
            at(&t, s).1
        );
    }
    // The second derivative, by differences of the exact first derivative, from either side.
    let eps = 1e-5;
    for xk in &IRREGULAR_X[1..4] {
        let left = (at(&t, *xk).1 - at(&t, xk - eps).1) / eps;
        let right = (at(&t, xk + eps).1 - at(&t, *xk).1) / eps;
        assert!(
            (left - right).abs() < 1e-3,
            "S'' jumps at {xk}: {left} vs {right}"
        );
    }
    // Natural: no curvature at the ends.
    let (x0, xn) = (IRREGULAR_X[0], IRREGULAR_X[4]);
    assert!(((at(&t, x0 + eps).1 - at(&t, x0).1) / eps).abs() < 1e-3);
    assert!(((at(&t, xn).1 - at(&t, xn - eps).1) / eps).abs() < 1e-3);
}

macro_rules! case {
    ($name:ident, $src:expr) => {
        #[test]
        fn $name() {
            insta::assert_snapshot!(stringify!($name), load($src).err().expect("a diagnostic"));
        }
    };
}

case!(
    spline_repeated_abscissa,
    "output y = spline(\"repeated.csv\", time)\n"
);
case!(spline_nan_value, "output y = spline(\"nan.csv\", time)\n");
case!(
    spline_empty_cell,
    "output y = spline(\"empty_cell.csv\", time)\n"
);
case!(
    spline_too_few_points,
    "output y = spline(\"two.csv\", time)\n"
);
case!(
    spline_missing_file,
    "output y = spline(\"nowhere.csv\", time)\n"
);
case!(
    spline_unknown_column,
    "output y = spline(\"hat.csv\", time, \"w\")\n"
);
case!(spline_path_not_a_string, "output y = spline(3, time)\n");
