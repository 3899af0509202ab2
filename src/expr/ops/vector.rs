//! Vectors: their operations, builders and forward-mode evaluation.

use super::Op;
use crate::expr::eval::{put3, v3, Operands};
use crate::expr::graph::{ExprGraph, ExprId, Scalar, Vector};

/// Operations making or taking vectors.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(crate) enum VectorOp {
    /// Operands: x, y, z.
    Make,
    /// Component 0, 1 or 2; a scalar.
    Coord(u8),
    Add,
    Sub,
    Neg,
    /// Operands: scale, vector.
    Scale,
    /// A scalar.
    Dot,
    Cross,
    /// A scalar.
    Norm,
}

impl ExprGraph {
    /// (x, y, z)
    pub fn vector(&mut self, x: Scalar, y: Scalar, z: Scalar) -> Vector {
        self.v(Op::Vector(VectorOp::Make), &[x.0, y.0, z.0])
    }
    /// Component `i` (0, 1, 2) of a vector.
    pub fn coord(&mut self, v: Vector, i: usize) -> Scalar {
        self.s(Op::Vector(VectorOp::Coord(i.min(2) as u8)), &[v.0])
    }
    /// x component
    pub fn coord_x(&mut self, v: Vector) -> Scalar {
        self.coord(v, 0)
    }
    /// y component
    pub fn coord_y(&mut self, v: Vector) -> Scalar {
        self.coord(v, 1)
    }
    /// z component
    pub fn coord_z(&mut self, v: Vector) -> Scalar {
        self.coord(v, 2)
    }
    /// a + b
    pub fn vadd(&mut self, a: Vector, b: Vector) -> Vector {
        let (a, b) = if a.0 <= b.0 { (a, b) } else { (b, a) };
        self.v(Op::Vector(VectorOp::Add), &[a.0, b.0])
    }
    /// a − b
    pub fn vsub(&mut self, a: Vector, b: Vector) -> Vector {
        self.v(Op::Vector(VectorOp::Sub), &[a.0, b.0])
    }
    /// −a
    pub fn vneg(&mut self, a: Vector) -> Vector {
        self.v(Op::Vector(VectorOp::Neg), &[a.0])
    }
    /// s · v
    pub fn vscale(&mut self, s: Scalar, v: Vector) -> Vector {
        self.v(Op::Vector(VectorOp::Scale), &[s.0, v.0])
    }
    /// a · b
    pub fn dot(&mut self, a: Vector, b: Vector) -> Scalar {
        let (a, b) = if a.0 <= b.0 { (a, b) } else { (b, a) };
        self.s(Op::Vector(VectorOp::Dot), &[a.0, b.0])
    }
    /// a × b
    pub fn cross(&mut self, a: Vector, b: Vector) -> Vector {
        self.v(Op::Vector(VectorOp::Cross), &[a.0, b.0])
    }
    /// ‖v‖ (derivative zero at v = 0)
    pub fn norm(&mut self, v: Vector) -> Scalar {
        self.s(Op::Vector(VectorOp::Norm), &[v.0])
    }
}

impl VectorOp {
    /// Evaluates the node: its value into `out`, its derivatives into `dt`.
    #[inline(always)]
    pub(crate) fn eval(&self, arg: &Operands<'_>, out: &mut [f64], dt: &mut [f64]) {
        let (s, val) = (|a: ExprId| arg.s(a), |a: ExprId| arg.val(a));
        match self {
            VectorOp::Make => {
                let [x, y, z] = arg.refs();
                out[0] = s(*x);
                out[1] = s(*y);
                out[2] = s(*z);
                arg.each_slot(|at, _| {
                    dt[3 * at.slot] = arg.ts(0, at);
                    dt[3 * at.slot + 1] = arg.ts(1, at);
                    dt[3 * at.slot + 2] = arg.ts(2, at);
                });
            }
            VectorOp::Coord(k) => {
                let [v] = arg.refs();
                let k = *k as usize;
                out[0] = val(*v)[k];
                arg.each_slot(|at, _| {
                    dt[at.slot] = arg.tan(0, at)[k];
                });
            }
            VectorOp::Add | VectorOp::Sub => {
                let [a, b] = arg.refs();
                let sign = if matches!(self, VectorOp::Add) {
                    1.0
                } else {
                    -1.0
                };
                let (x, y) = (v3(val(*a)), v3(val(*b)));
                put3(out, &(x + y * sign));
                arg.each_slot(|at, present| {
                    let d = match present {
                        [true, false, ..] => v3(arg.tan(0, at)),
                        [false, true, ..] => v3(arg.tan(1, at)) * sign,
                        _ => v3(arg.tan(0, at)) + v3(arg.tan(1, at)) * sign,
                    };
                    put3(&mut dt[3 * at.slot..], &d);
                });
            }
            VectorOp::Neg => {
                let [a] = arg.refs();
                put3(out, &-v3(val(*a)));
                arg.each_slot(|at, _| {
                    put3(&mut dt[3 * at.slot..], &-v3(arg.tan(0, at)));
                });
            }
            VectorOp::Scale => {
                let [k, v] = arg.refs();
                let (k_, x) = (s(*k), v3(val(*v)));
                put3(out, &(x * k_));
                arg.each_slot(|at, _| {
                    let d = x * arg.ts(0, at) + v3(arg.tan(1, at)) * k_;
                    put3(&mut dt[3 * at.slot..], &d);
                });
            }
            VectorOp::Dot => {
                let [a, b] = arg.refs();
                let (x, y) = (v3(val(*a)), v3(val(*b)));
                out[0] = x.dot(&y);
                arg.each_slot(|at, _| {
                    dt[at.slot] = v3(arg.tan(0, at)).dot(&y) + x.dot(&v3(arg.tan(1, at)));
                });
            }
            VectorOp::Cross => {
                let [a, b] = arg.refs();
                let (x, y) = (v3(val(*a)), v3(val(*b)));
                put3(out, &x.cross(&y));
                arg.each_slot(|at, _| {
                    let d = v3(arg.tan(0, at)).cross(&y) + x.cross(&v3(arg.tan(1, at)));
                    put3(&mut dt[3 * at.slot..], &d);
                });
            }
            VectorOp::Norm => {
                let [a] = arg.refs();
                let x = v3(val(*a));
                let n = x.norm();
                out[0] = n;
                arg.each_slot(|at, _| {
                    dt[at.slot] = if n > 0.0 {
                        x.dot(&v3(arg.tan(0, at))) / n
                    } else {
                        0.0
                    };
                });
            }
        }
    }
}
