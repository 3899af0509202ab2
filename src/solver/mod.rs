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
//! every tick only hands it new values.
//!
//! Two backends: [`ActiveSetQp`], a dense Goldfarb–Idnani dual active-set method that
//! eliminates the slacks of soft equality rows and is warm-started from the previous tick's
//! active set (module `active_set`), and [`ClarabelQp`], the Clarabel interior-point method,
//! the reference. [`DefaultQp`] is the controller's default: the active-set fast path, falling
//! back to Clarabel automatically when it fails numerically (counted in [`SolveInfo`]), or
//! Clarabel alone, as [`SolverSettings::backend`] selects. [`LexicographicQp`] solves strict
//! priorities among soft levels (equalities and bands) as a sequence of QPs of any backend
//! (module `lexicographic`).
//!
//! The fast path is the default because it solves the same problem to the same optimum (the
//! tests compare both on random QPs of the controller's shape and on every shipped example)
//! an order of magnitude faster; an infeasible hard set is a certificate of the dual method
//! (no step can satisfy a violated constraint) and is reported as such without a fallback.

mod active_set;
mod clarabel;
mod lexicographic;

pub use self::active_set::ActiveSetQp;
pub use self::clarabel::ClarabelQp;
pub use self::lexicographic::{
    BandRows, BandSides, DenseRows, LevelShape, LevelsInfo, LexicographicQp, PriorityLevel,
};

/// Which QP method the controller uses.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Hash)]
pub enum SolverKind {
    /// The active-set fast path, with Clarabel as automatic fallback.
    #[default]
    Fast,
    /// Clarabel alone.
    Clarabel,
}

impl SolverKind {
    /// The name on the command line (`--solver`).
    pub fn name(self) -> &'static str {
        match self {
            SolverKind::Fast => "fast",
            SolverKind::Clarabel => "clarabel",
        }
    }
}

impl std::str::FromStr for SolverKind {
    type Err = String;

    fn from_str(s: &str) -> Result<SolverKind, String> {
        match s {
            "fast" => Ok(SolverKind::Fast),
            "clarabel" => Ok(SolverKind::Clarabel),
            other => Err(format!(
                "unknown solver `{other}` (expected `fast` or `clarabel`)"
            )),
        }
    }
}

/// How the last solve went.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub struct SolveInfo {
    /// Iterations of the method that produced the answer (active-set changes for the fast
    /// path; 0 when the backend does not say).
    pub iterations: u32,
    /// Whether the fast path failed and Clarabel produced the answer (or the error).
    pub fallback: bool,
}

/// How a backend ended a solve that produced no solution, in the controller's terms: what
/// it does next depends on which (an infeasible hard set is explained by name, a limit or
/// numerical trouble of the fast path falls back to Clarabel). Every backend maps its own
/// statuses onto these.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum QpStatus {
    /// The solver has not run.
    Unsolved,
    /// The hard constraints contradict each other; `proved` is false when the backend found
    /// it only to reduced accuracy.
    Infeasible {
        /// Whether the backend proved it (a certificate to full accuracy).
        proved: bool,
    },
    /// The objective is unbounded below (not with the controller's positive-definite
    /// weights, but a backend may say so); `proved` as for [`QpStatus::Infeasible`].
    Unbounded {
        /// Whether the backend proved it.
        proved: bool,
    },
    /// The iteration limit ([`SolverSettings::max_iter`]) was reached.
    IterationLimit,
    /// The time limit was reached.
    TimeLimit,
    /// Numerical trouble: which kind.
    Numerical(Trouble),
}

/// The kinds of numerical trouble a backend reports.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum Trouble {
    /// The data has a non-finite or out-of-range entry (a NaN weight, a zero slack
    /// coefficient).
    BadData,
    /// A factorization failed (a singular or indefinite matrix).
    Factorization,
    /// The iterates stopped improving.
    NoProgress,
    /// The solve was interrupted from outside (a callback).
    Interrupted,
}

impl QpStatus {
    /// A stable snake_case code.
    pub fn code(self) -> &'static str {
        match self {
            QpStatus::Unsolved => "unsolved",
            QpStatus::Infeasible { proved: true } => "infeasible",
            QpStatus::Infeasible { proved: false } => "almost_infeasible",
            QpStatus::Unbounded { proved: true } => "unbounded",
            QpStatus::Unbounded { proved: false } => "almost_unbounded",
            QpStatus::IterationLimit => "iteration_limit",
            QpStatus::TimeLimit => "time_limit",
            QpStatus::Numerical(Trouble::BadData) => "bad_data",
            QpStatus::Numerical(Trouble::Factorization) => "factorization_failed",
            QpStatus::Numerical(Trouble::NoProgress) => "no_progress",
            QpStatus::Numerical(Trouble::Interrupted) => "interrupted",
        }
    }

    /// Whether the hard constraints contradict each other, proved or not.
    pub fn is_infeasible(self) -> bool {
        matches!(self, QpStatus::Infeasible { .. })
    }
}

impl std::fmt::Display for QpStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            QpStatus::Unsolved => "not solved",
            QpStatus::Infeasible { proved: true } => "infeasible",
            QpStatus::Infeasible { proved: false } => "infeasible to reduced accuracy",
            QpStatus::Unbounded { proved: true } => "unbounded",
            QpStatus::Unbounded { proved: false } => "unbounded to reduced accuracy",
            QpStatus::IterationLimit => "iteration limit reached",
            QpStatus::TimeLimit => "time limit reached",
            QpStatus::Numerical(Trouble::BadData) => "data not finite or out of range",
            QpStatus::Numerical(Trouble::Factorization) => "factorization failed",
            QpStatus::Numerical(Trouble::NoProgress) => "no progress",
            QpStatus::Numerical(Trouble::Interrupted) => "interrupted",
        })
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
    /// The method [`DefaultQp`] uses.
    pub backend: SolverKind,
    /// Iteration limit of one Clarabel solve.
    pub max_iter: u32,
    /// Iteration limit (active-set changes) of one fast-path solve; when reached the fast
    /// path fails with [`QpStatus::IterationLimit`] (and [`DefaultQp`] falls back to Clarabel).
    pub active_set_max_iter: u32,
    /// Largest QP the fast path takes, counted in its own variables (the decision variables
    /// less the eliminated slacks of soft equality rows). Its dense factorizations cost O(n³)
    /// per solve, Clarabel's sparse ones far less on large sparse tasks: measured on serial
    /// chains with a pose goal and joint limits, the two are even at about 100 to 150
    /// variables and the fast path is 5 times slower at 200 and 9 times at 800
    /// (docs/speed.md). Above this size [`DefaultQp`] uses Clarabel for every solve and says
    /// so ([`DefaultQp::fast_path_declined`]).
    pub active_set_max_variables: usize,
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
            backend: SolverKind::Fast,
            max_iter: 100,
            active_set_max_iter: 1000,
            active_set_max_variables: 128,
            tol_gap_abs: 1e-10,
            tol_gap_rel: 1e-10,
            tol_feas: 1e-10,
        }
    }
}

impl SolverSettings {
    /// Checks the ranges: at least one iteration, tolerances positive and finite.
    pub fn validate(&self) -> Result<(), QpError> {
        if self.active_set_max_variables == 0 {
            return Err(QpError::Settings {
                name: "active_set_max_variables",
                rule: "at least 1",
                value: 0.0,
            });
        }
        for (name, value) in [
            ("max_iter", self.max_iter),
            ("active_set_max_iter", self.active_set_max_iter),
        ] {
            if value == 0 {
                return Err(QpError::Settings {
                    name,
                    rule: "at least 1",
                    value: 0.0,
                });
            }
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
    /// The slack columns of soft rows: weighted only by their entry of `P`, each in the rows
    /// of one constraint row. A backend may eliminate the slack of an equality row.
    pub slacks: Vec<usize>,
}

impl QpStructure {
    /// Number of rows of `A`.
    pub fn rows(&self) -> usize {
        self.n_eq + self.n_ineq
    }

    /// Number of structural nonzeros of `A`.
    pub(crate) fn nnz(&self) -> usize {
        self.a_rowval.len()
    }

    /// Number of variables once the slacks of soft equality rows are eliminated (the size of
    /// the fast path's problem): a slack column whose rows are all equalities is eliminated.
    pub fn reduced_variables(&self) -> usize {
        let eliminated = self
            .slacks
            .iter()
            .filter(|&&s| {
                let rows = &self.a_rowval[self.a_colptr[s]..self.a_colptr[s + 1]];
                !rows.is_empty() && rows.iter().all(|&r| r < self.n_eq)
            })
            .count();
        self.nx - eliminated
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

    /// How the last solve went.
    fn info(&self) -> SolveInfo {
        SolveInfo::default()
    }

    /// What a run's summary should say about how this backend solved it (e.g. that a size
    /// rule sent every tick to another solver); `None` when there is nothing to say.
    fn summary_note(&self) -> Option<String> {
        None
    }
}

/// The controller's default backend: the active-set fast path with Clarabel as automatic
/// fallback ([`SolverKind::Fast`]), or Clarabel alone ([`SolverKind::Clarabel`]).
///
/// The fast path's numerical failures (iteration limit, a singular Hessian, non-finite data)
/// hand the same data to Clarabel; [`SolveInfo::fallback`] says so. Its infeasibility verdict
/// stands: the dual method proves it.
#[derive(Debug)]
pub struct DefaultQp {
    kind: SolverKind,
    /// The fast path, unless Clarabel alone was asked for or the QP is over
    /// [`SolverSettings::active_set_max_variables`] (then it is never built: its dense storage
    /// alone grows with the square of the size).
    fast: Option<ActiveSetQp>,
    /// (the QP's size, the limit) when the size rule declined the fast path.
    declined: Option<(usize, usize)>,
    clarabel: ClarabelQp,
    /// Whether Clarabel produced the last answer.
    from_clarabel: bool,
    info: SolveInfo,
}

impl QpBackend for DefaultQp {
    fn new(structure: &QpStructure, settings: &SolverSettings) -> Result<DefaultQp, QpError> {
        let n = structure.reduced_variables();
        let declined = (settings.backend == SolverKind::Fast
            && n > settings.active_set_max_variables)
            .then_some((n, settings.active_set_max_variables));
        let fast = match (settings.backend, declined) {
            (SolverKind::Fast, None) => Some(ActiveSetQp::new(structure, settings)?),
            _ => None,
        };
        Ok(DefaultQp {
            kind: settings.backend,
            fast,
            declined,
            clarabel: ClarabelQp::new(structure, settings)?,
            from_clarabel: true,
            info: SolveInfo::default(),
        })
    }

    fn solve(&mut self, p: &[f64], a: &[f64], b: &[f64]) -> Result<&[f64], QpError> {
        self.info = SolveInfo::default();
        if let Some(fast) = self.fast.as_mut() {
            match fast.solve(p, a, b) {
                Ok(_) => {
                    self.from_clarabel = false;
                    self.info.iterations = fast.iterations();
                    return Ok(fast.duals_and_x().1);
                }
                Err(QpError::Status(QpStatus::Infeasible { proved: true })) => {
                    self.from_clarabel = false;
                    return Err(QpError::Status(QpStatus::Infeasible { proved: true }));
                }
                Err(_) => self.info.fallback = true,
            }
        }
        self.from_clarabel = true;
        self.clarabel.solve(p, a, b)
    }

    fn summary_note(&self) -> Option<String> {
        self.declined.map(|(n, limit)| {
            format!(
                "the tick QP has {n} variables, more than the fast path's {limit}: \
                 Clarabel solved every tick (faster at this size; see docs/speed.md)"
            )
        })
    }

    fn duals(&self) -> &[f64] {
        match (&self.fast, self.from_clarabel) {
            (Some(fast), false) => fast.duals(),
            _ => self.clarabel.duals(),
        }
    }

    fn info(&self) -> SolveInfo {
        self.info
    }
}

impl DefaultQp {
    /// The method asked for ([`SolverSettings::backend`]).
    pub fn kind(&self) -> SolverKind {
        self.kind
    }

    /// `Some((size, limit))` when the fast path was asked for but the QP has more variables
    /// than [`SolverSettings::active_set_max_variables`], so Clarabel solves every tick.
    pub fn fast_path_declined(&self) -> Option<(usize, usize)> {
        self.declined
    }
}
