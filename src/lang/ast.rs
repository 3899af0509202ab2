//! Syntax tree of a `.task` file. Every node carries the byte span of its source text.

/// A byte range `start..end` in the task source.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct Span {
    /// First byte.
    pub start: usize,
    /// One past the last byte.
    pub end: usize,
}

impl Span {
    /// Span from `start` to `end` (bytes).
    pub fn new(start: usize, end: usize) -> Self {
        Span { start, end }
    }
    /// The smallest span covering both.
    pub fn join(self, other: Span) -> Span {
        Span::new(self.start.min(other.start), self.end.max(other.end))
    }
}

/// A name with its place in the source.
#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    /// The name as written.
    pub name: String,
    /// Where it is written.
    pub span: Span,
}

/// Binary operators, in the order of the grammar's precedence levels: the builder's
/// operators, so text and code build the same expressions.
pub use crate::task::builder::Arith as BinOp;

/// An expression node.
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    /// What it is.
    pub kind: ExprKind,
    /// Its source text.
    pub span: Span,
}

/// The forms of an expression.
#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// A number literal.
    Number(f64),
    /// A string literal (link, joint and file names).
    Str(String),
    /// A name: a binding, a variable, or a built-in constant (`time`, `pi`, `inf`).
    Name(Ident),
    /// `f(a, b, ...)`
    Call {
        /// The function name.
        func: Ident,
        /// The arguments.
        args: Vec<Expr>,
    },
    /// `recv.method(a, ...)`, e.g. `arm.frame("tool0")`.
    Method {
        /// The receiver (a robot or a model).
        recv: Box<Expr>,
        /// The method name.
        method: Ident,
        /// The arguments.
        args: Vec<Expr>,
    },
    /// `base.field`, e.g. `p.x` or `tcp.origin`.
    Field {
        /// The value accessed.
        base: Box<Expr>,
        /// The accessor.
        field: Ident,
    },
    /// `base[index]` on an array of scalars.
    Index {
        /// The array.
        base: Box<Expr>,
        /// The (constant) index, counted from 0.
        index: Box<Expr>,
    },
    /// `[a, b, ...]`, an array of scalars.
    Array(Vec<Expr>),
    /// `-a`
    Neg(Box<Expr>),
    /// `a op b`
    Binary {
        /// The operator.
        op: BinOp,
        /// Its span.
        op_span: Span,
        /// Left operand.
        lhs: Box<Expr>,
        /// Right operand.
        rhs: Box<Expr>,
    },
}

/// The declared type of an input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TypeName {
    /// `scalar`
    Scalar,
    /// `vector`
    Vector,
    /// `rotation`
    Rotation,
    /// `frame`
    Frame,
    /// `twist`
    Twist,
    /// `wrench`
    Wrench,
}

/// The three constraint kinds of eTaSL (seed 002 eqs. 11–13).
#[derive(Clone, Debug, PartialEq)]
pub enum ConstraintKindAst {
    /// `error e`: drive `e` (minus the target) to zero with gain K, eq. (11).
    Error(Expr),
    /// `velocity g`: make `g` move with the target velocity, eq. (12).
    Velocity(Expr),
    /// `model m measured h`: drive measurement `h` to the target through model `m`, eq. (13).
    Measurement {
        /// The model expression m(q, χ, t).
        model: Expr,
        /// The measured value h.
        measured: Expr,
    },
    /// `wrench T measured u`: seed 002 constraint 4 (eqs. 18–19), the task frame `T` complies
    /// with the measured wrench `u` through the stiffness clause.
    Wrench {
        /// The task frame T(q).
        frame: Expr,
        /// The measured wrench input u (as the sensor reports it).
        measured: Expr,
    },
}

/// A clause of a constraint declaration.
#[derive(Clone, Debug, PartialEq)]
pub enum Clause {
    /// `= target`
    Equal(Expr),
    /// `target_lower b`
    Lower(Expr),
    /// `target_upper b`
    Upper(Expr),
    /// `gain K`
    Gain(Expr),
    /// `weight w`
    Weight(Expr),
    /// `hard`
    Hard,
    /// `soft`
    Soft,
    /// `priority N`: the strict priority level of a soft constraint.
    Level(Expr),
    /// `stiffness [kpx, kpy, kpz, kdx, kdy, kdz]` of a wrench constraint (K_x, task frame).
    Stiffness(Expr),
    /// `in F` of a wrench constraint: the frame the sensor reports in.
    SensorFrame(Expr),
    /// `axes [x, z, ...]` of a wrench constraint: the controlled axes (`x y z` forces,
    /// `rx ry rz` torques, task-frame axes).
    Axes(Vec<Ident>),
    /// `tool mass M com c` of a wrench constraint: gravity compensation of the tool (kg; centre
    /// of mass in the sensor frame, m).
    Tool {
        /// The tool mass M (kg).
        mass: Expr,
        /// The centre of mass in the sensor frame (m).
        com: Expr,
    },
    /// `tare [on EVENT]` of a wrench constraint: subtract the compensated reading of the first
    /// tick, taken again after each firing of the monitor event EVENT.
    Tare(Option<Ident>),
}

impl Clause {
    /// The clause's keyword, as diagnostics name it.
    pub fn keyword(&self) -> &'static str {
        match self {
            Clause::Equal(_) => "target (=)",
            Clause::Lower(_) => "target_lower",
            Clause::Upper(_) => "target_upper",
            Clause::Gain(_) => "gain",
            Clause::Weight(_) => "weight",
            Clause::Hard | Clause::Soft => "priority (hard/soft)",
            Clause::Level(_) => "priority level",
            Clause::Stiffness(_) => "stiffness",
            Clause::SensorFrame(_) => "sensor frame (in)",
            Clause::Axes(_) => "axes",
            Clause::Tool { .. } => "tool",
            Clause::Tare(_) => "tare",
        }
    }

    /// Whether only a wrench constraint takes this clause.
    pub(crate) fn is_wrench_only(&self) -> bool {
        matches!(
            self,
            Clause::Stiffness(_)
                | Clause::SensorFrame(_)
                | Clause::Axes(_)
                | Clause::Tool { .. }
                | Clause::Tare(_)
        )
    }
}

/// A clause with its span.
#[derive(Clone, Debug, PartialEq)]
pub struct Spanned<T> {
    /// The node.
    pub node: T,
    /// Its source text.
    pub span: Span,
}

/// A clause of `limits`.
#[derive(Clone, Debug, PartialEq)]
pub enum LimitClause {
    /// `position on|off`
    Position(bool),
    /// `velocity on|off`
    Velocity(bool),
    /// `margin m` (radians or metres kept away from the position limits)
    Margin(Expr),
    /// `gain K` of the position-limit rows
    Gain(Expr),
    /// `acceleration on|off`: the acceleration and braking rows
    AccelerationRows(bool),
    /// `acceleration a`: one limit for every joint, or an array in joint order
    Acceleration(Expr),
    /// `regularization w`: the joints' regularization weight, one for every joint or an
    /// array in joint order
    Regularization(Expr),
}

/// When a monitor fires.
#[derive(Clone, Debug, PartialEq)]
pub enum MonitorCond {
    /// `e < c`: fires when e drops below c.
    Below(Expr),
    /// `e > c`: fires when e rises above c.
    Above(Expr),
    /// `e outside [lo, hi]`
    Outside(Expr, Expr),
}

/// What a monitor does when it fires.
#[derive(Clone, Debug, PartialEq)]
pub enum MonitorActionAst {
    /// `exit`
    Exit,
    /// `event [name]` (the monitor's name if absent)
    Event(Option<Ident>),
}

/// A declaration.
#[derive(Clone, Debug, PartialEq)]
pub enum StmtKind {
    /// `robot arm = urdf("path") [base EXPR] [initial EXPR]`
    Robot {
        /// Binding name.
        name: Ident,
        /// URDF path as written, relative to the task file.
        path: String,
        /// Span of the path string.
        path_span: Span,
        /// The constant pose of the robot's root in the world frame (`base EXPR`); the
        /// identity when absent.
        base: Option<Expr>,
        /// Initial joint positions (`initial [..]`), in URDF column order.
        initial: Option<Expr>,
    },
    /// `model m = load("path")`
    Model {
        /// Binding name.
        name: Ident,
        /// Model file path, relative to the task file.
        path: String,
        /// Span of the path string.
        path_span: Span,
    },
    /// `param k = 4` (overridable with `--set k=...`)
    Param {
        /// Name.
        name: Ident,
        /// Default value (a constant scalar).
        value: Expr,
    },
    /// `const p = vector(1, 2, 3)`
    Const {
        /// Name.
        name: Ident,
        /// Value (constant).
        value: Expr,
    },
    /// `input f: wrench = ...`
    Input {
        /// Name.
        name: Ident,
        /// Declared type.
        ty: TypeName,
        /// Span of the type name.
        ty_span: Span,
        /// Default value (constant), zero/identity when absent.
        default: Option<Expr>,
        /// `with velocity`: the span of that clause; the channel's velocity, estimated from
        /// successive samples, is its time derivative.
        velocity: Option<Span>,
    },
    /// `feature chi[4] = 0 weight 0.01`
    Feature {
        /// Name.
        name: Ident,
        /// Array size, if an array.
        size: Option<Expr>,
        /// Initial value (scalar or array), 0 when absent.
        init: Option<Expr>,
        /// Regularization weight override.
        weight: Option<Expr>,
    },
    /// `let x = e`
    Let {
        /// Name.
        name: Ident,
        /// Value.
        value: Expr,
    },
    /// `let f(a, b) = e`: a function, expanded where it is called.
    Function {
        /// Name.
        name: Ident,
        /// Parameter names.
        params: Vec<Ident>,
        /// Body, evaluated with the parameters bound to the arguments.
        body: Expr,
    },
    /// `constraint name: kind clauses...`
    Constraint {
        /// Name.
        name: Ident,
        /// Kind with its expressions.
        kind: ConstraintKindAst,
        /// Span of the kind part.
        kind_span: Span,
        /// Clauses in source order.
        clauses: Vec<Spanned<Clause>>,
    },
    /// `bound velocity x in [lo, hi]`
    Bound {
        /// The variable(s) bounded.
        target: Expr,
        /// Lower bound.
        lower: Expr,
        /// Upper bound.
        upper: Expr,
    },
    /// `limits position on velocity on margin 0.01`
    Limits {
        /// Clauses in source order.
        clauses: Vec<Spanned<LimitClause>>,
    },
    /// `monitor name: e < c => exit`
    Monitor {
        /// Name.
        name: Ident,
        /// Watched expression.
        expr: Expr,
        /// Condition.
        cond: MonitorCond,
        /// Action.
        action: MonitorActionAst,
    },
    /// `output name = e`
    Output {
        /// Name.
        name: Ident,
        /// Recorded expression.
        value: Expr,
    },
    /// `duration 10`
    Duration {
        /// Default run time in seconds.
        value: Expr,
    },
    /// `[final] phase name { ... }`: declarations active only while the phase is.
    Phase {
        /// Name.
        name: Ident,
        /// The span of `final`, if the phase is final (it may have no way out).
        final_span: Option<Span>,
        /// The declarations of the phase (let, constraint, monitor, output).
        body: Vec<Stmt>,
    },
    /// `transition from -> to when e < c` or `transition from -> to on event`.
    Transition {
        /// The phase it leaves.
        from: Ident,
        /// The phase it enters, or `stop`.
        to: Ident,
        /// What fires it.
        trigger: TransitionTrigger,
    },
    /// `initial phase name` (default: the first phase declared).
    InitialPhase {
        /// The phase the run starts in.
        name: Ident,
    },
    /// `environment plane normal n offset d stiffness k ...`: an obstacle of the built-in
    /// arm's compliant environment.
    Environment {
        /// The obstacle's shape.
        shape: EnvShapeAst,
        /// Its clauses.
        clauses: Vec<Spanned<EnvClause>>,
    },
}

/// What fires a phase transition.
#[derive(Clone, Debug, PartialEq)]
pub enum TransitionTrigger {
    /// `when e < c` (or `>`, `outside`): a condition watched while the phase is active.
    When {
        /// Watched expression.
        expr: Box<Expr>,
        /// Condition.
        cond: Box<MonitorCond>,
    },
    /// `on NAME`: a monitor event (a monitor's `event NAME`, or its name).
    On(Ident),
}

/// The shape of an `environment` obstacle.
#[derive(Clone, Debug, PartialEq)]
pub enum EnvShapeAst {
    /// `plane normal n offset d`: the surface n·x = d (free space where n points).
    Plane {
        /// Outward normal.
        normal: Expr,
        /// Offset along the normal (m).
        offset: Expr,
    },
    /// `box center c size s`: an axis-aligned box of full extents s (m).
    Box {
        /// Centre (m).
        center: Expr,
        /// Full extents (m).
        size: Expr,
    },
}

/// A clause of `environment`.
#[derive(Clone, Debug, PartialEq)]
pub enum EnvClause {
    /// `stiffness k` (N/m).
    Stiffness(Expr),
    /// `friction mu`.
    Friction(Expr),
    /// `touching "link" radius r`: the contact sphere on a link.
    Touching {
        /// Link name.
        link: (String, Span),
        /// Sphere radius (m), 0 if not given.
        radius: Option<Expr>,
    },
    /// `sensor CHANNEL in "link" tool mass M com c`: the wrench input fed, in the link's frame.
    Sensor {
        /// The wrench input channel.
        channel: Ident,
        /// The sensor link (default: the touching link).
        link: Option<(String, Span)>,
        /// Simulated tool mass and centre of mass (sensor frame).
        tool: Option<(Expr, Expr)>,
    },
}

/// A declaration with its span.
#[derive(Clone, Debug, PartialEq)]
pub struct Stmt {
    /// The declaration.
    pub kind: StmtKind,
    /// Its whole source text.
    pub span: Span,
}

/// A parsed `.task` file.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct TaskFile {
    /// Declarations in source order.
    pub stmts: Vec<Stmt>,
}
