//! The one table of built-in functions. Everything the checker knows about a built-in comes
//! from its row: the name and the signature shown in diagnostics, the argument and result
//! types, the builder that adds it to the graph, the field it is also written as (`v.x`), the
//! help it gives for a type mismatch, and the one-line doc of the reference table in
//! docs/language.md ([`builtins_markdown`]).
//!
//! Adding a built-in is one row here; its builder calls the graph's constructor.

use crate::expr::{AnyExpr, ExprGraph, Frame, Rotation, Scalar, Twist, Type, Vector, Wrench};

/// What one argument of a built-in accepts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Param {
    /// Exactly this type.
    Is(Type),
    /// Any single value (not an array).
    Any,
    /// Any of these types.
    OneOf(&'static [Type]),
    /// The same type as argument `i` (0-based).
    SameAs(usize),
}

/// The type a built-in returns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Returns {
    /// Always this type.
    Is(Type),
    /// The type of argument `i` (0-based).
    SameAs(usize),
}

/// Builds the expression from arguments already checked against the signature; `None` only
/// if they do not fit it.
pub(crate) type Build = fn(&mut ExprGraph, &[AnyExpr]) -> Option<AnyExpr>;

/// One built-in function.
pub(crate) struct Builtin {
    /// The name it is called by.
    pub(crate) name: &'static str,
    /// Argument names (as shown in the signature) and what each accepts.
    pub(crate) params: &'static [(&'static str, Param)],
    /// The result type.
    pub(crate) returns: Returns,
    /// Adds the expression to the graph.
    pub(crate) build: Build,
    /// `Some("x")`: also written `v.x` on its one argument.
    pub(crate) field: Option<&'static str>,
    /// Help shown when the argument's type is found where the result's type is expected
    /// (a frame where a vector is expected: "origin(F) is the frame's position").
    pub(crate) converts: Option<&'static str>,
    /// Help shown when an argument of this type is passed where it is not accepted.
    pub(crate) misuse: Option<(Type, &'static str)>,
    /// One line for the reference table.
    pub(crate) doc: &'static str,
}

impl Builtin {
    /// `name(a, b)`, as in diagnostics.
    pub(crate) fn signature(&self) -> String {
        let names: Vec<&str> = self.params.iter().map(|p| p.0).collect();
        format!("{}({})", self.name, names.join(", "))
    }
}

const S: Type = Type::Scalar;
const V: Type = Type::Vector;
const R: Type = Type::Rotation;
const F: Type = Type::Frame;
const T: Type = Type::Twist;
const W: Type = Type::Wrench;

fn sc(a: &[AnyExpr], i: usize) -> Option<Scalar> {
    a.get(i)?.as_scalar()
}
fn ve(a: &[AnyExpr], i: usize) -> Option<Vector> {
    match a.get(i)? {
        AnyExpr::Vector(v) => Some(*v),
        _ => None,
    }
}
fn ro(a: &[AnyExpr], i: usize) -> Option<Rotation> {
    match a.get(i)? {
        AnyExpr::Rotation(r) => Some(*r),
        _ => None,
    }
}
fn fr(a: &[AnyExpr], i: usize) -> Option<Frame> {
    match a.get(i)? {
        AnyExpr::Frame(f) => Some(*f),
        _ => None,
    }
}
fn tw(a: &[AnyExpr], i: usize) -> Option<Twist> {
    match a.get(i)? {
        AnyExpr::Twist(t) => Some(*t),
        _ => None,
    }
}
fn wr(a: &[AnyExpr], i: usize) -> Option<Wrench> {
    match a.get(i)? {
        AnyExpr::Wrench(w) => Some(*w),
        _ => None,
    }
}

/// A row with no field and no help.
const fn row(
    name: &'static str,
    params: &'static [(&'static str, Param)],
    returns: Returns,
    build: Build,
    doc: &'static str,
) -> Builtin {
    Builtin {
        name,
        params,
        returns,
        build,
        field: None,
        converts: None,
        misuse: None,
        doc,
    }
}

impl Builtin {
    const fn field(mut self, f: &'static str) -> Self {
        self.field = Some(f);
        self
    }
    const fn converts(mut self, help: &'static str) -> Self {
        self.converts = Some(help);
        self
    }
    const fn misuse(mut self, ty: Type, help: &'static str) -> Self {
        self.misuse = Some((ty, help));
        self
    }
}

/// The axis `R * e` for a unit vector e of the reference frame: a column of R.
fn rotated_axis(g: &mut ExprGraph, a: &[AnyExpr], axis: nalgebra::Vector3<f64>) -> Option<AnyExpr> {
    let r = ro(a, 0)?;
    let axis = g.const_vector(axis);
    Some(g.rot_apply(r, axis).into())
}

/// The angles of `rpy`: for R = Rz(yaw)·Ry(pitch)·Rx(roll), R₂₀ = −sin(pitch),
/// (R₂₁, R₂₂) = cos(pitch)·(sin(roll), cos(roll)) and (R₀₀, R₁₀) = cos(pitch)·(cos(yaw),
/// sin(yaw)). Built from columns of R, `atan2` and `sqrt`, so the derivatives are exact;
/// they are singular at gimbal lock (cos(pitch) = 0), as every RPY extraction is.
fn rpy_angles(g: &mut ExprGraph, a: &[AnyExpr]) -> Option<AnyExpr> {
    let r = ro(a, 0)?;
    let column = |g: &mut ExprGraph, axis| {
        let e = g.const_vector(axis);
        g.rot_apply(r, e)
    };
    let (c0, c1, c2) = (
        column(g, nalgebra::Vector3::x()),
        column(g, nalgebra::Vector3::y()),
        column(g, nalgebra::Vector3::z()),
    );
    let (r00, r10, r20) = (g.coord_x(c0), g.coord_y(c0), g.coord_z(c0));
    let (r21, r22) = (g.coord_z(c1), g.coord_z(c2));
    let roll = g.atan2(r21, r22);
    let (a2, b2) = (g.mul(r00, r00), g.mul(r10, r10));
    let sum = g.add(a2, b2);
    let cos_pitch = g.sqrt(sum);
    let minus_r20 = g.neg(r20);
    let pitch = g.atan2(minus_r20, cos_pitch);
    let yaw = g.atan2(r10, r00);
    Some(g.vector(roll, pitch, yaw).into())
}

const X: (&str, Param) = ("x", Param::Is(S));
const Y: (&str, Param) = ("y", Param::Is(S));

/// Every built-in function, in the order of the reference table.
pub(crate) static BUILTINS: &[Builtin] = &[
    row(
        "sin",
        &[X],
        Returns::Is(S),
        |g, a| Some(g.sin(sc(a, 0)?).into()),
        "sine",
    ),
    row(
        "cos",
        &[X],
        Returns::Is(S),
        |g, a| Some(g.cos(sc(a, 0)?).into()),
        "cosine",
    ),
    row(
        "tan",
        &[X],
        Returns::Is(S),
        |g, a| Some(g.tan(sc(a, 0)?).into()),
        "tangent",
    ),
    row(
        "asin",
        &[X],
        Returns::Is(S),
        |g, a| Some(g.asin(sc(a, 0)?).into()),
        "arc sine",
    ),
    row(
        "acos",
        &[X],
        Returns::Is(S),
        |g, a| Some(g.acos(sc(a, 0)?).into()),
        "arc cosine",
    ),
    row(
        "exp",
        &[X],
        Returns::Is(S),
        |g, a| Some(g.exp(sc(a, 0)?).into()),
        "e^x",
    ),
    row(
        "log",
        &[X],
        Returns::Is(S),
        |g, a| Some(g.log(sc(a, 0)?).into()),
        "natural logarithm",
    ),
    row(
        "sqrt",
        &[X],
        Returns::Is(S),
        |g, a| Some(g.sqrt(sc(a, 0)?).into()),
        "square root",
    ),
    row(
        "abs",
        &[X],
        Returns::Is(S),
        |g, a| Some(g.abs(sc(a, 0)?).into()),
        "absolute value",
    ),
    row(
        "floor",
        &[X],
        Returns::Is(S),
        |g, a| {
            g.call(crate::expr::rounding::floor(), &[sc(a, 0)?])
                .map(Into::into)
        },
        "the largest integer ≤ x (zero derivative)",
    ),
    row(
        "ceil",
        &[X],
        Returns::Is(S),
        |g, a| {
            g.call(crate::expr::rounding::ceil(), &[sc(a, 0)?])
                .map(Into::into)
        },
        "the smallest integer ≥ x (zero derivative)",
    ),
    row(
        "round",
        &[X],
        Returns::Is(S),
        |g, a| {
            g.call(crate::expr::rounding::round(), &[sc(a, 0)?])
                .map(Into::into)
        },
        "the nearest integer, halves away from zero (zero derivative)",
    ),
    row(
        "sign",
        &[X],
        Returns::Is(S),
        |g, a| {
            g.call(crate::expr::rounding::sign(), &[sc(a, 0)?])
                .map(Into::into)
        },
        "−1, 0 or 1 (zero derivative)",
    ),
    row(
        "fmod",
        &[("a", Param::Is(S)), ("b", Param::Is(S))],
        Returns::Is(S),
        |g, a| {
            g.call(crate::expr::rounding::fmod(), &[sc(a, 0)?, sc(a, 1)?])
                .map(Into::into)
        },
        "a − b·trunc(a/b), the remainder with the sign of a (C's fmod)",
    ),
    row(
        "near_zero",
        &[X, ("tol", Param::Is(S))],
        Returns::Is(S),
        |g, a| {
            g.call(crate::expr::profiles::near_zero(), &[sc(a, 0)?, sc(a, 1)?])
                .map(Into::into)
        },
        "1 where |x| < tol, else −1, for conditional and monitors (zero derivative)",
    ),
    row(
        "trapezoid",
        &[
            ("t", Param::Is(S)),
            ("distance", Param::Is(S)),
            ("v_max", Param::Is(S)),
            ("a_max", Param::Is(S)),
        ],
        Returns::Is(S),
        |g, a| {
            let args = [sc(a, 0)?, sc(a, 1)?, sc(a, 2)?, sc(a, 3)?];
            g.call(crate::expr::profiles::trapezoid_profile(), &args)
                .map(Into::into)
        },
        "the position at time t of a rest-to-rest trapezoidal velocity profile over distance",
    ),
    row(
        "atan2",
        &[Y, X],
        Returns::Is(S),
        |g, a| Some(g.atan2(sc(a, 0)?, sc(a, 1)?).into()),
        "the angle of the point (x, y), in (−π, π]",
    ),
    row(
        "pow",
        &[X, Y],
        Returns::Is(S),
        |g, a| Some(g.pow(sc(a, 0)?, sc(a, 1)?).into()),
        "x^y",
    ),
    row(
        "min",
        &[("a", Param::Is(S)), ("b", Param::Is(S))],
        Returns::Is(S),
        |g, a| Some(g.min(sc(a, 0)?, sc(a, 1)?).into()),
        "the smaller of a and b",
    ),
    row(
        "max",
        &[("a", Param::Is(S)), ("b", Param::Is(S))],
        Returns::Is(S),
        |g, a| Some(g.max(sc(a, 0)?, sc(a, 1)?).into()),
        "the larger of a and b",
    ),
    row(
        "saturate",
        &[X, ("lower", Param::Is(S)), ("upper", Param::Is(S))],
        Returns::Is(S),
        |g, a| Some(g.saturate(sc(a, 0)?, sc(a, 1)?, sc(a, 2)?).into()),
        "x clamped to [lower, upper]",
    ),
    row(
        "conditional",
        &[
            ("c", Param::Is(S)),
            ("a", Param::Any),
            ("b", Param::SameAs(1)),
        ],
        Returns::SameAs(1),
        |g, a| g.conditional(sc(a, 0)?, *a.get(1)?, *a.get(2)?),
        "a where c ≥ 0, else b (any type, both the same)",
    ),
    row(
        "vector",
        &[X, Y, ("z", Param::Is(S))],
        Returns::Is(V),
        |g, a| Some(g.vector(sc(a, 0)?, sc(a, 1)?, sc(a, 2)?).into()),
        "the vector (x, y, z)",
    ),
    row(
        "coord_x",
        &[("v", Param::Is(V))],
        Returns::Is(S),
        |g, a| Some(g.coord_x(ve(a, 0)?).into()),
        "the x component",
    )
    .field("x"),
    row(
        "coord_y",
        &[("v", Param::Is(V))],
        Returns::Is(S),
        |g, a| Some(g.coord_y(ve(a, 0)?).into()),
        "the y component",
    )
    .field("y"),
    row(
        "coord_z",
        &[("v", Param::Is(V))],
        Returns::Is(S),
        |g, a| Some(g.coord_z(ve(a, 0)?).into()),
        "the z component",
    )
    .field("z"),
    row(
        "dot",
        &[("a", Param::Is(V)), ("b", Param::Is(V))],
        Returns::Is(S),
        |g, a| Some(g.dot(ve(a, 0)?, ve(a, 1)?).into()),
        "dot product",
    ),
    row(
        "cross",
        &[("a", Param::Is(V)), ("b", Param::Is(V))],
        Returns::Is(V),
        |g, a| Some(g.cross(ve(a, 0)?, ve(a, 1)?).into()),
        "cross product a × b",
    ),
    row(
        "norm",
        &[("v", Param::Is(V))],
        Returns::Is(S),
        |g, a| Some(g.norm(ve(a, 0)?).into()),
        "Euclidean length",
    )
    .converts("use v.x, v.y, v.z or norm(v)"),
    row(
        "rot_x",
        &[("angle", Param::Is(S))],
        Returns::Is(R),
        |g, a| Some(g.rot_x(sc(a, 0)?).into()),
        "rotation about the x axis",
    ),
    row(
        "rot_y",
        &[("angle", Param::Is(S))],
        Returns::Is(R),
        |g, a| Some(g.rot_y(sc(a, 0)?).into()),
        "rotation about the y axis",
    ),
    row(
        "rot_z",
        &[("angle", Param::Is(S))],
        Returns::Is(R),
        |g, a| Some(g.rot_z(sc(a, 0)?).into()),
        "rotation about the z axis",
    ),
    row(
        "rot_axis",
        &[("axis", Param::Is(V)), ("angle", Param::Is(S))],
        Returns::Is(R),
        |g, a| Some(g.rot_axis(ve(a, 0)?, sc(a, 1)?).into()),
        "rotation by angle about axis",
    ),
    row(
        "rpy",
        &[
            ("roll", Param::Is(S)),
            ("pitch", Param::Is(S)),
            ("yaw", Param::Is(S)),
        ],
        Returns::Is(R),
        |g, a| {
            // URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw)·Ry(pitch)·Rx(roll).
            let (rx, ry, rz) = (g.rot_x(sc(a, 0)?), g.rot_y(sc(a, 1)?), g.rot_z(sc(a, 2)?));
            let zy = g.rot_compose(rz, ry);
            Some(g.rot_compose(zy, rx).into())
        },
        "URDF's fixed-axis roll-pitch-yaw, Rz(yaw)·Ry(pitch)·Rx(roll)",
    ),
    row(
        "rpy_angles",
        &[("R", Param::Is(R))],
        Returns::Is(V),
        rpy_angles,
        "vector(roll, pitch, yaw) with R = rpy(roll, pitch, yaw), pitch in [−π/2, π/2]",
    ),
    row(
        "unit_x",
        &[("R", Param::Is(R))],
        Returns::Is(V),
        |g, a| rotated_axis(g, a, nalgebra::Vector3::x()),
        "the first column of R: the rotated x axis",
    ),
    row(
        "unit_y",
        &[("R", Param::Is(R))],
        Returns::Is(V),
        |g, a| rotated_axis(g, a, nalgebra::Vector3::y()),
        "the second column of R: the rotated y axis",
    ),
    row(
        "unit_z",
        &[("R", Param::Is(R))],
        Returns::Is(V),
        |g, a| rotated_axis(g, a, nalgebra::Vector3::z()),
        "the third column of R: the rotated z axis",
    ),
    row(
        "quaternion",
        &[X, Y, ("z", Param::Is(S)), ("w", Param::Is(S))],
        Returns::Is(R),
        |g, a| {
            Some(
                g.rot_quaternion(sc(a, 0)?, sc(a, 1)?, sc(a, 2)?, sc(a, 3)?)
                    .into(),
            )
        },
        "the rotation of the quaternion x i + y j + z k + w (normalized)",
    ),
    row(
        "rotvec",
        &[("R", Param::Is(R))],
        Returns::Is(V),
        |g, a| Some(g.rotvec(ro(a, 0)?).into()),
        "the equivalent axis-angle vector (log map)",
    )
    .converts("rotvec(R) is the rotation's equivalent axis-angle vector"),
    row(
        "from_rotvec",
        &[("v", Param::Is(V))],
        Returns::Is(R),
        |g, a| Some(g.rot_from_rotvec(ve(a, 0)?).into()),
        "the rotation of an axis-angle vector (exp map)",
    )
    .converts("from_rotvec(v) turns a rotation vector into a rotation"),
    row(
        "inverse",
        &[("R or F", Param::OneOf(&[R, F]))],
        Returns::SameAs(0),
        |g, a| match a.first()? {
            AnyExpr::Rotation(r) => Some(g.rot_inverse(*r).into()),
            AnyExpr::Frame(f) => Some(g.frame_inverse(*f).into()),
            _ => None,
        },
        "the inverse rotation or frame",
    )
    .misuse(S, "for 1/x write 1 / x"),
    row(
        "origin",
        &[("F", Param::Is(F))],
        Returns::Is(V),
        |g, a| Some(g.frame_origin(fr(a, 0)?).into()),
        "the frame's position",
    )
    .field("origin")
    .converts("origin(F) is the frame's position"),
    row(
        "rotation",
        &[("F", Param::Is(F))],
        Returns::Is(R),
        |g, a| Some(g.frame_rotation(fr(a, 0)?).into()),
        "the frame's orientation",
    )
    .field("rotation")
    .converts("rotation(F) is the frame's orientation"),
    row(
        "frame",
        &[("R", Param::Is(R)), ("p", Param::Is(V))],
        Returns::Is(F),
        |g, a| Some(g.frame(ro(a, 0)?, ve(a, 1)?).into()),
        "the frame with orientation R and origin p",
    ),
    row(
        "twist",
        &[("linear", Param::Is(V)), ("angular", Param::Is(V))],
        Returns::Is(T),
        |g, a| Some(g.twist(ve(a, 0)?, ve(a, 1)?).into()),
        "the twist of a linear and an angular velocity",
    ),
    row(
        "wrench",
        &[("force", Param::Is(V)), ("torque", Param::Is(V))],
        Returns::Is(W),
        |g, a| Some(g.wrench(ve(a, 0)?, ve(a, 1)?).into()),
        "the wrench of a force and a torque",
    ),
    row(
        "tool_weight",
        &[
            ("S", Param::Is(F)),
            ("M", Param::Is(S)),
            ("c", Param::Is(V)),
        ],
        Returns::Is(W),
        |g, a| Some(tool_weight(g, fr(a, 0)?, sc(a, 1)?, ve(a, 2)?).into()),
        "the weight of a tool of mass M (kg) with centre of mass c in S, as a sensor at S reads it",
    ),
    row(
        "linear",
        &[("t", Param::Is(T))],
        Returns::Is(V),
        |g, a| Some(g.twist_linear(tw(a, 0)?).into()),
        "the linear velocity of a twist",
    )
    .field("linear")
    .converts("use t.linear or t.angular"),
    row(
        "angular",
        &[("t", Param::Is(T))],
        Returns::Is(V),
        |g, a| Some(g.twist_angular(tw(a, 0)?).into()),
        "the angular velocity of a twist",
    )
    .field("angular"),
    row(
        "force",
        &[("w", Param::Is(W))],
        Returns::Is(V),
        |g, a| Some(g.wrench_force(wr(a, 0)?).into()),
        "the force of a wrench",
    )
    .field("force")
    .converts("use w.force or w.torque"),
    row(
        "torque",
        &[("w", Param::Is(W))],
        Returns::Is(V),
        |g, a| Some(g.wrench_torque(wr(a, 0)?).into()),
        "the torque of a wrench",
    )
    .field("torque"),
    row(
        "ref_point",
        &[
            ("twist or wrench", Param::OneOf(&[T, W])),
            ("d", Param::Is(V)),
        ],
        Returns::SameAs(0),
        |g, a| {
            let d = ve(a, 1)?;
            match a.first()? {
                AnyExpr::Twist(t) => Some(g.twist_ref_point(*t, d).into()),
                AnyExpr::Wrench(w) => Some(g.wrench_ref_point(*w, d).into()),
                _ => None,
            }
        },
        "the twist or wrench with its reference point moved by d (v + ω × d, m + f × d)",
    ),
    row(
        "make_constant",
        &[("e", Param::Any)],
        Returns::SameAs(0),
        |g, a| Some(g.make_constant(*a.first()?)),
        "the value now, with zero derivative",
    ),
    row(
        "initial_value",
        &[("e", Param::Any)],
        Returns::SameAs(0),
        |g, a| Some(g.initial_value(*a.first()?)),
        "the value at the first tick, held",
    ),
];

/// The wrench gravity exerts on a tool of mass `mass` with centre of mass `com` (in `sensor`
/// axes), in `sensor` axes about its origin, as a force/torque sensor at `sensor` reads it:
/// f_g = R_sᵀ (0, 0, −M g), m_g = c × f_g (g = [`crate::task::environment::GRAVITY`], along −z of the
/// base). The wrench constraint's `tool` clause subtracts exactly this.
pub(crate) fn tool_weight(g: &mut ExprGraph, sensor: Frame, mass: Scalar, com: Vector) -> Wrench {
    let r_s = g.frame_rotation(sensor);
    let r_s_inv = g.rot_inverse(r_s);
    let down = g.const_vector(nalgebra::Vector3::new(
        0.0,
        0.0,
        -crate::task::environment::GRAVITY,
    ));
    let weight = g.vscale(mass, down);
    let f_g = g.rot_apply(r_s_inv, weight);
    let m_g = g.cross(com, f_g);
    g.wrench(f_g, m_g)
}

/// The built-in called `name`.
pub(crate) fn find(name: &str) -> Option<&'static Builtin> {
    BUILTINS.iter().find(|b| b.name == name)
}

/// eTaSL's (KDL expression graph's) names for what tasl spells otherwise, and the help to
/// show when a task uses one: an eTaSL user's first habit.
const ETASL_NAMES: &[(&str, &str)] = &[
    ("maximum", "eTaSL's `maximum(a, b)` is `max(a, b)` in tasl"),
    ("minimum", "eTaSL's `minimum(a, b)` is `min(a, b)` in tasl"),
    ("getRotVec", "eTaSL's `getRotVec(R)` is `rotvec(R)` in tasl (the axis-angle vector)"),
    (
        "getRPY",
        "eTaSL's `getRPY(R)` is `rpy_angles(R)` in tasl (roll, pitch, yaw with R = rpy(roll, pitch, yaw))",
    ),
    ("inv", "eTaSL's `inv(T)` is `inverse(T)` in tasl"),
    ("make_vector", "eTaSL's `make_vector(x, y, z)` is `vector(x, y, z)` in tasl"),
    ("make_frame", "eTaSL's `make_frame(R, p)` is `frame(R, p)` in tasl"),
    ("make_twist", "eTaSL's `make_twist(v, w)` is `twist(v, w)` in tasl"),
    ("make_wrench", "eTaSL's `make_wrench(f, m)` is `wrench(f, m)` in tasl"),
    ("constant", "eTaSL's `constant(x)` is just `x` in tasl; `make_constant(e)` freezes an expression's derivative"),
    ("rot", "eTaSL's `rot(axis, angle)` is `rot_axis(axis, angle)` in tasl"),
    ("translate_x", "tasl writes a translation as `frame(rot_x(0), vector(x, 0, 0))`"),
    ("translate_y", "tasl writes a translation as `frame(rot_x(0), vector(0, y, 0))`"),
    ("translate_z", "tasl writes a translation as `frame(rot_x(0), vector(0, 0, z))`"),
    ("time", "`time` is a variable in tasl, not a function: write `time`"),
];

/// The help for `name` if it is one of eTaSL's names for a tasl built-in.
pub(crate) fn etasl_name(name: &str) -> Option<&'static str> {
    ETASL_NAMES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, help)| *help)
}

/// The names of every built-in, for suggestions.
pub(crate) fn names() -> impl Iterator<Item = &'static str> {
    BUILTINS.iter().map(|b| b.name)
}

/// The built-in written as `.field` on a value of type `ty`.
pub(crate) fn field(ty: Type, field: &str) -> Option<&'static Builtin> {
    BUILTINS
        .iter()
        .find(|b| b.field == Some(field) && b.params.len() == 1 && b.params[0].1 == Param::Is(ty))
}

/// The field other libraries (KDL, eTaSL, ROS) call `field` on a value of type `ty`: a frame's
/// `position`/`translation`/`p` is tasl's `origin`, its `M` or `orientation` the `rotation`.
/// Edit distance alone would pick `rotation` for `position`.
pub(crate) fn field_synonym(ty: Type, field: &str) -> Option<&'static str> {
    match (ty, field) {
        (F, "position" | "translation" | "p" | "pos") => Some("origin"),
        (F, "M" | "orientation" | "rot") => Some("rotation"),
        _ => None,
    }
}

/// The fields of a value of type `ty`, in table order.
pub(crate) fn fields(ty: Type) -> Vec<&'static str> {
    BUILTINS
        .iter()
        .filter(|b| b.params.len() == 1 && b.params[0].1 == Param::Is(ty))
        .filter_map(|b| b.field)
        .collect()
}

/// How to get a `want` from a `have`, if one built-in does it and says how.
pub(crate) fn conversion_hint(have: Type, want: Type) -> Option<&'static str> {
    BUILTINS
        .iter()
        .find(|b| {
            b.converts.is_some()
                && b.params.len() == 1
                && b.params[0].1 == Param::Is(have)
                && b.returns == Returns::Is(want)
        })
        .and_then(|b| b.converts)
}

fn same_as(i: usize, arity: usize) -> String {
    if arity == 1 {
        "same as its argument".into()
    } else {
        format!("same as argument {}", i + 1)
    }
}

fn param_text(p: Param, params: &[(&str, Param)]) -> String {
    match p {
        Param::Is(t) => t.to_string(),
        Param::Any => "any".into(),
        Param::OneOf(ts) => ts
            .iter()
            .map(|t| t.to_string())
            .collect::<Vec<_>>()
            .join(" or "),
        Param::SameAs(i) => same_as(i, params.len()),
    }
}

/// The reference table of built-ins, as it stands in docs/language.md.
pub fn builtins_markdown() -> String {
    let mut out = String::from("| Function | Arguments | Result | Meaning |\n|---|---|---|---|\n");
    for b in BUILTINS {
        let args: Vec<String> = b
            .params
            .iter()
            .map(|&(_, p)| param_text(p, b.params))
            .collect();
        let result = match b.returns {
            Returns::Is(t) => t.to_string(),
            Returns::SameAs(i) => same_as(i, b.params.len()),
        };
        let mut doc = b.doc.to_string();
        if let Some(f) = b.field {
            doc.push_str(&format!("; also `{}.{f}`", b.params[0].0));
        }
        out.push_str(&format!(
            "| `{}` | {} | {} | {} |\n",
            b.signature(),
            args.join(", "),
            result,
            doc
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique() {
        for (i, b) in BUILTINS.iter().enumerate() {
            assert!(
                BUILTINS[..i].iter().all(|c| c.name != b.name),
                "{} twice",
                b.name
            );
        }
    }

    #[test]
    fn same_as_refers_to_an_earlier_argument() {
        for b in BUILTINS {
            for (i, p) in b.params.iter().enumerate() {
                if let Param::SameAs(j) = p.1 {
                    assert!(j < i, "{}", b.name);
                }
            }
            if let Returns::SameAs(j) = b.returns {
                assert!(j < b.params.len(), "{}", b.name);
            }
        }
    }

    /// A constant of type `ty` in `g`.
    fn sample(g: &mut ExprGraph, ty: Type) -> AnyExpr {
        let s = g.constant(0.3);
        let v = g.vector(s, s, s);
        let r = g.rot_x(s);
        match ty {
            Type::Scalar => s.into(),
            Type::Vector => v.into(),
            Type::Rotation => r.into(),
            Type::Frame => g.frame(r, v).into(),
            Type::Twist => g.twist(v, v).into(),
            Type::Wrench => g.wrench(v, v).into(),
        }
    }

    /// Every builder accepts every argument type its signature lets through, and returns the
    /// type the signature promises.
    #[test]
    fn builders_match_their_signatures() {
        let all = [S, V, R, F, T, W];
        for b in BUILTINS {
            // Each choice for the first argument that accepts several types.
            let first: Vec<Type> = match b.params[0].1 {
                Param::Is(t) => vec![t],
                Param::Any | Param::SameAs(_) => all.to_vec(),
                Param::OneOf(ts) => ts.to_vec(),
            };
            for t0 in first {
                let mut g = ExprGraph::new();
                let mut types = vec![t0];
                for &(_, p) in &b.params[1..] {
                    types.push(match p {
                        Param::Is(t) => t,
                        Param::Any => S,
                        Param::OneOf(ts) => ts[0],
                        Param::SameAs(j) => types[j],
                    });
                }
                let args: Vec<AnyExpr> = types.iter().map(|&t| sample(&mut g, t)).collect();
                let r = (b.build)(&mut g, &args)
                    .unwrap_or_else(|| panic!("{} refuses {types:?}", b.name));
                let want = match b.returns {
                    Returns::Is(t) => t,
                    Returns::SameAs(j) => types[j],
                };
                assert_eq!(r.ty(), want, "{} on {types:?}", b.name);
            }
        }
    }

    #[test]
    fn fields_have_one_argument() {
        for b in BUILTINS.iter().filter(|b| b.field.is_some()) {
            assert_eq!(b.params.len(), 1, "{}", b.name);
            assert!(matches!(b.params[0].1, Param::Is(_)), "{}", b.name);
        }
    }
}

#[cfg(test)]
mod etasl_names {
    use super::{etasl_name, find, ETASL_NAMES};

    /// Every hint that names a tasl function (`… is \`name(…\``) names one that exists, and no
    /// eTaSL name shadows a tasl built-in.
    #[test]
    fn hints_point_at_existing_builtins() {
        for (etasl, help) in ETASL_NAMES {
            assert!(find(etasl).is_none(), "`{etasl}` is a tasl built-in");
            assert_eq!(etasl_name(etasl), Some(*help));
            if let Some(rest) = help.split(" is `").nth(1) {
                let name = rest.split('(').next().unwrap();
                if rest.contains('(') && !name.contains(' ') && name != "x" {
                    assert!(find(name).is_some(), "`{etasl}` points at `{name}`");
                }
            }
        }
    }
}
