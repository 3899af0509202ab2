//! The weighted QP of one control tick and its solver backends.
//!
//! The controller's problem (seed 002, eq. 10) is put in the conic form
//!
//! ```text
//! minimize ½ xᵀ P x   subject to   A x + s = b,   s ∈ {0}^{n_eq} × ℝ₊^{n_ineq}
//! ```
//!
//! with `P` diagonal. The sparsity patterns are fixed when the task is compiled: a backend is
//! made once from the [`QpStructure`] and the [`SolverSettings`] ([`QpBackend::new`]), and
//! every tick only hands it new values. [`ClarabelQp`] is the one backend.

mod clarabel;

pub use self::clarabel::ClarabelQp;

/// How a backend ended a solve that produced no solution. The names are Clarabel's.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum QpStatus {
    /// The solver has not run.
    Unsolved,
    /// The hard constraints contradict each other.
    PrimalInfeasible,
    /// The objective is unbounded below.
    DualInfeasible,
    /// Primal infeasible, to reduced accuracy.
    AlmostPrimalInfeasible,
    /// Dual infeasible, to reduced accuracy.
    AlmostDualInfeasible,
    /// The iteration limit ([`SolverSettings::max_iter`]) was reached.
    MaxIterations,
    /// The time limit was reached.
    MaxTime,
    /// Numerical trouble (e.g. a singular factorization).
    NumericalError,
    /// The iterates stopped improving.
    InsufficientProgress,
    /// A user callback stopped the solver.
    CallbackTerminated,
}

impl QpStatus {
    /// A stable snake_case code.
    pub fn code(self) -> &'static str {
        match self {
            QpStatus::Unsolved => "unsolved",
            QpStatus::PrimalInfeasible => "primal_infeasible",
            QpStatus::DualInfeasible => "dual_infeasible",
            QpStatus::AlmostPrimalInfeasible => "almost_primal_infeasible",
            QpStatus::AlmostDualInfeasible => "almost_dual_infeasible",
            QpStatus::MaxIterations => "max_iterations",
            QpStatus::MaxTime => "max_time",
            QpStatus::NumericalError => "numerical_error",
            QpStatus::InsufficientProgress => "insufficient_progress",
            QpStatus::CallbackTerminated => "callback_terminated",
        }
    }
}

impl std::fmt::Display for QpStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // The variant name, as the messages have always shown it.
        std::fmt::Debug::fmt(self, f)
    }
}

/// Errors of a QP backend.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QpError {
    /// A setting out of range.
    #[error("solver setting {name} must be {rule}, got {value}")]
    Settings {
        /// The setting.
        name: &'static str,
        /// What it must be.
        rule: &'static str,
        /// The value given.
        value: f64,
    },
    /// The backend rejected the problem data at set-up (its message).
    #[error("QP set-up failed: {0}")]
    Setup(String),
    /// The backend rejected a data update (its message).
    #[error("QP data update failed: {0}")]
    Update(String),
    /// The backend finished without a solution.
    #[error("QP not solved: {0}")]
    Status(QpStatus),
    /// The backend reported success but returned non-finite numbers.
    #[error("QP solution is not finite")]
    NonFinite,
}

impl QpError {
    /// A stable snake_case code.
    pub fn code(&self) -> &'static str {
        match self {
            QpError::Settings { .. } => "solver_settings",
            QpError::Setup(_) => "solver_setup",
            QpError::Update(_) => "solver_update",
            QpError::Status(_) => "solver_status",
            QpError::NonFinite => "solver_non_finite",
        }
    }
}

/// Tolerances and limits of the QP solve.
#[derive(Clone, Debug, PartialEq)]
pub struct SolverSettings {
    /// Iteration limit of one solve.
    pub max_iter: u32,
    /// Absolute duality-gap tolerance.
    pub tol_gap_abs: f64,
    /// Relative duality-gap tolerance.
    pub tol_gap_rel: f64,
    /// Feasibility tolerance.
    pub tol_feas: f64,
}

impl Default for SolverSettings {
    /// Tight tolerances: a control tick's QP is small and well scaled, and loose solutions
    /// show as jitter in the commanded velocities.
    fn default() -> Self {
        SolverSettings {
            max_iter: 100,
            tol_gap_abs: 1e-10,
            tol_gap_rel: 1e-10,
            tol_feas: 1e-10,
        }
    }
}

impl SolverSettings {
    /// Checks the ranges: at least one iteration, tolerances positive and finite.
    pub fn validate(&self) -> Result<(), QpError> {
        if self.max_iter == 0 {
            return Err(QpError::Settings {
                name: "max_iter",
                rule: "at least 1",
                value: 0.0,
            });
        }
        for (name, value) in [
            ("tol_gap_abs", self.tol_gap_abs),
            ("tol_gap_rel", self.tol_gap_rel),
            ("tol_feas", self.tol_feas),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(QpError::Settings {
                    name,
                    rule: "positive and finite",
                    value,
                });
            }
        }
        Ok(())
    }
}

/// Sparsity structure of the tick QP (compressed sparse columns).
#[derive(Clone, Debug, PartialEq)]
pub struct QpStructure {
    /// Number of decision variables.
    pub nx: usize,
    /// Equality rows (first in `A`).
    pub n_eq: usize,
    /// Inequality rows `a x ≤ b` (after the equalities).
    pub n_ineq: usize,
    /// Column pointers of `A` (length nx + 1).
    pub a_colptr: Vec<usize>,
    /// Row indices of `A`'s structural nonzeros, explicit zeros included.
    pub a_rowval: Vec<usize>,
}

impl QpStructure {
    /// Number of rows of `A`.
    pub fn rows(&self) -> usize {
        self.n_eq + self.n_ineq
    }

    /// Number of structural nonzeros of `A`.
    pub fn nnz(&self) -> usize {
        self.a_rowval.len()
    }
}

/// A QP backend: made once for a fixed structure, then solves for new values each tick.
///
/// A solve must not allocate once the backend is set up (the controller's tick allocates
/// nothing of its own).
pub trait QpBackend: std::fmt::Debug + Sized {
    /// A backend for `structure` with `settings` (checked; see [`SolverSettings::validate`]).
    fn new(structure: &QpStructure, settings: &SolverSettings) -> Result<Self, QpError>;

    /// Solves with diagonal `p` (length nx), `A` values in the structure's order, and `b`.
    /// Returns the primal solution.
    fn solve(&mut self, p: &[f64], a: &[f64], b: &[f64]) -> Result<&[f64], QpError>;

    /// Multipliers `z` of the last solve (`P x + Aᵀ z = 0`, `z ∈ K*`); empty before the
    /// first solve.
    fn duals(&self) -> &[f64];
}
