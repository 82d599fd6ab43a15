//! The reference backend: Clarabel (interior point, sparse LDLᵀ) on the staged QP.

use super::kkt::{farkas_certificate, kkt_residuals};
use super::{
    Cone, MpcProblem, QpBackend, QpSolution, QpStatus, SolveBudget, SolverSettings, SparseQp, StageLayout, Triplets,
};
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
        SolverStatus::MaxIterations => QpStatus::MaxIterations,
        // only a budget sets a time limit
        SolverStatus::MaxTime => QpStatus::OverBudget,
        _ => QpStatus::NumericalError,
    }
}

/// Solves a [`SparseQp`] with Clarabel.
pub fn solve_conic(qp: &SparseQp, settings: &SolverSettings) -> ConicResult {
    solve_conic_limited(qp, settings, f64::INFINITY)
}

/// [`solve_conic`] within `time_limit` seconds (Clarabel's own limit, tested each iteration).
fn solve_conic_limited(qp: &SparseQp, settings: &SolverSettings, time_limit: f64) -> ConicResult {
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
    // the shapes must agree: P n×n, A m×n, the cones m rows, every entry inside its matrix
    let inside = |t: &Triplets, rows: usize| t.entries.iter().all(|e| e.0 < rows && e.1 < n);
    let shaped = (qp.p.rows, qp.p.cols, qp.a.rows, qp.a.cols) == (n, n, m, n)
        && qp.cones.iter().map(|c| c.dim()).sum::<usize>() == m
        && inside(&qp.p, n)
        && inside(&qp.a, m);
    if !finite || !shaped {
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
        .time_limit(time_limit)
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
    /// What the next solves may spend ([`QpBackend::set_budget`]).
    budget: Option<SolveBudget>,
}

impl ClarabelBackend {
    /// A backend with the given settings.
    pub fn new(settings: SolverSettings) -> Self {
        ClarabelBackend { settings, budget: None }
    }
}

/// Relative KKT residual (the scaling of [`kkt_residuals`]) at or below which a conic solution is
/// accepted as solved, whatever Clarabel's own status says. Clarabel's gap tolerances here
/// (1e-12 abs, 1e-14 rel) sit at the floor of what double precision reaches, so on the cone of
/// (20) it often stops with `InsufficientProgress` or `NumericalError` at an iterate that is
/// optimal to 1e-11 (spec/s3b-stability.md, "Solving the QCQP (20)").
pub const ACCEPT_KKT: f64 = 1e-9;

/// A point that is not accepted but has residuals ≤ this, and that Clarabel itself calls solved or
/// almost solved, is reported [`QpStatus::AlmostSolved`] (usable); above it, a numerical error.
pub const ACCEPT_ALMOST_KKT: f64 = 1e-6;

/// The solves [`solve_accepted`] tries in turn until one is accepted: (shift about the given point
/// or about the best iterate so far, scale the cones). Unscaled is the second try because on the
/// rare problem where the scaled cone makes Clarabel stop early the unscaled one often does not.
const ATTEMPTS: [(Shift, bool); 3] = [(Shift::Given, true), (Shift::Given, false), (Shift::BestIterate, true)];

#[derive(Debug, Clone, Copy, PartialEq)]
enum Shift {
    Given,
    BestIterate,
}

/// Scales the rows of every second-order cone by the reciprocal of the largest coefficient of its
/// first row (a positive multiple of a cone's rows keeps the cone; its multipliers scale by the
/// same factor). For (20) this is 1/p: the θ coefficient becomes 1 and the right-hand side the
/// path length left, instead of ~1e4 against the O(1) rows of (10). Returns the factor per row.
fn scale_cones(qp: &mut SparseQp) -> Vec<f64> {
    let mut factor = vec![1.0; qp.b.len()];
    let mut row = 0;
    for c in &qp.cones {
        if let Cone::Soc(k) = *c {
            let lead = qp.a.entries.iter().filter(|e| e.0 == row).fold(0.0f64, |m, e| m.max(e.2.abs()));
            if lead > 0.0 && lead.is_finite() {
                factor[row..row + k].fill(1.0 / lead);
            }
        }
        row += c.dim();
    }
    for e in &mut qp.a.entries {
        e.2 *= factor[e.0];
    }
    for (b, f) in qp.b.iter_mut().zip(&factor) {
        *b *= f;
    }
    factor
}

/// How a [`solve_accepted`] ended, beside the solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Acceptance {
    /// Clarabel's own status of the last solve.
    pub clarabel: QpStatus,
    /// Largest relative KKT residual of the returned point (infinite if it is not finite).
    pub kkt: f64,
    /// Solves made (at most three: scaled, unscaled, about the best iterate).
    pub solves: u32,
}

/// Solves `qp` with Clarabel in the variable `δ = x − x̂` (see [`SparseQp::shifted`]) with its cones
/// scaled, and judges the result by its own KKT residuals rather than by Clarabel's status: a point
/// with residuals ≤ [`ACCEPT_KKT`] is [`QpStatus::Solved`]; a certificate that passes
/// [`farkas_certificate`] over the box `bounds` (which must contain every feasible x) is
/// [`QpStatus::Infeasible`]; otherwise it is solved again unscaled, then about the best iterate, and the best
/// point is reported as almost solved (residuals ≤
/// [`ACCEPT_ALMOST_KKT`] and Clarabel agreeing), or with Clarabel's failure status. The
/// returned x is in the original variables and z in the original rows.
pub fn solve_accepted(
    qp: &SparseQp,
    x_hat: &[f64],
    bounds: &[(f64, f64)],
    settings: &SolverSettings,
) -> (ConicResult, Acceptance) {
    solve_accepted_within(qp, x_hat, bounds, settings, None)
}

/// [`solve_accepted`] within `budget`, what the QP (14) or the QCQP (20) may spend of a step's
/// budget ([`crate::controller::StepBudget`]): its solves together make at most
/// `budget.iterations` iterations and none runs past its deadline (Clarabel's `max_iter` and
/// `time_limit`, kept within one iteration). A solve the budget stops ends the attempts: its last iterate, unless
/// it is accepted, is [`QpStatus::OverBudget`]; so is a budget spent before a solve, with the
/// best point so far (NaN if none).
pub fn solve_accepted_within(
    qp: &SparseQp,
    x_hat: &[f64],
    bounds: &[(f64, f64)],
    settings: &SolverSettings,
    budget: Option<SolveBudget>,
) -> (ConicResult, Acceptance) {
    let mut iterations = 0;
    let mut best: Option<(ConicResult, Acceptance)> = None;
    for (solve, &(shift, scale)) in (1..).zip(ATTEMPTS.iter()) {
        let mut within = *settings;
        let mut time_limit = f64::INFINITY;
        if let Some(b) = budget {
            within.max_iter = settings.max_iter.min(b.iterations.saturating_sub(iterations));
            if let Some(d) = b.deadline {
                time_limit = d.saturating_duration_since(std::time::Instant::now()).as_secs_f64();
            }
            if within.max_iter == 0 || time_limit <= 0.0 {
                return over_budget(qp, best, iterations, solve - 1);
            }
        }
        let capped = within.max_iter < settings.max_iter;
        let centre = match (shift, &best) {
            (Shift::BestIterate, Some((r, _))) => r.x.clone(),
            _ => x_hat.to_vec(),
        };
        let shifted = qp.shifted(&centre);
        let mut scaled = shifted.clone();
        let factor = if scale { scale_cones(&mut scaled) } else { vec![1.0; qp.b.len()] };
        let mut r = solve_conic_limited(&scaled, &within, time_limit);
        iterations += r.iterations;
        r.iterations = iterations;
        for ((z, s), f) in r.z.iter_mut().zip(r.s.iter_mut()).zip(&factor) {
            *z *= f;
            *s /= f;
        }
        let clarabel = r.status;
        if clarabel == QpStatus::Infeasible {
            let shifted_bounds: Vec<(f64, f64)> =
                bounds.iter().zip(&centre).map(|(&(lo, hi), h)| (lo - h, hi - h)).collect();
            if farkas_certificate(&shifted, &r.z, &shifted_bounds).is_some() {
                return (r, Acceptance { clarabel, kkt: f64::INFINITY, solves: solve });
            }
            r.status = QpStatus::NumericalError;
        }
        let finite = r.x.iter().chain(&r.z).all(|v| v.is_finite());
        let kkt = if finite { kkt_residuals(&shifted, &r.x, &r.z).max() } else { f64::NAN };
        let kkt = if kkt.is_nan() { f64::INFINITY } else { kkt };
        for (x, h) in r.x.iter_mut().zip(&centre) {
            *x += h;
        }
        let accepted = Acceptance { clarabel, kkt, solves: solve };
        if kkt <= ACCEPT_KKT {
            r.status = QpStatus::Solved;
            return (r, accepted);
        }
        let stopped = clarabel == QpStatus::OverBudget || (capped && clarabel == QpStatus::MaxIterations);
        if stopped {
            return over_budget(qp, Some((r, accepted)).filter(|_| finite), iterations, solve);
        }
        if finite && best.as_ref().map_or(true, |(_, a)| kkt < a.kkt) {
            best = Some((r, accepted));
        }
    }
    // not accepted: the best point, almost solved if Clarabel says so and its residuals allow
    let (mut r, mut a) = best.unwrap_or_else(|| {
        let a = Acceptance { clarabel: QpStatus::NumericalError, kkt: f64::INFINITY, solves: 0 };
        (failed_result(qp, QpStatus::NumericalError), a)
    });
    r.status = match r.status {
        QpStatus::Solved | QpStatus::AlmostSolved if a.kkt <= ACCEPT_ALMOST_KKT => QpStatus::AlmostSolved,
        QpStatus::Solved | QpStatus::AlmostSolved => QpStatus::NumericalError,
        other => other,
    };
    r.iterations = iterations;
    a.solves = ATTEMPTS.len() as u32;
    (r, a)
}

/// The end of [`solve_accepted_within`] when its budget runs out: `last` (the budget's point),
/// [`QpStatus::OverBudget`], after `solves` solves and `iterations` iterations in all.
fn over_budget(
    qp: &SparseQp,
    last: Option<(ConicResult, Acceptance)>,
    iterations: u32,
    solves: u32,
) -> (ConicResult, Acceptance) {
    let (mut r, mut a) = last.unwrap_or_else(|| {
        let a = Acceptance { clarabel: QpStatus::OverBudget, kkt: f64::INFINITY, solves };
        (failed_result(qp, QpStatus::OverBudget), a)
    });
    r.status = QpStatus::OverBudget;
    r.iterations = iterations;
    a.solves = solves;
    (r, a)
}

fn failed_result(qp: &SparseQp, status: QpStatus) -> ConicResult {
    let (n, m) = (qp.q.len(), qp.b.len());
    ConicResult { status, x: vec![f64::NAN; n], z: vec![f64::NAN; m], s: vec![f64::NAN; m], iterations: 0 }
}

impl ClarabelBackend {
    /// Its [`QpBackend::name`].
    pub const NAME: &'static str = "clarabel";
}

impl QpBackend for ClarabelBackend {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }

    fn as_any_mut(&mut self) -> Option<&mut dyn std::any::Any> {
        Some(self)
    }

    fn set_budget(&mut self, budget: Option<SolveBudget>) -> bool {
        self.budget = budget;
        true
    }

    fn solve(&mut self, problem: &MpcProblem) -> QpSolution {
        // Solved for the step from the hold rollout: in absolute coordinates the linear term is
        // ~1e5 (it carries the linearisation point), Clarabel's relative dual tolerance is then
        // loose in absolute terms, and its first input was up to 1.2e-4 A from the optimum; from
        // the rollout, 6.5e-7 A (spec/s3a-ltv.md, "Clarabel in shifted variables").
        let qp = problem.to_sparse();
        let (r, _) =
            solve_accepted_within(&qp, &problem.hold_rollout(), &problem.variable_box(), &self.settings, self.budget);
        let (plan, xi, theta) = StageLayout::of(problem).unpack(&r.x, problem.horizon());
        QpSolution {
            objective: problem.objective_13(&plan, &xi, &theta),
            plan,
            xi,
            theta,
            status: r.status,
            iterations: r.iterations,
            x: r.x,
            z: r.z,
            solver: Self::NAME,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qp::Triplets;

    #[test]
    fn clarabels_statuses_map_to_the_outcomes_that_solve_accepted_documents() {
        use QpStatus as Q;
        use SolverStatus as S;
        // a dual infeasibility (an unbounded QP) cannot arise from (14), whose Hessian is
        // positive definite: it is an error, as are the rest
        let expected = [
            (S::Solved, Q::Solved),
            (S::AlmostSolved, Q::AlmostSolved),
            (S::PrimalInfeasible, Q::Infeasible),
            (S::AlmostPrimalInfeasible, Q::Infeasible),
            (S::MaxIterations, Q::MaxIterations),
            (S::MaxTime, Q::OverBudget),
            (S::DualInfeasible, Q::NumericalError),
            (S::AlmostDualInfeasible, Q::NumericalError),
            (S::NumericalError, Q::NumericalError),
            (S::InsufficientProgress, Q::NumericalError),
            (S::CallbackTerminated, Q::NumericalError),
            (S::Unsolved, Q::NumericalError),
        ];
        for (s, q) in expected {
            assert_eq!(map_status(s), q, "{s:?}");
        }
    }

    /// Rows `rows` (each a row of A over two variables and its b) under `cones`.
    fn rows(rows: &[([f64; 2], f64)], cones: Vec<Cone>) -> SparseQp {
        let mut a = Triplets::new(rows.len(), 2);
        for (r, (row, _)) in rows.iter().enumerate() {
            a.push(r, 0, row[0]);
            a.push(r, 1, row[1]);
        }
        let b = rows.iter().map(|r| r.1).collect();
        SparseQp { p: Triplets::new(2, 2), q: vec![0.0; 2], constant: 0.0, a, b, cones }
    }

    #[test]
    fn a_cones_rows_are_scaled_by_its_first_rows_largest_coefficient_and_nothing_else_is() {
        // an inequality row with large coefficients, then a cone whose first row's largest |a| is
        // 4 (its other rows larger still): only the cone's three rows are divided by 4, b included
        let mut qp = rows(
            &[([100.0, -200.0], 3.0), ([-4.0, 2.0], 8.0), ([0.0, 50.0], 1.0), ([30.0, 0.0], -2.0)],
            vec![Cone::Nonneg(1), Cone::Soc(3)],
        );
        let factor = scale_cones(&mut qp);
        assert_eq!(factor, [1.0, 0.25, 0.25, 0.25]);
        // exact: division by a power of two (`Triplets::push` stores no zeros)
        let a: Vec<f64> = qp.a.entries.iter().map(|e| e.2).collect();
        assert_eq!(a, [100.0, -200.0, -1.0, 0.5, 12.5, 7.5]);
        assert_eq!(qp.b, [3.0, 2.0, 0.25, -0.5]);
        // a cone whose first row is zero or not finite is left as it is (no division by 0 or ∞)
        for lead in [0.0, f64::INFINITY] {
            let mut qp = rows(&[([lead, 0.0], 1.0), ([0.0, 3.0], 2.0)], vec![Cone::Soc(2)]);
            assert_eq!(scale_cones(&mut qp), [1.0, 1.0], "first row {lead}");
            assert_eq!(qp.b, [1.0, 2.0]);
        }
    }
}
