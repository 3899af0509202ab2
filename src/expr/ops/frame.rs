//! Frames: their operations, builders and forward-mode evaluation. A frame's derivative is
//! the derivative of its origin followed by its angular velocity (the twist at its origin,
//! base-frame axes).

use super::rotation::AxisSkews;
use super::Op;
use crate::expr::eval::{axis_of, m3, put3, v3, Operands};
use crate::expr::graph::{bits, ExprGraph, ExprId, Frame, Rotation, Scalar, Twist, Vector};
use crate::expr::so3;
use crate::expr::value::Type;
use nalgebra::Vector3;

/// Operations making or taking frames.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(crate) enum FrameOp {
    /// Operands: rotation, origin.
    Make,
    /// A vector.
    Origin,
    /// A rotation.
    Rotation,
    Compose,
    Inverse,
    /// Operands: frame, point; a vector.
    Apply,
    /// `F ∘ (R(axis, θ), 0)`: a frame turned about a constant unit axis (its bits) of its own,
    /// through its origin, as a revolute joint turns its child; operands: the frame, θ.
    RotAxis([u64; 3]),
    /// The pose error of frame `a` against frame `b`: `(p_a − p_b, log(R_a R_bᵀ))`, six
    /// numbers, the rows of `error_rows(difference(a, b))` in one node; operands: a, b.
    PoseError,
}

impl ExprGraph {
    /// The frame with rotation `r` and origin `p`.
    pub fn frame(&mut self, r: Rotation, p: Vector) -> Frame {
        self.f(Op::Frame(FrameOp::Make), &[r.0, p.0])
    }
    /// The origin of a frame (of `frame(r, p)`, `p` itself: a copy is not worth a node).
    pub fn frame_origin(&mut self, f: Frame) -> Vector {
        if self.nodes[f.0.index()].op == Op::Frame(FrameOp::Make) {
            return Vector(self.operands(f.0)[1]);
        }
        self.v(Op::Frame(FrameOp::Origin), &[f.0])
    }
    /// The rotation of a frame (of `frame(r, p)`, `r` itself).
    pub fn frame_rotation(&mut self, f: Frame) -> Rotation {
        if self.nodes[f.0.index()].op == Op::Frame(FrameOp::Make) {
            return Rotation(self.operands(f.0)[0]);
        }
        self.r(Op::Frame(FrameOp::Rotation), &[f.0])
    }
    /// a ∘ b
    pub fn frame_compose(&mut self, a: Frame, b: Frame) -> Frame {
        self.f(Op::Frame(FrameOp::Compose), &[a.0, b.0])
    }
    /// F⁻¹
    pub fn frame_inverse(&mut self, f: Frame) -> Frame {
        self.f(Op::Frame(FrameOp::Inverse), &[f.0])
    }
    /// F p = R p + origin
    pub fn frame_apply(&mut self, f: Frame, p: Vector) -> Vector {
        self.v(Op::Frame(FrameOp::Apply), &[f.0, p.0])
    }
    /// `f ∘ (R(axis, angle), 0)`, the frame turned about its own constant axis (normalized
    /// here, as in [`rot_axis_const`](Self::rot_axis_const)): a revolute joint's motion on the
    /// frame before it, in one node. Equal to
    /// `frame_compose(f, frame(rot_axis_const(axis, angle), 0))`, without the two nodes
    /// between and the pass over their derivatives.
    pub fn frame_rot_axis(&mut self, f: Frame, axis: Vector3<f64>, angle: Scalar) -> Frame {
        let n = axis.norm();
        let a = if n > 0.0 { axis / n } else { Vector3::zeros() };
        let b = bits(a.as_slice());
        self.f(
            Op::Frame(FrameOp::RotAxis([b[0], b[1], b[2]])),
            &[f.0, angle.0],
        )
    }
    /// The pose error of `a` against `b` in one node (see
    /// [`difference_components`](Self::difference_components)); six numbers with a
    /// six-number tangent, stored as a twist is.
    pub(crate) fn pose_error(&mut self, a: Frame, b: Frame) -> Twist {
        Twist(self.push(Op::Frame(FrameOp::PoseError), Type::Twist, &[a.0, b.0]))
    }
}

impl FrameOp {
    /// Evaluates the node: its value into `out`, its derivatives into `dt`.
    #[inline(always)]
    pub(crate) fn eval(
        &self,
        arg: &Operands<'_>,
        axes: &AxisSkews,
        out: &mut [f64],
        dt: &mut [f64],
    ) {
        let val = |a: ExprId| arg.val(a);
        match self {
            FrameOp::Make => {
                let [r, p] = arg.refs();
                out[..9].copy_from_slice(val(*r));
                out[9..12].copy_from_slice(val(*p));
                arg.each_slot(|at, _| {
                    dt[6 * at.slot..6 * at.slot + 3].copy_from_slice(arg.tan(1, at));
                    dt[6 * at.slot + 3..6 * at.slot + 6].copy_from_slice(arg.tan(0, at));
                });
            }
            FrameOp::Origin => {
                let [f] = arg.refs();
                out.copy_from_slice(&val(*f)[9..12]);
                arg.each_slot(|at, _| {
                    dt[3 * at.slot..3 * at.slot + 3].copy_from_slice(&arg.tan(0, at)[..3]);
                });
            }
            FrameOp::Rotation => {
                let [f] = arg.refs();
                out.copy_from_slice(&val(*f)[..9]);
                arg.each_slot(|at, _| {
                    dt[3 * at.slot..3 * at.slot + 3].copy_from_slice(&arg.tan(0, at)[3..6]);
                });
            }
            FrameOp::Compose => compose(arg, out, dt),
            FrameOp::RotAxis(axis) => rot_axis(arg, axis, axes, out, dt),
            FrameOp::Inverse => {
                let [f] = arg.refs();
                let fv = val(*f);
                let (r, p) = (m3(fv), v3(&fv[9..]));
                let rt = r.transpose();
                out[..9].copy_from_slice(rt.as_slice());
                put3(&mut out[9..], &-(rt * p));
                arg.each_slot(|at, _| {
                    let tf = arg.tan(0, at);
                    let (dp, w) = (v3(tf), v3(&tf[3..]));
                    put3(&mut dt[6 * at.slot..], &(rt * (w.cross(&p) - dp)));
                    put3(&mut dt[6 * at.slot + 3..], &-(rt * w));
                });
            }
            FrameOp::Apply => {
                let [f, p] = arg.refs();
                let fv = val(*f);
                let (r, o) = (m3(fv), v3(&fv[9..]));
                let rp = r * v3(val(*p));
                put3(out, &(rp + o));
                arg.each_slot(|at, _| {
                    let tf = arg.tan(0, at);
                    let d = v3(tf) + v3(&tf[3..]).cross(&rp) + r * v3(arg.tan(1, at));
                    put3(&mut dt[3 * at.slot..], &d);
                });
            }
            FrameOp::PoseError => pose_error(arg, out, dt),
        }
    }
}

/// `a ∘ b`: `(R_a R_b, p_a + R_a p_b)`.
#[inline(always)]
fn compose(arg: &Operands<'_>, out: &mut [f64], dt: &mut [f64]) {
    let [a, b] = arg.refs();
    let (fa, fb) = (arg.val(*a), arg.val(*b));
    let (ra, pa, rb, pb) = (m3(fa), v3(&fa[9..]), m3(fb), v3(&fb[9..]));
    let rpb = ra * pb;
    out[..9].copy_from_slice((ra * rb).as_slice());
    put3(&mut out[9..], &(pa + rpb));
    arg.each_slot(|at, present| {
        let (ta, tb) = (arg.tan(0, at), arg.tan(1, at));
        let (dp, w) = match present {
            // A constant right factor (a link offset): the most common case.
            [true, false, ..] => {
                let wa = v3(&ta[3..]);
                (v3(ta) + wa.cross(&rpb), wa)
            }
            [false, true, ..] => (ra * v3(tb), ra * v3(&tb[3..])),
            _ => {
                let wa = v3(&ta[3..]);
                let dp = v3(ta) + wa.cross(&rpb) + ra * v3(tb);
                (dp, wa + ra * v3(&tb[3..]))
            }
        };
        put3(&mut dt[6 * at.slot..], &dp);
        put3(&mut dt[6 * at.slot + 3..], &w);
    });
}

/// `F ∘ (R(axis, θ), 0)`.
#[inline(always)]
fn rot_axis(
    arg: &Operands<'_>,
    axis: &[u64; 3],
    axes: &AxisSkews,
    out: &mut [f64],
    dt: &mut [f64],
) {
    let [f, angle] = arg.refs();
    let axis = axis_of(axis);
    let (k, kk) = axes.of(arg.node());
    let fv = arg.val(*f);
    let rb = m3(fv);
    let rm = so3::axis_angle_skew(k, kk, arg.s(*angle));
    out[..9].copy_from_slice((rb * rm).as_slice());
    out[9..12].copy_from_slice(&fv[9..12]);
    // The origin moves with the frame only; ω = ω_f + R_f axis θ̇.
    arg.each_slot(|at, present| {
        let o = 6 * at.slot;
        let turn = || rb * (axis * arg.ts(1, at));
        match present {
            [true, false, ..] => dt[o..o + 6].copy_from_slice(arg.tan(0, at)),
            [false, true, ..] => {
                dt[o..o + 3].fill(0.0);
                put3(&mut dt[o + 3..], &turn());
            }
            _ => {
                let tf = arg.tan(0, at);
                dt[o..o + 3].copy_from_slice(&tf[..3]);
                put3(&mut dt[o + 3..], &(v3(&tf[3..]) + turn()));
            }
        }
    });
}

/// `(p_a − p_b, log(R_a R_bᵀ))`.
#[inline(always)]
fn pose_error(arg: &Operands<'_>, out: &mut [f64], dt: &mut [f64]) {
    let [a, b] = arg.refs();
    let (fa, fb) = (arg.val(*a), arg.val(*b));
    // As difference() and error_rows() build it: VSub, RotInverse, RotCompose
    // and Rotvec, with the same operations in the same order.
    let (ra, rbt) = (m3(fa), m3(fb).transpose());
    put3(out, &(v3(&fa[9..]) + v3(&fb[9..]) * -1.0));
    let phi = so3::log(&(ra * rbt));
    put3(&mut out[3..], &phi);
    let jinv = so3::left_jacobian_inverse(&phi);
    arg.each_slot(|at, present| {
        let (ta, tb) = (arg.tan(0, at), arg.tan(1, at));
        let (dp, w) = match present {
            // A constant goal: the most common case.
            [true, false, ..] => (v3(ta), v3(&ta[3..])),
            [false, true, ..] => (v3(tb) * -1.0, ra * -(rbt * v3(&tb[3..]))),
            _ => (
                v3(ta) + v3(tb) * -1.0,
                v3(&ta[3..]) + ra * -(rbt * v3(&tb[3..])),
            ),
        };
        put3(&mut dt[6 * at.slot..], &dp);
        put3(&mut dt[6 * at.slot + 3..], &(jinv * w));
    });
}
