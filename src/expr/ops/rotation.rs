//! Rotations: their operations, builders and forward-mode evaluation. A rotation's
//! derivative is its angular velocity in the base frame (`Ṙ = [ω]× R`).

use super::Op;
use crate::expr::eval::{axis_of, m3, put3, v3, Operands};
use crate::expr::graph::{bits, ExprGraph, ExprId, Rotation, Scalar, Vector};
use crate::expr::so3;
use nalgebra::{Matrix3, Vector3};

/// Operations making or taking rotations.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(crate) enum RotationOp {
    /// A rotation about a constant unit axis (its bits); operand: the angle.
    AxisConst([u64; 3]),
    /// Operands: x, y, z, w.
    Quaternion,
    /// exp of a rotation vector.
    FromRotvec,
    /// log: the rotation vector of a rotation; a vector.
    Rotvec,
    Compose,
    Inverse,
    /// Operands: rotation, vector; a vector.
    Apply,
}

impl ExprGraph {
    /// Rotation about a constant axis (normalized here; a zero axis gives the identity).
    pub fn rot_axis_const(&mut self, axis: Vector3<f64>, angle: Scalar) -> Rotation {
        let n = axis.norm();
        let a = if n > 0.0 { axis / n } else { Vector3::zeros() };
        let b = bits(a.as_slice());
        self.r(
            Op::Rotation(RotationOp::AxisConst([b[0], b[1], b[2]])),
            &[angle.0],
        )
    }
    /// Rotation about x.
    pub fn rot_x(&mut self, angle: Scalar) -> Rotation {
        self.rot_axis_const(Vector3::x(), angle)
    }
    /// Rotation about y.
    pub fn rot_y(&mut self, angle: Scalar) -> Rotation {
        self.rot_axis_const(Vector3::y(), angle)
    }
    /// Rotation about z.
    pub fn rot_z(&mut self, angle: Scalar) -> Rotation {
        self.rot_axis_const(Vector3::z(), angle)
    }
    /// Rotation about an axis expression (normalized) by an angle.
    pub fn rot_axis(&mut self, axis: Vector, angle: Scalar) -> Rotation {
        let n = self.norm(axis);
        let s = self.div(angle, n);
        let phi = self.vscale(s, axis);
        self.rot_from_rotvec(phi)
    }
    /// Rotation of the normalized quaternion x i + y j + z k + w.
    pub fn rot_quaternion(&mut self, x: Scalar, y: Scalar, z: Scalar, w: Scalar) -> Rotation {
        self.r(Op::Rotation(RotationOp::Quaternion), &[x.0, y.0, z.0, w.0])
    }
    /// exp of a rotation vector.
    pub fn rot_from_rotvec(&mut self, v: Vector) -> Rotation {
        self.r(Op::Rotation(RotationOp::FromRotvec), &[v.0])
    }
    /// The rotation vector (equivalent axis times angle) of a rotation: the log map.
    pub fn rotvec(&mut self, r: Rotation) -> Vector {
        self.v(Op::Rotation(RotationOp::Rotvec), &[r.0])
    }
    /// a ∘ b
    pub fn rot_compose(&mut self, a: Rotation, b: Rotation) -> Rotation {
        self.r(Op::Rotation(RotationOp::Compose), &[a.0, b.0])
    }
    /// R⁻¹ = Rᵀ
    pub fn rot_inverse(&mut self, r: Rotation) -> Rotation {
        self.r(Op::Rotation(RotationOp::Inverse), &[r.0])
    }
    /// R v
    pub fn rot_apply(&mut self, r: Rotation, v: Vector) -> Vector {
        self.v(Op::Rotation(RotationOp::Apply), &[r.0, v.0])
    }
}

/// `[a]×` and `[a]×²` of the constant axis `a` of each evaluated turn about one (see
/// [`Op::const_axis`]), computed once, at construction.
#[derive(Clone, Debug)]
pub(crate) struct AxisSkews {
    skew: Vec<(Matrix3<f64>, Matrix3<f64>)>,
    /// Each node's entry in `skew`.
    index: Vec<u32>,
}

impl AxisSkews {
    /// The skew matrices of the turns among the nodes of `order`.
    pub(crate) fn new(graph: &ExprGraph, order: &[u32]) -> AxisSkews {
        let (mut skew, mut index) = (Vec::new(), vec![0; graph.nodes.len()]);
        for &i in order {
            let i = i as usize;
            if let Some(a) = graph.nodes[i].op.const_axis() {
                let k = so3::skew(&axis_of(a));
                index[i] = skew.len() as u32;
                skew.push((k, k * k));
            }
        }
        AxisSkews { skew, index }
    }

    /// Node `i`'s `[a]×` and `[a]×²`.
    #[inline(always)]
    pub(crate) fn of(&self, i: usize) -> &(Matrix3<f64>, Matrix3<f64>) {
        &self.skew[self.index[i] as usize]
    }
}

impl RotationOp {
    /// Evaluates the node: its value into `out`, its derivatives into `dt`.
    #[inline(always)]
    pub(crate) fn eval(
        &self,
        arg: &Operands<'_>,
        axes: &AxisSkews,
        out: &mut [f64],
        dt: &mut [f64],
    ) {
        let (s, val) = (|a: ExprId| arg.s(a), |a: ExprId| arg.val(a));
        match self {
            RotationOp::AxisConst(axis) => {
                let [angle] = arg.refs();
                let axis = axis_of(axis);
                let (k, kk) = axes.of(arg.node());
                let r = so3::axis_angle_skew(k, kk, s(*angle));
                out.copy_from_slice(r.as_slice());
                arg.each_slot(|at, _| {
                    put3(&mut dt[3 * at.slot..], &(axis * arg.ts(0, at)));
                });
            }
            RotationOp::Quaternion => {
                let [x, y, z, w] = arg.refs();
                let q = nalgebra::Vector4::new(s(*x), s(*y), s(*z), s(*w));
                let n = q.norm();
                let u = q / n;
                let uq = nalgebra::UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(
                    u[3], u[0], u[1], u[2],
                ));
                out.copy_from_slice(uq.to_rotation_matrix().matrix().as_slice());
                let uv = Vector3::new(u[0], u[1], u[2]);
                arg.each_slot(|at, _| {
                    let ts = |k| arg.ts(k, at);
                    let dq = nalgebra::Vector4::new(ts(0), ts(1), ts(2), ts(3));
                    let du = (dq - u * u.dot(&dq)) / n;
                    let dv = Vector3::new(du[0], du[1], du[2]);
                    // ω = 2 (w v̇ − ẇ v + v × v̇) for the unit quaternion (w, v).
                    let omega = (dv * u[3] - uv * du[3] + uv.cross(&dv)) * 2.0;
                    put3(&mut dt[3 * at.slot..], &omega);
                });
            }
            RotationOp::FromRotvec => {
                let [v] = arg.refs();
                let phi = v3(val(*v));
                out.copy_from_slice(so3::exp(&phi).as_slice());
                let jl = so3::left_jacobian(&phi);
                arg.each_slot(|at, _| {
                    put3(&mut dt[3 * at.slot..], &(jl * v3(arg.tan(0, at))));
                });
            }
            RotationOp::Rotvec => {
                let [r] = arg.refs();
                let phi = so3::log(&m3(val(*r)));
                put3(out, &phi);
                let jinv = so3::left_jacobian_inverse(&phi);
                arg.each_slot(|at, _| {
                    put3(&mut dt[3 * at.slot..], &(jinv * v3(arg.tan(0, at))));
                });
            }
            RotationOp::Compose => {
                let [a, b] = arg.refs();
                let (ra, rb) = (m3(val(*a)), m3(val(*b)));
                out.copy_from_slice((ra * rb).as_slice());
                arg.each_slot(|at, present| {
                    let w = match present {
                        [true, false, ..] => v3(arg.tan(0, at)),
                        [false, true, ..] => ra * v3(arg.tan(1, at)),
                        _ => v3(arg.tan(0, at)) + ra * v3(arg.tan(1, at)),
                    };
                    put3(&mut dt[3 * at.slot..], &w);
                });
            }
            RotationOp::Inverse => {
                let [a] = arg.refs();
                let rt = m3(val(*a)).transpose();
                out.copy_from_slice(rt.as_slice());
                arg.each_slot(|at, _| {
                    put3(&mut dt[3 * at.slot..], &-(rt * v3(arg.tan(0, at))));
                });
            }
            RotationOp::Apply => {
                let [r, v] = arg.refs();
                let rv = m3(val(*r)) * v3(val(*v));
                let rm = m3(val(*r));
                put3(out, &rv);
                arg.each_slot(|at, _| {
                    let d = v3(arg.tan(0, at)).cross(&rv) + rm * v3(arg.tan(1, at));
                    put3(&mut dt[3 * at.slot..], &d);
                });
            }
        }
    }
}
