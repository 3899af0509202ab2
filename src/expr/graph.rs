//! The expression arena: nodes, typed handles and the builder operations.
//!
//! Every operation is hash-consed: building the same operation on the same operands twice
//! returns the same node, so a sub-expression shared by several constraints is evaluated once
//! per tick.

use super::node::{Node, NodeLayout};
use super::ops::Op;
use super::value::{Type, Value};
use std::collections::HashMap;
use std::fmt;
use std::sync::Arc;

/// Index of a node in an [`ExprGraph`].
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ExprId(pub(crate) u32);

impl ExprId {
    /// The node's position in the arena.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// A variable of the task: one Jacobian column and one entry of the QP's decision vector.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct VarId(pub u32);

impl VarId {
    /// The variable's column.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// An input channel: a value set from outside before each tick.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct InputId(pub u32);

impl InputId {
    /// The channel's position.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

macro_rules! handle {
    ($(#[$doc:meta] $name:ident => $ty:ident),* $(,)?) => {$(
        #[$doc]
        #[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
        pub struct $name(pub(crate) ExprId);
        impl $name {
            /// The underlying node.
            pub fn id(self) -> ExprId { self.0 }
        }
        impl From<$name> for AnyExpr {
            fn from(e: $name) -> AnyExpr { AnyExpr::$name(e) }
        }
    )*};
}

handle! {
    /// A scalar-valued expression.
    Scalar => Scalar,
    /// A vector-valued expression.
    Vector => Vector,
    /// A rotation-valued expression.
    Rotation => Rotation,
    /// A frame-valued expression.
    Frame => Frame,
    /// A twist-valued expression.
    Twist => Twist,
    /// A wrench-valued expression.
    Wrench => Wrench,
}

/// An expression of any type.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum AnyExpr {
    /// See [`Scalar`].
    Scalar(Scalar),
    /// See [`Vector`].
    Vector(Vector),
    /// See [`Rotation`].
    Rotation(Rotation),
    /// See [`Frame`].
    Frame(Frame),
    /// See [`Twist`].
    Twist(Twist),
    /// See [`Wrench`].
    Wrench(Wrench),
}

impl AnyExpr {
    /// The expression's type.
    pub fn ty(&self) -> Type {
        match self {
            AnyExpr::Scalar(_) => Type::Scalar,
            AnyExpr::Vector(_) => Type::Vector,
            AnyExpr::Rotation(_) => Type::Rotation,
            AnyExpr::Frame(_) => Type::Frame,
            AnyExpr::Twist(_) => Type::Twist,
            AnyExpr::Wrench(_) => Type::Wrench,
        }
    }

    /// The underlying node.
    pub fn id(&self) -> ExprId {
        match self {
            AnyExpr::Scalar(e) => e.0,
            AnyExpr::Vector(e) => e.0,
            AnyExpr::Rotation(e) => e.0,
            AnyExpr::Frame(e) => e.0,
            AnyExpr::Twist(e) => e.0,
            AnyExpr::Wrench(e) => e.0,
        }
    }

    /// Wraps a node of a known type.
    pub(crate) fn from_id(ty: Type, id: ExprId) -> AnyExpr {
        match ty {
            Type::Scalar => AnyExpr::Scalar(Scalar(id)),
            Type::Vector => AnyExpr::Vector(Vector(id)),
            Type::Rotation => AnyExpr::Rotation(Rotation(id)),
            Type::Frame => AnyExpr::Frame(Frame(id)),
            Type::Twist => AnyExpr::Twist(Twist(id)),
            Type::Wrench => AnyExpr::Wrench(Wrench(id)),
        }
    }

    /// The scalar, if this is one.
    pub fn as_scalar(&self) -> Option<Scalar> {
        match self {
            AnyExpr::Scalar(s) => Some(*s),
            _ => None,
        }
    }
}

/// Whether a variable is a robot joint or a feature variable.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum VarKind {
    /// A robot joint coordinate q.
    Joint,
    /// A feature variable χ_f (task-space coordinate, path parameter, latent variable, …).
    Feature,
}

/// Everything the engine knows about a variable.
#[derive(Clone, Debug, PartialEq)]
pub struct VarInfo {
    /// Name, unique within the task (the checker enforces it).
    pub name: String,
    /// Joint or feature.
    pub kind: VarKind,
    /// Initial position.
    pub initial: f64,
    /// Regularization weight on this variable's velocity; `None` uses the controller default.
    pub weight: Option<f64>,
    /// Position limits (joints from the URDF).
    pub position_limits: Option<(f64, f64)>,
    /// Symmetric velocity limit (joints from the URDF).
    pub velocity_limit: Option<f64>,
}

impl VarInfo {
    /// A variable with no limits and the default weight.
    pub fn new(name: impl Into<String>, kind: VarKind, initial: f64) -> VarInfo {
        VarInfo {
            name: name.into(),
            kind,
            initial,
            weight: None,
            position_limits: None,
            velocity_limit: None,
        }
    }
}

/// A smooth scalar function of scalar arguments supplied from outside the engine (learned-model
/// generators, splines, sensor models). Its derivatives flow through the forward pass.
pub trait ScalarFunction: Send + Sync + fmt::Debug {
    /// Name used in diagnostics and debug output.
    fn name(&self) -> &str;
    /// Number of arguments.
    fn arity(&self) -> usize;
    /// Value at `args`; writes ∂f/∂args\[i\] into `grad[i]` (`grad.len() == arity`).
    fn eval(&self, args: &[f64], grad: &mut [f64]) -> f64;
}

/// An input channel's declaration.
#[derive(Clone, Debug)]
pub struct InputInfo {
    /// Name.
    pub name: String,
    /// Value used until the first `set_input`.
    pub default: Value,
    /// The node that reads the channel.
    pub node: ExprId,
    /// Variables the channel's Jacobian may depend on (set with `set_input_jacobian`).
    pub jacobian_vars: Vec<VarId>,
    /// Whether the channel has a partial time derivative.
    pub has_time_derivative: bool,
}

/// One node of the arena: its operation, type and the range of its operands.
#[derive(Clone, Debug)]
pub(crate) struct Entry {
    pub(crate) op: Op,
    pub(crate) ty: Type,
    pub(crate) first: u32,
    pub(crate) count: u32,
}

/// A registered user node with the flat layout of its inputs and outputs.
#[derive(Clone, Debug)]
pub(crate) struct UserNode {
    pub(crate) node: Arc<dyn Node>,
    pub(crate) layout: NodeLayout,
}

/// One arena of hash-consed expression nodes, with the task's variables and input channels.
#[derive(Clone, Debug, Default)]
pub struct ExprGraph {
    pub(crate) nodes: Vec<Entry>,
    /// Every node's operands, concatenated in node order.
    operands: Vec<ExprId>,
    index: HashMap<(Op, Type, Box<[ExprId]>), ExprId>,
    pub(crate) variables: Vec<VarInfo>,
    pub(crate) var_nodes: Vec<ExprId>,
    pub(crate) inputs: Vec<InputInfo>,
    pub(crate) functions: Vec<Arc<dyn ScalarFunction>>,
    pub(crate) user_nodes: Vec<UserNode>,
    /// Event names of the [`latched_on`](Self::latched_on) nodes, indexed by their operand.
    pub(crate) latch_events: Vec<String>,
}

pub(crate) fn bits(v: &[f64]) -> Box<[u64]> {
    // -0.0 and 0.0 are one constant.
    v.iter()
        .map(|x| if *x == 0.0 { 0 } else { x.to_bits() })
        .collect()
}

impl ExprGraph {
    /// An empty graph.
    pub fn new() -> ExprGraph {
        ExprGraph::default()
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True when the graph has no nodes.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The type of a node.
    pub fn type_of(&self, id: ExprId) -> Type {
        self.nodes[id.index()].ty
    }

    /// The node as an expression of its own type.
    pub fn any(&self, id: ExprId) -> AnyExpr {
        AnyExpr::from_id(self.type_of(id), id)
    }

    /// The node of `op` on `operands`, of type `ty`: an existing one if the same operation
    /// was built on the same operands before (hash-consing), else a new one.
    pub(crate) fn push(&mut self, op: Op, ty: Type, operands: &[ExprId]) -> ExprId {
        let key = (op, ty, Box::<[ExprId]>::from(operands));
        if let Some(id) = self.index.get(&key) {
            return *id;
        }
        let id = ExprId(self.nodes.len() as u32);
        self.nodes.push(Entry {
            op: key.0.clone(),
            ty,
            first: self.operands.len() as u32,
            count: operands.len() as u32,
        });
        self.operands.extend_from_slice(operands);
        self.index.insert(key, id);
        id
    }

    /// The operands of a node, in the order its operation reads them.
    pub(crate) fn operands(&self, id: ExprId) -> &[ExprId] {
        let e = &self.nodes[id.index()];
        &self.operands[e.first as usize..(e.first + e.count) as usize]
    }

    pub(crate) fn s(&mut self, op: Op, operands: &[ExprId]) -> Scalar {
        Scalar(self.push(op, Type::Scalar, operands))
    }
    pub(crate) fn v(&mut self, op: Op, operands: &[ExprId]) -> Vector {
        Vector(self.push(op, Type::Vector, operands))
    }
    pub(crate) fn r(&mut self, op: Op, operands: &[ExprId]) -> Rotation {
        Rotation(self.push(op, Type::Rotation, operands))
    }
    pub(crate) fn f(&mut self, op: Op, operands: &[ExprId]) -> Frame {
        Frame(self.push(op, Type::Frame, operands))
    }

    // ----- derived helpers used by the compiler -------------------------------------------

    /// The scalar rows of an error expression: a scalar itself; a vector's components; the
    /// rotation vector of a rotation; a frame's origin then its rotation vector; the six
    /// components of a twist or wrench.
    pub fn error_rows(&mut self, e: AnyExpr) -> Vec<Scalar> {
        let vec3 = |g: &mut ExprGraph, v: Vector| (0..3).map(|i| g.coord(v, i)).collect::<Vec<_>>();
        match e {
            AnyExpr::Scalar(s) => vec![s],
            AnyExpr::Vector(v) => vec3(self, v),
            AnyExpr::Rotation(r) => {
                let v = self.rotvec(r);
                vec3(self, v)
            }
            AnyExpr::Frame(f) => {
                let p = self.frame_origin(f);
                let r = self.frame_rotation(f);
                let phi = self.rotvec(r);
                let mut rows = vec3(self, p);
                rows.extend(vec3(self, phi));
                rows
            }
            AnyExpr::Twist(t) => {
                let (a, b) = (self.twist_linear(t), self.twist_angular(t));
                let mut rows = vec3(self, a);
                rows.extend(vec3(self, b));
                rows
            }
            AnyExpr::Wrench(w) => {
                let (a, b) = (self.wrench_force(w), self.wrench_torque(w));
                let mut rows = vec3(self, a);
                rows.extend(vec3(self, b));
                rows
            }
        }
    }

    /// The scalar rows of [`error_rows`](Self::error_rows) as components of fewer nodes:
    /// row `k` is component `c` of expression `e` for the `k`-th `(e, c)` (a scalar's own
    /// value, a vector's coordinates, a twist's or wrench's six numbers). The values and
    /// derivatives are those of the rows, without a node per coordinate.
    pub(crate) fn error_components(&mut self, e: AnyExpr) -> Vec<(AnyExpr, usize)> {
        let vec3 = |v: Vector| (0..3).map(move |k| (AnyExpr::Vector(v), k));
        match e {
            AnyExpr::Scalar(_) => vec![(e, 0)],
            AnyExpr::Vector(v) => vec3(v).collect(),
            AnyExpr::Rotation(r) => vec3(self.rotvec(r)).collect(),
            AnyExpr::Frame(f) => {
                let p = self.frame_origin(f);
                let r = self.frame_rotation(f);
                let phi = self.rotvec(r);
                vec3(p).chain(vec3(phi)).collect()
            }
            AnyExpr::Twist(_) | AnyExpr::Wrench(_) => (0..6).map(|k| (e, k)).collect(),
        }
    }

    /// The rows of `error_rows(difference(a, b))` as components of nodes, like
    /// [`error_components`](Self::error_components): for two frames one node computes all six
    /// (origin difference, rotation vector of `R_a R_bᵀ`), exactly as the separate nodes
    /// would. Returns `None` when the types differ.
    pub fn difference_components(
        &mut self,
        a: AnyExpr,
        b: AnyExpr,
    ) -> Option<Vec<(AnyExpr, usize)>> {
        if let (AnyExpr::Frame(fa), AnyExpr::Frame(fb)) = (a, b) {
            let e = self.pose_error(fa, fb);
            return Some((0..6).map(|k| (AnyExpr::Twist(e), k)).collect());
        }
        let d = self.difference(a, b)?;
        Some(self.error_components(d))
    }

    /// The difference `a ⊖ b` of two expressions of the same type, as an expression whose
    /// [`error_rows`](Self::error_rows) vanish when `a = b`: a − b for scalars, vectors, twists
    /// and wrenches; `a ∘ b⁻¹` for rotations; for frames the origin difference with the rotation
    /// `R_a R_bᵀ`. Returns `None` when the types differ.
    pub fn difference(&mut self, a: AnyExpr, b: AnyExpr) -> Option<AnyExpr> {
        Some(match (a, b) {
            (AnyExpr::Scalar(a), AnyExpr::Scalar(b)) => self.sub(a, b).into(),
            (AnyExpr::Vector(a), AnyExpr::Vector(b)) => self.vsub(a, b).into(),
            (AnyExpr::Rotation(a), AnyExpr::Rotation(b)) => {
                let bi = self.rot_inverse(b);
                self.rot_compose(a, bi).into()
            }
            (AnyExpr::Frame(a), AnyExpr::Frame(b)) => {
                let (pa, pb) = (self.frame_origin(a), self.frame_origin(b));
                let (ra, rb) = (self.frame_rotation(a), self.frame_rotation(b));
                let p = self.vsub(pa, pb);
                let rbi = self.rot_inverse(rb);
                let r = self.rot_compose(ra, rbi);
                self.frame(r, p).into()
            }
            (AnyExpr::Twist(a), AnyExpr::Twist(b)) => {
                let (la, lb) = (self.twist_linear(a), self.twist_linear(b));
                let (wa, wb) = (self.twist_angular(a), self.twist_angular(b));
                let (l, w) = (self.vsub(la, lb), self.vsub(wa, wb));
                self.twist(l, w).into()
            }
            (AnyExpr::Wrench(a), AnyExpr::Wrench(b)) => {
                let (fa, fb) = (self.wrench_force(a), self.wrench_force(b));
                let (ma, mb) = (self.wrench_torque(a), self.wrench_torque(b));
                let (f, m) = (self.vsub(fa, fb), self.vsub(ma, mb));
                self.wrench(f, m).into()
            }
            _ => return None,
        })
    }
}
