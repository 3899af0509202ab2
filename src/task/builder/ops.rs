//! The arithmetic operators on task expressions, by operand type: the one table the checker's
//! `+ - * / ^` and unary `-` and the builder's [`TaskBuilder::binary`](super::TaskBuilder::binary)
//! share.

use crate::expr::{AnyExpr, ExprGraph};

/// A binary operator of the task language.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arith {
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`: also rotation and frame composition, rotating and transforming vectors, scaling.
    Mul,
    /// `/`: of scalars, and of a vector by a scalar.
    Div,
    /// `^`: a scalar to a scalar power.
    Pow,
}

impl Arith {
    /// The operator as written.
    pub(crate) fn symbol(self) -> &'static str {
        match self {
            Arith::Add => "+",
            Arith::Sub => "-",
            Arith::Mul => "*",
            Arith::Div => "/",
            Arith::Pow => "^",
        }
    }
}

/// `a op b`, or `None` when the operator does not apply to these types.
pub(crate) fn binary(g: &mut ExprGraph, op: Arith, a: AnyExpr, b: AnyExpr) -> Option<AnyExpr> {
    use AnyExpr as A;
    use Arith::*;
    Some(match (op, a, b) {
        (Add, A::Scalar(x), A::Scalar(y)) => g.add(x, y).into(),
        (Sub, A::Scalar(x), A::Scalar(y)) => g.sub(x, y).into(),
        (Mul, A::Scalar(x), A::Scalar(y)) => g.mul(x, y).into(),
        (Div, A::Scalar(x), A::Scalar(y)) => g.div(x, y).into(),
        (Pow, A::Scalar(x), A::Scalar(y)) => g.pow(x, y).into(),
        (Add, A::Vector(x), A::Vector(y)) => g.vadd(x, y).into(),
        (Sub, A::Vector(x), A::Vector(y)) => g.vsub(x, y).into(),
        (Mul, A::Scalar(s), A::Vector(v)) | (Mul, A::Vector(v), A::Scalar(s)) => {
            g.vscale(s, v).into()
        }
        (Div, A::Vector(v), A::Scalar(s)) => {
            let one = g.constant(1.0);
            let inv = g.div(one, s);
            g.vscale(inv, v).into()
        }
        (Mul, A::Rotation(x), A::Rotation(y)) => g.rot_compose(x, y).into(),
        (Mul, A::Rotation(x), A::Vector(y)) => g.rot_apply(x, y).into(),
        (Mul, A::Rotation(x), A::Twist(y)) => g.twist_rotate(x, y).into(),
        (Mul, A::Rotation(x), A::Wrench(y)) => g.wrench_rotate(x, y).into(),
        (Mul, A::Frame(x), A::Frame(y)) => g.frame_compose(x, y).into(),
        (Mul, A::Frame(x), A::Vector(y)) => g.frame_apply(x, y).into(),
        (Add | Sub, A::Twist(x), A::Twist(y)) => {
            let (l1, w1, l2, w2) = (
                g.twist_linear(x),
                g.twist_angular(x),
                g.twist_linear(y),
                g.twist_angular(y),
            );
            let (l, w) = if op == Add {
                (g.vadd(l1, l2), g.vadd(w1, w2))
            } else {
                (g.vsub(l1, l2), g.vsub(w1, w2))
            };
            g.twist(l, w).into()
        }
        (Add | Sub, A::Wrench(x), A::Wrench(y)) => {
            let (l1, w1, l2, w2) = (
                g.wrench_force(x),
                g.wrench_torque(x),
                g.wrench_force(y),
                g.wrench_torque(y),
            );
            let (l, w) = if op == Add {
                (g.vadd(l1, l2), g.vadd(w1, w2))
            } else {
                (g.vsub(l1, l2), g.vsub(w1, w2))
            };
            g.wrench(l, w).into()
        }
        (Mul, A::Scalar(s), A::Twist(t)) | (Mul, A::Twist(t), A::Scalar(s)) => {
            let (l, w) = (g.twist_linear(t), g.twist_angular(t));
            let (l, w) = (g.vscale(s, l), g.vscale(s, w));
            g.twist(l, w).into()
        }
        (Mul, A::Scalar(s), A::Wrench(t)) | (Mul, A::Wrench(t), A::Scalar(s)) => {
            let (l, w) = (g.wrench_force(t), g.wrench_torque(t));
            let (l, w) = (g.vscale(s, l), g.vscale(s, w));
            g.wrench(l, w).into()
        }
        _ => return None,
    })
}

/// `-a`, or `None` for a rotation or a frame (whose inverse is `inverse(...)`).
pub(crate) fn negate(g: &mut ExprGraph, a: AnyExpr) -> Option<AnyExpr> {
    Some(match a {
        AnyExpr::Scalar(s) => g.neg(s).into(),
        AnyExpr::Vector(v) => g.vneg(v).into(),
        AnyExpr::Twist(t) => {
            let (l, w) = (g.twist_linear(t), g.twist_angular(t));
            let (l, w) = (g.vneg(l), g.vneg(w));
            g.twist(l, w).into()
        }
        AnyExpr::Wrench(t) => {
            let (l, w) = (g.wrench_force(t), g.wrench_torque(t));
            let (l, w) = (g.vneg(l), g.vneg(w));
            g.wrench(l, w).into()
        }
        AnyExpr::Rotation(_) | AnyExpr::Frame(_) => return None,
    })
}
