//! Errors of compiling a task and of a tick.

use crate::solver::{QpError, QpStatus};

/// A task that cannot be compiled. The task itself is valid (see [`crate::task`]); what can
/// still fail is the controller's own configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CompileError {
    /// A controller setting out of range.
    #[error("controller setting {name} must be {rule}, got {value}")]
    Settings {
        /// The setting.
        name: &'static str,
        /// What it must be.
        rule: &'static str,
        /// The value given.
        value: f64,
    },
    /// The QP backend refused the structure or the solver settings.
    #[error(transparent)]
    Solver(#[from] QpError),
}

impl CompileError {
    /// A stable snake_case code.
    pub fn code(&self) -> &'static str {
        match self {
            CompileError::Settings { .. } => "controller_settings",
            CompileError::Solver(e) => e.code(),
        }
    }
}

/// Why a tick produced no motion. After any of these the commanded velocities are all zero.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TickError {
    /// A value, Jacobian entry or time derivative of a constraint row is NaN or infinite.
    #[error("constraint '{constraint}', row {row}: {what} is not finite")]
    NonFinite {
        /// Constraint (or bound) name.
        constraint: String,
        /// Row.
        row: usize,
        /// What was not finite.
        what: &'static str,
    },
    /// A weight evaluated negative or non-finite.
    #[error("constraint '{constraint}': weight {weight} is negative or not finite")]
    BadWeight {
        /// Constraint.
        constraint: String,
        /// Its value.
        weight: f64,
    },
    /// A variable's position is NaN or infinite.
    #[error("variable '{var}': position {value} is not finite")]
    NonFinitePosition {
        /// Variable.
        var: String,
        /// The value.
        value: f64,
    },
    /// An input channel was given an unusable value.
    #[error("input '{input}': {reason}")]
    InvalidInput {
        /// Channel.
        input: String,
        /// Why.
        reason: String,
    },
    /// The tick's time is NaN or infinite.
    #[error("time {time} is not finite")]
    NonFiniteTime {
        /// The time given.
        time: f64,
    },
    /// Limits and bounds of a variable contradict each other at this position.
    #[error("variable '{var}': bounds cannot be met, velocity must be ≥ {lower} and ≤ {upper} (position {position})")]
    InfeasibleBounds {
        /// Variable.
        var: String,
        /// Lowest allowed velocity.
        lower: f64,
        /// Highest allowed velocity.
        upper: f64,
        /// Current position.
        position: f64,
    },
    /// The hard constraints cannot all hold this tick (the QP is infeasible); `constraints`
    /// is an irreducible subset that conflicts within the joint limits.
    #[error("{}", infeasible_message(.constraints, *.status))]
    InfeasibleHard {
        /// The conflicting hard constraints, each needed for the conflict.
        constraints: Vec<String>,
        /// The solver's verdict.
        status: QpStatus,
    },
    /// The QP solver failed (infeasible hard constraints, iteration limit, numerical trouble).
    #[error(transparent)]
    Qp(#[from] QpError),
}

impl TickError {
    /// A stable snake_case code naming what went wrong: `non_finite_value`, `bad_weight`,
    /// `non_finite_position`, `invalid_input`, `non_finite_time`, `infeasible_bounds`, or
    /// the solver's (`solver_status`, `solver_non_finite`, `solver_setup`, `solver_update`,
    /// `solver_settings`).
    pub fn code(&self) -> &'static str {
        match self {
            TickError::NonFinite { .. } => "non_finite_value",
            TickError::BadWeight { .. } => "bad_weight",
            TickError::NonFinitePosition { .. } => "non_finite_position",
            TickError::InvalidInput { .. } => "invalid_input",
            TickError::NonFiniteTime { .. } => "non_finite_time",
            TickError::InfeasibleBounds { .. } => "infeasible_bounds",
            TickError::InfeasibleHard { .. } => "infeasible_hard",
            TickError::Qp(e) => e.code(),
        }
    }

    /// Whether a QP was solved (and failed); false for the faults found before the solve.
    pub fn is_solver_failure(&self) -> bool {
        matches!(self, TickError::Qp(_) | TickError::InfeasibleHard { .. })
    }
}

/// "hard constraint 'a' cannot hold …" or "hard constraints 'a' and 'b' cannot hold together …".
fn infeasible_message(constraints: &[String], status: QpStatus) -> String {
    if constraints.len() == 1 {
        format!(
            "hard constraint {} cannot hold within the joint limits (QP {status})",
            quoted(constraints)
        )
    } else {
        format!(
            "hard constraints {} cannot hold together within the joint limits (QP {status})",
            quoted(constraints)
        )
    }
}

/// `'a'`, `'a' and 'b'`, `'a', 'b' and 'c'`.
fn quoted(names: &[String]) -> String {
    let q: Vec<String> = names.iter().map(|n| format!("'{n}'")).collect();
    match q.split_last() {
        None => String::new(),
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} and {last}", rest.join(", ")),
    }
}
