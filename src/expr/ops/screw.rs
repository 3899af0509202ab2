//! Twists and wrenches, which share the 6-number layout (linear or force part first): their
//! operations, builders and forward-mode evaluation.

use super::Op;
use crate::expr::eval::{m3, put3, v3, Operands};
use crate::expr::graph::{ExprGraph, ExprId, Rotation, Twist, Vector, Wrench};
use crate::expr::value::Type;

/// Operations making or taking twists and wrenches.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(crate) enum ScrewOp {
    /// Operands: the two vectors.
    Pair,
    /// The first vector (linear velocity, force).
    First,
    /// The second vector (angular velocity, torque).
    Second,
    /// Operands: twist, displacement.
    TwistRefPoint,
    /// Operands: wrench, displacement.
    WrenchRefPoint,
    /// Operands: rotation, twist or wrench.
    Rotate6,
}

impl ExprGraph {
    fn screw(&mut self, op: ScrewOp, ty: Type, operands: &[ExprId]) -> ExprId {
        self.push(Op::Screw(op), ty, operands)
    }

    /// A twist from linear and angular velocity.
    pub fn twist(&mut self, linear: Vector, angular: Vector) -> Twist {
        Twist(self.screw(ScrewOp::Pair, Type::Twist, &[linear.0, angular.0]))
    }
    /// The linear velocity of a twist.
    pub fn twist_linear(&mut self, t: Twist) -> Vector {
        self.v(Op::Screw(ScrewOp::First), &[t.0])
    }
    /// The angular velocity of a twist.
    pub fn twist_angular(&mut self, t: Twist) -> Vector {
        self.v(Op::Screw(ScrewOp::Second), &[t.0])
    }
    /// Moves the reference point by `d` (base coordinates): v' = v + ω × d.
    pub fn twist_ref_point(&mut self, t: Twist, d: Vector) -> Twist {
        Twist(self.screw(ScrewOp::TwistRefPoint, Type::Twist, &[t.0, d.0]))
    }
    /// Expresses a twist in another base: (R v, R ω).
    pub fn twist_rotate(&mut self, r: Rotation, t: Twist) -> Twist {
        Twist(self.screw(ScrewOp::Rotate6, Type::Twist, &[r.0, t.0]))
    }
    /// A wrench from force and torque.
    pub fn wrench(&mut self, force: Vector, torque: Vector) -> Wrench {
        Wrench(self.screw(ScrewOp::Pair, Type::Wrench, &[force.0, torque.0]))
    }
    /// The force of a wrench.
    pub fn wrench_force(&mut self, w: Wrench) -> Vector {
        self.v(Op::Screw(ScrewOp::First), &[w.0])
    }
    /// The torque of a wrench.
    pub fn wrench_torque(&mut self, w: Wrench) -> Vector {
        self.v(Op::Screw(ScrewOp::Second), &[w.0])
    }
    /// Moves the reference point by `d` (base coordinates): m' = m + f × d.
    pub fn wrench_ref_point(&mut self, w: Wrench, d: Vector) -> Wrench {
        Wrench(self.screw(ScrewOp::WrenchRefPoint, Type::Wrench, &[w.0, d.0]))
    }
    /// Expresses a wrench in another base: (R f, R m).
    pub fn wrench_rotate(&mut self, r: Rotation, w: Wrench) -> Wrench {
        Wrench(self.screw(ScrewOp::Rotate6, Type::Wrench, &[r.0, w.0]))
    }
}

impl ScrewOp {
    /// Evaluates the node: its value into `out`, its derivatives into `dt`.
    #[inline(always)]
    pub(crate) fn eval(&self, arg: &Operands<'_>, out: &mut [f64], dt: &mut [f64]) {
        let val = |a: ExprId| arg.val(a);
        match self {
            ScrewOp::Pair => {
                let [a, b] = arg.refs();
                out[..3].copy_from_slice(val(*a));
                out[3..].copy_from_slice(val(*b));
                arg.each_slot(|at, _| {
                    dt[6 * at.slot..6 * at.slot + 3].copy_from_slice(arg.tan(0, at));
                    dt[6 * at.slot + 3..6 * at.slot + 6].copy_from_slice(arg.tan(1, at));
                });
            }
            ScrewOp::First | ScrewOp::Second => {
                let [x] = arg.refs();
                let o = if matches!(self, ScrewOp::First) { 0 } else { 3 };
                out.copy_from_slice(&val(*x)[o..o + 3]);
                arg.each_slot(|at, _| {
                    dt[3 * at.slot..3 * at.slot + 3].copy_from_slice(&arg.tan(0, at)[o..o + 3]);
                });
            }
            ScrewOp::TwistRefPoint | ScrewOp::WrenchRefPoint => {
                ref_point(arg, matches!(self, ScrewOp::TwistRefPoint), out, dt)
            }
            ScrewOp::Rotate6 => {
                let [r, x] = arg.refs();
                let rm = m3(val(*r));
                let xv = val(*x);
                let (ra, rb) = (rm * v3(xv), rm * v3(&xv[3..]));
                put3(out, &ra);
                put3(&mut out[3..], &rb);
                arg.each_slot(|at, _| {
                    let w = v3(arg.tan(0, at));
                    let tx = arg.tan(1, at);
                    put3(&mut dt[6 * at.slot..], &(w.cross(&ra) + rm * v3(tx)));
                    put3(
                        &mut dt[6 * at.slot + 3..],
                        &(w.cross(&rb) + rm * v3(&tx[3..])),
                    );
                });
            }
        }
    }
}

/// A twist's or wrench's change of reference point.
#[inline(always)]
fn ref_point(arg: &Operands<'_>, twist: bool, out: &mut [f64], dt: &mut [f64]) {
    let [x, d] = arg.refs();
    let xv = arg.val(*x);
    let (a, b, dv) = (v3(xv), v3(&xv[3..]), v3(arg.val(*d)));
    // twist: (v + ω × d, ω); wrench: (f, m + f × d)
    if twist {
        put3(out, &(a + b.cross(&dv)));
        put3(&mut out[3..], &b);
    } else {
        put3(out, &a);
        put3(&mut out[3..], &(b + a.cross(&dv)));
    }
    arg.each_slot(|at, _| {
        let tx = arg.tan(0, at);
        let (da, db, dd) = (v3(tx), v3(&tx[3..]), v3(arg.tan(1, at)));
        if twist {
            put3(&mut dt[6 * at.slot..], &(da + db.cross(&dv) + b.cross(&dd)));
            put3(&mut dt[6 * at.slot + 3..], &db);
        } else {
            put3(&mut dt[6 * at.slot..], &da);
            put3(
                &mut dt[6 * at.slot + 3..],
                &(db + da.cross(&dv) + a.cross(&dd)),
            );
        }
    });
}
