//! The weighted QP of one control tick and its solver backend.
//!
//! The controller's problem (seed 002, eq. 10) is put in Clarabel's form
//!
//! ```text
//! minimize ½ xᵀ P x   subject to   A x + s = b,   s ∈ {0}^{n_eq} × ℝ₊^{n_ineq}
//! ```
//!
//! with `P` diagonal. The sparsity patterns are fixed when the task is compiled; every tick
//! only overwrites values, so the solver is set up once and later ticks use Clarabel's
//! `update_*` calls.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// Errors of a QP solve.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QpError {
    /// The solver rejected the problem data at set-up.
    #[error("QP set-up failed: {0}")]
    Setup(String),
    /// The solver rejected a data update.
    #[error("QP data update failed: {0}")]
    Update(String),
    /// The solver finished without a solution.
    #[error("QP not solved: {0}")]
    Status(String),
    /// The solver reported success but returned non-finite numbers.
    #[error("QP solution is not finite")]
    NonFinite,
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

/// A QP backend: solves the problem for new values on a fixed structure.
pub trait QpSolver {
    /// Solves with diagonal `p` (length nx), `A` values in the structure's order, and `b`.
    /// Returns the primal solution.
    fn solve(&mut self, p: &[f64], a: &[f64], b: &[f64]) -> Result<&[f64], QpError>;

    /// Multipliers `z` of the last solve (Clarabel's sign convention: `P x + Aᵀ z = 0`,
    /// `z ∈ K*`).
    fn duals(&self) -> &[f64];
}

/// The Clarabel interior-point backend.
pub struct ClarabelQp {
    structure: QpStructure,
    settings: DefaultSettings<f64>,
    solver: Option<DefaultSolver<f64>>,
    q: Vec<f64>,
    // Owned copies handed to `update_*`, reused so that a solve does not allocate.
    p_buf: Vec<f64>,
    a_buf: Vec<f64>,
    b_buf: Vec<f64>,
}

impl std::fmt::Debug for ClarabelQp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClarabelQp")
            .field("structure", &self.structure)
            .field("set_up", &self.solver.is_some())
            .finish()
    }
}

impl ClarabelQp {
    /// A backend for a structure; the solver itself is set up at the first solve.
    pub fn new(structure: QpStructure) -> ClarabelQp {
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            // Data updates need the problem exactly as given: no presolve, no dropped zeros.
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .max_iter(100)
            .tol_gap_abs(1e-10)
            .tol_gap_rel(1e-10)
            .tol_feas(1e-10)
            .build()
            .expect("static Clarabel settings are valid");
        let q = vec![0.0; structure.nx];
        ClarabelQp {
            p_buf: vec![0.0; structure.nx],
            a_buf: vec![0.0; structure.nnz()],
            b_buf: vec![0.0; structure.rows()],
            structure,
            settings,
            solver: None,
            q,
        }
    }

    fn matrices(&self, p: &[f64], a: &[f64]) -> (CscMatrix<f64>, CscMatrix<f64>) {
        let nx = self.structure.nx;
        let pm = CscMatrix::new(nx, nx, (0..=nx).collect(), (0..nx).collect(), p.to_vec());
        let am = CscMatrix::new(
            self.structure.rows(),
            nx,
            self.structure.a_colptr.clone(),
            self.structure.a_rowval.clone(),
            a.to_vec(),
        );
        (pm, am)
    }
}

impl QpSolver for ClarabelQp {
    fn solve(&mut self, p: &[f64], a: &[f64], b: &[f64]) -> Result<&[f64], QpError> {
        match &mut self.solver {
            Some(solver) => {
                self.p_buf.copy_from_slice(p);
                self.a_buf.copy_from_slice(a);
                self.b_buf.copy_from_slice(b);
                let update = |e: clarabel::solver::DataUpdateError| QpError::Update(e.to_string());
                solver.update_P(&self.p_buf).map_err(update)?;
                solver.update_A(&self.a_buf).map_err(update)?;
                solver.update_b(&self.b_buf).map_err(update)?;
            }
            None => {
                let (pm, am) = self.matrices(p, a);
                let mut cones = Vec::new();
                if self.structure.n_eq > 0 {
                    cones.push(SupportedConeT::ZeroConeT(self.structure.n_eq));
                }
                if self.structure.n_ineq > 0 {
                    cones.push(SupportedConeT::NonnegativeConeT(self.structure.n_ineq));
                }
                let solver =
                    DefaultSolver::new(&pm, &self.q, &am, b, &cones, self.settings.clone())
                        .map_err(|e| QpError::Setup(e.to_string()))?;
                self.solver = Some(solver);
            }
        }
        let solver = self.solver.as_mut().expect("set up above");
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {}
            status => return Err(QpError::Status(format!("{status:?}"))),
        }
        if solver.solution.x.iter().any(|x| !x.is_finite()) {
            return Err(QpError::NonFinite);
        }
        Ok(&solver.solution.x)
    }

    fn duals(&self) -> &[f64] {
        self.solver.as_ref().map_or(&[], |s| &s.solution.z)
    }
}
