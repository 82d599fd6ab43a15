//! Control Algorithm 1 (§III-B): the controller's settings, its state between steps, and one step.
//!
//! ```text
//! 1) Set l = 0, m = 0 and calculate û*_0, v̂*_0 using Procedure 1
//! 2) Linearise the prediction of ‖ξ̃_{(l+1)N}, θ_{(l+1)N}‖_V using (21) and û*_{lN}, v̂*_{lN}
//! 3) Linearise the predictions of ε̂c and ε̂l using (11)-(12) and û*_{lN+m}, v̂*_{lN+m}
//! 4) Solve the constrained optimisation (20) to obtain u*_{lN+m} and v*_{lN+m}
//! 5) Apply the first element of u*_{lN+m} to the plant and update θ_k with the first of v*
//! 6) Calculate û*_{lN+m+1}, v̂*_{lN+m+1} from u*_{lN+m}, v*_{lN+m}
//! 7) If m = N − 1, set m = 0, increment l and return to Step 2. Otherwise increment m, Step 3.
//! ```
//!
//! Step 1 is [`Controller::initialise`], steps 2-7 are one [`Controller::step`]. Step 4 follows §IV:
//! the QP (14) is solved first and the QCQP (20) only when the QP's prediction violates the
//! linearised contraction constraint. The closed loop around it (plant, disturbances, the step
//! log) is [`crate::simulation`].
//!
//! ```
//! use mpcc::path::Path;
//! use mpcc::{Controller, ControllerSettings, Discretisation, PlantParams};
//! let path = mpcc::path::Line::new([0.0, 0.0], [20.0, 10.0])?;
//! let model = PlantParams::table_ii().model(Discretisation::Zoh);
//! let mut controller = Controller::new(&path, model.clone(), ControllerSettings::paper(10.0, 10.0, 0.22))?;
//! let (mut xi, mut theta) = (model.at_rest(&path, path.theta_start()), path.theta_start());
//! controller.initialise(&xi, theta)?; // Procedure 1
//! for _ in 0..5 {
//!     let out = controller.step(&xi, theta)?; // steps 2-7
//!     assert!(out.status.is_usable() && out.v >= 0.0);
//!     xi = model.dynamics().step(&xi, &out.u)?; // the plant: here the model itself
//!     theta += out.v;
//! }
//! assert_eq!(controller.k(), 5);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod access;
mod budget;
mod input_bounds;
mod inputs;
mod outcome;
mod settings;

pub use budget::{StepBudget, MAX_BUDGET_MS};
use inputs::StepRecordParts;
pub use inputs::THETA_SLACK;
pub use outcome::{BlockInfo, ContractionOutcome, NonFinite, StepOutput};
pub use settings::{ControllerSettings, InputBounds};

use crate::contraction::{block_index, v_norm_with};
use crate::cost::{cost_7, Weights};
use crate::error::{OutOfRange, SetupError};
use crate::ltv::{linearise_into, rollout};
use crate::model::{Matrix, Model, Vector};
use crate::path::PathRef;
use crate::plan::Plan;
use crate::qp::{Limits, MpcProblem, QpBackend, QpSolution, QpStatus, SocConstraint};
use crate::warm_start::{procedure_1, shift_zero_in_place, Procedure1Report};
use std::time::Instant;

/// Relative tolerance of the linearised (20) on the QP's prediction: `lhs ≤ rhs (1 + CONE_TOL)`
/// counts as satisfied. The QCQP is solved to KKT residuals ≤ 1e-9 relative
/// ([`crate::qp::clarabel_backend::ACCEPT_KKT`]), so its own solutions pass this test.
pub const CONE_TOL: f64 = 1e-9;

/// Control Algorithm 1 for a path and a model (1) with ξ_d.
pub struct Controller<'a> {
    path: PathRef<'a>,
    model: Model,
    settings: ControllerSettings,
    backend: Box<dyn QpBackend>,
    warm: Plan,
    u_prev: Vector,
    v_prev: f64,
    k: usize,
    block: Option<BlockInfo>,
    consecutive_failures: usize,
    /// L with P = LᵀL (empty without the constraint).
    chol: Matrix,
    // buffers reused by every step, so that a step allocates nothing once warm
    problem: MpcProblem,
    sol: QpSolution,
    qcqp: QpSolution,
    applied_solution: bool,
    soc: Option<SocConstraint>,
    work: [Vector; 2],
    e: Vector,
    out: StepOutput,
}

impl<'a> Controller<'a> {
    /// A controller for `path` predicting with `model`; the settings are validated against the
    /// model's sizes. `path` is borrowed (`&path`) or shared (`Arc::new(path)`, a `'static`
    /// controller that owns its path; [`PathRef`]).
    pub fn new(path: impl Into<PathRef<'a>>, model: Model, settings: ControllerSettings) -> Result<Self, SetupError> {
        let path = path.into();
        let (nx, nu) = (model.nx(), model.nu());
        settings.validate(nx, nu)?;
        settings.validate_for_path(path.length())?;
        let backend = settings.backend.create(&settings.solver);
        let theta_s = path.theta_start();
        let problem = MpcProblem {
            model: model.dynamics().clone(),
            xi0: Vector::zeros(nx),
            theta0: theta_s,
            u_prev: Vector::zeros(nu),
            v_prev: 0.0,
            stages: Vec::with_capacity(settings.horizon),
            weights: settings.weights.clone(),
            limits: Limits {
                u_lower: settings.u_max.lower(nu),
                u_upper: settings.u_max.upper(nu),
                v_max: settings.v_max,
                theta_s,
                state_box: settings
                    .state_box
                    .as_ref()
                    .map(|(l, h)| (Vector::from_column_slice(l), Vector::from_column_slice(h))),
            },
            contraction: None,
        };
        let chol = settings.contraction.as_ref().map_or(Matrix::zeros(0, 0), |c| c.chol_upper());
        let soc = settings.contraction.as_ref().map(|c| SocConstraint {
            stage: settings.horizon,
            chol_upper: chol.clone(),
            xi_d: Vector::zeros(nx),
            grad_xi_d: Vector::zeros(nx),
            theta_hat: 0.0,
            p: c.p,
            rhs: 0.0,
        });
        Ok(Controller {
            path,
            warm: Plan::zeros(settings.horizon, nu),
            settings,
            backend,
            u_prev: Vector::zeros(nu),
            v_prev: 0.0,
            k: 0,
            block: None,
            consecutive_failures: 0,
            chol,
            problem,
            sol: QpSolution::empty(),
            qcqp: QpSolution::empty(),
            applied_solution: false,
            soc,
            work: [Vector::zeros(nx), Vector::zeros(nx)],
            e: Vector::zeros(nx),
            out: StepOutput {
                u: Vector::zeros(nu),
                v: 0.0,
                status: QpStatus::InvalidData,
                iterations: 0,
                fallback: false,
                contraction: ContractionOutcome::Off,
                qcqp_solver: None,
                qp_solver: "",
                block: None,
                solve_time: 0.0,
                non_finite: None,
            },
            model,
        })
    }

    /// The same controller with `backend` solving its QPs (14) and QCQPs (20) instead of the one
    /// `settings.backend` names (for a solver of one's own, or to test the fallbacks).
    pub fn with_backend(mut self, backend: Box<dyn QpBackend>) -> Self {
        self.backend = backend;
        self
    }

    /// The solution whose first element the last [`Controller::step`] applied (None after a
    /// fallback or before the first step).
    pub fn last_solution(&self) -> Option<&QpSolution> {
        self.applied_solution.then_some(&self.sol)
    }

    /// The problem (14) at (ξ, θ) linearised about `plan` (Algorithm 1 step 3). ξ of n finite
    /// entries, θ finite in [θs, 0] and a plan of N inputs of n_u (and N speeds); else an `Err`
    /// names which.
    pub fn problem(&self, xi: &Vector, theta: f64, plan: &Plan) -> Result<MpcProblem, OutOfRange> {
        self.check_measurement(xi, theta, true)?;
        self.check_plan(plan)?;
        Ok(self.problem_of(xi, theta, plan))
    }

    /// [`Controller::problem`] on checked sizes.
    fn problem_of(&self, xi: &Vector, theta: f64, plan: &Plan) -> MpcProblem {
        let mut p = self.problem.clone();
        let mut work = self.work.clone();
        self.fill_problem(&mut p, xi, theta, plan, &mut work);
        p
    }

    /// Fills `p` with (14) at (ξ, θ) linearised about `plan`, reusing its buffers.
    fn fill_problem(&self, p: &mut MpcProblem, xi: &Vector, theta: f64, plan: &Plan, work: &mut [Vector; 2]) {
        linearise_into(&*self.path, self.model.dynamics(), xi, theta, plan, &mut p.stages, work);
        p.xi0.copy_from(xi);
        p.theta0 = theta;
        p.u_prev.copy_from(&self.u_prev);
        p.v_prev = self.v_prev;
        p.contraction = None;
    }

    /// Algorithm 1 step 1: Procedure 1 from the zero plan at (ξ_0, θ_0).
    ///
    /// ξ_0 must have the model's n entries, all finite, and θ_0 be finite in [θs, 0]; else an
    /// `Err` names it.
    pub fn initialise(&mut self, xi0: &Vector, theta0: f64) -> Result<Procedure1Report, OutOfRange> {
        self.check_measurement(xi0, theta0, true)?;
        let settings = self.settings.procedure1;
        let initial = Plan::zeros(self.settings.horizon, self.model.nu());
        // Procedure 1 runs on the controller's own backend, so that the first step starts from
        // its last iterate (the Riccati backend warm-starts; a cold first step took 14 iterations).
        let mut backend = std::mem::replace(&mut self.backend, self.settings.backend.create(&self.settings.solver));
        // the sizes were checked above, and every plan comes from a solver of this problem
        let (plan, report) = procedure_1(initial, &settings, |plan| {
            let problem = self.problem_of(xi0, theta0, plan);
            let sol = backend.solve(&problem);
            let cost = self.cost_of(xi0, theta0, &sol.plan);
            (sol, cost)
        });
        self.backend = backend;
        self.warm = plan;
        self.k = 0;
        self.block = None;
        Ok(report)
    }

    /// J of (7) for `plan` from (ξ, θ), with the sizes of [`Controller::problem`].
    pub fn true_cost(&self, xi: &Vector, theta: f64, plan: &Plan) -> Result<f64, OutOfRange> {
        self.check_measurement(xi, theta, true)?;
        self.check_plan(plan)?;
        Ok(self.cost_of(xi, theta, plan))
    }

    /// [`Controller::true_cost`] on checked sizes.
    fn cost_of(&self, xi: &Vector, theta: f64, plan: &Plan) -> f64 {
        let (xs, ts) = rollout(self.model.dynamics(), xi, theta, plan);
        let pos = self.model.dynamics().position();
        cost_7(&*self.path, &self.settings.weights, pos, &xs, &ts, plan, &self.u_prev, self.v_prev)
    }

    /// Algorithm 1 step 2 for the current k at the measured (ξ, θ): a new block at k = lN
    /// (linearised about the warm start û*_{lN}, v̂*_{lN}), else the current block. `e` is work
    /// space for ξ̃ (length n).
    fn block_at(&self, xi: &Vector, theta: f64, e: &mut Vector) -> Option<BlockInfo> {
        let c = self.settings.contraction.as_ref()?;
        let (l, _) = block_index(self.k, self.settings.horizon);
        if let Some(b) = self.block.filter(|b| b.l == l) {
            return Some(b);
        }
        // ξ̃_{lN} = ξ_{lN} − ξ_d(θ_{lN}) of (15)
        self.model.equilibrium().eval(&self.path.point(theta), 0, e);
        for (ei, x) in e.iter_mut().zip(xi.iter()) {
            *ei = x - *ei;
        }
        let v_norm = v_norm_with(&self.chol, c.p, e, theta);
        Some(BlockInfo { l, v_norm, bound: c.bound(v_norm), theta_hat_end: theta + self.warm.v.iter().sum::<f64>() })
    }

    /// Writes the block's linearised constraint (20)-(21) for the current k into `soc`.
    fn fill_constraint(&self, b: &BlockInfo, soc: &mut SocConstraint) {
        let (_, m) = block_index(self.k, self.settings.horizon);
        let pt = self.path.point(b.theta_hat_end);
        self.model.equilibrium().eval(&pt, 0, &mut soc.xi_d);
        self.model.equilibrium().eval(&pt, 1, &mut soc.grad_xi_d);
        soc.stage = self.settings.horizon - m;
        soc.theta_hat = b.theta_hat_end;
        soc.rhs = b.bound;
    }

    /// The linearised contraction constraint (20)-(21) that [`Controller::step`] imposes at the
    /// current k when it measures (ξ, θ): at k = lN a new block is linearised from (ξ_{lN}, θ_{lN})
    /// and the warm start, for 0 < m < N the block's constraint holds (binding stage N − m).
    /// None without a contraction constraint.
    pub fn contraction_constraint(&self, xi: &Vector, theta: f64) -> Option<SocConstraint> {
        let mut e = Vector::zeros(self.model.nx());
        let b = self.block_at(xi, theta, &mut e)?;
        let mut soc = self.soc.clone()?;
        self.fill_constraint(&b, &mut soc);
        Some(soc)
    }

    /// One pass of Algorithm 1 steps 2-7 at the measured (ξ_k, θ_k). With the Riccati backend it
    /// allocates nothing once warm (`tests/alloc.rs`), the QCQP (20) included unless it falls
    /// back to Clarabel.
    ///
    /// A ξ of another length than the model's n, or a finite θ outside [θs, 0] (by more than
    /// [`THETA_SLACK`]), is an `Err` naming it. A non-finite ξ or θ is an outcome, not an error: no
    /// QP is solved, the step reports [`QpStatus::InvalidData`] with [`NonFinite::MeasuredState`]
    /// and applies the fallback plan, as for a failed solve.
    pub fn step(&mut self, xi: &Vector, theta: f64) -> Result<&StepOutput, OutOfRange> {
        self.check_measurement(xi, theta, false)?;
        let t0 = Instant::now();
        if !(xi.iter().all(|v| v.is_finite()) && theta.is_finite()) {
            return Ok(self.step_without_solution(t0, NonFinite::MeasuredState));
        }
        // step 2: once per block (k = lN), linearise the contraction about the warm start.
        let mut e = std::mem::take(&mut self.e);
        self.block = self.block_at(xi, theta, &mut e);
        self.e = e;
        if let (Some(b), Some(mut soc)) = (self.block, self.soc.take()) {
            self.fill_constraint(&b, &mut soc);
            self.soc = Some(soc);
        }
        // step 3: linearise (11)-(12) about the rollout of the warm start (the problem's buffers
        // are taken out and put back, so nothing is allocated).
        let mut p = std::mem::replace(&mut self.problem, empty_problem());
        let mut work = std::mem::replace(&mut self.work, [Vector::zeros(0), Vector::zeros(0)]);
        self.fill_problem(&mut p, xi, theta, &self.warm, &mut work);
        self.work = work;
        if !p.stages.iter().all(|s| s.c.iter().chain(s.j.iter()).all(|v| v.is_finite())) {
            self.problem = p;
            return Ok(self.step_without_solution(t0, NonFinite::Linearisation));
        }
        let mut non_finite = None;
        // step 4: QP (14) first; QCQP (20) only if the QP's prediction violates the contraction;
        // both within the step's budget, if there is one.
        let budget = self.settings.step_budget.map(|b| b.starting_at(t0));
        self.backend.set_budget(budget);
        self.backend.solve_into(&p, &mut self.sol);
        let mut iterations = self.sol.iterations;
        let qp_solver = self.sol.solver;
        let mut contraction = ContractionOutcome::Off;
        let mut qcqp_solver = None;
        if let (Some(soc), Some(_)) = (&self.soc, self.block) {
            let i = soc.stage - 1;
            let s = &self.sol;
            // what the QP left of the step's budget, for the QCQP
            let left = budget.map(|b| b.after(s.iterations));
            contraction = if s.status == QpStatus::OverBudget {
                ContractionOutcome::OverBudget
            } else if !s.status.is_usable() {
                ContractionOutcome::QpFailed
            } else if soc.lhs(&s.xi[i], s.theta[i]) <= soc.rhs * (1.0 + CONE_TOL) {
                ContractionOutcome::SatisfiedByQp
            } else if left.is_some_and(|b| b.spent()) {
                ContractionOutcome::OverBudget
            } else {
                self.backend.set_budget(left);
                // the constraint is moved into the problem and back (a clone would allocate)
                p.contraction = self.soc.take();
                self.backend.solve_into(&p, &mut self.qcqp);
                self.soc = p.contraction.take();
                iterations += self.qcqp.iterations;
                qcqp_solver = Some(self.qcqp.solver);
                match self.qcqp.status {
                    st if st.is_usable() => {
                        std::mem::swap(&mut self.sol, &mut self.qcqp);
                        ContractionOutcome::QcqpSolved
                    }
                    QpStatus::Infeasible => ContractionOutcome::Infeasible,
                    QpStatus::OverBudget => ContractionOutcome::OverBudget,
                    _ => ContractionOutcome::QcqpFailed,
                }
            };
        }
        if budget.is_some() {
            self.backend.set_budget(None);
        }
        p.contraction = None;
        self.problem = p;
        let solve_time = t0.elapsed().as_secs_f64();
        let sol = &self.sol;
        let finite_solution =
            sol.plan.u.iter().all(|u| u.iter().all(|x| x.is_finite())) && sol.plan.v.iter().all(|v| v.is_finite());
        // a QP over budget applies its last iterate (the budget's documented result)
        let applicable = sol.status.is_usable() || sol.status == QpStatus::OverBudget;
        if non_finite.is_none() && applicable && !finite_solution {
            non_finite = Some(NonFinite::QpSolution);
        }
        let usable = applicable && finite_solution;
        let status = if applicable && !usable { QpStatus::NumericalError } else { sol.status };
        if usable {
            self.warm.copy_from(&self.sol.plan);
        }
        let out = StepRecordParts { status, iterations, contraction, qcqp_solver, qp_solver, non_finite };
        Ok(self.apply(usable, out, solve_time))
    }

    /// A step whose data are not finite: no QP is solved; InvalidData and the fallback plan.
    fn step_without_solution(&mut self, t0: Instant, location: NonFinite) -> &StepOutput {
        let out = StepRecordParts {
            status: QpStatus::InvalidData,
            iterations: 0,
            contraction: if self.settings.contraction.is_some() {
                ContractionOutcome::QpFailed
            } else {
                ContractionOutcome::Off
            },
            qcqp_solver: None,
            qp_solver: self.sol.solver,
            non_finite: Some(location),
        };
        self.block = None;
        self.apply(false, out, t0.elapsed().as_secs_f64())
    }

    /// Steps 5-7 of Algorithm 1 after the solve: the first elements of the warm start applied
    /// (the new plan if `usable`, else the shifted previous plan), the shift, k + 1.
    fn apply(&mut self, usable: bool, parts: StepRecordParts, solve_time: f64) -> &StepOutput {
        // Fallback: the shifted previous plan (still feasible for (10) on the nominal model).
        let fallback = !usable;
        if usable {
            self.consecutive_failures = 0;
        } else {
            self.consecutive_failures += 1;
        }
        self.applied_solution = usable;
        // step 5: apply the first elements, projected onto 𝒰 and [0, v_max] to remove
        // solver-tolerance violations (≤ tol).
        let (lo, hi) = (&self.problem.limits.u_lower, &self.problem.limits.u_upper);
        for (j, (o, w)) in self.out.u.iter_mut().zip(self.warm.u[0].iter()).enumerate() {
            *o = w.clamp(lo[j], hi[j]);
        }
        let v = self.warm.v[0].clamp(0.0, self.settings.v_max);
        self.u_prev.copy_from(&self.out.u);
        self.v_prev = v;
        // step 6: shift and append zero inputs (§III-A-2), in place.
        shift_zero_in_place(&mut self.warm);
        // step 7: advance k = lN + m.
        self.k += 1;
        let out = &mut self.out;
        out.v = v;
        out.status = parts.status;
        out.iterations = parts.iterations;
        out.fallback = fallback;
        out.contraction = parts.contraction;
        out.qcqp_solver = parts.qcqp_solver;
        out.qp_solver = parts.qp_solver;
        out.block = self.block;
        out.solve_time = solve_time;
        out.non_finite = parts.non_finite;
        &self.out
    }
}

/// A placeholder problem with no data (no allocation), swapped in while a step fills the real one.
fn empty_problem() -> MpcProblem {
    MpcProblem {
        model: crate::model::LinearModel::empty(),
        xi0: Vector::zeros(0),
        theta0: 0.0,
        u_prev: Vector::zeros(0),
        v_prev: 0.0,
        stages: Vec::new(),
        weights: Weights { q_c: 0.0, q_l: 0.0, q_theta: 0.0, r: Vec::new() },
        limits: Limits {
            u_lower: Vector::zeros(0),
            u_upper: Vector::zeros(0),
            v_max: 0.0,
            theta_s: 0.0,
            state_box: None,
        },
        contraction: None,
    }
}
