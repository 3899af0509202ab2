//! A natural cubic spline through tabulated points, as a [`ScalarFunction`] of its abscissa
//! (eTaSL's CubicSpline). Natural: the second derivative is zero at both ends. Outside the
//! table it continues as the straight line of its end slope, so it stays C¹ (and C², the
//! end's second derivative being zero).
use super::graph::ScalarFunction;
use crate::support::tridiagonal::Tridiagonal;
use thiserror::Error;

/// Why a table does not make a spline. Rows are 1-based data rows of the table.
#[derive(Debug, Error, PartialEq)]
pub enum SplineError {
    /// Fewer than three points.
    #[error("a spline needs at least 3 points, found {0}")]
    TooFewPoints(usize),
    /// A NaN or infinite abscissa or value.
    #[error("row {row}: the {what} is not a finite number")]
    NotFinite {
        /// The row.
        row: usize,
        /// "abscissa" or "value".
        what: &'static str,
    },
    /// The abscissa does not increase strictly from the row before.
    #[error("row {row}: the abscissa {x} does not increase (the row before has {previous})")]
    NotIncreasing {
        /// The row.
        row: usize,
        /// Its abscissa.
        x: f64,
        /// The previous row's abscissa.
        previous: f64,
    },
}

/// A natural cubic spline: knots `x`, values `y` and second derivatives `m` at the knots.
#[derive(Debug)]
pub struct CubicSpline {
    name: String,
    x: Vec<f64>,
    y: Vec<f64>,
    m: Vec<f64>,
}

impl CubicSpline {
    /// The natural spline through `(x[i], y[i])`; `name` shows in debug output.
    pub fn natural(name: &str, x: Vec<f64>, y: Vec<f64>) -> Result<CubicSpline, SplineError> {
        let n = x.len().min(y.len());
        if n < 3 {
            return Err(SplineError::TooFewPoints(n));
        }
        for i in 0..n {
            if !x[i].is_finite() {
                return Err(SplineError::NotFinite {
                    row: i + 1,
                    what: "abscissa",
                });
            }
            if !y[i].is_finite() {
                return Err(SplineError::NotFinite {
                    row: i + 1,
                    what: "value",
                });
            }
            if i > 0 && x[i] <= x[i - 1] {
                return Err(SplineError::NotIncreasing {
                    row: i + 1,
                    x: x[i],
                    previous: x[i - 1],
                });
            }
        }
        // Continuity of the first derivative at the interior knots, with m[0] = m[n-1] = 0:
        // h[i-1]/6·m[i-1] + (h[i-1] + h[i])/3·m[i] + h[i]/6·m[i+1] = slope[i] − slope[i-1].
        // The system is tridiagonal and diagonally dominant.
        let h: Vec<f64> = (0..n - 1).map(|i| x[i + 1] - x[i]).collect();
        let slope: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
        let k = n - 2;
        let diag: Vec<f64> = (1..=k).map(|i| (h[i - 1] + h[i]) / 3.0).collect();
        let lower: Vec<f64> = (1..=k).map(|i| h[i - 1] / 6.0).collect();
        let upper: Vec<f64> = (1..=k).map(|i| h[i] / 6.0).collect();
        let mut m = vec![0.0; n];
        for i in 1..=k {
            m[i] = slope[i] - slope[i - 1];
        }
        Tridiagonal::factor(lower, &diag, &upper).solve_in_place(&mut m[1..=k]);
        Ok(CubicSpline {
            name: name.to_string(),
            x,
            y,
            m,
        })
    }

    /// The value and the first derivative at `s`.
    pub(crate) fn value_and_slope(&self, s: f64) -> (f64, f64) {
        let n = self.x.len();
        if s.is_nan() {
            return (f64::NAN, f64::NAN);
        }
        if s < self.x[0] {
            let (y0, d0) = self.on_interval(0, self.x[0]);
            return (y0 + d0 * (s - self.x[0]), d0);
        }
        if s > self.x[n - 1] {
            let (y1, d1) = self.on_interval(n - 2, self.x[n - 1]);
            return (y1 + d1 * (s - self.x[n - 1]), d1);
        }
        // The interval [x[i], x[i+1]] holding s.
        let i = self.x.partition_point(|&x| x <= s).clamp(1, n - 1) - 1;
        self.on_interval(i, s)
    }

    fn on_interval(&self, i: usize, s: f64) -> (f64, f64) {
        let (x0, x1, y0, y1, m0, m1) = (
            self.x[i],
            self.x[i + 1],
            self.y[i],
            self.y[i + 1],
            self.m[i],
            self.m[i + 1],
        );
        let h = x1 - x0;
        let (a, b) = (x1 - s, s - x0);
        let (c0, c1) = (y0 / h - m0 * h / 6.0, y1 / h - m1 * h / 6.0);
        let value = m0 * a * a * a / (6.0 * h) + m1 * b * b * b / (6.0 * h) + c0 * a + c1 * b;
        let slope = -m0 * a * a / (2.0 * h) + m1 * b * b / (2.0 * h) - c0 + c1;
        (value, slope)
    }
}

impl ScalarFunction for CubicSpline {
    fn name(&self) -> &str {
        &self.name
    }
    fn arity(&self) -> usize {
        1
    }
    fn eval(&self, args: &[f64], grad: &mut [f64]) -> f64 {
        let (value, slope) = self.value_and_slope(args[0]);
        grad[0] = slope;
        value
    }
}
