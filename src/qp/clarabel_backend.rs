//! The reference backend: Clarabel (interior point, sparse LDLᵀ) on the staged QP.

use super::{Cone, MpcProblem, QpBackend, QpSolution, QpStatus, SolverSettings, SparseQp, StageLayout};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// Raw result of a conic solve.
#[derive(Debug, Clone, PartialEq)]
pub struct ConicResult {
    /// Outcome.
    pub status: QpStatus,
    /// Primal solution.
    pub x: Vec<f64>,
    /// Dual solution.
    pub z: Vec<f64>,
    /// Slacks.
    pub s: Vec<f64>,
    /// Iterations.
    pub iterations: u32,
}

fn map_status(s: SolverStatus) -> QpStatus {
    match s {
        SolverStatus::Solved => QpStatus::Solved,
        SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => QpStatus::Infeasible,
        SolverStatus::MaxIterations | SolverStatus::MaxTime => QpStatus::MaxIterations,
        _ => QpStatus::NumericalError,
    }
}

/// Solves a [`SparseQp`] with Clarabel.
pub fn solve_conic(qp: &SparseQp, settings: &SolverSettings) -> ConicResult {
    let n = qp.q.len();
    let m = qp.b.len();
    let failed = |status| ConicResult {
        status,
        x: vec![f64::NAN; n],
        z: vec![f64::NAN; m],
        s: vec![f64::NAN; m],
        iterations: 0,
    };
    let finite = qp.q.iter().chain(&qp.b).all(|v| v.is_finite())
        && qp.p.entries.iter().chain(&qp.a.entries).all(|e| e.2.is_finite());
    if !finite {
        return failed(QpStatus::InvalidData);
    }
    let (cp, rp, vp) = qp.p.to_csc();
    let (ca, ra, va) = qp.a.to_csc();
    let p = CscMatrix::new(n, n, cp, rp, vp);
    let a = CscMatrix::new(m, n, ca, ra, va);
    let cones: Vec<SupportedConeT<f64>> = qp
        .cones
        .iter()
        .map(|c| match *c {
            Cone::Zero(k) => SupportedConeT::ZeroConeT(k),
            Cone::Nonneg(k) => SupportedConeT::NonnegativeConeT(k),
            Cone::Soc(k) => SupportedConeT::SecondOrderConeT(k),
        })
        .collect();
    let Ok(cs) = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(settings.max_iter)
        .tol_feas(settings.tol)
        .tol_gap_abs(settings.tol_gap_abs)
        .tol_gap_rel(settings.tol_gap_rel)
        .presolve_enable(false)
        // Ruiz equilibration makes this problem worse: with it Clarabel ends 6 of 120 sampled
        // steps of the (1000, 0.1) run at reduced accuracy or with a numerical error, and the
        // accepted solutions miss the optimum by up to 15 %; without it, none (spec/s3a-ltv.md).
        .equilibrate_enable(false)
        .build()
    else {
        return failed(QpStatus::InvalidData);
    };
    let Ok(mut solver) = DefaultSolver::new(&p, &qp.q, &a, &qp.b, &cones, cs) else {
        return failed(QpStatus::InvalidData);
    };
    solver.solve();
    let sol = &solver.solution;
    ConicResult {
        status: map_status(sol.status),
        x: sol.x.clone(),
        z: sol.z.clone(),
        s: sol.s.clone(),
        iterations: sol.iterations,
    }
}

/// Clarabel on [`MpcProblem::to_sparse`].
#[derive(Debug, Clone)]
pub struct ClarabelBackend {
    settings: SolverSettings,
}

impl ClarabelBackend {
    /// A backend with the given settings.
    pub fn new(settings: SolverSettings) -> Self {
        ClarabelBackend { settings }
    }
}

impl QpBackend for ClarabelBackend {
    fn name(&self) -> &'static str {
        "clarabel"
    }

    fn solve(&mut self, problem: &MpcProblem) -> QpSolution {
        // Solved for the step from the hold rollout: in absolute coordinates the linear term is
        // ~1e5 (it carries the linearisation point), Clarabel's relative dual tolerance is then
        // loose in absolute terms, and its first input was up to 1.2e-4 A from the optimum; from
        // the rollout, 6.5e-7 A (spec/s3a-ltv.md, "Clarabel in shifted variables").
        let qp = problem.to_sparse();
        let x_hat = problem.hold_rollout();
        let mut r = solve_conic(&qp.shifted(&x_hat), &self.settings);
        for (x, h) in r.x.iter_mut().zip(&x_hat) {
            *x += h;
        }
        let (plan, xi, theta) = StageLayout::unpack(&r.x, problem.horizon());
        QpSolution {
            objective: problem.objective_13(&plan, &xi, &theta),
            plan,
            xi,
            theta,
            status: r.status,
            iterations: r.iterations,
            x: r.x,
            z: r.z,
        }
    }
}
