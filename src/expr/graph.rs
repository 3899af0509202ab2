//! The expression arena: nodes, typed handles and the builder operations.
//!
//! Every operation is hash-consed: building the same operation on the same operands twice
//! returns the same node, so a sub-expression shared by several constraints is evaluated once
//! per tick.

use super::node::{Node, NodeError, NodeLayout};
use super::value::{Type, Value};
use nalgebra::Vector3;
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

/// Operations. An operation holds only its non-node parameters; its operands (other nodes)
/// are stored uniformly in [`ExprGraph::operands`], in the order the evaluator reads them, and
/// always have smaller indices than the node itself. So adding an operation takes a variant
/// here, its arm in the evaluator and its builder method; the operand walk and the derivative
/// columns are derived from the operand list.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Op {
    Const(Box<[u64]>),
    Var(VarId),
    Time,
    Input(InputId),
    // scalars
    Add,
    Sub,
    Mul,
    Div,
    Pow,
    Atan2,
    Min,
    Max,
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
    /// Operands: x, lo, hi.
    Saturate,
    /// Operands: condition, then, else.
    Conditional,
    /// A registered [`ScalarFunction`]; operands: its arguments.
    Call(u32),
    // vectors
    Vector,
    Coord(u8),
    VAdd,
    VSub,
    VNeg,
    /// Operands: scale, vector.
    VScale,
    Dot,
    Cross,
    Norm,
    // rotations
    /// A rotation about a constant unit axis (its bits); operand: the angle.
    RotAxisConst([u64; 3]),
    /// Operands: x, y, z, w.
    RotQuaternion,
    RotFromRotvec,
    Rotvec,
    RotCompose,
    RotInverse,
    /// Operands: rotation, vector.
    RotApply,
    // frames
    /// Operands: rotation, origin.
    Frame,
    Origin,
    FrameRotation,
    FrameCompose,
    FrameInverse,
    /// Operands: frame, point.
    FrameApply,
    /// `F ∘ (R(axis, θ), 0)`: a frame turned about a constant unit axis (its bits) of its own,
    /// through its origin, as a revolute joint turns its child; operands: the frame, θ.
    FrameRotAxis([u64; 3]),
    // twists and wrenches share the 6-number layout
    Pair,
    First,
    Second,
    /// Operands: twist, displacement.
    TwistRefPoint,
    /// Operands: wrench, displacement.
    WrenchRefPoint,
    /// Operands: rotation, twist or wrench.
    Rotate6,
    /// The pose error of frame `a` against frame `b`: `(p_a − p_b, log(R_a R_bᵀ))`, six
    /// numbers, the rows of `error_rows(difference(a, b))` in one node; operands: a, b.
    PoseError,
    // user nodes
    /// One evaluation of the registered [`Node`] at this index; operands: its inputs. Its
    /// storage holds every output, concatenated (see [`NodeLayout`]).
    Node(u32),
    /// Output `index` of the [`Op::Node`] that is the only operand.
    Output(u16),
    // time-behaviour
    MakeConstant,
    InitialValue,
    /// Like [`Op::InitialValue`], and taken again at the next evaluation after each firing of
    /// the event at this index of [`ExprGraph::latch_events`] (a tare on command).
    LatchOn(u32),
}

impl Op {
    /// The operands whose derivatives flow into this node's derivative: all of them, except
    /// where the operation says otherwise. Leaves (variables, time, inputs) have no operands
    /// and their own columns, set by the evaluator.
    pub(crate) fn differentiated<'a>(&self, operands: &'a [ExprId]) -> &'a [ExprId] {
        match self {
            // The condition only selects a branch (it may also be a branch itself).
            Op::Conditional => &operands[1..],
            Op::MakeConstant | Op::InitialValue | Op::LatchOn(_) => &[],
            _ => operands,
        }
    }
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
    /// Event names of the [`Op::LatchOn`] nodes, indexed by their operand.
    latch_events: Vec<String>,
}

fn bits(v: &[f64]) -> Box<[u64]> {
    // -0.0 and 0.0 are one constant.
    v.iter()
        .map(|x| if *x == 0.0 { 0 } else { x.to_bits() })
        .collect()
}

impl ExprGraph {
    /// The user nodes of the graph, each once (a node used by several calls is shared), so a
    /// caller can collect their [`Node::warnings`] after a run.
    pub fn user_node_objects(&self) -> Vec<Arc<dyn Node>> {
        let mut out: Vec<Arc<dyn Node>> = Vec::new();
        for u in &self.user_nodes {
            if !out.iter().any(|n| Arc::ptr_eq(n, &u.node)) {
                out.push(u.node.clone());
            }
        }
        out
    }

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

    fn push(&mut self, op: Op, ty: Type, operands: &[ExprId]) -> ExprId {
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

    fn s(&mut self, op: Op, operands: &[ExprId]) -> Scalar {
        Scalar(self.push(op, Type::Scalar, operands))
    }
    fn v(&mut self, op: Op, operands: &[ExprId]) -> Vector {
        Vector(self.push(op, Type::Vector, operands))
    }
    fn r(&mut self, op: Op, operands: &[ExprId]) -> Rotation {
        Rotation(self.push(op, Type::Rotation, operands))
    }
    fn f(&mut self, op: Op, operands: &[ExprId]) -> Frame {
        Frame(self.push(op, Type::Frame, operands))
    }

    // ----- leaves -------------------------------------------------------------------------

    /// Declares a variable and returns its column and its expression.
    pub fn add_variable(&mut self, info: VarInfo) -> (VarId, Scalar) {
        let var = VarId(self.variables.len() as u32);
        self.variables.push(info);
        let id = self.push(Op::Var(var), Type::Scalar, &[]);
        self.var_nodes.push(id);
        (var, Scalar(id))
    }

    /// The task's variables, in column order.
    pub fn variables(&self) -> &[VarInfo] {
        &self.variables
    }

    /// Mutable access to a variable's declaration.
    pub fn variable_info_mut(&mut self, v: VarId) -> &mut VarInfo {
        &mut self.variables[v.index()]
    }

    /// The expression of a declared variable.
    pub fn variable(&self, v: VarId) -> Scalar {
        Scalar(self.var_nodes[v.index()])
    }

    /// Finds a variable by name.
    pub fn find_variable(&self, name: &str) -> Option<VarId> {
        self.variables
            .iter()
            .position(|v| v.name == name)
            .map(|i| VarId(i as u32))
    }

    /// The time variable t.
    pub fn time(&mut self) -> Scalar {
        self.s(Op::Time, &[])
    }

    /// A scalar constant.
    pub fn constant(&mut self, v: f64) -> Scalar {
        self.s(Op::Const(bits(&[v])), &[])
    }

    /// A constant of any type.
    pub fn constant_value(&mut self, v: &Value) -> AnyExpr {
        let id = self.push(Op::Const(bits(&v.to_flat())), v.ty(), &[]);
        AnyExpr::from_id(v.ty(), id)
    }

    /// A constant vector.
    pub fn const_vector(&mut self, v: Vector3<f64>) -> Vector {
        Vector(self.push(Op::Const(bits(v.as_slice())), Type::Vector, &[]))
    }

    /// A constant rotation matrix (not checked for orthonormality).
    pub fn const_rotation(&mut self, r: nalgebra::Matrix3<f64>) -> Rotation {
        Rotation(self.push(Op::Const(bits(r.as_slice())), Type::Rotation, &[]))
    }

    /// A constant frame.
    pub fn const_frame(&mut self, iso: &nalgebra::Isometry3<f64>) -> Frame {
        let v = Value::Frame {
            rotation: *iso.rotation.to_rotation_matrix().matrix(),
            origin: iso.translation.vector,
        };
        Frame(self.push(Op::Const(bits(&v.to_flat())), Type::Frame, &[]))
    }

    /// An input channel with no Jacobian (a measurement or a reference streamed in).
    pub fn input(&mut self, name: &str, default: Value) -> (InputId, AnyExpr) {
        self.input_with_jacobian(name, default, &[], false)
    }

    /// An input channel whose Jacobian with respect to `vars` (and time derivative, if
    /// `time`) is set from outside each tick.
    pub fn input_with_jacobian(
        &mut self,
        name: &str,
        default: Value,
        vars: &[VarId],
        time: bool,
    ) -> (InputId, AnyExpr) {
        let input = InputId(self.inputs.len() as u32);
        let ty = default.ty();
        let node = self.push(Op::Input(input), ty, &[]);
        self.inputs.push(InputInfo {
            name: name.to_string(),
            default,
            node,
            jacobian_vars: vars.to_vec(),
            has_time_derivative: time,
        });
        (input, AnyExpr::from_id(ty, node))
    }

    /// The declared input channels.
    pub fn inputs(&self) -> &[InputInfo] {
        &self.inputs
    }

    // ----- scalars ------------------------------------------------------------------------

    /// a + b
    pub fn add(&mut self, a: Scalar, b: Scalar) -> Scalar {
        let (a, b) = if a.0 <= b.0 { (a, b) } else { (b, a) };
        self.s(Op::Add, &[a.0, b.0])
    }
    /// a − b
    pub fn sub(&mut self, a: Scalar, b: Scalar) -> Scalar {
        self.s(Op::Sub, &[a.0, b.0])
    }
    /// a · b
    pub fn mul(&mut self, a: Scalar, b: Scalar) -> Scalar {
        let (a, b) = if a.0 <= b.0 { (a, b) } else { (b, a) };
        self.s(Op::Mul, &[a.0, b.0])
    }
    /// a / b
    pub fn div(&mut self, a: Scalar, b: Scalar) -> Scalar {
        self.s(Op::Div, &[a.0, b.0])
    }
    /// a ^ b
    pub fn pow(&mut self, a: Scalar, b: Scalar) -> Scalar {
        self.s(Op::Pow, &[a.0, b.0])
    }
    /// atan2(y, x)
    pub fn atan2(&mut self, y: Scalar, x: Scalar) -> Scalar {
        self.s(Op::Atan2, &[y.0, x.0])
    }
    /// min(a, b)
    pub fn min(&mut self, a: Scalar, b: Scalar) -> Scalar {
        self.s(Op::Min, &[a.0, b.0])
    }
    /// max(a, b)
    pub fn max(&mut self, a: Scalar, b: Scalar) -> Scalar {
        self.s(Op::Max, &[a.0, b.0])
    }
    /// −a
    pub fn neg(&mut self, a: Scalar) -> Scalar {
        self.s(Op::Neg, &[a.0])
    }
    /// sin a
    pub fn sin(&mut self, a: Scalar) -> Scalar {
        self.s(Op::Sin, &[a.0])
    }
    /// cos a
    pub fn cos(&mut self, a: Scalar) -> Scalar {
        self.s(Op::Cos, &[a.0])
    }
    /// tan a
    pub fn tan(&mut self, a: Scalar) -> Scalar {
        self.s(Op::Tan, &[a.0])
    }
    /// asin a
    pub fn asin(&mut self, a: Scalar) -> Scalar {
        self.s(Op::Asin, &[a.0])
    }
    /// acos a
    pub fn acos(&mut self, a: Scalar) -> Scalar {
        self.s(Op::Acos, &[a.0])
    }
    /// exp a
    pub fn exp(&mut self, a: Scalar) -> Scalar {
        self.s(Op::Exp, &[a.0])
    }
    /// natural logarithm
    pub fn log(&mut self, a: Scalar) -> Scalar {
        self.s(Op::Log, &[a.0])
    }
    /// square root
    pub fn sqrt(&mut self, a: Scalar) -> Scalar {
        self.s(Op::Sqrt, &[a.0])
    }
    /// |a|
    pub fn abs(&mut self, a: Scalar) -> Scalar {
        self.s(Op::Abs, &[a.0])
    }
    /// x clamped to \[lo, hi\]; the derivative is zero where clamped.
    pub fn saturate(&mut self, x: Scalar, lo: Scalar, hi: Scalar) -> Scalar {
        self.s(Op::Saturate, &[x.0, lo.0, hi.0])
    }
    /// `a` where `c ≥ 0`, else `b`. Returns `None` when `a` and `b` differ in type.
    pub fn conditional(&mut self, c: Scalar, a: AnyExpr, b: AnyExpr) -> Option<AnyExpr> {
        if a.ty() != b.ty() {
            return None;
        }
        let id = self.push(Op::Conditional, a.ty(), &[c.0, a.id(), b.id()]);
        Some(AnyExpr::from_id(a.ty(), id))
    }
    /// A user function of scalar arguments. Returns `None` when the argument count is wrong.
    pub fn call(&mut self, f: Arc<dyn ScalarFunction>, args: &[Scalar]) -> Option<Scalar> {
        if args.len() != f.arity() {
            return None;
        }
        let index = match self.functions.iter().position(|g| Arc::ptr_eq(g, &f)) {
            Some(i) => i,
            None => {
                self.functions.push(f);
                self.functions.len() - 1
            }
        };
        let args: Vec<ExprId> = args.iter().map(|a| a.0).collect();
        Some(self.s(Op::Call(index as u32), &args))
    }

    /// One evaluation of a user [`Node`] on `inputs`, and one expression per output, in the
    /// node's output order. The node is evaluated once per graph evaluation however many of
    /// its outputs are used; the same node object on the same inputs is the same evaluation.
    pub fn node(
        &mut self,
        node: Arc<dyn Node>,
        inputs: &[AnyExpr],
    ) -> Result<Vec<AnyExpr>, NodeError> {
        let name = || node.name().to_string();
        let (declared, outputs) = (node.inputs(), node.outputs());
        if declared.len() != inputs.len() {
            return Err(NodeError::InputCount {
                node: name(),
                expected: declared.len(),
                found: inputs.len(),
            });
        }
        if let Some(k) = (0..inputs.len()).find(|&k| inputs[k].ty() != declared[k]) {
            return Err(NodeError::InputType {
                node: name(),
                index: k,
                expected: declared[k],
                found: inputs[k].ty(),
            });
        }
        if outputs.is_empty() || outputs.len() > u16::MAX as usize {
            return Err(NodeError::OutputCount {
                node: name(),
                found: outputs.len(),
            });
        }
        let index = match self
            .user_nodes
            .iter()
            .position(|u| Arc::ptr_eq(&u.node, &node))
        {
            Some(i) => i,
            None => {
                let layout = NodeLayout::new(declared, outputs);
                self.user_nodes.push(UserNode { node, layout });
                self.user_nodes.len() - 1
            }
        };
        let operands: Vec<ExprId> = inputs.iter().map(|e| e.id()).collect();
        // The evaluation node stores every output; it has no expression type of its own and
        // is only reached through the projections.
        let eval = self.push(Op::Node(index as u32), Type::Scalar, &operands);
        let types = self.user_nodes[index].layout.outputs.clone();
        Ok(types
            .iter()
            .enumerate()
            .map(|(k, ty)| AnyExpr::from_id(*ty, self.push(Op::Output(k as u16), *ty, &[eval])))
            .collect())
    }

    // ----- vectors ------------------------------------------------------------------------

    /// (x, y, z)
    pub fn vector(&mut self, x: Scalar, y: Scalar, z: Scalar) -> Vector {
        self.v(Op::Vector, &[x.0, y.0, z.0])
    }
    /// Component `i` (0, 1, 2) of a vector.
    pub fn coord(&mut self, v: Vector, i: usize) -> Scalar {
        self.s(Op::Coord(i.min(2) as u8), &[v.0])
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
        self.v(Op::VAdd, &[a.0, b.0])
    }
    /// a − b
    pub fn vsub(&mut self, a: Vector, b: Vector) -> Vector {
        self.v(Op::VSub, &[a.0, b.0])
    }
    /// −a
    pub fn vneg(&mut self, a: Vector) -> Vector {
        self.v(Op::VNeg, &[a.0])
    }
    /// s · v
    pub fn vscale(&mut self, s: Scalar, v: Vector) -> Vector {
        self.v(Op::VScale, &[s.0, v.0])
    }
    /// a · b
    pub fn dot(&mut self, a: Vector, b: Vector) -> Scalar {
        let (a, b) = if a.0 <= b.0 { (a, b) } else { (b, a) };
        self.s(Op::Dot, &[a.0, b.0])
    }
    /// a × b
    pub fn cross(&mut self, a: Vector, b: Vector) -> Vector {
        self.v(Op::Cross, &[a.0, b.0])
    }
    /// ‖v‖ (derivative zero at v = 0)
    pub fn norm(&mut self, v: Vector) -> Scalar {
        self.s(Op::Norm, &[v.0])
    }

    // ----- rotations ----------------------------------------------------------------------

    /// Rotation about a constant axis (normalized here; a zero axis gives the identity).
    pub fn rot_axis_const(&mut self, axis: Vector3<f64>, angle: Scalar) -> Rotation {
        let n = axis.norm();
        let a = if n > 0.0 { axis / n } else { Vector3::zeros() };
        let b = bits(a.as_slice());
        self.r(Op::RotAxisConst([b[0], b[1], b[2]]), &[angle.0])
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
        self.r(Op::RotQuaternion, &[x.0, y.0, z.0, w.0])
    }
    /// exp of a rotation vector.
    pub fn rot_from_rotvec(&mut self, v: Vector) -> Rotation {
        self.r(Op::RotFromRotvec, &[v.0])
    }
    /// The rotation vector (equivalent axis times angle) of a rotation: the log map.
    pub fn rotvec(&mut self, r: Rotation) -> Vector {
        self.v(Op::Rotvec, &[r.0])
    }
    /// a ∘ b
    pub fn rot_compose(&mut self, a: Rotation, b: Rotation) -> Rotation {
        self.r(Op::RotCompose, &[a.0, b.0])
    }
    /// R⁻¹ = Rᵀ
    pub fn rot_inverse(&mut self, r: Rotation) -> Rotation {
        self.r(Op::RotInverse, &[r.0])
    }
    /// R v
    pub fn rot_apply(&mut self, r: Rotation, v: Vector) -> Vector {
        self.v(Op::RotApply, &[r.0, v.0])
    }

    // ----- frames -------------------------------------------------------------------------

    /// The frame with rotation `r` and origin `p`.
    pub fn frame(&mut self, r: Rotation, p: Vector) -> Frame {
        self.f(Op::Frame, &[r.0, p.0])
    }
    /// The origin of a frame (of `frame(r, p)`, `p` itself: a copy is not worth a node).
    pub fn frame_origin(&mut self, f: Frame) -> Vector {
        if self.nodes[f.0.index()].op == Op::Frame {
            return Vector(self.operands(f.0)[1]);
        }
        self.v(Op::Origin, &[f.0])
    }
    /// The rotation of a frame (of `frame(r, p)`, `r` itself).
    pub fn frame_rotation(&mut self, f: Frame) -> Rotation {
        if self.nodes[f.0.index()].op == Op::Frame {
            return Rotation(self.operands(f.0)[0]);
        }
        self.r(Op::FrameRotation, &[f.0])
    }
    /// a ∘ b
    pub fn frame_compose(&mut self, a: Frame, b: Frame) -> Frame {
        self.f(Op::FrameCompose, &[a.0, b.0])
    }
    /// F⁻¹
    pub fn frame_inverse(&mut self, f: Frame) -> Frame {
        self.f(Op::FrameInverse, &[f.0])
    }
    /// F p = R p + origin
    pub fn frame_apply(&mut self, f: Frame, p: Vector) -> Vector {
        self.v(Op::FrameApply, &[f.0, p.0])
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
        self.f(Op::FrameRotAxis([b[0], b[1], b[2]]), &[f.0, angle.0])
    }

    // ----- twists and wrenches ------------------------------------------------------------

    /// A twist from linear and angular velocity.
    pub fn twist(&mut self, linear: Vector, angular: Vector) -> Twist {
        Twist(self.push(Op::Pair, Type::Twist, &[linear.0, angular.0]))
    }
    /// The linear velocity of a twist.
    pub fn twist_linear(&mut self, t: Twist) -> Vector {
        self.v(Op::First, &[t.0])
    }
    /// The angular velocity of a twist.
    pub fn twist_angular(&mut self, t: Twist) -> Vector {
        self.v(Op::Second, &[t.0])
    }
    /// Moves the reference point by `d` (base coordinates): v' = v + ω × d.
    pub fn twist_ref_point(&mut self, t: Twist, d: Vector) -> Twist {
        Twist(self.push(Op::TwistRefPoint, Type::Twist, &[t.0, d.0]))
    }
    /// Expresses a twist in another base: (R v, R ω).
    pub fn twist_rotate(&mut self, r: Rotation, t: Twist) -> Twist {
        Twist(self.push(Op::Rotate6, Type::Twist, &[r.0, t.0]))
    }
    /// A wrench from force and torque.
    pub fn wrench(&mut self, force: Vector, torque: Vector) -> Wrench {
        Wrench(self.push(Op::Pair, Type::Wrench, &[force.0, torque.0]))
    }
    /// The force of a wrench.
    pub fn wrench_force(&mut self, w: Wrench) -> Vector {
        self.v(Op::First, &[w.0])
    }
    /// The torque of a wrench.
    pub fn wrench_torque(&mut self, w: Wrench) -> Vector {
        self.v(Op::Second, &[w.0])
    }
    /// Moves the reference point by `d` (base coordinates): m' = m + f × d.
    pub fn wrench_ref_point(&mut self, w: Wrench, d: Vector) -> Wrench {
        Wrench(self.push(Op::WrenchRefPoint, Type::Wrench, &[w.0, d.0]))
    }
    /// Expresses a wrench in another base: (R f, R m).
    pub fn wrench_rotate(&mut self, r: Rotation, w: Wrench) -> Wrench {
        Wrench(self.push(Op::Rotate6, Type::Wrench, &[r.0, w.0]))
    }

    // ----- time behaviour -----------------------------------------------------------------

    /// The value of `e` now, with zero derivatives (eTaSL's `make_constant`).
    pub fn make_constant(&mut self, e: AnyExpr) -> AnyExpr {
        let id = self.push(Op::MakeConstant, e.ty(), &[e.id()]);
        AnyExpr::from_id(e.ty(), id)
    }
    /// The value of `e` at the first tick, held afterwards, with zero derivatives.
    pub fn initial_value(&mut self, e: AnyExpr) -> AnyExpr {
        let id = self.push(Op::InitialValue, e.ty(), &[e.id()]);
        AnyExpr::from_id(e.ty(), id)
    }

    /// The value of `e` at the first tick, held, and taken again at the evaluation after each
    /// firing of the event `event` (a monitor's `event NAME`); zero derivatives.
    pub fn latched_on(&mut self, e: AnyExpr, event: &str) -> AnyExpr {
        let k = match self.latch_events.iter().position(|n| n == event) {
            Some(k) => k,
            None => {
                self.latch_events.push(event.to_string());
                self.latch_events.len() - 1
            }
        };
        let id = self.push(Op::LatchOn(k as u32), e.ty(), &[e.id()]);
        AnyExpr::from_id(e.ty(), id)
    }

    /// The events that re-take [`latched_on`](Self::latched_on) values, by index.
    pub fn latch_events(&self) -> &[String] {
        &self.latch_events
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
    pub fn error_components(&mut self, e: AnyExpr) -> Vec<(AnyExpr, usize)> {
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
            // Six numbers with a six-number tangent: stored as a twist is.
            let e = Twist(self.push(Op::PoseError, Type::Twist, &[fa.0, fb.0]));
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

    /// The user node registered at `index` of an `Op::Node`.
    pub(crate) fn user_node(&self, index: u32) -> &UserNode {
        &self.user_nodes[index as usize]
    }

    /// The function registered at `index` of a `Call` node.
    pub(crate) fn function(&self, index: u32) -> &Arc<dyn ScalarFunction> {
        &self.functions[index as usize]
    }
}
