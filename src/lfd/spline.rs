//! Interpolating cubic splines with not-a-knot end conditions.
//!
//! Written here rather than taken from a crate: the spline crates on crates.io either do not
//! interpolate with C² continuity (Catmull-Rom / Bézier keys in `splines`), do not offer the
//! not-a-knot end condition (the default of MATLAB's `spline` and SciPy's `CubicSpline`, and the
//! most accurate one near the ends), or do not expose first derivatives, which the generator needs
//! for exact gradients. The algorithm is small: second-derivative formulation, not-a-knot rows
//! folded into a tridiagonal system that stays diagonally dominant, solved once per knot vector
//! and reused for every signal sharing the knots.

use crate::support::tridiagonal::Tridiagonal;

/// A cubic spline through `(x[i], y[i])`, `x` strictly increasing.
///
/// Exact at the knots, C² everywhere in `[x[0], x[n-1]]`. With 3 knots it is the interpolating
/// parabola, with 2 the line, with 1 a constant (the not-a-knot limits). Outside the knot range
/// the value is clamped to the end value and the derivatives are zero.
#[derive(Clone, Debug, PartialEq)]
pub struct CubicSpline {
    x: Vec<f64>,
    y: Vec<f64>,
    /// Second derivatives at the knots.
    m: Vec<f64>,
}

/// A location on a knot vector (see [`CubicSpline::point`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SplinePoint {
    /// Before the first knot, or a single-knot spline: the first value, zero derivatives.
    First,
    /// After the last knot: the last value, zero derivatives.
    Last,
    /// On piece `i` (`x[i] ≤ t ≤ x[i+1]`), with the piece's weights `a = (x[i+1] − t)/h`,
    /// `b = (t − x[i])/h` and length `h`.
    Inside {
        /// The piece.
        i: usize,
        /// Weight of the left knot.
        a: f64,
        /// Weight of the right knot.
        b: f64,
        /// Length of the piece.
        h: f64,
    },
}

/// Factorization of the not-a-knot system for one knot vector; reusable across signals.
#[derive(Clone, Debug)]
pub(crate) struct SplineKnots {
    x: Vec<f64>,
    h: Vec<f64>,
    /// The factored system for the unknowns M_1..M_{n-2} (n ≥ 4).
    system: Tridiagonal,
}

impl SplineKnots {
    /// Prepare the knot vector. Returns `None` if `x` is empty, not finite, or not strictly
    /// increasing (callers turn that into a domain error with context).
    pub fn new(x: &[f64]) -> Option<Self> {
        if x.is_empty() || x.iter().any(|v| !v.is_finite()) {
            return None;
        }
        if x.windows(2).any(|w| w[1] <= w[0]) {
            return None;
        }
        let n = x.len();
        let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
        let system = if n >= 4 {
            not_a_knot_system(&h)
        } else {
            Tridiagonal::default()
        };
        Some(SplineKnots {
            x: x.to_vec(),
            h,
            system,
        })
    }

    /// Fit the spline through `y` (same length as the knots).
    pub fn fit(&self, y: &[f64]) -> CubicSpline {
        assert_eq!(y.len(), self.x.len(), "spline values must match the knots");
        let mut m = vec![0.0; self.x.len()];
        let mut scratch = Vec::new();
        self.second_derivatives(y, &mut m, &mut scratch);
        CubicSpline {
            x: self.x.clone(),
            y: y.to_vec(),
            m,
        }
    }

    /// Where `t` falls on these knots; equal to [`CubicSpline::point`] of a spline fitted on
    /// them.
    pub fn point(&self, t: f64) -> SplinePoint {
        let n = self.x.len();
        if n == 1 || t < self.x[0] {
            return SplinePoint::First;
        }
        if t > self.x[n - 1] {
            return SplinePoint::Last;
        }
        let i = match self.x.partition_point(|&v| v <= t) {
            0 => 0,
            p if p >= n => n - 2,
            p => p - 1,
        };
        let h = self.x[i + 1] - self.x[i];
        let a = (self.x[i + 1] - t) / h;
        let b = (t - self.x[i]) / h;
        SplinePoint::Inside { i, a, b, h }
    }

    /// The spline through `y` evaluated at `points` (from [`point`](Self::point)) into `out`,
    /// number for number what [`fit`](Self::fit) and [`CubicSpline::eval_all_at`] give, without
    /// building the spline: `m` and `scratch` are work buffers reused across calls.
    pub fn sample(
        &self,
        y: &[f64],
        points: &[SplinePoint],
        out: &mut [f64],
        m: &mut Vec<f64>,
        scratch: &mut Vec<f64>,
    ) {
        assert_eq!(y.len(), self.x.len(), "spline values must match the knots");
        m.clear();
        m.resize(y.len(), 0.0);
        self.second_derivatives(y, m, scratch);
        for (o, p) in out.iter_mut().zip(points) {
            *o = eval_piece(y, m, p).0;
        }
    }

    /// Second derivatives at the knots of the spline through `y`, into `m` (length n).
    fn second_derivatives(&self, y: &[f64], m: &mut [f64], d: &mut Vec<f64>) {
        let n = self.x.len();
        let h = &self.h;
        match n {
            1 | 2 => {}
            3 => {
                // Parabola: constant second derivative.
                let s0 = (y[1] - y[0]) / h[0];
                let s1 = (y[2] - y[1]) / h[1];
                let c = 2.0 * (s1 - s0) / (h[0] + h[1]);
                m.iter_mut().for_each(|v| *v = c);
            }
            _ => {
                d.clear();
                d.extend(
                    (1..=n - 2)
                        .map(|i| 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1])),
                );
                self.system.solve_in_place(d);
                m[1..n - 1].copy_from_slice(d);
                m[0] = ((h[0] + h[1]) * m[1] - h[0] * m[2]) / h[1];
                let (a, b) = (h[n - 3], h[n - 2]);
                m[n - 1] = ((a + b) * m[n - 2] - b * m[n - 3]) / a;
            }
        }
    }
}

/// The not-a-knot system in the second derivatives M_1..M_{n-2} for knot spacings `h`
/// (n ≥ 4 knots), factored.
fn not_a_knot_system(h: &[f64]) -> Tridiagonal {
    let n = h.len() + 1;
    // Unknowns M_1..M_{n-2}; k = i-1 indexes them.
    let k_n = n - 2;
    let mut diag = vec![0.0; k_n];
    let mut lower = vec![0.0; k_n];
    let mut upper = vec![0.0; k_n];
    for i in 1..=n - 2 {
        let k = i - 1;
        diag[k] = 2.0 * (h[i - 1] + h[i]);
        if i > 1 {
            lower[k] = h[i - 1];
        }
        if i < n - 2 {
            upper[k] = h[i];
        }
    }
    // Not-a-knot at x_1: M_0 = ((h0+h1) M_1 - h0 M_2) / h1, folded into row i = 1.
    let (h0, h1) = (h[0], h[1]);
    diag[0] += h0 * (h0 + h1) / h1;
    upper[0] -= h0 * h0 / h1;
    // Not-a-knot at x_{n-2}: M_{n-1} = ((a+b) M_{n-2} - b M_{n-3}) / a with
    // a = h_{n-3}, b = h_{n-2}; folded into row i = n-2.
    let (a, b) = (h[n - 3], h[n - 2]);
    diag[k_n - 1] += b * (a + b) / a;
    // n >= 4 gives k_n >= 2, so the two folds hit different rows.
    lower[k_n - 1] -= b * b / a;
    Tridiagonal::factor(lower, &diag, &upper)
}

/// Value, first and second derivative of the spline with values `y` and second derivatives
/// `m` at `p`.
fn eval_piece(y: &[f64], m: &[f64], p: &SplinePoint) -> (f64, f64, f64) {
    match *p {
        SplinePoint::First => (y[0], 0.0, 0.0),
        SplinePoint::Last => (y[y.len() - 1], 0.0, 0.0),
        SplinePoint::Inside { i, a, b, h } => {
            let (y0, y1, m0, m1) = (y[i], y[i + 1], m[i], m[i + 1]);
            let v = a * y0 + b * y1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
            let d =
                (y1 - y0) / h + (-(3.0 * a * a - 1.0) * m0 + (3.0 * b * b - 1.0) * m1) * h / 6.0;
            let dd = a * m0 + b * m1;
            (v, d, dd)
        }
    }
}

impl CubicSpline {
    /// Fit a single spline; `None` if `x` is not strictly increasing and finite or the lengths
    /// differ.
    pub fn new(x: &[f64], y: &[f64]) -> Option<Self> {
        if x.len() != y.len() {
            return None;
        }
        Some(SplineKnots::new(x)?.fit(y))
    }

    /// The knots.
    pub fn knots(&self) -> &[f64] {
        &self.x
    }

    /// Locate the interval containing `t` (already clamped).
    fn interval(&self, t: f64) -> usize {
        let n = self.x.len();
        match self.x.partition_point(|&v| v <= t) {
            0 => 0,
            p if p >= n => n - 2,
            p => p - 1,
        }
    }

    /// Where `t` falls on this spline's knots. Splines fitted on the same [`SplineKnots`] share
    /// it, so a caller evaluating many of them at one `t` locates `t` once
    /// (see [`eval_all_at`](Self::eval_all_at)).
    pub fn point(&self, t: f64) -> SplinePoint {
        let n = self.x.len();
        if n == 1 || t < self.x[0] {
            return SplinePoint::First;
        }
        if t > self.x[n - 1] {
            return SplinePoint::Last;
        }
        let i = self.interval(t);
        let h = self.x[i + 1] - self.x[i];
        let a = (self.x[i + 1] - t) / h;
        let b = (t - self.x[i]) / h;
        SplinePoint::Inside { i, a, b, h }
    }

    /// Value, first and second derivative at a point located on the same knots with
    /// [`point`](Self::point).
    pub(crate) fn eval_all_at(&self, p: &SplinePoint) -> (f64, f64, f64) {
        eval_piece(&self.y, &self.m, p)
    }

    /// Value, first and second derivative at `t`. At the end knots the one-sided derivatives
    /// of the end pieces; strictly outside `[x0, x_{n-1}]`: end value, zero derivatives.
    pub(crate) fn eval_all(&self, t: f64) -> (f64, f64, f64) {
        self.eval_all_at(&self.point(t))
    }

    /// Value at `t` (clamped outside the knots).
    pub fn eval(&self, t: f64) -> f64 {
        self.eval_all(t).0
    }

    /// Value and first derivative at `t` (derivative 0 outside the knots).
    pub fn eval_d(&self, t: f64) -> (f64, f64) {
        let (v, d, _) = self.eval_all(t);
        (v, d)
    }

    /// One-sided derivatives at interior knot `i` from the left and right pieces:
    /// `((f'_-, f''_-), (f'_+, f''_+))`. Used to verify C² continuity.
    pub fn knot_derivatives(&self, i: usize) -> ((f64, f64), (f64, f64)) {
        let piece = |j: usize, at_left_end: bool| {
            let h = self.x[j + 1] - self.x[j];
            let (a, b) = if at_left_end { (1.0, 0.0) } else { (0.0, 1.0) };
            let (y0, y1, m0, m1) = (self.y[j], self.y[j + 1], self.m[j], self.m[j + 1]);
            let d =
                (y1 - y0) / h + (-(3.0 * a * a - 1.0) * m0 + (3.0 * b * b - 1.0) * m1) * h / 6.0;
            (d, a * m0 + b * m1)
        };
        (piece(i - 1, false), piece(i, true))
    }

    /// Third derivative on piece `i` (constant per piece).
    pub fn third_derivative(&self, i: usize) -> f64 {
        (self.m[i + 1] - self.m[i]) / (self.x[i + 1] - self.x[i])
    }
}
