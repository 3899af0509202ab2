//! eTaSL's `near_zero` test and a trapezoidal motion profile, as [`ScalarFunction`]s.
//!
//! The profile's derivatives with respect to all four arguments (time, distance, maximum
//! velocity, maximum acceleration) are exact: the closed form is evaluated on dual numbers
//! carrying the four partial derivatives.
use super::graph::ScalarFunction;
use std::ops::{Add, Div, Mul, Neg, Sub};
use std::sync::{Arc, LazyLock};

/// `near_zero(x, tol)`: 1 where |x| < tol, −1 elsewhere, with zero derivative. The false value
/// is −1 rather than 0 because tasl's `conditional(c, a, b)` takes `a` where c ≥ 0: so
/// `conditional(near_zero(x, tol), a, b)` is `a` near zero, and a monitor
/// `near_zero(x, tol) > 0` holds near zero.
#[derive(Debug)]
struct NearZero;

impl ScalarFunction for NearZero {
    fn name(&self) -> &str {
        "near_zero"
    }
    fn arity(&self) -> usize {
        2
    }
    fn eval(&self, args: &[f64], grad: &mut [f64]) -> f64 {
        grad[0] = 0.0;
        grad[1] = 0.0;
        if args[0].is_nan() || args[1].is_nan() {
            return f64::NAN;
        }
        if args[0].abs() < args[1] {
            1.0
        } else {
            -1.0
        }
    }
}

/// A value and its partial derivatives with respect to the profile's four arguments.
#[derive(Clone, Copy, Debug)]
struct Dual {
    v: f64,
    d: [f64; 4],
}

impl Dual {
    fn constant(v: f64) -> Dual {
        Dual { v, d: [0.0; 4] }
    }
    fn arg(v: f64, i: usize) -> Dual {
        let mut d = [0.0; 4];
        d[i] = 1.0;
        Dual { v, d }
    }
    fn map(self, v: f64, dv: f64) -> Dual {
        Dual {
            v,
            d: self.d.map(|x| x * dv),
        }
    }
    fn sqrt(self) -> Dual {
        let s = self.v.sqrt();
        self.map(s, 0.5 / s)
    }
    fn abs(self) -> Dual {
        if self.v < 0.0 {
            -self
        } else {
            self
        }
    }
}

impl Add for Dual {
    type Output = Dual;
    fn add(self, o: Dual) -> Dual {
        Dual {
            v: self.v + o.v,
            d: std::array::from_fn(|i| self.d[i] + o.d[i]),
        }
    }
}
impl Sub for Dual {
    type Output = Dual;
    fn sub(self, o: Dual) -> Dual {
        self + (-o)
    }
}
impl Neg for Dual {
    type Output = Dual;
    fn neg(self) -> Dual {
        self.map(-self.v, -1.0)
    }
}
// The product and quotient rules are the point of these impls.
#[allow(clippy::suspicious_arithmetic_impl)]
impl Mul for Dual {
    type Output = Dual;
    fn mul(self, o: Dual) -> Dual {
        Dual {
            v: self.v * o.v,
            d: std::array::from_fn(|i| self.d[i] * o.v + self.v * o.d[i]),
        }
    }
}
#[allow(clippy::suspicious_arithmetic_impl)]
impl Div for Dual {
    type Output = Dual;
    fn div(self, o: Dual) -> Dual {
        let q = self.v / o.v;
        Dual {
            v: q,
            d: std::array::from_fn(|i| (self.d[i] - q * o.d[i]) / o.v),
        }
    }
}

/// `trapezoid(t, distance, v_max, a_max)`: the position at time t of a rest-to-rest motion
/// over `distance` (either sign) that accelerates at `a_max` up to `v_max`, cruises, and
/// decelerates at `a_max`; a triangle (no cruise, peak velocity √(|distance|·a_max)) when
/// the distance is too short to reach `v_max`. 0 before t = 0, `distance` after the end.
/// NaN unless `v_max` and `a_max` are positive, which the tick reports as non-finite.
#[derive(Debug)]
struct Trapezoid;

/// The profile on dual numbers.
fn trapezoid(t: Dual, distance: Dual, v_max: Dual, a_max: Dual) -> Dual {
    if !(v_max.v > 0.0 && a_max.v > 0.0 && distance.v.is_finite()) {
        return Dual::constant(f64::NAN);
    }
    let sign = if distance.v < 0.0 { -1.0 } else { 1.0 };
    let d = distance.abs();
    let half = Dual::constant(0.5);
    // Acceleration time and peak velocity: trapezoid when v_max is reached, else triangle.
    let (t_a, v_peak) = if d.v * a_max.v >= v_max.v * v_max.v {
        (v_max / a_max, v_max)
    } else {
        let t_a = (d / a_max).sqrt();
        (t_a, a_max * t_a)
    };
    // The end time: 2·t_a plus the cruise, (d − v_peak·t_a)/v_peak.
    let t_end = t_a + d / v_peak;
    let s = if t.v <= 0.0 {
        Dual::constant(0.0)
    } else if t.v < t_a.v {
        half * a_max * t * t
    } else if t.v < t_end.v - t_a.v {
        half * v_peak * t_a + v_peak * (t - t_a)
    } else if t.v < t_end.v {
        let r = t_end - t;
        d - half * a_max * r * r
    } else {
        d
    };
    s.map(sign * s.v, sign)
}

impl ScalarFunction for Trapezoid {
    fn name(&self) -> &str {
        "trapezoid"
    }
    fn arity(&self) -> usize {
        4
    }
    fn eval(&self, args: &[f64], grad: &mut [f64]) -> f64 {
        let a: [Dual; 4] = std::array::from_fn(|i| Dual::arg(args[i], i));
        let s = trapezoid(a[0], a[1], a[2], a[3]);
        grad.copy_from_slice(&s.d);
        s.v
    }
}

// One shared object per function, so the graph hash-conses equal calls.
static NEAR_ZERO: LazyLock<Arc<dyn ScalarFunction>> = LazyLock::new(|| Arc::new(NearZero));
static TRAPEZOID: LazyLock<Arc<dyn ScalarFunction>> = LazyLock::new(|| Arc::new(Trapezoid));

/// `near_zero(x, tol)`: 1 where |x| < tol, else −1 (zero derivative).
pub fn near_zero() -> Arc<dyn ScalarFunction> {
    NEAR_ZERO.clone()
}
/// `trapezoid(t, distance, v_max, a_max)`: the position along a trapezoidal velocity profile.
pub(crate) fn trapezoid_profile() -> Arc<dyn ScalarFunction> {
    TRAPEZOID.clone()
}
