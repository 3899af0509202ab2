//! Test-side model of expressions: a typed random tree, its construction in the engine's
//! [`ExprGraph`], and an independent reference interpreter generic over the number type
//! (`f64` for values, `num_dual::Dual64` for exact forward-mode derivatives).
//!
//! The tree is generated from a stream of `u32` choices (choice 0 = the simplest option, and a
//! missing choice reads as 0), so proptest's shrinking of the stream shrinks the expression.
#![allow(dead_code)]

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use num_dual::{Dual64, DualNum};
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::sync::Arc;
use tasl::expr::{
    AnyExpr, ExprGraph, Frame, Rotation, Scalar, ScalarFunction, Twist, Type, Value, VarInfo,
    VarKind, Vector, Wrench,
};

// ----- numbers ------------------------------------------------------------------------------

/// A number the reference interpreter runs on: its value is `re()`, `eps()` its derivative
/// along the seeded direction (zero for `f64`).
pub trait Num: DualNum<Primitive = f64> + Copy {
    /// Derivative part.
    fn eps(&self) -> f64;
    /// Value part.
    fn val(&self) -> f64;
}
impl Num for f64 {
    fn eps(&self) -> f64 {
        0.0
    }
    fn val(&self) -> f64 {
        *self
    }
}
impl Num for Dual64 {
    fn eps(&self) -> f64 {
        self.eps
    }
    fn val(&self) -> f64 {
        self.re
    }
}

fn c<D: Num>(x: f64) -> D {
    D::from(x)
}

// ----- the tree -----------------------------------------------------------------------------

/// Binary scalar operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SBin {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
    Atan2,
    Min,
    Max,
}

/// Unary scalar operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SUn {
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

/// `make_constant` or `initial_value`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Freeze {
    MakeConstant,
    InitialValue,
}

type B<T> = Box<T>;

#[derive(Clone, Debug)]
pub enum S {
    Var(usize),
    Time,
    Const(f64),
    Bin(SBin, B<S>, B<S>),
    Un(SUn, B<S>),
    Saturate(B<S>, B<S>, B<S>),
    Cond(B<S>, B<S>, B<S>),
    Call(B<S>, B<S>),
    Coord(B<V>, usize),
    Dot(B<V>, B<V>),
    Norm(B<V>),
    Frozen(Freeze, B<S>),
}

#[derive(Clone, Debug)]
pub enum V {
    Const([f64; 3]),
    Make(B<S>, B<S>, B<S>),
    Add(B<V>, B<V>),
    Sub(B<V>, B<V>),
    Neg(B<V>),
    Scale(B<S>, B<V>),
    Cross(B<V>, B<V>),
    RotApply(B<R>, B<V>),
    FrameApply(B<F>, B<V>),
    Origin(B<F>),
    Rotvec(B<R>),
    TwistLinear(B<T>),
    TwistAngular(B<T>),
    WrenchForce(B<W>),
    WrenchTorque(B<W>),
    Cond(B<S>, B<V>, B<V>),
    Frozen(Freeze, B<V>),
}

#[derive(Clone, Debug)]
pub enum R {
    /// A constant rotation given by its rotation vector.
    Const([f64; 3]),
    /// `rot_x`, `rot_y`, `rot_z` (axis 0, 1, 2) or `rot_axis_const` with the given axis (3).
    AxisConst(usize, [f64; 3], B<S>),
    Axis(B<V>, B<S>),
    Quat(B<S>, B<S>, B<S>, B<S>),
    FromRotvec(B<V>),
    Compose(B<R>, B<R>),
    Inverse(B<R>),
    FrameRotation(B<F>),
    Cond(B<S>, B<R>, B<R>),
    Frozen(Freeze, B<R>),
}

#[derive(Clone, Debug)]
pub enum F {
    /// Rotation vector and origin.
    Const([f64; 3], [f64; 3]),
    Make(B<R>, B<V>),
    Compose(B<F>, B<F>),
    Inverse(B<F>),
    /// `frame_rot_axis`: the frame turned about a constant axis of its own by an angle.
    RotAxis(B<F>, [f64; 3], B<S>),
    Cond(B<S>, B<F>, B<F>),
    Frozen(Freeze, B<F>),
}

#[derive(Clone, Debug)]
pub enum T {
    Const([f64; 6]),
    Make(B<V>, B<V>),
    RefPoint(B<T>, B<V>),
    Rotate(B<R>, B<T>),
    Cond(B<S>, B<T>, B<T>),
}

#[derive(Clone, Debug)]
pub enum W {
    Const([f64; 6]),
    Make(B<V>, B<V>),
    RefPoint(B<W>, B<V>),
    Rotate(B<R>, B<W>),
    Cond(B<S>, B<W>, B<W>),
}

/// A tree of any type.
#[derive(Clone, Debug)]
pub enum Tree {
    S(S),
    V(V),
    R(R),
    F(F),
    T(T),
    W(W),
}

// ----- generator ----------------------------------------------------------------------------

/// Builds random trees from a stream of choices.
pub struct Gen<'a> {
    data: &'a [u32],
    pos: usize,
    /// Whether `make_constant`/`initial_value` may appear (not when finite-differencing: their
    /// derivative is zero by definition while their value follows the operand).
    pub allow_frozen: bool,
}

fn b<X>(x: X) -> Box<X> {
    Box::new(x)
}

impl<'a> Gen<'a> {
    pub fn new(data: &'a [u32], allow_frozen: bool) -> Gen<'a> {
        Gen {
            data,
            pos: 0,
            allow_frozen,
        }
    }
    fn next(&mut self) -> u32 {
        let v = self.data.get(self.pos).copied().unwrap_or(0);
        self.pos += 1;
        v
    }
    fn pick(&mut self, n: u32) -> u32 {
        self.next() % n
    }
    fn real(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() as f64 / u32::MAX as f64)
    }
    fn v3(&mut self, lo: f64, hi: f64) -> [f64; 3] {
        [self.real(lo, hi), self.real(lo, hi), self.real(lo, hi)]
    }
    fn freeze(&mut self) -> Freeze {
        if self.pick(2) == 0 {
            Freeze::MakeConstant
        } else {
            Freeze::InitialValue
        }
    }

    /// A tree of a random type and depth at most `depth`.
    pub fn tree(&mut self, depth: u32) -> Tree {
        match self.pick(6) {
            0 => Tree::S(self.scalar(depth)),
            1 => Tree::V(self.vector(depth)),
            2 => Tree::R(self.rotation(depth)),
            3 => Tree::F(self.frame(depth)),
            4 => Tree::T(self.twist(depth)),
            _ => Tree::W(self.wrench(depth)),
        }
    }

    pub fn scalar_leaf(&mut self) -> S {
        match self.pick(5) {
            0..=2 => S::Var(self.pick(3) as usize),
            3 => S::Time,
            _ => S::Const(self.real(-2.0, 2.0)),
        }
    }

    /// A strictly positive expression of `a`: 1 + a² or exp(a).
    fn positive(&mut self, a: S) -> S {
        if self.pick(2) == 0 {
            let sq = S::Bin(SBin::Mul, b(a.clone()), b(a));
            S::Bin(SBin::Add, b(S::Const(1.0)), b(sq))
        } else {
            S::Un(SUn::Exp, b(a))
        }
    }

    pub fn scalar(&mut self, d: u32) -> S {
        if d == 0 {
            return self.scalar_leaf();
        }
        let e = d - 1;
        let bin = |g: &mut Gen, op| S::Bin(op, b(g.scalar(e)), b(g.scalar(e)));
        let un = |g: &mut Gen, op| S::Un(op, b(g.scalar(e)));
        match self.pick(26) {
            0 => self.scalar_leaf(),
            1 => bin(self, SBin::Add),
            2 => bin(self, SBin::Sub),
            3 => bin(self, SBin::Mul),
            4 => bin(self, SBin::Div),
            5 => {
                let base = self.scalar(e);
                let base = self.positive(base);
                S::Bin(SBin::Pow, b(base), b(self.scalar(e)))
            }
            6 => bin(self, SBin::Atan2),
            7 => bin(self, SBin::Min),
            8 => bin(self, SBin::Max),
            9 => un(self, SUn::Neg),
            10 => un(self, SUn::Sin),
            11 => un(self, SUn::Cos),
            // tan of sin(·): |argument| ≤ 1, far from the poles
            12 => S::Un(SUn::Tan, b(un(self, SUn::Sin))),
            13 => {
                let s = un(self, SUn::Sin);
                let s = S::Bin(SBin::Mul, b(S::Const(0.9)), b(s));
                S::Un(SUn::Asin, b(s))
            }
            14 => {
                let s = un(self, SUn::Cos);
                let s = S::Bin(SBin::Mul, b(S::Const(0.9)), b(s));
                S::Un(SUn::Acos, b(s))
            }
            15 => un(self, SUn::Exp),
            16 => {
                let a = self.scalar(e);
                S::Un(SUn::Log, b(self.positive(a)))
            }
            17 => {
                let a = self.scalar(e);
                S::Un(SUn::Sqrt, b(self.positive(a)))
            }
            18 => un(self, SUn::Abs),
            19 => {
                let x = self.scalar(e);
                if self.pick(2) == 0 {
                    let lo = self.real(-1.5, 0.0);
                    let hi = self.real(0.0, 1.5);
                    S::Saturate(b(x), b(S::Const(lo)), b(S::Const(hi)))
                } else {
                    S::Saturate(b(x), b(self.scalar(e)), b(self.scalar(e)))
                }
            }
            20 => S::Cond(b(self.scalar(e)), b(self.scalar(e)), b(self.scalar(e))),
            21 => S::Call(b(self.scalar(e)), b(self.scalar(e))),
            22 => S::Coord(b(self.vector(e)), self.pick(3) as usize),
            23 => S::Dot(b(self.vector(e)), b(self.vector(e))),
            24 => S::Norm(b(self.vector(e))),
            _ => {
                if self.allow_frozen {
                    let f = self.freeze();
                    S::Frozen(f, b(self.scalar(e)))
                } else {
                    bin(self, SBin::Mul)
                }
            }
        }
    }

    pub fn vector_leaf(&mut self) -> V {
        if self.pick(2) == 0 {
            V::Make(
                b(self.scalar_leaf()),
                b(self.scalar_leaf()),
                b(self.scalar_leaf()),
            )
        } else {
            V::Const(self.v3(-2.0, 2.0))
        }
    }

    pub fn vector(&mut self, d: u32) -> V {
        if d == 0 {
            return self.vector_leaf();
        }
        let e = d - 1;
        match self.pick(17) {
            0 => self.vector_leaf(),
            1 => V::Make(b(self.scalar(e)), b(self.scalar(e)), b(self.scalar(e))),
            2 => V::Add(b(self.vector(e)), b(self.vector(e))),
            3 => V::Sub(b(self.vector(e)), b(self.vector(e))),
            4 => V::Neg(b(self.vector(e))),
            5 => V::Scale(b(self.scalar(e)), b(self.vector(e))),
            6 => V::Cross(b(self.vector(e)), b(self.vector(e))),
            7 => V::RotApply(b(self.rotation(e)), b(self.vector(e))),
            8 => V::FrameApply(b(self.frame(e)), b(self.vector(e))),
            9 => V::Origin(b(self.frame(e))),
            10 => V::Rotvec(b(self.rotation(e))),
            11 => V::TwistLinear(b(self.twist(e))),
            12 => V::TwistAngular(b(self.twist(e))),
            13 => V::WrenchForce(b(self.wrench(e))),
            14 => V::WrenchTorque(b(self.wrench(e))),
            15 => V::Cond(b(self.scalar(e)), b(self.vector(e)), b(self.vector(e))),
            _ => {
                if self.allow_frozen {
                    let f = self.freeze();
                    V::Frozen(f, b(self.vector(e)))
                } else {
                    V::Cross(b(self.vector(e)), b(self.vector(e)))
                }
            }
        }
    }

    fn axis_const(&mut self, angle: S) -> R {
        let (k, axis) = self.axis();
        R::AxisConst(k, axis, b(angle))
    }

    /// A coordinate axis (0, 1, 2) or a random one (3), not normalized.
    fn axis(&mut self) -> (usize, [f64; 3]) {
        let k = self.pick(4) as usize;
        let axis = if k < 3 {
            let mut a = [0.0; 3];
            a[k] = 1.0;
            a
        } else {
            let mut a = self.v3(-1.0, 1.0);
            if a.iter().all(|x| x.abs() < 0.1) {
                a[0] = 1.0;
            }
            a
        };
        (k, axis)
    }

    pub fn rotation_leaf(&mut self) -> R {
        if self.pick(2) == 0 {
            let angle = self.scalar_leaf();
            self.axis_const(angle)
        } else {
            R::Const(self.v3(-1.5, 1.5))
        }
    }

    pub fn rotation(&mut self, d: u32) -> R {
        if d == 0 {
            return self.rotation_leaf();
        }
        let e = d - 1;
        match self.pick(11) {
            0 => self.rotation_leaf(),
            1 => {
                let a = self.scalar(e);
                self.axis_const(a)
            }
            2 => R::Axis(b(self.vector(e)), b(self.scalar(e))),
            3 => R::Quat(
                b(self.scalar(e)),
                b(self.scalar(e)),
                b(self.scalar(e)),
                b(self.scalar(e)),
            ),
            4 => R::FromRotvec(b(self.vector(e))),
            5 | 10 => R::Compose(b(self.rotation(e)), b(self.rotation(e))),
            6 => R::Inverse(b(self.rotation(e))),
            7 => R::FrameRotation(b(self.frame(e))),
            8 => R::Cond(b(self.scalar(e)), b(self.rotation(e)), b(self.rotation(e))),
            _ => {
                if self.allow_frozen {
                    let f = self.freeze();
                    R::Frozen(f, b(self.rotation(e)))
                } else {
                    R::FromRotvec(b(self.vector(e)))
                }
            }
        }
    }

    pub fn frame_leaf(&mut self) -> F {
        if self.pick(2) == 0 {
            F::Make(b(self.rotation_leaf()), b(self.vector_leaf()))
        } else {
            F::Const(self.v3(-1.5, 1.5), self.v3(-2.0, 2.0))
        }
    }

    pub fn frame(&mut self, d: u32) -> F {
        if d == 0 {
            return self.frame_leaf();
        }
        let e = d - 1;
        match self.pick(8) {
            0 => self.frame_leaf(),
            1 | 6 => F::Make(b(self.rotation(e)), b(self.vector(e))),
            7 => {
                let f = self.frame(e);
                let (_, axis) = self.axis();
                F::RotAxis(b(f), axis, b(self.scalar(e)))
            }
            2 => F::Compose(b(self.frame(e)), b(self.frame(e))),
            3 => F::Inverse(b(self.frame(e))),
            4 => F::Cond(b(self.scalar(e)), b(self.frame(e)), b(self.frame(e))),
            _ => {
                if self.allow_frozen {
                    let f = self.freeze();
                    F::Frozen(f, b(self.frame(e)))
                } else {
                    F::Compose(b(self.frame(e)), b(self.frame(e)))
                }
            }
        }
    }

    fn six(&mut self) -> [f64; 6] {
        let a = self.v3(-2.0, 2.0);
        let c = self.v3(-2.0, 2.0);
        [a[0], a[1], a[2], c[0], c[1], c[2]]
    }

    pub fn twist(&mut self, d: u32) -> T {
        if d == 0 {
            return if self.pick(2) == 0 {
                T::Make(b(self.vector_leaf()), b(self.vector_leaf()))
            } else {
                T::Const(self.six())
            };
        }
        let e = d - 1;
        match self.pick(5) {
            0 | 1 => T::Make(b(self.vector(e)), b(self.vector(e))),
            2 => T::RefPoint(b(self.twist(e)), b(self.vector(e))),
            3 => T::Rotate(b(self.rotation(e)), b(self.twist(e))),
            _ => T::Cond(b(self.scalar(e)), b(self.twist(e)), b(self.twist(e))),
        }
    }

    pub fn wrench(&mut self, d: u32) -> W {
        if d == 0 {
            return if self.pick(2) == 0 {
                W::Make(b(self.vector_leaf()), b(self.vector_leaf()))
            } else {
                W::Const(self.six())
            };
        }
        let e = d - 1;
        match self.pick(5) {
            0 | 1 => W::Make(b(self.vector(e)), b(self.vector(e))),
            2 => W::RefPoint(b(self.wrench(e)), b(self.vector(e))),
            3 => W::Rotate(b(self.rotation(e)), b(self.wrench(e))),
            _ => W::Cond(b(self.scalar(e)), b(self.wrench(e)), b(self.wrench(e))),
        }
    }
}

// ----- the user function used by `call` -----------------------------------------------------

/// f(a, b) = a·sin(b) + a²/2, a smooth two-argument user function.
#[derive(Debug)]
pub struct Blend;

impl ScalarFunction for Blend {
    fn name(&self) -> &str {
        "blend"
    }
    fn arity(&self) -> usize {
        2
    }
    fn eval(&self, args: &[f64], grad: &mut [f64]) -> f64 {
        let (a, b) = (args[0], args[1]);
        grad[0] = b.sin() + a;
        grad[1] = a * b.cos();
        a * b.sin() + 0.5 * a * a
    }
}

fn blend<D: Num>(a: D, b: D) -> D {
    a * b.sin() + a * a * 0.5
}

// ----- construction in the engine -----------------------------------------------------------

fn const_rot(phi: &[f64; 3]) -> Matrix3<f64> {
    *Rotation3::new(Vector3::from(*phi)).matrix()
}

fn unit_axis(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::from(*a).normalize()
}

/// Builds trees in a graph with three variables, recording every sub-expression in post-order
/// (the reference interpreter records its values in the same order).
pub struct Builder {
    pub g: ExprGraph,
    pub vars: [Scalar; 3],
    f: Arc<dyn ScalarFunction>,
    /// Every node of the tree, post-order.
    pub nodes: Vec<AnyExpr>,
    /// Debug text of every node's subtree, post-order (for failure messages).
    pub labels: Vec<String>,
    /// Names of the builder operations used.
    pub used: BTreeSet<&'static str>,
}

impl Builder {
    pub fn new(x0: [f64; 3]) -> Builder {
        let mut g = ExprGraph::new();
        let kinds = [VarKind::Joint, VarKind::Feature, VarKind::Joint];
        let mut vars = Vec::new();
        for (i, k) in kinds.iter().enumerate() {
            vars.push(g.add_variable(VarInfo::new(format!("x{i}"), *k, x0[i])).1);
        }
        Builder {
            g,
            vars: [vars[0], vars[1], vars[2]],
            f: Arc::new(Blend),
            nodes: Vec::new(),
            labels: Vec::new(),
            used: BTreeSet::new(),
        }
    }

    fn rec(&mut self, e: AnyExpr, label: &dyn std::fmt::Debug) -> AnyExpr {
        self.nodes.push(e);
        let mut s = String::new();
        let _ = write!(s, "{label:?}");
        self.labels.push(s);
        e
    }

    fn u(&mut self, name: &'static str) {
        self.used.insert(name);
    }

    fn frozen(&mut self, f: Freeze, e: AnyExpr) -> AnyExpr {
        match f {
            Freeze::MakeConstant => {
                self.u("make_constant");
                self.g.make_constant(e)
            }
            Freeze::InitialValue => {
                self.u("initial_value");
                self.g.initial_value(e)
            }
        }
    }

    fn cond(&mut self, c: Scalar, a: AnyExpr, b: AnyExpr) -> AnyExpr {
        self.u("conditional");
        self.g.conditional(c, a, b).expect("branches of one type")
    }

    pub fn build(&mut self, t: &Tree) -> AnyExpr {
        match t {
            Tree::S(x) => self.scalar(x).into(),
            Tree::V(x) => self.vector(x).into(),
            Tree::R(x) => self.rotation(x).into(),
            Tree::F(x) => self.frame(x).into(),
            Tree::T(x) => self.twist(x).into(),
            Tree::W(x) => self.wrench(x).into(),
        }
    }

    pub fn scalar(&mut self, e: &S) -> Scalar {
        let r = match e {
            S::Var(i) => self.vars[*i],
            S::Time => {
                self.u("time");
                self.g.time()
            }
            S::Const(v) => {
                self.u("constant");
                self.g.constant(*v)
            }
            S::Bin(op, a, b) => {
                let (a, b) = (self.scalar(a), self.scalar(b));
                let g = &mut self.g;
                let (name, r) = match op {
                    SBin::Add => ("add", g.add(a, b)),
                    SBin::Sub => ("sub", g.sub(a, b)),
                    SBin::Mul => ("mul", g.mul(a, b)),
                    SBin::Div => ("div", g.div(a, b)),
                    SBin::Pow => ("pow", g.pow(a, b)),
                    SBin::Atan2 => ("atan2", g.atan2(a, b)),
                    SBin::Min => ("min", g.min(a, b)),
                    SBin::Max => ("max", g.max(a, b)),
                };
                self.u(name);
                r
            }
            S::Un(op, a) => {
                let a = self.scalar(a);
                let g = &mut self.g;
                let (name, r) = match op {
                    SUn::Neg => ("neg", g.neg(a)),
                    SUn::Sin => ("sin", g.sin(a)),
                    SUn::Cos => ("cos", g.cos(a)),
                    SUn::Tan => ("tan", g.tan(a)),
                    SUn::Asin => ("asin", g.asin(a)),
                    SUn::Acos => ("acos", g.acos(a)),
                    SUn::Exp => ("exp", g.exp(a)),
                    SUn::Log => ("log", g.log(a)),
                    SUn::Sqrt => ("sqrt", g.sqrt(a)),
                    SUn::Abs => ("abs", g.abs(a)),
                };
                self.u(name);
                r
            }
            S::Saturate(x, lo, hi) => {
                let (x, lo, hi) = (self.scalar(x), self.scalar(lo), self.scalar(hi));
                self.u("saturate");
                self.g.saturate(x, lo, hi)
            }
            S::Cond(c, a, b) => {
                let (c, a, b) = (self.scalar(c), self.scalar(a), self.scalar(b));
                self.cond(c, a.into(), b.into())
                    .as_scalar()
                    .expect("scalar")
            }
            S::Call(a, b) => {
                let (a, b) = (self.scalar(a), self.scalar(b));
                self.u("call");
                let f = self.f.clone();
                self.g.call(f, &[a, b]).expect("arity 2")
            }
            S::Coord(v, k) => {
                let v = self.vector(v);
                let (name, r) = match k {
                    0 => ("coord_x", self.g.coord_x(v)),
                    1 => ("coord_y", self.g.coord_y(v)),
                    _ => ("coord_z", self.g.coord_z(v)),
                };
                self.u(name);
                r
            }
            S::Dot(a, b) => {
                let (a, b) = (self.vector(a), self.vector(b));
                self.u("dot");
                self.g.dot(a, b)
            }
            S::Norm(a) => {
                let a = self.vector(a);
                self.u("norm");
                self.g.norm(a)
            }
            S::Frozen(f, a) => {
                let a = self.scalar(a);
                match self.frozen(*f, a.into()) {
                    AnyExpr::Scalar(s) => s,
                    other => panic!("frozen scalar has type {}", other.ty()),
                }
            }
        };
        self.rec(r.into(), e);
        r
    }

    pub fn vector(&mut self, e: &V) -> Vector {
        let r = match e {
            V::Const(v) => {
                self.u("const_vector");
                self.g.const_vector(Vector3::from(*v))
            }
            V::Make(x, y, z) => {
                let (x, y, z) = (self.scalar(x), self.scalar(y), self.scalar(z));
                self.u("vector");
                self.g.vector(x, y, z)
            }
            V::Add(a, b) => {
                let (a, b) = (self.vector(a), self.vector(b));
                self.u("vadd");
                self.g.vadd(a, b)
            }
            V::Sub(a, b) => {
                let (a, b) = (self.vector(a), self.vector(b));
                self.u("vsub");
                self.g.vsub(a, b)
            }
            V::Neg(a) => {
                let a = self.vector(a);
                self.u("vneg");
                self.g.vneg(a)
            }
            V::Scale(s, v) => {
                let (s, v) = (self.scalar(s), self.vector(v));
                self.u("vscale");
                self.g.vscale(s, v)
            }
            V::Cross(a, b) => {
                let (a, b) = (self.vector(a), self.vector(b));
                self.u("cross");
                self.g.cross(a, b)
            }
            V::RotApply(r, v) => {
                let (r, v) = (self.rotation(r), self.vector(v));
                self.u("rot_apply");
                self.g.rot_apply(r, v)
            }
            V::FrameApply(f, v) => {
                let (f, v) = (self.frame(f), self.vector(v));
                self.u("frame_apply");
                self.g.frame_apply(f, v)
            }
            V::Origin(f) => {
                let f = self.frame(f);
                self.u("frame_origin");
                self.g.frame_origin(f)
            }
            V::Rotvec(r) => {
                let r = self.rotation(r);
                self.u("rotvec");
                self.g.rotvec(r)
            }
            V::TwistLinear(t) => {
                let t = self.twist(t);
                self.u("twist_linear");
                self.g.twist_linear(t)
            }
            V::TwistAngular(t) => {
                let t = self.twist(t);
                self.u("twist_angular");
                self.g.twist_angular(t)
            }
            V::WrenchForce(w) => {
                let w = self.wrench(w);
                self.u("wrench_force");
                self.g.wrench_force(w)
            }
            V::WrenchTorque(w) => {
                let w = self.wrench(w);
                self.u("wrench_torque");
                self.g.wrench_torque(w)
            }
            V::Cond(c, a, b) => {
                let (c, a, b) = (self.scalar(c), self.vector(a), self.vector(b));
                match self.cond(c, a.into(), b.into()) {
                    AnyExpr::Vector(v) => v,
                    other => panic!("conditional vector has type {}", other.ty()),
                }
            }
            V::Frozen(f, a) => {
                let a = self.vector(a);
                match self.frozen(*f, a.into()) {
                    AnyExpr::Vector(v) => v,
                    other => panic!("frozen vector has type {}", other.ty()),
                }
            }
        };
        self.rec(r.into(), e);
        r
    }

    pub fn rotation(&mut self, e: &R) -> Rotation {
        let r = match e {
            R::Const(phi) => {
                self.u("const_rotation");
                self.g.const_rotation(const_rot(phi))
            }
            R::AxisConst(k, axis, a) => {
                let a = self.scalar(a);
                match k {
                    0 => {
                        self.u("rot_x");
                        self.g.rot_x(a)
                    }
                    1 => {
                        self.u("rot_y");
                        self.g.rot_y(a)
                    }
                    2 => {
                        self.u("rot_z");
                        self.g.rot_z(a)
                    }
                    _ => {
                        self.u("rot_axis_const");
                        self.g.rot_axis_const(Vector3::from(*axis), a)
                    }
                }
            }
            R::Axis(v, a) => {
                let (v, a) = (self.vector(v), self.scalar(a));
                self.u("rot_axis");
                self.g.rot_axis(v, a)
            }
            R::Quat(x, y, z, w) => {
                let (x, y) = (self.scalar(x), self.scalar(y));
                let (z, w) = (self.scalar(z), self.scalar(w));
                self.u("rot_quaternion");
                self.g.rot_quaternion(x, y, z, w)
            }
            R::FromRotvec(v) => {
                let v = self.vector(v);
                self.u("rot_from_rotvec");
                self.g.rot_from_rotvec(v)
            }
            R::Compose(a, b) => {
                let (a, b) = (self.rotation(a), self.rotation(b));
                self.u("rot_compose");
                self.g.rot_compose(a, b)
            }
            R::Inverse(a) => {
                let a = self.rotation(a);
                self.u("rot_inverse");
                self.g.rot_inverse(a)
            }
            R::FrameRotation(f) => {
                let f = self.frame(f);
                self.u("frame_rotation");
                self.g.frame_rotation(f)
            }
            R::Cond(c, a, b) => {
                let (c, a, b) = (self.scalar(c), self.rotation(a), self.rotation(b));
                match self.cond(c, a.into(), b.into()) {
                    AnyExpr::Rotation(v) => v,
                    other => panic!("conditional rotation has type {}", other.ty()),
                }
            }
            R::Frozen(f, a) => {
                let a = self.rotation(a);
                match self.frozen(*f, a.into()) {
                    AnyExpr::Rotation(v) => v,
                    other => panic!("frozen rotation has type {}", other.ty()),
                }
            }
        };
        self.rec(r.into(), e);
        r
    }

    pub fn frame(&mut self, e: &F) -> Frame {
        let r = match e {
            F::Const(phi, p) => {
                self.u("const_frame");
                let iso = Isometry3::from_parts(
                    Translation3::from(Vector3::from(*p)),
                    UnitQuaternion::from_scaled_axis(Vector3::from(*phi)),
                );
                self.g.const_frame(&iso)
            }
            F::Make(r, p) => {
                let (r, p) = (self.rotation(r), self.vector(p));
                self.u("frame");
                self.g.frame(r, p)
            }
            F::Compose(a, b) => {
                let (a, b) = (self.frame(a), self.frame(b));
                self.u("frame_compose");
                self.g.frame_compose(a, b)
            }
            F::Inverse(a) => {
                let a = self.frame(a);
                self.u("frame_inverse");
                self.g.frame_inverse(a)
            }
            F::RotAxis(f, axis, a) => {
                let (f, a) = (self.frame(f), self.scalar(a));
                self.u("frame_rot_axis");
                self.g.frame_rot_axis(f, Vector3::from(*axis), a)
            }
            F::Cond(c, a, b) => {
                let (c, a, b) = (self.scalar(c), self.frame(a), self.frame(b));
                match self.cond(c, a.into(), b.into()) {
                    AnyExpr::Frame(v) => v,
                    other => panic!("conditional frame has type {}", other.ty()),
                }
            }
            F::Frozen(f, a) => {
                let a = self.frame(a);
                match self.frozen(*f, a.into()) {
                    AnyExpr::Frame(v) => v,
                    other => panic!("frozen frame has type {}", other.ty()),
                }
            }
        };
        self.rec(r.into(), e);
        r
    }

    pub fn twist(&mut self, e: &T) -> Twist {
        let r = match e {
            T::Const(v) => {
                self.u("constant_value");
                let val = Value::Twist {
                    linear: Vector3::new(v[0], v[1], v[2]),
                    angular: Vector3::new(v[3], v[4], v[5]),
                };
                match self.g.constant_value(&val) {
                    AnyExpr::Twist(t) => t,
                    other => panic!("constant twist has type {}", other.ty()),
                }
            }
            T::Make(a, b) => {
                let (a, b) = (self.vector(a), self.vector(b));
                self.u("twist");
                self.g.twist(a, b)
            }
            T::RefPoint(t, d) => {
                let (t, d) = (self.twist(t), self.vector(d));
                self.u("twist_ref_point");
                self.g.twist_ref_point(t, d)
            }
            T::Rotate(r, t) => {
                let (r, t) = (self.rotation(r), self.twist(t));
                self.u("twist_rotate");
                self.g.twist_rotate(r, t)
            }
            T::Cond(c, a, b) => {
                let (c, a, b) = (self.scalar(c), self.twist(a), self.twist(b));
                match self.cond(c, a.into(), b.into()) {
                    AnyExpr::Twist(v) => v,
                    other => panic!("conditional twist has type {}", other.ty()),
                }
            }
        };
        self.rec(r.into(), e);
        r
    }

    pub fn wrench(&mut self, e: &W) -> Wrench {
        let r = match e {
            W::Const(v) => {
                self.u("constant_value");
                let val = Value::Wrench {
                    force: Vector3::new(v[0], v[1], v[2]),
                    torque: Vector3::new(v[3], v[4], v[5]),
                };
                match self.g.constant_value(&val) {
                    AnyExpr::Wrench(t) => t,
                    other => panic!("constant wrench has type {}", other.ty()),
                }
            }
            W::Make(a, b) => {
                let (a, b) = (self.vector(a), self.vector(b));
                self.u("wrench");
                self.g.wrench(a, b)
            }
            W::RefPoint(t, d) => {
                let (t, d) = (self.wrench(t), self.vector(d));
                self.u("wrench_ref_point");
                self.g.wrench_ref_point(t, d)
            }
            W::Rotate(r, t) => {
                let (r, t) = (self.rotation(r), self.wrench(t));
                self.u("wrench_rotate");
                self.g.wrench_rotate(r, t)
            }
            W::Cond(c, a, b) => {
                let (c, a, b) = (self.scalar(c), self.wrench(a), self.wrench(b));
                match self.cond(c, a.into(), b.into()) {
                    AnyExpr::Wrench(v) => v,
                    other => panic!("conditional wrench has type {}", other.ty()),
                }
            }
        };
        self.rec(r.into(), e);
        r
    }
}

/// Every builder operation the random generator is meant to reach.
pub const ALL_OPS: &[&str] = &[
    "time",
    "constant",
    "add",
    "sub",
    "mul",
    "div",
    "pow",
    "atan2",
    "min",
    "max",
    "neg",
    "sin",
    "cos",
    "tan",
    "asin",
    "acos",
    "exp",
    "log",
    "sqrt",
    "abs",
    "saturate",
    "conditional",
    "call",
    "coord_x",
    "coord_y",
    "coord_z",
    "dot",
    "norm",
    "make_constant",
    "initial_value",
    "const_vector",
    "vector",
    "vadd",
    "vsub",
    "vneg",
    "vscale",
    "cross",
    "rot_apply",
    "frame_apply",
    "frame_origin",
    "rotvec",
    "twist_linear",
    "twist_angular",
    "wrench_force",
    "wrench_torque",
    "const_rotation",
    "rot_x",
    "rot_y",
    "rot_z",
    "rot_axis_const",
    "rot_axis",
    "rot_quaternion",
    "rot_from_rotvec",
    "rot_compose",
    "rot_inverse",
    "frame_rotation",
    "const_frame",
    "frame",
    "frame_compose",
    "frame_inverse",
    "frame_rot_axis",
    "constant_value",
    "twist",
    "twist_ref_point",
    "twist_rotate",
    "wrench",
    "wrench_ref_point",
    "wrench_rotate",
];

// ----- reference interpreter ----------------------------------------------------------------

pub type V3<D> = [D; 3];
/// Row-major 3×3 matrix: `m[row][col]`.
pub type M3<D> = [[D; 3]; 3];

/// A reference value.
#[derive(Clone, Debug)]
pub enum Val<D> {
    S(D),
    V(V3<D>),
    R(M3<D>),
    F(M3<D>, V3<D>),
    T(V3<D>, V3<D>),
    W(V3<D>, V3<D>),
}

fn vadd<D: Num>(a: &V3<D>, b: &V3<D>) -> V3<D> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn vsub<D: Num>(a: &V3<D>, b: &V3<D>) -> V3<D> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn vscale<D: Num>(s: D, a: &V3<D>) -> V3<D> {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn dot<D: Num>(a: &V3<D>, b: &V3<D>) -> D {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross<D: Num>(a: &V3<D>, b: &V3<D>) -> V3<D> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn mv<D: Num>(m: &M3<D>, v: &V3<D>) -> V3<D> {
    [dot(&m[0], v), dot(&m[1], v), dot(&m[2], v)]
}
fn mm<D: Num>(a: &M3<D>, b: &M3<D>) -> M3<D> {
    let mut r = [[c::<D>(0.0); 3]; 3];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    r
}
fn tr<D: Num>(a: &M3<D>) -> M3<D> {
    let mut r = *a;
    for (i, row) in r.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = a[j][i];
        }
    }
    r
}
fn mconst<D: Num>(m: &Matrix3<f64>) -> M3<D> {
    let mut r = [[c::<D>(0.0); 3]; 3];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = c(m[(i, j)]);
        }
    }
    r
}
fn vconst<D: Num>(v: &[f64]) -> V3<D> {
    [c(v[0]), c(v[1]), c(v[2])]
}

/// Rotation matrix of the unit quaternion w + x i + y j + z k (textbook formula).
fn quat_matrix<D: Num>(w: D, x: D, y: D, z: D) -> M3<D> {
    let one = c::<D>(1.0);
    let two = 2.0;
    [
        [
            one - (y * y + z * z) * two,
            (x * y - w * z) * two,
            (x * z + w * y) * two,
        ],
        [
            (x * y + w * z) * two,
            one - (x * x + z * z) * two,
            (y * z - w * x) * two,
        ],
        [
            (x * z - w * y) * two,
            (y * z + w * x) * two,
            one - (x * x + y * y) * two,
        ],
    ]
}

/// Rotation about a unit axis, through the half-angle quaternion (a different route from the
/// engine's Rodrigues formula).
fn axis_angle_quat<D: Num>(u: &V3<D>, angle: D) -> M3<D> {
    let (s, co) = (angle * 0.5).sin_cos();
    quat_matrix(co, u[0] * s, u[1] * s, u[2] * s)
}

/// exp of a rotation vector: Rodrigues with sin θ/θ and (1 − cos θ)/θ² written as series in
/// θ² near zero, so the dual numbers stay finite at φ = 0.
fn rodrigues<D: Num>(phi: &V3<D>) -> M3<D> {
    let t2 = dot(phi, phi);
    let (a, bb) = if t2.val() < 1e-4 {
        let a = c::<D>(1.0) - t2 / 6.0 + t2 * t2 / 120.0 - t2 * t2 * t2 / 5040.0
            + t2 * t2 * t2 * t2 / 362880.0;
        let bb = c::<D>(0.5) - t2 / 24.0 + t2 * t2 / 720.0 - t2 * t2 * t2 / 40320.0
            + t2 * t2 * t2 * t2 / 3628800.0;
        (a, bb)
    } else {
        let th = t2.sqrt();
        (th.sin() / th, (c::<D>(1.0) - th.cos()) / t2)
    };
    let k = skew(phi);
    let k2 = mm(&k, &k);
    let mut r = [[c::<D>(0.0); 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            let id = if i == j { 1.0 } else { 0.0 };
            r[i][j] = c::<D>(id) + k[i][j] * a + k2[i][j] * bb;
        }
    }
    r
}

fn skew<D: Num>(v: &V3<D>) -> M3<D> {
    let z = c::<D>(0.0);
    [[z, -v[2], v[1]], [v[2], z, -v[0]], [-v[1], v[0], z]]
}

/// vee of the antisymmetric part of `m`.
pub fn vee<D: Num>(m: &M3<D>) -> V3<D> {
    [
        (m[2][1] - m[1][2]) * 0.5,
        (m[0][2] - m[2][0]) * 0.5,
        (m[1][0] - m[0][1]) * 0.5,
    ]
}

/// Rotation angle of a rotation matrix (f64, for the distance-to-π check).
fn angle_of(m: &M3<f64>) -> f64 {
    let w = vee(m);
    let s = dot(&w, &w).sqrt();
    let co = (m[0][0] + m[1][1] + m[2][2] - 1.0) * 0.5;
    s.atan2(co)
}

/// The log map: θ = atan2(sin θ, cos θ) with sin θ = |vee(R − Rᵀ)|/2, and θ/sin θ as a series
/// in sin²θ near the identity (dual numbers stay finite at R = I).
fn log_map<D: Num>(m: &M3<D>) -> V3<D> {
    let w = vee(m); // = sin θ · axis
    let s2 = dot(&w, &w);
    let co = (m[0][0] + m[1][1] + m[2][2] - 1.0) * 0.5;
    if s2.val() < 1e-6 && co.val() > 0.0 {
        // arcsin(s)/s = 1 + s²/6 + 3s⁴/40 + 5s⁶/112 + 35s⁸/1152
        let f = c::<D>(1.0)
            + s2 / 6.0
            + s2 * s2 * (3.0 / 40.0)
            + s2 * s2 * s2 * (5.0 / 112.0)
            + s2 * s2 * s2 * s2 * (35.0 / 1152.0);
        vscale(f, &w)
    } else {
        let s = s2.sqrt();
        let th = s.atan2(co);
        vscale(th / s, &w)
    }
}

/// How close an evaluation came to the non-smooth or singular points of the operators.
#[derive(Clone, Debug)]
pub struct Margins {
    /// Smallest |kink argument| / max(1, |its derivative|) over the non-smooth operators.
    pub kink: f64,
    /// Smallest π − θ over the arguments of `rotvec`.
    pub pi_gap: f64,
    /// Largest |value| of any node.
    pub max_abs: f64,
    /// Whether every number (values and derivatives) is finite.
    pub finite: bool,
}

impl Default for Margins {
    fn default() -> Margins {
        Margins {
            kink: f64::INFINITY,
            pi_gap: f64::INFINITY,
            max_abs: 0.0,
            finite: true,
        }
    }
}

impl Margins {
    fn kink<D: Num>(&mut self, x: D) {
        let m = x.val().abs() / x.eps().abs().max(1.0);
        self.kink = self.kink.min(m);
    }
    fn see<D: Num>(&mut self, xs: &[D]) {
        for x in xs {
            if !(x.val().is_finite() && x.eps().is_finite()) {
                self.finite = false;
            }
            self.max_abs = self.max_abs.max(x.val().abs());
        }
    }
    /// Combines the margins of several passes.
    pub fn merge(&mut self, o: &Margins) {
        self.kink = self.kink.min(o.kink);
        self.pi_gap = self.pi_gap.min(o.pi_gap);
        self.max_abs = self.max_abs.max(o.max_abs);
        self.finite &= o.finite;
    }
}

/// Reference interpreter; records every node's value in post-order.
pub struct Interp<D> {
    pub x: [D; 3],
    pub t: D,
    pub nodes: Vec<Val<D>>,
    pub m: Margins,
}

fn flat<D: Num>(v: &Val<D>) -> Vec<D> {
    match v {
        Val::S(s) => vec![*s],
        Val::V(a) => a.to_vec(),
        Val::R(r) => r.iter().flatten().copied().collect(),
        Val::F(r, p) => r.iter().flatten().chain(p.iter()).copied().collect(),
        Val::T(a, b) | Val::W(a, b) => a.iter().chain(b.iter()).copied().collect(),
    }
}

fn frozen<D: Num>(x: D) -> D {
    c(x.val())
}

impl<D: Num> Interp<D> {
    pub fn new(x: [D; 3], t: D) -> Interp<D> {
        Interp {
            x,
            t,
            nodes: Vec::new(),
            m: Margins::default(),
        }
    }

    fn rec(&mut self, v: Val<D>) {
        self.m.see(&flat(&v));
        self.nodes.push(v);
    }

    pub fn eval(&mut self, t: &Tree) -> Val<D> {
        match t {
            Tree::S(x) => Val::S(self.scalar(x)),
            Tree::V(x) => Val::V(self.vector(x)),
            Tree::R(x) => Val::R(self.rotation(x)),
            Tree::F(x) => {
                let (r, p) = self.frame(x);
                Val::F(r, p)
            }
            Tree::T(x) => {
                let (a, b) = self.twist(x);
                Val::T(a, b)
            }
            Tree::W(x) => {
                let (a, b) = self.wrench(x);
                Val::W(a, b)
            }
        }
    }

    pub fn scalar(&mut self, e: &S) -> D {
        let r = match e {
            S::Var(i) => self.x[*i],
            S::Time => self.t,
            S::Const(v) => c(*v),
            S::Bin(op, a, b) => {
                let (a, b) = (self.scalar(a), self.scalar(b));
                match op {
                    SBin::Add => a + b,
                    SBin::Sub => a - b,
                    SBin::Mul => a * b,
                    SBin::Div => {
                        self.m.kink(b);
                        a / b
                    }
                    // the generator keeps the base positive
                    SBin::Pow => a.powd(b),
                    SBin::Atan2 => {
                        // singular at the origin, a branch cut on the negative x axis
                        self.m.kink(a.abs() + b.abs());
                        if b.val() < 0.0 {
                            self.m.kink(a);
                        }
                        a.atan2(b)
                    }
                    SBin::Min => {
                        self.m.kink(a - b);
                        if a.val() <= b.val() {
                            a
                        } else {
                            b
                        }
                    }
                    SBin::Max => {
                        self.m.kink(a - b);
                        if a.val() >= b.val() {
                            a
                        } else {
                            b
                        }
                    }
                }
            }
            S::Un(op, a) => {
                let a = self.scalar(a);
                match op {
                    SUn::Neg => -a,
                    SUn::Sin => a.sin(),
                    SUn::Cos => a.cos(),
                    SUn::Tan => a.tan(),
                    SUn::Asin => a.asin(),
                    SUn::Acos => a.acos(),
                    SUn::Exp => a.exp(),
                    SUn::Log => a.ln(),
                    SUn::Sqrt => a.sqrt(),
                    SUn::Abs => {
                        self.m.kink(a);
                        if a.val() >= 0.0 {
                            a
                        } else {
                            -a
                        }
                    }
                }
            }
            S::Saturate(x, lo, hi) => {
                let (x, lo, hi) = (self.scalar(x), self.scalar(lo), self.scalar(hi));
                self.m.kink(x - lo);
                self.m.kink(x - hi);
                if x.val() < lo.val() {
                    lo
                } else if x.val() > hi.val() {
                    hi
                } else {
                    x
                }
            }
            S::Cond(cnd, a, b) => {
                let (cnd, a, b) = (self.scalar(cnd), self.scalar(a), self.scalar(b));
                self.m.kink(cnd);
                if cnd.val() >= 0.0 {
                    a
                } else {
                    b
                }
            }
            S::Call(a, b) => {
                let (a, b) = (self.scalar(a), self.scalar(b));
                blend(a, b)
            }
            S::Coord(v, k) => self.vector(v)[*k],
            S::Dot(a, b) => {
                let (a, b) = (self.vector(a), self.vector(b));
                dot(&a, &b)
            }
            S::Norm(a) => {
                let a = self.vector(a);
                let n = dot(&a, &a).sqrt();
                self.m.kink(n);
                n
            }
            S::Frozen(_, a) => frozen(self.scalar(a)),
        };
        self.rec(Val::S(r));
        r
    }

    pub fn vector(&mut self, e: &V) -> V3<D> {
        let r = match e {
            V::Const(v) => vconst(v),
            V::Make(x, y, z) => [self.scalar(x), self.scalar(y), self.scalar(z)],
            V::Add(a, b) => {
                let (a, b) = (self.vector(a), self.vector(b));
                vadd(&a, &b)
            }
            V::Sub(a, b) => {
                let (a, b) = (self.vector(a), self.vector(b));
                vsub(&a, &b)
            }
            V::Neg(a) => vscale(c(-1.0), &self.vector(a)),
            V::Scale(s, v) => {
                let (s, v) = (self.scalar(s), self.vector(v));
                vscale(s, &v)
            }
            V::Cross(a, b) => {
                let (a, b) = (self.vector(a), self.vector(b));
                cross(&a, &b)
            }
            V::RotApply(r, v) => {
                let (r, v) = (self.rotation(r), self.vector(v));
                mv(&r, &v)
            }
            V::FrameApply(f, v) => {
                let ((r, o), v) = (self.frame(f), self.vector(v));
                vadd(&mv(&r, &v), &o)
            }
            V::Origin(f) => self.frame(f).1,
            V::Rotvec(r) => {
                let r = self.rotation(r);
                let re: M3<f64> = r.map(|row| row.map(|x| x.val()));
                self.m.pi_gap = self.m.pi_gap.min(std::f64::consts::PI - angle_of(&re));
                log_map(&r)
            }
            V::TwistLinear(t) => self.twist(t).0,
            V::TwistAngular(t) => self.twist(t).1,
            V::WrenchForce(w) => self.wrench(w).0,
            V::WrenchTorque(w) => self.wrench(w).1,
            V::Cond(cnd, a, b) => {
                let (cnd, a, b) = (self.scalar(cnd), self.vector(a), self.vector(b));
                self.m.kink(cnd);
                if cnd.val() >= 0.0 {
                    a
                } else {
                    b
                }
            }
            V::Frozen(_, a) => self.vector(a).map(frozen),
        };
        self.rec(Val::V(r));
        r
    }

    pub fn rotation(&mut self, e: &R) -> M3<D> {
        let r = match e {
            R::Const(phi) => mconst(&const_rot(phi)),
            R::AxisConst(_, axis, a) => {
                let a = self.scalar(a);
                let u = unit_axis(axis);
                axis_angle_quat(&vconst(u.as_slice()), a)
            }
            R::Axis(v, a) => {
                let (v, a) = (self.vector(v), self.scalar(a));
                let n = dot(&v, &v).sqrt();
                self.m.kink(n);
                axis_angle_quat(&vscale(n.recip(), &v), a)
            }
            R::Quat(x, y, z, w) => {
                let (x, y) = (self.scalar(x), self.scalar(y));
                let (z, w) = (self.scalar(z), self.scalar(w));
                let n = (x * x + y * y + z * z + w * w).sqrt();
                self.m.kink(n);
                quat_matrix(w / n, x / n, y / n, z / n)
            }
            R::FromRotvec(v) => rodrigues(&self.vector(v)),
            R::Compose(a, b) => {
                let (a, b) = (self.rotation(a), self.rotation(b));
                mm(&a, &b)
            }
            R::Inverse(a) => tr(&self.rotation(a)),
            R::FrameRotation(f) => self.frame(f).0,
            R::Cond(cnd, a, b) => {
                let (cnd, a, b) = (self.scalar(cnd), self.rotation(a), self.rotation(b));
                self.m.kink(cnd);
                if cnd.val() >= 0.0 {
                    a
                } else {
                    b
                }
            }
            R::Frozen(_, a) => self.rotation(a).map(|row| row.map(frozen)),
        };
        self.rec(Val::R(r));
        r
    }

    pub fn frame(&mut self, e: &F) -> (M3<D>, V3<D>) {
        let r = match e {
            F::Const(phi, p) => (mconst(&const_rot(phi)), vconst(p)),
            F::Make(r, p) => (self.rotation(r), self.vector(p)),
            F::Compose(a, b) => {
                let ((ra, pa), (rb, pb)) = (self.frame(a), self.frame(b));
                (mm(&ra, &rb), vadd(&pa, &mv(&ra, &pb)))
            }
            F::Inverse(a) => {
                let (r, p) = self.frame(a);
                let rt = tr(&r);
                let q = mv(&rt, &p);
                (rt, vscale(c(-1.0), &q))
            }
            F::RotAxis(f, axis, a) => {
                let ((r, p), a) = (self.frame(f), self.scalar(a));
                let u = unit_axis(axis);
                (mm(&r, &axis_angle_quat(&vconst(u.as_slice()), a)), p)
            }
            F::Cond(cnd, a, b) => {
                let (cnd, a, b) = (self.scalar(cnd), self.frame(a), self.frame(b));
                self.m.kink(cnd);
                if cnd.val() >= 0.0 {
                    a
                } else {
                    b
                }
            }
            F::Frozen(_, a) => {
                let (r, p) = self.frame(a);
                (r.map(|row| row.map(frozen)), p.map(frozen))
            }
        };
        self.rec(Val::F(r.0, r.1));
        r
    }

    pub fn twist(&mut self, e: &T) -> (V3<D>, V3<D>) {
        let r = match e {
            T::Const(v) => (vconst(&v[..3]), vconst(&v[3..])),
            T::Make(a, b) => (self.vector(a), self.vector(b)),
            T::RefPoint(t, d) => {
                let ((v, w), d) = (self.twist(t), self.vector(d));
                (vadd(&v, &cross(&w, &d)), w)
            }
            T::Rotate(r, t) => {
                let (r, (v, w)) = (self.rotation(r), self.twist(t));
                (mv(&r, &v), mv(&r, &w))
            }
            T::Cond(cnd, a, b) => {
                let (cnd, a, b) = (self.scalar(cnd), self.twist(a), self.twist(b));
                self.m.kink(cnd);
                if cnd.val() >= 0.0 {
                    a
                } else {
                    b
                }
            }
        };
        self.rec(Val::T(r.0, r.1));
        r
    }

    pub fn wrench(&mut self, e: &W) -> (V3<D>, V3<D>) {
        let r = match e {
            W::Const(v) => (vconst(&v[..3]), vconst(&v[3..])),
            W::Make(a, b) => (self.vector(a), self.vector(b)),
            W::RefPoint(t, d) => {
                let ((f, m), d) = (self.wrench(t), self.vector(d));
                (f, vadd(&m, &cross(&f, &d)))
            }
            W::Rotate(r, t) => {
                let (r, (f, m)) = (self.rotation(r), self.wrench(t));
                (mv(&r, &f), mv(&r, &m))
            }
            W::Cond(cnd, a, b) => {
                let (cnd, a, b) = (self.scalar(cnd), self.wrench(a), self.wrench(b));
                self.m.kink(cnd);
                if cnd.val() >= 0.0 {
                    a
                } else {
                    b
                }
            }
        };
        self.rec(Val::W(r.0, r.1));
        r
    }
}

// ----- conversions to the engine's flat layouts ---------------------------------------------

/// The engine's flat value layout (rotations column-major, frames rotation then origin).
pub fn engine_layout(v: &Val<f64>) -> Vec<f64> {
    let colmajor = |r: &M3<f64>| -> Vec<f64> {
        let mut out = Vec::with_capacity(9);
        for j in 0..3 {
            for row in r.iter() {
                out.push(row[j]);
            }
        }
        out
    };
    match v {
        Val::S(s) => vec![*s],
        Val::V(a) => a.to_vec(),
        Val::R(r) => colmajor(r),
        Val::F(r, p) => {
            let mut out = colmajor(r);
            out.extend_from_slice(p);
            out
        }
        Val::T(a, b) | Val::W(a, b) => a.iter().chain(b.iter()).copied().collect(),
    }
}

/// The value part of a dual reference value.
pub fn re_of(v: &Val<Dual64>) -> Val<f64> {
    let r3 = |a: &V3<Dual64>| a.map(|x| x.re);
    let m3 = |m: &M3<Dual64>| m.map(|row| row.map(|x| x.re));
    match v {
        Val::S(s) => Val::S(s.re),
        Val::V(a) => Val::V(r3(a)),
        Val::R(m) => Val::R(m3(m)),
        Val::F(m, p) => Val::F(m3(m), r3(p)),
        Val::T(a, b) => Val::T(r3(a), r3(b)),
        Val::W(a, b) => Val::W(r3(a), r3(b)),
    }
}

/// The engine's tangent convention applied to a dual value: a rotation's derivative is
/// ω = vee(Ṙ Rᵀ); a frame's is (ṗ, ω); the rest are the derivatives of their numbers.
pub fn dual_tangent(v: &Val<Dual64>) -> Vec<f64> {
    let e3 = |a: &V3<Dual64>| a.map(|x| x.eps);
    let omega = |m: &M3<Dual64>| {
        let rdot = m.map(|row| row.map(|x| x.eps));
        let r = m.map(|row| row.map(|x| x.re));
        vee(&mm(&rdot, &tr(&r)))
    };
    match v {
        Val::S(s) => vec![s.eps],
        Val::V(a) => e3(a).to_vec(),
        Val::R(m) => omega(m).to_vec(),
        Val::F(m, p) => e3(p).iter().chain(omega(m).iter()).copied().collect(),
        Val::T(a, b) | Val::W(a, b) => e3(a).iter().chain(e3(b).iter()).copied().collect(),
    }
}

/// The engine's tangent from two flat engine values at ±h around `mid`, by central
/// differences: for rotations ω = vee((R₊ − R₋)/(2h) · R₀ᵀ).
pub fn fd_tangent(ty: Type, plus: &[f64], minus: &[f64], mid: &[f64], h: f64) -> Vec<f64> {
    let d: Vec<f64> = plus
        .iter()
        .zip(minus)
        .map(|(p, m)| (p - m) / (2.0 * h))
        .collect();
    let omega = |dr: &[f64], r0: &[f64]| {
        let dr = Matrix3::from_column_slice(&dr[..9]);
        let r0 = Matrix3::from_column_slice(&r0[..9]);
        let k = dr * r0.transpose();
        vec![
            0.5 * (k[(2, 1)] - k[(1, 2)]),
            0.5 * (k[(0, 2)] - k[(2, 0)]),
            0.5 * (k[(1, 0)] - k[(0, 1)]),
        ]
    };
    match ty {
        Type::Rotation => omega(&d, mid),
        Type::Frame => {
            let mut out = d[9..12].to_vec();
            out.extend(omega(&d, mid));
            out
        }
        _ => d,
    }
}

/// `|a − b| ≤ tol · max(1, |a|, |b|)` for every component; returns the worst offending index.
pub fn close(a: &[f64], b: &[f64], tol: f64) -> Result<(), String> {
    if a.len() != b.len() {
        return Err(format!("length {} vs {}", a.len(), b.len()));
    }
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        let scale = 1f64.max(x.abs()).max(y.abs());
        // written so that NaN on either side fails
        let within = (x - y).abs() <= tol * scale;
        if !within {
            return Err(format!(
                "component {i}: {x:e} vs {y:e} (tol {tol:e} × {scale:e})"
            ));
        }
    }
    Ok(())
}
