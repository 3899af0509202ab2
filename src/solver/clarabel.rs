//! The Clarabel interior-point backend.

use super::{QpBackend, QpError, QpStatus, QpStructure, SolverSettings, Trouble};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// The Clarabel interior-point backend. The solver is set up at the first solve; later solves
/// use Clarabel's `update_*` calls on the same structure.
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

fn status(s: SolverStatus) -> QpStatus {
    match s {
        // Success statuses never reach here; "unsolved" is the honest name if one did.
        SolverStatus::Unsolved | SolverStatus::Solved | SolverStatus::AlmostSolved => {
            QpStatus::Unsolved
        }
        SolverStatus::PrimalInfeasible => QpStatus::Infeasible { proved: true },
        SolverStatus::AlmostPrimalInfeasible => QpStatus::Infeasible { proved: false },
        SolverStatus::DualInfeasible => QpStatus::Unbounded { proved: true },
        SolverStatus::AlmostDualInfeasible => QpStatus::Unbounded { proved: false },
        SolverStatus::MaxIterations => QpStatus::IterationLimit,
        SolverStatus::MaxTime => QpStatus::TimeLimit,
        SolverStatus::NumericalError => QpStatus::Numerical(Trouble::Factorization),
        SolverStatus::InsufficientProgress => QpStatus::Numerical(Trouble::NoProgress),
        SolverStatus::CallbackTerminated => QpStatus::Numerical(Trouble::Interrupted),
    }
}

impl QpBackend for ClarabelQp {
    fn new(structure: &QpStructure, settings: &SolverSettings) -> Result<ClarabelQp, QpError> {
        settings.validate()?;
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            // Data updates need the problem exactly as given: no presolve, no dropped zeros.
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .max_iter(settings.max_iter)
            .tol_gap_abs(settings.tol_gap_abs)
            .tol_gap_rel(settings.tol_gap_rel)
            .tol_feas(settings.tol_feas)
            .build()
            .map_err(|e| QpError::Setup(e.to_string()))?;
        Ok(ClarabelQp {
            p_buf: vec![0.0; structure.nx],
            a_buf: vec![0.0; structure.nnz()],
            b_buf: vec![0.0; structure.rows()],
            q: vec![0.0; structure.nx],
            structure: structure.clone(),
            settings,
            solver: None,
        })
    }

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
        let Some(solver) = self.solver.as_mut() else {
            return Err(QpError::Status(QpStatus::Unsolved));
        };
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {}
            s => return Err(QpError::Status(status(s))),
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
