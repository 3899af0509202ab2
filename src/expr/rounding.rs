//! Piecewise functions of eTaSL's expression library: `floor`, `ceil`, `round`, `sign` and
//! `fmod`, as [`ScalarFunction`]s. Piecewise-constant ones have zero derivative (the
//! derivative where it exists; at a jump none exists and zero is what eTaSL uses).
use super::graph::ScalarFunction;
use std::sync::{Arc, LazyLock};

#[derive(Debug)]
enum Rounding {
    Floor,
    Ceil,
    Round,
    Sign,
    Fmod,
}

impl ScalarFunction for Rounding {
    fn name(&self) -> &str {
        match self {
            Rounding::Floor => "floor",
            Rounding::Ceil => "ceil",
            Rounding::Round => "round",
            Rounding::Sign => "sign",
            Rounding::Fmod => "fmod",
        }
    }

    fn arity(&self) -> usize {
        if matches!(self, Rounding::Fmod) {
            2
        } else {
            1
        }
    }

    fn eval(&self, args: &[f64], grad: &mut [f64]) -> f64 {
        let x = args[0];
        grad[0] = 0.0;
        match self {
            Rounding::Floor => x.floor(),
            Rounding::Ceil => x.ceil(),
            // Half away from zero, as C's and Lua's round.
            Rounding::Round => x.round(),
            Rounding::Sign if x > 0.0 => 1.0,
            Rounding::Sign if x < 0.0 => -1.0,
            Rounding::Sign => 0.0,
            Rounding::Fmod => {
                // C's fmod (and eTaSL's): a − b·trunc(a/b), the sign of a; NaN for b = 0,
                // which the tick then reports as a non-finite value.
                let (a, b) = (x, args[1]);
                grad[0] = 1.0;
                grad[1] = -(a / b).trunc();
                a % b
            }
        }
    }
}

// One shared object per function, so the graph hash-conses equal calls.
static FLOOR: LazyLock<Arc<dyn ScalarFunction>> = LazyLock::new(|| Arc::new(Rounding::Floor));
static CEIL: LazyLock<Arc<dyn ScalarFunction>> = LazyLock::new(|| Arc::new(Rounding::Ceil));
static ROUND: LazyLock<Arc<dyn ScalarFunction>> = LazyLock::new(|| Arc::new(Rounding::Round));
static SIGN: LazyLock<Arc<dyn ScalarFunction>> = LazyLock::new(|| Arc::new(Rounding::Sign));
static FMOD: LazyLock<Arc<dyn ScalarFunction>> = LazyLock::new(|| Arc::new(Rounding::Fmod));

/// `floor(x)`: the largest integer ≤ x.
pub fn floor() -> Arc<dyn ScalarFunction> {
    FLOOR.clone()
}
/// `ceil(x)`: the smallest integer ≥ x.
pub fn ceil() -> Arc<dyn ScalarFunction> {
    CEIL.clone()
}
/// `round(x)`: the nearest integer, halves away from zero.
pub fn round() -> Arc<dyn ScalarFunction> {
    ROUND.clone()
}
/// `sign(x)`: −1, 0 or 1.
pub fn sign() -> Arc<dyn ScalarFunction> {
    SIGN.clone()
}
/// `fmod(a, b)`: a − b·trunc(a/b), with the sign of a.
pub fn fmod() -> Arc<dyn ScalarFunction> {
    FMOD.clone()
}
