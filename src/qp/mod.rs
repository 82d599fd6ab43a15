//! The LTV problem (14) (and (20) with the contraction constraint) as a quadratic program.
//!
//! [`MpcProblem`] holds the staged data; [`SparseQp`] is its sparse staged form (states kept as
//! variables) in the conic form `min ½xᵀPx + qᵀx s.t. Ax + s = b, s ∈ 𝒦` that Clarabel takes;
//! [`condensed`] builds the same problem a second way with the states eliminated; [`kkt`]
//! checks any solution against the QP data, independent of the solver's own report.
//!
//! ```
//! use mpcc::qp::{kkt::kkt_residuals, ClarabelBackend, QpBackend, SolverSettings};
//! use mpcc::path::Path;
//! use mpcc::{Controller, ControllerSettings, Discretisation, Line, PlantParams};
//! let path = Line::new([0.0, 0.0], [20.0, 10.0])?;
//! let model = PlantParams::table_ii().model(Discretisation::Zoh);
//! let c = Controller::new(&path, model.clone(), ControllerSettings::paper(10.0, 10.0, 0.22))?;
//! let xi = model.at_rest(&path, path.theta_start());
//! let problem = c.problem(&xi, path.theta_start(), c.warm_start())?; // (14) about the zero plan
//! let sol = ClarabelBackend::new(SolverSettings::default()).solve(&problem);
//! assert!(sol.status.is_usable());
//! assert!(kkt_residuals(&problem.to_sparse(), &sol.x, &sol.z).max() <= 1e-9);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod clarabel_backend;
pub mod condensed;
pub mod kkt;
pub mod riccati;
mod sparse;

pub use crate::ltv::StageCost;
pub use crate::plan::Plan;
pub use clarabel_backend::ClarabelBackend;
pub use riccati::RiccatiBackend;
pub use sparse::{Cone, SparseQp, StageLayout, Triplets};

use crate::cost::Weights;
use crate::model::{LinearModel, Matrix, Vector};
use serde::{Deserialize, Serialize};

/// The constraint set of (10): 𝒰 = {lower_j ≤ u_j ≤ upper_j} (§IV: |u_j| ≤ 1 A), v ∈ [0, v_max],
/// θ ∈ [θs, 0] and an optional box for 𝒳.
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    /// Lower input bounds, one per input (§IV: −1 A).
    pub u_lower: Vector,
    /// Upper input bounds, one per input (§IV: 1 A).
    pub u_upper: Vector,
    /// v_max of (4), mm per sample.
    pub v_max: f64,
    /// θs of (2), mm (< 0).
    pub theta_s: f64,
    /// Optional box 𝒳 = {lower ≤ ξ ≤ upper}.
    pub state_box: Option<(Vector, Vector)>,
}

/// The linearised contraction constraint (20)-(21) as a second-order cone on stage `stage`:
/// `‖L (ξ − ξ_d(θ̂) − ∇ξ_d(θ̂)(θ − θ̂))‖ + p |θ| ≤ rhs`, with `P = LᵀL` and θ ≤ 0 so |θ| = −θ.
#[derive(Debug, Clone, PartialEq)]
pub struct SocConstraint {
    /// Horizon stage (1..=N) that is time (l+1)N.
    pub stage: usize,
    /// L with P = LᵀL (upper Cholesky factor of P of (18)).
    pub chol_upper: Matrix,
    /// ξ_d(θ̂*) of (21).
    pub xi_d: Vector,
    /// ∇ξ_d(θ̂*) of (21).
    pub grad_xi_d: Vector,
    /// θ̂*_{(l+1)N,lN}, the expansion point of (21).
    pub theta_hat: f64,
    /// p of (18).
    pub p: f64,
    /// Right-hand side of (20): α‖·‖_V or ‖·‖_V − α̃.
    pub rhs: f64,
}

impl SocConstraint {
    /// Left-hand side of (20) at (ξ, θ): `‖ξ̃ᵃ, θ‖_V` with the linearised ξ_d of (21). Allocates
    /// nothing (L is applied row by row).
    pub fn lhs(&self, xi: &Vector, theta: f64) -> f64 {
        let dt = theta - self.theta_hat;
        let n = self.xi_d.len();
        let mut sum = 0.0;
        for r in 0..n {
            let mut acc = 0.0;
            for c in 0..n {
                acc += self.chol_upper[(r, c)] * (xi[c] - self.xi_d[c] - self.grad_xi_d[c] * dt);
            }
            sum += acc * acc;
        }
        sum.sqrt() + self.p * theta.abs()
    }

    /// A proof from the data alone that (20) is infeasible, as its margin (None when it does not
    /// prove it): θ advances by at most v_max a stage (4), so at this stage, from θ_k,
    /// `lhs ≥ p|θ_j| ≥ −p θ_j ≥ p (−θ_k − j v_max)`; when that exceeds rhs by more than the
    /// rounding of these sums (1e-9 relative), no plan meets (20).
    pub fn unreachable_margin(&self, theta0: f64, v_max: f64) -> Option<f64> {
        let least = self.p * (-theta0 - self.stage as f64 * v_max);
        let margin = least - self.rhs;
        (margin > 1e-9 * (1.0 + self.rhs.abs() + least.abs())).then_some(margin)
    }
}

/// One instance of problem (14)/(20) at time k.
#[derive(Debug, Clone, PartialEq)]
pub struct MpcProblem {
    /// The prediction model (1).
    pub model: LinearModel,
    /// ξ_k.
    pub xi0: Vector,
    /// θ_k.
    pub theta0: f64,
    /// u_{k−1}, for Δu_k.
    pub u_prev: Vector,
    /// v_{k−1}, for Δv_k.
    pub v_prev: f64,
    /// Stage data for i = 1..N (index i−1).
    pub stages: Vec<StageCost>,
    /// Weights (8).
    pub weights: Weights,
    /// Constraints (10).
    pub limits: Limits,
    /// The contraction constraint of (20), if imposed.
    pub contraction: Option<SocConstraint>,
}

impl MpcProblem {
    /// Horizon N.
    pub fn horizon(&self) -> usize {
        self.stages.len()
    }

    /// J^a of (13) for a plan and its predicted trajectory, summed from the stage errors: the
    /// backends report this rather than `½xᵀPx + qᵀx + constant`, whose terms are ~1e8 at the
    /// path's start (the linearisation is in absolute coordinates) and cancel to J^a ~ 1e-2 at
    /// its end, with a rounding error of ~1e-7.
    pub fn objective_13(&self, plan: &Plan, xi: &[Vector], theta: &[f64]) -> f64 {
        let qm = self.weights.q_matrix();
        let r = &self.weights.r;
        let nu = self.u_prev.len();
        let [ix, iy] = self.model.position();
        // Δ = w_i − w_{i−1} with w = (u, v), w_{−1} = (u_{k−1}, v_{k−1}), once per stage and on
        // the stack for up to seven inputs (the XY table has two): this runs on every step
        let mut stack = [0.0; 8];
        let mut heap = Vec::new();
        let delta: &mut [f64] = if nu < stack.len() {
            &mut stack[..=nu]
        } else {
            heap.resize(nu + 1, 0.0);
            &mut heap
        };
        let mut j = 0.0;
        for i in 0..self.horizon() {
            let e = self.stages[i].errors(xi[i][ix], xi[i][iy], theta[i]);
            let (u_prev, v_prev) = if i == 0 { (&self.u_prev, self.v_prev) } else { (&plan.u[i - 1], plan.v[i - 1]) };
            for (d, (u, p)) in delta.iter_mut().zip(plan.u[i].iter().zip(u_prev.iter())) {
                *d = u - p;
            }
            delta[nu] = plan.v[i] - v_prev;
            let mut quad = 0.0;
            for (row, da) in r.iter().zip(delta.iter()) {
                for (rab, db) in row.iter().zip(delta.iter()) {
                    quad += da * rab * db;
                }
            }
            j += (e.transpose() * qm * e)[0] - self.weights.q_theta * theta[i] + quad;
        }
        j
    }
}

/// How a QP solve ended. An outcome, not an error: the controller records it and applies its
/// fallback when it is not [`QpStatus::Solved`] or [`QpStatus::AlmostSolved`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QpStatus {
    /// Solved to the requested tolerances.
    Solved,
    /// Solved to reduced tolerances.
    AlmostSolved,
    /// Iteration limit reached.
    MaxIterations,
    /// Certificate of primal infeasibility (Assumption 3 fails).
    Infeasible,
    /// Numerical failure or lack of progress.
    NumericalError,
    /// Non-finite data were passed in.
    InvalidData,
    /// The step's budget ([`SolveBudget`]) ran out first: the solution is the last iterate (it
    /// satisfies the dynamics; the controller applies it, [`crate::controller::StepBudget`]).
    OverBudget,
}

impl QpStatus {
    /// True when the solution may be applied.
    pub fn is_usable(self) -> bool {
        matches!(self, QpStatus::Solved | QpStatus::AlmostSolved)
    }
}

impl std::fmt::Display for QpStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = match self {
            QpStatus::Solved => "solved",
            QpStatus::AlmostSolved => "almost_solved",
            QpStatus::MaxIterations => "max_iterations",
            QpStatus::Infeasible => "infeasible",
            QpStatus::NumericalError => "numerical_error",
            QpStatus::InvalidData => "invalid_data",
            QpStatus::OverBudget => "over_budget",
        };
        f.write_str(s)
    }
}

/// The solution of one [`MpcProblem`].
#[derive(Debug, Clone, PartialEq)]
pub struct QpSolution {
    /// Optimal inputs u*, v*.
    pub plan: Plan,
    /// Predicted ξ_{k+1..k+N}.
    pub xi: Vec<Vector>,
    /// Predicted θ_{k+1..k+N}.
    pub theta: Vec<f64>,
    /// J^a of (13) at the solution (including constants).
    pub objective: f64,
    /// Outcome.
    pub status: QpStatus,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Primal variables in the [`SparseQp`] layout.
    pub x: Vec<f64>,
    /// Dual variables in the [`SparseQp`] layout.
    pub z: Vec<f64>,
    /// The [`QpBackend::name`] of the solver that produced it (the Riccati backend hands a QP
    /// that ends in a numerical error to Clarabel).
    pub solver: &'static str,
}

/// A QP solver for [`MpcProblem`].
pub trait QpBackend: Send {
    /// A short name, written into [`QpSolution::solver`] and the step log: a backend of one's
    /// own reports itself, not one of the built-in kinds.
    fn name(&self) -> &'static str;
    /// Solves (14), or (20) when `problem.contraction` is set.
    fn solve(&mut self, problem: &MpcProblem) -> QpSolution;

    /// [`QpBackend::solve`] into a caller-owned solution, reusing its buffers: backends that
    /// override it (the Riccati one) do not allocate once the sizes are set.
    fn solve_into(&mut self, problem: &MpcProblem, out: &mut QpSolution) {
        *out = self.solve(problem);
    }

    /// The backend as `Any`, so that [`crate::Controller::backend_as`] can hand out its own type;
    /// a backend of one's own returns `Some(self)` to be reachable that way.
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        None
    }

    /// [`QpBackend::as_any`], mutable.
    fn as_any_mut(&mut self) -> Option<&mut dyn std::any::Any> {
        None
    }

    /// What the next solves may spend (None: only [`SolverSettings::max_iter`]); true if this
    /// backend keeps it. A backend that keeps a budget stops within one iteration of it with
    /// [`QpStatus::OverBudget`] and hands nothing to a slower fallback. The controller sets it
    /// per step ([`crate::controller::StepBudget`]); the default keeps none. Both backends here
    /// keep it.
    fn set_budget(&mut self, budget: Option<SolveBudget>) -> bool {
        let _ = budget;
        false
    }
}

/// What one solve may spend: its share of a step's budget.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SolveBudget {
    /// Factorisations (iterations), at most.
    pub iterations: u32,
    /// No iteration starts after this instant (monotonic clock).
    pub deadline: Option<std::time::Instant>,
}

impl SolveBudget {
    /// True when nothing is left: no iteration, or the deadline has passed.
    pub fn spent(&self) -> bool {
        self.iterations == 0 || past(self.deadline)
    }

    /// What is left after `iterations` of it were used.
    pub fn after(self, iterations: u32) -> SolveBudget {
        SolveBudget { iterations: self.iterations.saturating_sub(iterations), ..self }
    }
}

/// Whether a budget's deadline has passed (no deadline: never).
#[inline(always)]
pub(crate) fn past(deadline: Option<std::time::Instant>) -> bool {
    deadline.is_some_and(|d| std::time::Instant::now() >= d)
}

impl QpSolution {
    /// An empty solution, to be filled by [`QpBackend::solve_into`].
    pub fn empty() -> Self {
        QpSolution {
            plan: Plan::default(),
            xi: Vec::new(),
            theta: Vec::new(),
            objective: f64::NAN,
            status: QpStatus::InvalidData,
            iterations: 0,
            x: Vec::new(),
            z: Vec::new(),
            solver: "",
        }
    }
}

/// Which QP backend the controller uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum BackendKind {
    /// Clarabel on the sparse staged QP (reference).
    #[default]
    Clarabel,
    /// Structure-exploiting interior point with a Riccati recursion (real time).
    Riccati,
}

impl BackendKind {
    /// The name its backend reports ([`QpBackend::name`]).
    pub fn name(self) -> &'static str {
        match self {
            BackendKind::Clarabel => ClarabelBackend::NAME,
            BackendKind::Riccati => RiccatiBackend::NAME,
        }
    }

    /// A fresh backend of this kind.
    pub fn create(self, settings: &SolverSettings) -> Box<dyn QpBackend> {
        match self {
            BackendKind::Clarabel => Box::new(ClarabelBackend::new(*settings)),
            BackendKind::Riccati => Box::new(RiccatiBackend::new(*settings)),
        }
    }
}

/// Interior-point settings shared by the backends.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSettings {
    /// Iteration cap.
    pub max_iter: u32,
    /// Feasibility tolerance (Clarabel's `tol_feas`; the Riccati backend's primal, dual and
    /// complementarity tolerance).
    pub tol: f64,
    /// Clarabel's absolute duality-gap tolerance.
    pub tol_gap_abs: f64,
    /// Clarabel's relative duality-gap tolerance. Clarabel measures the gap relative to its own
    /// objective, which lacks J^a's constant and is ~1e5 times larger than J^a here, so 1e-14 is
    /// needed for J^a to within ~1e-8 relative (spec/s3a-ltv.md).
    pub tol_gap_rel: f64,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings { max_iter: 100, tol: 1e-10, tol_gap_abs: 1e-12, tol_gap_rel: 1e-14 }
    }
}
