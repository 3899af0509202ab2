//! Scalar arithmetic and the elementary functions: their operations, builders and
//! forward-mode evaluation.

use super::Op;
use crate::expr::eval::Operands;
use crate::expr::graph::{ExprGraph, ExprId, Scalar};

/// Operations on scalars, one scalar out.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(crate) enum ScalarOp {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
    /// Operands: y, x.
    Atan2,
    Neg,
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Exp,
    Log,
    Sqrt,
    Abs,
}

impl ExprGraph {
    fn scalar_op(&mut self, op: ScalarOp, operands: &[ExprId]) -> Scalar {
        self.s(Op::Scalar(op), operands)
    }

    /// a + b
    pub fn add(&mut self, a: Scalar, b: Scalar) -> Scalar {
        let (a, b) = if a.0 <= b.0 { (a, b) } else { (b, a) };
        self.scalar_op(ScalarOp::Add, &[a.0, b.0])
    }
    /// a − b
    pub fn sub(&mut self, a: Scalar, b: Scalar) -> Scalar {
        self.scalar_op(ScalarOp::Sub, &[a.0, b.0])
    }
    /// a · b
    pub fn mul(&mut self, a: Scalar, b: Scalar) -> Scalar {
        let (a, b) = if a.0 <= b.0 { (a, b) } else { (b, a) };
        self.scalar_op(ScalarOp::Mul, &[a.0, b.0])
    }
    /// a / b
    pub fn div(&mut self, a: Scalar, b: Scalar) -> Scalar {
        self.scalar_op(ScalarOp::Div, &[a.0, b.0])
    }
    /// a ^ b
    pub fn pow(&mut self, a: Scalar, b: Scalar) -> Scalar {
        self.scalar_op(ScalarOp::Pow, &[a.0, b.0])
    }
    /// atan2(y, x)
    pub fn atan2(&mut self, y: Scalar, x: Scalar) -> Scalar {
        self.scalar_op(ScalarOp::Atan2, &[y.0, x.0])
    }
    /// −a
    pub fn neg(&mut self, a: Scalar) -> Scalar {
        self.scalar_op(ScalarOp::Neg, &[a.0])
    }
    /// sin a
    pub fn sin(&mut self, a: Scalar) -> Scalar {
        self.scalar_op(ScalarOp::Sin, &[a.0])
    }
    /// cos a
    pub fn cos(&mut self, a: Scalar) -> Scalar {
        self.scalar_op(ScalarOp::Cos, &[a.0])
    }
    /// tan a
    pub fn tan(&mut self, a: Scalar) -> Scalar {
        self.scalar_op(ScalarOp::Tan, &[a.0])
    }
    /// asin a
    pub fn asin(&mut self, a: Scalar) -> Scalar {
        self.scalar_op(ScalarOp::Asin, &[a.0])
    }
    /// acos a
    pub fn acos(&mut self, a: Scalar) -> Scalar {
        self.scalar_op(ScalarOp::Acos, &[a.0])
    }
    /// exp a
    pub fn exp(&mut self, a: Scalar) -> Scalar {
        self.scalar_op(ScalarOp::Exp, &[a.0])
    }
    /// natural logarithm
    pub fn log(&mut self, a: Scalar) -> Scalar {
        self.scalar_op(ScalarOp::Log, &[a.0])
    }
    /// square root
    pub fn sqrt(&mut self, a: Scalar) -> Scalar {
        self.scalar_op(ScalarOp::Sqrt, &[a.0])
    }
    /// |a|
    pub fn abs(&mut self, a: Scalar) -> Scalar {
        self.scalar_op(ScalarOp::Abs, &[a.0])
    }
}

impl ScalarOp {
    /// Evaluates the node: its value into `out`, its derivatives into `dt`.
    #[inline(always)]
    pub(crate) fn eval(&self, arg: &Operands<'_>, out: &mut [f64], dt: &mut [f64]) {
        let s = |a: ExprId| arg.s(a);
        // `r` is the value; `dx`, `dy` the operands' derivatives for one column.
        macro_rules! binary {
            (|$x:ident, $y:ident| $v:expr, |$dx:ident, $dy:ident, $r:ident| $d:expr) => {{
                let [a, b] = arg.refs();
                let ($x, $y) = (s(*a), s(*b));
                let $r = $v;
                out[0] = $r;
                arg.each_slot(|at, _| {
                    let ($dx, $dy) = (arg.ts(0, at), arg.ts(1, at));
                    dt[at.slot] = $d;
                });
            }};
        }
        // `factor` is the derivative of the function at the operand's value.
        macro_rules! unary {
            (|$x:ident| $v:expr, |$r:ident| $f:expr) => {{
                let [a] = arg.refs();
                let $x = s(*a);
                let $r = $v;
                out[0] = $r;
                let factor = $f;
                arg.each_slot(|at, _| {
                    dt[at.slot] = factor * arg.ts(0, at);
                });
            }};
        }
        match self {
            ScalarOp::Add => binary!(|x, y| x + y, |dx, dy, _r| dx + dy),
            ScalarOp::Sub => binary!(|x, y| x - y, |dx, dy, _r| dx - dy),
            ScalarOp::Mul => binary!(|x, y| x * y, |dx, dy, _r| dx * y + x * dy),
            ScalarOp::Div => binary!(|x, y| x / y, |dx, dy, r| (dx - r * dy) / y),
            ScalarOp::Pow => binary!(|x, y| x.powf(y), |dx, dy, r| {
                let base = if dx != 0.0 {
                    y * x.powf(y - 1.0) * dx
                } else {
                    0.0
                };
                // The ln term only where the exponent actually varies.
                base + if dy != 0.0 { r * x.ln() * dy } else { 0.0 }
            }),
            ScalarOp::Atan2 => binary!(|y, x| y.atan2(x), |dy, dx, _r| {
                let n = x * x + y * y;
                if n > 0.0 {
                    (x * dy - y * dx) / n
                } else {
                    0.0
                }
            }),
            ScalarOp::Neg => unary!(|x| -x, |_r| -1.0),
            ScalarOp::Sin => unary!(|x| x.sin(), |_r| x.cos()),
            ScalarOp::Cos => unary!(|x| x.cos(), |_r| -x.sin()),
            ScalarOp::Tan => unary!(|x| x.tan(), |r| 1.0 + r * r),
            ScalarOp::Asin => unary!(|x| x.asin(), |_r| 1.0 / (1.0 - x * x).sqrt()),
            ScalarOp::Acos => unary!(|x| x.acos(), |_r| -1.0 / (1.0 - x * x).sqrt()),
            ScalarOp::Exp => unary!(|x| x.exp(), |r| r),
            ScalarOp::Log => unary!(|x| x.ln(), |_r| 1.0 / x),
            ScalarOp::Sqrt => unary!(|x| x.sqrt(), |r| 0.5 / r),
            ScalarOp::Abs => unary!(|x| x.abs(), |_r| {
                if x > 0.0 {
                    1.0
                } else if x < 0.0 {
                    -1.0
                } else {
                    0.0
                }
            }),
        }
    }
}
