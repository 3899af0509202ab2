//! The elaborated task: variables and expressions (in the graph), constraints, bounds,
//! monitors and outputs. This is what the language's checker produces and what the
//! controller compiles.

use crate::expr::{AnyExpr, ExprGraph, Scalar, Type, VarId};

/// Whether a constraint may be violated at a cost.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Priority {
    /// Never violated: no slack (eTaSL priorities 0 and 1).
    Hard,
    /// One slack per row, weighted in the objective (eTaSL priority 2).
    Soft,
}

/// The three velocity-resolved controllers of eTaSL (seed 002, eqs. 11–13).
#[derive(Clone, Debug, PartialEq)]
pub enum ConstraintKind {
    /// Eq. (11): `J ẋ = −K (e − target) − ∂e/∂t (+ ε)`.
    Error {
        /// The task expression e.
        expr: AnyExpr,
        /// The gain K (1/s), the inverse of the time constant.
        gain: f64,
    },
    /// Eq. (12): `J ẋ = v − ∂g/∂t (+ ε)`; the target is the velocity v.
    Velocity {
        /// The task expression g.
        expr: AnyExpr,
    },
    /// Eq. (13): `J_m ẋ = −K (h − h*) − ∂m/∂t (+ ε)`: the Jacobian comes from the model m, the
    /// value from the measurement h.
    Measurement {
        /// The model m(q, χ_f, t) describing how the measurement evolves.
        model: AnyExpr,
        /// The measurement h (typically an input channel).
        measurement: AnyExpr,
        /// The gain K (1/s).
        gain: f64,
    },
}

/// What a constraint drives its rows to.
#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    /// Equality with zero (the identity for rotations and frames).
    Zero,
    /// Equality with an expression of the same type as the constrained one. For
    /// [`ConstraintKind::Velocity`] it is the desired velocity: a scalar for a scalar, a vector
    /// for a vector, a vector (angular velocity) for a rotation, a twist for a frame.
    Equal(AnyExpr),
    /// An inequality band, one entry per row; `None` leaves that side open.
    Band {
        /// target_lower, per row.
        lower: Vec<Option<f64>>,
        /// target_upper, per row.
        upper: Vec<Option<f64>>,
    },
}

/// One constraint of the task.
#[derive(Clone, Debug, PartialEq)]
pub struct Constraint {
    /// Name, for reports and diagnostics.
    pub name: String,
    /// Which of the three controllers.
    pub kind: ConstraintKind,
    /// Weight of the slack of every row (soft constraints); may vary in time.
    pub weight: Scalar,
    /// Hard or soft.
    pub priority: Priority,
    /// Equality or band.
    pub target: Target,
}

impl Constraint {
    /// The type whose rows this constraint constrains.
    pub fn row_type(&self) -> Type {
        match &self.kind {
            ConstraintKind::Error { expr, .. } | ConstraintKind::Velocity { expr } => expr.ty(),
            ConstraintKind::Measurement { measurement, .. } => measurement.ty(),
        }
    }

    /// Number of QP rows: scalar 1, vector and rotation 3, frame, twist and wrench 6.
    pub fn rows(&self) -> usize {
        self.row_type().tangent_len()
    }
}

/// A hard box bound on one variable's velocity.
#[derive(Clone, Debug, PartialEq)]
pub struct VelocityBound {
    /// The variable.
    pub var: VarId,
    /// Lowest velocity, if any.
    pub lower: Option<f64>,
    /// Highest velocity, if any.
    pub upper: Option<f64>,
}

/// How URDF joint limits become hard constraints.
#[derive(Clone, Debug, PartialEq)]
pub struct LimitSettings {
    /// Enforce joint position limits: `K (lo + margin − q) ≤ q̇ ≤ K (hi − margin − q)`.
    pub position: bool,
    /// Enforce joint velocity limits: `|q̇| ≤ v_max`.
    pub velocity: bool,
    /// Distance kept from the position limits (rad or m).
    pub margin: f64,
    /// Gain K (1/s) of the position-limit rows. With explicit Euler at dt, the limit is never
    /// crossed when `K · dt ≤ 1`.
    pub gain: f64,
}

impl Default for LimitSettings {
    fn default() -> Self {
        LimitSettings {
            position: true,
            velocity: true,
            margin: 0.0,
            gain: 10.0,
        }
    }
}

/// What a monitor does when its expression leaves its band.
#[derive(Clone, Debug, PartialEq)]
pub enum MonitorAction {
    /// Stop the task.
    Exit,
    /// Record a named event in the trace.
    Event(String),
}

/// Watches a scalar expression and acts when it leaves `[lower, upper]`. It fires once each time
/// the expression leaves the band (edge-triggered).
#[derive(Clone, Debug, PartialEq)]
pub struct Monitor {
    /// Name.
    pub name: String,
    /// The watched expression.
    pub expr: Scalar,
    /// Lower end of the band, if any.
    pub lower: Option<f64>,
    /// Upper end of the band, if any.
    pub upper: Option<f64>,
    /// What to do.
    pub action: MonitorAction,
}

/// A named expression recorded in the trace.
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    /// Column name.
    pub name: String,
    /// The expression.
    pub expr: AnyExpr,
}

/// A checked task, ready to compile.
#[derive(Clone, Debug)]
pub struct Task {
    /// The expression arena with the variables and inputs.
    pub graph: ExprGraph,
    /// The constraints.
    pub constraints: Vec<Constraint>,
    /// Box bounds on variable velocities.
    pub velocity_bounds: Vec<VelocityBound>,
    /// URDF joint limits.
    pub limits: LimitSettings,
    /// Monitors.
    pub monitors: Vec<Monitor>,
    /// Outputs.
    pub outputs: Vec<Output>,
}

impl Task {
    /// A task with no constraints over the given graph.
    pub fn new(graph: ExprGraph) -> Task {
        Task {
            graph,
            constraints: Vec::new(),
            velocity_bounds: Vec::new(),
            limits: LimitSettings::default(),
            monitors: Vec::new(),
            outputs: Vec::new(),
        }
    }

    /// Number of QP rows of a constraint.
    pub fn rows(&self, c: &Constraint) -> usize {
        c.rows()
    }
}
