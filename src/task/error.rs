//! Why a task (or one of its parts) is refused.

use crate::expr::Type;

/// A constraint, bound, limit setting, monitor or output that cannot be part of a task.
///
/// Every rule the controller relies on is checked here, once, when the task is built: a
/// [`Task`](super::Task) that exists is valid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TaskError {
    /// A priority level on a hard constraint, or level 0 on a soft one.
    #[error(
        "constraint '{constraint}': priority level {level} is only for a soft constraint, at level 1 or more (hard is level 0)"
    )]
    BadLevel {
        /// Constraint.
        constraint: String,
        /// The level asked for.
        level: u32,
    },
    /// K ≤ 0 or not finite.
    #[error("constraint '{constraint}': the gain K must be positive and finite, got {gain}")]
    BadGain {
        /// Constraint.
        constraint: String,
        /// The gain.
        gain: f64,
    },
    /// The target's type doesn't fit the constraint.
    #[error("constraint '{constraint}': expected a {expected} target, found a {found}")]
    TargetType {
        /// Constraint.
        constraint: String,
        /// Needed type.
        expected: Type,
        /// Given type.
        found: Type,
    },
    /// A band with the wrong number of entries.
    #[error(
        "constraint '{constraint}': the band has {found} entries but the constraint has {expected} rows"
    )]
    BandShape {
        /// Constraint.
        constraint: String,
        /// Rows.
        expected: usize,
        /// Entries given.
        found: usize,
    },
    /// A band end that is NaN.
    #[error("constraint '{constraint}', row {row}: a band end is NaN")]
    NanBand {
        /// Constraint.
        constraint: String,
        /// Row (0-based).
        row: usize,
    },
    /// target_lower > target_upper.
    #[error(
        "constraint '{constraint}', row {row}: empty band, target_lower {lower} > target_upper {upper}"
    )]
    EmptyBand {
        /// Constraint.
        constraint: String,
        /// Row (0-based).
        row: usize,
        /// Lower end.
        lower: f64,
        /// Upper end.
        upper: f64,
    },
    /// Model and measurement row counts differ.
    #[error("constraint '{constraint}': the measurement has {rows} rows but the model's Jacobian has {model_rows}")]
    MeasurementShape {
        /// Constraint.
        constraint: String,
        /// Measurement rows.
        rows: usize,
        /// Model Jacobian rows.
        model_rows: usize,
    },
    /// An expression handle that is not a node of the task's graph (built on another graph).
    #[error("{item}: an expression is not a node of the task's graph")]
    ForeignExpression {
        /// What holds the expression, e.g. "constraint 'reach'".
        item: String,
    },
    /// A velocity bound on a variable the graph does not have.
    #[error("velocity bound on variable #{index}, which the task's graph does not declare")]
    UnknownVariable {
        /// The variable's index.
        index: usize,
    },
    /// A velocity bound end that is NaN.
    #[error("variable '{var}': a velocity bound is NaN")]
    NanVelocityBound {
        /// Variable.
        var: String,
    },
    /// The velocity bounds of a variable (its own and its URDF velocity limit) leave no
    /// velocity.
    #[error("variable '{var}': velocity bounds are empty: lower {lower} > upper {upper}")]
    EmptyVelocityBounds {
        /// Variable.
        var: String,
        /// Highest of the lower bounds.
        lower: f64,
        /// Lowest of the upper bounds.
        upper: f64,
    },
    /// Position limits that are not finite, or that the margin closes.
    #[error(
        "variable '{var}': position limits [{lower}, {upper}] with margin {margin} leave no room"
    )]
    NoRoomInLimits {
        /// Variable.
        var: String,
        /// Lower position limit.
        lower: f64,
        /// Upper position limit.
        upper: f64,
        /// The limit margin.
        margin: f64,
    },
    /// A limit margin that is negative or not finite.
    #[error("the limit margin must be finite and not negative, got {margin}")]
    BadLimitMargin {
        /// The margin.
        margin: f64,
    },
    /// A limit gain that is not positive and finite.
    #[error("the limit gain must be positive and finite, got {gain}")]
    BadLimitGain {
        /// The gain.
        gain: f64,
    },
    /// An acceleration limit that is not positive and finite.
    #[error("the acceleration limit{} must be positive and finite, got {value}", joint.as_ref().map(|j| format!(" of '{j}'")).unwrap_or_default())]
    BadAccelerationLimit {
        /// The joint, or none for the limit of all joints.
        joint: Option<String>,
        /// The value.
        value: f64,
    },
    /// A per-joint acceleration limit on a variable that is not a joint of the task.
    #[error("an acceleration limit names variable {var}, which is not a joint of the task")]
    AccelerationNotOnJoint {
        /// The variable's index.
        var: usize,
    },
    /// A monitor band that is NaN or empty.
    #[error("monitor '{monitor}': the band [{lower:?}, {upper:?}] is NaN or empty")]
    MonitorBand {
        /// Monitor.
        monitor: String,
        /// Lower end.
        lower: Option<f64>,
        /// Upper end.
        upper: Option<f64>,
    },
    /// The phases refer to a constraint, monitor, output or phase that does not exist, put one
    /// item in two phases, or have no phase to start in.
    #[error("phases: {reason}")]
    BadPhases {
        /// What is wrong.
        reason: String,
    },
}

impl TaskError {
    /// A stable snake_case code naming the rule that was broken.
    pub fn code(&self) -> &'static str {
        match self {
            TaskError::BadLevel { .. } => "bad_level",
            TaskError::BadGain { .. } => "bad_gain",
            TaskError::TargetType { .. } => "target_type",
            TaskError::BandShape { .. } => "band_shape",
            TaskError::NanBand { .. } => "nan_band",
            TaskError::EmptyBand { .. } => "empty_band",
            TaskError::MeasurementShape { .. } => "measurement_shape",
            TaskError::ForeignExpression { .. } => "foreign_expression",
            TaskError::UnknownVariable { .. } => "unknown_variable",
            TaskError::NanVelocityBound { .. } => "nan_velocity_bound",
            TaskError::EmptyVelocityBounds { .. } => "empty_velocity_bounds",
            TaskError::NoRoomInLimits { .. } => "no_room_in_limits",
            TaskError::BadLimitMargin { .. } => "bad_limit_margin",
            TaskError::BadLimitGain { .. } => "bad_limit_gain",
            TaskError::BadAccelerationLimit { .. } => "bad_acceleration_limit",
            TaskError::AccelerationNotOnJoint { .. } => "acceleration_not_on_joint",
            TaskError::MonitorBand { .. } => "monitor_band",
            TaskError::BadPhases { .. } => "bad_phases",
        }
    }
}
