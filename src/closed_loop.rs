//! Control Algorithm 1 (§III-B) as a controller with a testable [`Controller::step`], and the
//! closed-loop driver [`simulate`] with its step log and the metrics of §IV (spec/table3.md).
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
//! Step 4 follows §IV: the QP (14) is solved first and the QCQP (20) only when the QP's
//! prediction violates the linearised contraction constraint.

use crate::contour::{contour_errors, project};
use crate::contraction::{block_index, xi_tilde, ContractionSettings};
use crate::cost::{cost_7, Weights};
use crate::error::{require_positive, ConfigError};
use crate::ltv::{linearise_into, rollout};
use crate::path::Path;
use crate::plant::{Discretisation, Input, LinearModel, PlantParams, State, IX, IY, NX};
use crate::qp::{
    BackendKind, Limits, MpcProblem, Plan, QpBackend, QpSolution, QpStatus, SocConstraint, SolverSettings,
};
use crate::warm_start::{procedure_1, shift_in_place, Procedure1Report, Procedure1Settings};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Relative tolerance of the linearised (20) on the QP's prediction: `lhs ≤ rhs (1 + CONE_TOL)`
/// counts as satisfied. The QCQP is solved to KKT residuals ≤ 1e-9 relative
/// ([`crate::qp::clarabel_backend::ACCEPT_KKT`]), so its own solutions pass this test.
pub const CONE_TOL: f64 = 1e-9;

/// Settings of the controller: the paper's parameters of (7)-(10), (18)-(20) and the numerics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSettings {
    /// Horizon N of (7) (§IV: 50).
    pub horizon: usize,
    /// Weights (8).
    pub weights: Weights,
    /// Current limit of 𝒰, A (§IV: 1).
    pub u_max: f64,
    /// v_max of (4), mm per sample.
    pub v_max: f64,
    /// Optional state box 𝒳 of (10): (lower, upper) per state; ±∞ for none.
    #[serde(default)]
    pub state_box: Option<([f64; NX], [f64; NX])>,
    /// Contraction constraint (20); `None` runs the plain LTV controller (14).
    #[serde(default)]
    pub contraction: Option<ContractionSettings>,
    /// Procedure 1 tolerances.
    #[serde(default)]
    pub procedure1: Procedure1Settings,
    /// QP backend.
    #[serde(default)]
    pub backend: BackendKind,
    /// Interior-point settings.
    #[serde(default)]
    pub solver: SolverSettings,
    /// Consecutive QP failures after which the run stops (fallback, spec/robustness.md).
    #[serde(default = "default_max_failures")]
    pub max_consecutive_failures: usize,
}

fn default_max_failures() -> usize {
    10
}

impl ControllerSettings {
    /// §IV's settings for a Table III weight pair, without the contraction constraint.
    pub fn paper(q_c: f64, q_theta: f64, v_max: f64) -> Self {
        ControllerSettings {
            horizon: 50,
            weights: Weights::paper(q_c, q_theta),
            u_max: 1.0,
            v_max,
            state_box: None,
            contraction: None,
            procedure1: Procedure1Settings::default(),
            backend: BackendKind::Clarabel,
            solver: SolverSettings::default(),
            max_consecutive_failures: default_max_failures(),
        }
    }

    /// Checks every field; errors name the field, value and allowed range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.horizon == 0 {
            return Err(ConfigError::out_of_range("controller.horizon", 0, ">= 1"));
        }
        self.weights.validate()?;
        require_positive("controller.u_max", self.u_max)?;
        require_positive("controller.v_max", self.v_max)?;
        if let Some((lo, hi)) = &self.state_box {
            for i in 0..NX {
                if lo[i].is_nan() || hi[i].is_nan() || lo[i] > hi[i] {
                    return Err(ConfigError::out_of_range(
                        format!("controller.state_box[{i}]"),
                        format!("[{}, {}]", lo[i], hi[i]),
                        "lower <= upper, not NaN",
                    ));
                }
            }
        }
        if let Some(c) = &self.contraction {
            c.validate()?;
        }
        self.procedure1.validate()?;
        require_positive("controller.solver.tol", self.solver.tol)?;
        require_positive("controller.solver.tol_gap_abs", self.solver.tol_gap_abs)?;
        require_positive("controller.solver.tol_gap_rel", self.solver.tol_gap_rel)?;
        if self.solver.max_iter == 0 {
            return Err(ConfigError::out_of_range("controller.solver.max_iter", 0, ">= 1"));
        }
        if self.max_consecutive_failures == 0 {
            return Err(ConfigError::out_of_range("controller.max_consecutive_failures", 0, ">= 1"));
        }
        Ok(())
    }
}

/// What step 4 did about the contraction constraint (20), recorded for every step.
///
/// Whenever the QCQP is solved or found infeasible, its solution (or the QP's) is the one applied;
/// the documented fallback for [`ContractionOutcome::QcqpFailed`] and
/// [`ContractionOutcome::Infeasible`] is the QP (14)'s solution (spec/s3b-stability.md, "Solving
/// the QCQP (20)").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContractionOutcome {
    /// No contraction constraint configured.
    Off,
    /// The QP (14) itself failed, so its prediction could not be checked against (20): the
    /// fallback plan was applied.
    QpFailed,
    /// The QP (14) already satisfied the linearised constraint.
    SatisfiedByQp,
    /// The QCQP (20) was solved and applied.
    QcqpSolved,
    /// The QCQP solver failed on a problem it did not show infeasible (a solver defect, counted and
    /// reported): the QP's solution was applied.
    QcqpFailed,
    /// The QCQP (20) is infeasible, proven by a checked Farkas certificate (Assumption 3
    /// violated): the QP's solution was applied.
    Infeasible,
}

impl ContractionOutcome {
    /// All outcomes, in the order of the summaries.
    pub const ALL: [ContractionOutcome; 6] = [
        ContractionOutcome::Off,
        ContractionOutcome::QpFailed,
        ContractionOutcome::SatisfiedByQp,
        ContractionOutcome::QcqpSolved,
        ContractionOutcome::QcqpFailed,
        ContractionOutcome::Infeasible,
    ];

    /// The snake_case name used in logs and the trajectory CSV.
    pub fn name(self) -> &'static str {
        match self {
            ContractionOutcome::Off => "off",
            ContractionOutcome::QpFailed => "qp_failed",
            ContractionOutcome::SatisfiedByQp => "satisfied_by_qp",
            ContractionOutcome::QcqpSolved => "qcqp_solved",
            ContractionOutcome::QcqpFailed => "qcqp_failed",
            ContractionOutcome::Infeasible => "infeasible",
        }
    }
}

impl std::fmt::Display for ContractionOutcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The outcome of one [`Controller::step`].
#[derive(Debug, Clone, PartialEq)]
pub struct StepOutput {
    /// Applied u_k (A).
    pub u: Input,
    /// Applied v_k (mm per sample).
    pub v: f64,
    /// Status of the QP (or QCQP) whose solution was applied.
    pub status: QpStatus,
    /// Interior-point iterations of all solves in this step.
    pub iterations: u32,
    /// Whether the shifted previous plan was applied because the QP failed.
    pub fallback: bool,
    /// Contraction handling.
    pub contraction: ContractionOutcome,
    /// ‖ξ̃_{lN}, θ_{lN}‖_V at the start of the current block (if the constraint is on).
    pub v_norm_block: Option<f64>,
    /// The linearised contraction constraint (20)-(21) in force at this step.
    pub constraint: Option<SocConstraint>,
    /// Wall time of linearise + solve, s.
    pub solve_time: f64,
    /// Where a non-finite value was met in this step, if anywhere: `"measured state"`,
    /// `"linearisation (11)-(12)"` or `"QP solution"`. The fallback was applied.
    pub non_finite: Option<&'static str>,
}

/// Contraction data held constant over one block of N steps (Algorithm 1 step 2).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Block {
    /// l of (17): the block these data belong to.
    l: usize,
    /// ‖ξ̃_{lN}, θ_{lN}‖_V.
    v_ln: f64,
    /// θ̂*_{(l+1)N,lN} = θ_{lN} + Σ v̂*: the end of the warm start's θ rollout (errata E8).
    theta_hat_end: f64,
}

/// Control Algorithm 1.
pub struct Controller<'a> {
    path: &'a dyn Path,
    plant: PlantParams,
    model: LinearModel,
    settings: ControllerSettings,
    backend: Box<dyn QpBackend>,
    warm: Plan,
    u_prev: Input,
    v_prev: f64,
    k: usize,
    block: Option<Block>,
    consecutive_failures: usize,
    // buffers reused by every step, so that a step allocates nothing once warm
    problem: MpcProblem,
    sol: QpSolution,
    qcqp: QpSolution,
    applied_solution: bool,
}

impl<'a> Controller<'a> {
    /// A controller for `path` whose prediction model (1) is `plant` discretised by `method`.
    pub fn new(
        path: &'a dyn Path,
        plant: PlantParams,
        method: Discretisation,
        settings: ControllerSettings,
    ) -> Result<Self, ConfigError> {
        plant.validate()?;
        settings.validate()?;
        let backend = settings.backend.create(&settings.solver);
        let model = plant.discrete(method);
        let problem = empty_problem(model, &settings, path.theta_start());
        Ok(Controller {
            path,
            plant,
            model,
            warm: Plan::zeros(settings.horizon),
            settings,
            backend,
            u_prev: Input::zeros(),
            v_prev: 0.0,
            k: 0,
            block: None,
            consecutive_failures: 0,
            problem,
            sol: QpSolution::empty(),
            qcqp: QpSolution::empty(),
            applied_solution: false,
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

    /// The prediction model.
    pub fn model(&self) -> &LinearModel {
        &self.model
    }

    /// The settings.
    pub fn settings(&self) -> &ControllerSettings {
        &self.settings
    }

    /// The current warm start û*_k, v̂*_k.
    pub fn warm_start(&self) -> &Plan {
        &self.warm
    }

    /// The time index k of the next step.
    pub fn k(&self) -> usize {
        self.k
    }

    /// Consecutive QP failures so far.
    pub fn consecutive_failures(&self) -> usize {
        self.consecutive_failures
    }

    /// The problem (14) at (ξ, θ) linearised about `plan` (Algorithm 1 step 3).
    pub fn problem(&self, xi: &State, theta: f64, plan: &Plan) -> MpcProblem {
        let mut p = empty_problem(self.model, &self.settings, self.path.theta_start());
        self.fill_problem(&mut p, xi, theta, plan);
        p
    }

    /// Fills `p` with (14) at (ξ, θ) linearised about `plan`, reusing its stage vector.
    fn fill_problem(&self, p: &mut MpcProblem, xi: &State, theta: f64, plan: &Plan) {
        linearise_into(self.path, &self.model, xi, theta, plan, &mut p.stages);
        p.model = self.model;
        p.xi0 = *xi;
        p.theta0 = theta;
        p.u_prev = self.u_prev;
        p.v_prev = self.v_prev;
        p.weights = self.settings.weights;
        p.limits = self.limits();
        p.contraction = None;
    }

    fn limits(&self) -> Limits {
        Limits {
            u_max: self.settings.u_max,
            v_max: self.settings.v_max,
            theta_s: self.path.theta_start(),
            state_box: self
                .settings
                .state_box
                .map(|(l, h)| (State::from_column_slice(&l), State::from_column_slice(&h))),
        }
    }

    /// Algorithm 1 step 1: Procedure 1 from the zero plan at (ξ_0, θ_0).
    pub fn initialise(&mut self, xi0: &State, theta0: f64) -> Procedure1Report {
        let settings = self.settings.procedure1;
        let initial = Plan::zeros(self.settings.horizon);
        // Procedure 1 runs on the controller's own backend, so that the first step starts from
        // its last iterate (the Riccati backend warm-starts; a cold first step took 14 iterations).
        let mut backend = std::mem::replace(&mut self.backend, self.settings.backend.create(&self.settings.solver));
        let (plan, report) = procedure_1(initial, &settings, |plan| {
            let problem = self.problem(xi0, theta0, plan);
            let sol = backend.solve(&problem);
            let cost = self.true_cost(xi0, theta0, &sol.plan);
            (sol, cost)
        });
        self.backend = backend;
        self.warm = plan;
        self.k = 0;
        self.block = None;
        report
    }

    /// J of (7) for `plan` from (ξ, θ).
    pub fn true_cost(&self, xi: &State, theta: f64, plan: &Plan) -> f64 {
        let (xs, ts) = rollout(&self.model, xi, theta, plan);
        cost_7(self.path, &self.settings.weights, &xs, &ts, plan, &self.u_prev, self.v_prev)
    }

    /// Algorithm 1 step 2 for the current k at the measured (ξ, θ): a new block at k = lN
    /// (linearised about the warm start û*_{lN}, v̂*_{lN}), else the current block.
    fn block_at(&self, xi: &State, theta: f64) -> Option<Block> {
        let c = self.settings.contraction.as_ref()?;
        let (l, _) = block_index(self.k, self.settings.horizon);
        match self.block {
            Some(b) if b.l == l => Some(b),
            _ => Some(Block {
                l,
                v_ln: c.v_norm(&xi_tilde(&self.plant, self.path, xi, theta), theta),
                theta_hat_end: theta + self.warm.v.iter().sum::<f64>(),
            }),
        }
    }

    /// The linearised contraction constraint (20)-(21) that [`Controller::step`] imposes at the
    /// current k when it measures (ξ, θ): at k = lN a new block is linearised from (ξ_{lN}, θ_{lN})
    /// and the warm start, for 0 < m < N the block's constraint holds (binding stage N − m).
    /// None without a contraction constraint.
    pub fn contraction_constraint(&self, xi: &State, theta: f64) -> Option<SocConstraint> {
        let c = self.settings.contraction.as_ref()?;
        let b = self.block_at(xi, theta)?;
        let (_, m) = block_index(self.k, self.settings.horizon);
        Some(c.linearise(&self.plant, self.path, self.settings.horizon, m, b.theta_hat_end, b.v_ln))
    }

    /// One pass of Algorithm 1 steps 2-7 at the measured (ξ_k, θ_k). With the Riccati backend it
    /// allocates nothing once warm (`tests/alloc.rs`); the QCQP (20) goes to Clarabel, which does.
    pub fn step(&mut self, xi: &State, theta: f64) -> StepOutput {
        let t0 = Instant::now();
        // step 2: once per block (k = lN), linearise the contraction about the warm start.
        let constraint = self.contraction_constraint(xi, theta);
        self.block = self.block_at(xi, theta);
        // step 3: linearise (11)-(12) about the rollout of the warm start (the problem's buffers
        // are taken out and put back, so nothing is allocated).
        let mut p = std::mem::replace(&mut self.problem, empty_problem(self.model, &self.settings, 0.0));
        self.fill_problem(&mut p, xi, theta, &self.warm);
        let mut non_finite = if !(xi.iter().all(|v| v.is_finite()) && theta.is_finite()) {
            Some("measured state")
        } else if !p.stages.iter().all(|s| s.c.iter().chain(s.j.iter()).all(|v| v.is_finite())) {
            Some("linearisation (11)-(12)")
        } else {
            None
        };
        // step 4: QP (14) first; QCQP (20) only if the QP's prediction violates the contraction.
        self.backend.solve_into(&p, &mut self.sol);
        let mut iterations = self.sol.iterations;
        let mut contraction = ContractionOutcome::Off;
        if let Some(soc) = constraint {
            let i = soc.stage - 1;
            let s = &self.sol;
            contraction = if !s.status.is_usable() {
                ContractionOutcome::QpFailed
            } else if soc.lhs(&s.xi[i], s.theta[i]) <= soc.rhs * (1.0 + CONE_TOL) {
                ContractionOutcome::SatisfiedByQp
            } else {
                p.contraction = Some(soc);
                self.backend.solve_into(&p, &mut self.qcqp);
                iterations += self.qcqp.iterations;
                match self.qcqp.status {
                    st if st.is_usable() => {
                        std::mem::swap(&mut self.sol, &mut self.qcqp);
                        ContractionOutcome::QcqpSolved
                    }
                    QpStatus::Infeasible => ContractionOutcome::Infeasible,
                    _ => ContractionOutcome::QcqpFailed,
                }
            };
        }
        self.problem = p;
        let solve_time = t0.elapsed().as_secs_f64();
        let sol = &self.sol;
        let finite_solution =
            sol.plan.u.iter().all(|u| u.iter().all(|x| x.is_finite())) && sol.plan.v.iter().all(|v| v.is_finite());
        if non_finite.is_none() && sol.status.is_usable() && !finite_solution {
            non_finite = Some("QP solution");
        }
        let usable = sol.status.is_usable() && finite_solution;
        let status = if sol.status.is_usable() && !usable { QpStatus::NumericalError } else { sol.status };
        // Fallback: the shifted previous plan (still feasible for (10) on the nominal model).
        let fallback = !usable;
        if usable {
            self.consecutive_failures = 0;
            self.warm.u.copy_from_slice(&sol.plan.u);
            self.warm.v.copy_from_slice(&sol.plan.v);
        } else {
            self.consecutive_failures += 1;
        }
        self.applied_solution = usable;
        // step 5: apply the first elements, projected onto 𝒰 and [0, v_max] to remove
        // solver-tolerance violations (≤ tol).
        let umax = self.settings.u_max;
        let u = self.warm.u[0].map(|x| x.clamp(-umax, umax));
        let v = self.warm.v[0].clamp(0.0, self.settings.v_max);
        self.u_prev = u;
        self.v_prev = v;
        // step 6: shift and append zero inputs (§III-A-2), in place.
        shift_in_place(&mut self.warm, Input::zeros(), 0.0);
        // step 7: advance k = lN + m.
        self.k += 1;
        StepOutput {
            u,
            v,
            status,
            iterations,
            fallback,
            contraction,
            v_norm_block: self.block.map(|b| b.v_ln),
            constraint,
            solve_time,
            non_finite,
        }
    }
}

/// A problem (14) with no stages yet (no allocation), filled by `Controller::fill_problem`.
fn empty_problem(model: LinearModel, settings: &ControllerSettings, theta_s: f64) -> MpcProblem {
    MpcProblem {
        model,
        xi0: State::zeros(),
        theta0: theta_s,
        u_prev: Input::zeros(),
        v_prev: 0.0,
        stages: Vec::new(),
        weights: settings.weights,
        limits: Limits { u_max: settings.u_max, v_max: settings.v_max, theta_s, state_box: None },
        contraction: None,
    }
}

/// Settings of the simulated closed loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSettings {
    /// The controller's model parameters (Table II).
    pub model: PlantParams,
    /// The controller's discretisation.
    pub model_discretisation: Discretisation,
    /// The simulated plant's parameters (equal to `model` unless studying mismatch).
    pub plant: PlantParams,
    /// The simulated plant's discretisation.
    pub plant_discretisation: Discretisation,
    /// δ: the path counts as traversed at the first k with θ_k ≥ −δ (mm).
    pub end_tolerance: f64,
    /// Step cap; reaching it ends the run with [`RunStatus::MaxSteps`].
    pub max_steps: usize,
    /// |θ_k − θ_r| above which the path counts as lost (mm).
    pub lost_threshold: f64,
    /// A step disturbance torque on the loads (not known to the controller).
    #[serde(default)]
    pub disturbance: Option<Disturbance>,
    /// Gaussian measurement noise on the measured x, y (the plant itself is not perturbed).
    #[serde(default)]
    pub noise: Option<MeasurementNoise>,
}

/// A step disturbance torque on the loads from step `start` on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Disturbance {
    /// First step at which the torque acts.
    pub start: usize,
    /// Torque on the x and y loads, N m.
    pub torque: [f64; 2],
}

/// Zero-mean Gaussian noise on the measured positions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasurementNoise {
    /// Standard deviation, mm.
    pub std: f64,
    /// Seed of the generator (xorshift64* with Box–Muller), so runs repeat exactly.
    pub seed: u64,
}

/// A seeded standard-normal generator (xorshift64*, Box–Muller).
#[derive(Debug, Clone)]
struct Gaussian {
    state: u64,
}

impl Gaussian {
    fn new(seed: u64) -> Self {
        Gaussian { state: seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1 }
    }

    fn uniform(&mut self) -> f64 {
        self.state ^= self.state >> 12;
        self.state ^= self.state << 25;
        self.state ^= self.state >> 27;
        let v = self.state.wrapping_mul(0x2545_F491_4F6C_DD1D);
        ((v >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    fn sample(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

impl SimulationSettings {
    /// Nominal simulation: plant = model = Table II with the given discretisation.
    pub fn nominal(method: Discretisation) -> Self {
        SimulationSettings {
            model: PlantParams::table_ii(),
            model_discretisation: method,
            plant: PlantParams::table_ii(),
            plant_discretisation: method,
            end_tolerance: 1e-3,
            max_steps: 5000,
            lost_threshold: 1.0,
            disturbance: None,
            noise: None,
        }
    }

    /// δ > 0, at least one step, valid plant parameters.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.model.validate()?;
        self.plant.validate()?;
        require_positive("simulation.end_tolerance", self.end_tolerance)?;
        require_positive("simulation.lost_threshold", self.lost_threshold)?;
        if let Some(d) = &self.disturbance {
            for (i, t) in d.torque.iter().enumerate() {
                crate::error::require_finite(&format!("simulation.disturbance.torque[{i}]"), *t)?;
            }
        }
        if let Some(n) = &self.noise {
            crate::error::require_nonnegative("simulation.noise.std", n.std)?;
        }
        if self.max_steps == 0 {
            return Err(ConfigError::out_of_range("simulation.max_steps", 0, ">= 1"));
        }
        Ok(())
    }
}

/// One row of the step log: the state at time k and the input applied over [k, k+1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// Time index k.
    pub k: usize,
    /// t = k Ts, s.
    pub t: f64,
    /// ξ_k.
    pub xi: [f64; NX],
    /// θ_k, mm.
    pub theta: f64,
    /// u_k, A (zero on the final row).
    pub u: [f64; 2],
    /// v_k, mm per sample (zero on the final row).
    pub v: f64,
    /// ε̂c(ξ_k, θ_k) of (5), mm.
    pub ec_hat: f64,
    /// ε̂l(ξ_k, θ_k) of (6), mm.
    pub el_hat: f64,
    /// ε^c of (3) by projection, mm.
    pub ec_true: f64,
    /// θ_r(x_k, y_k) of (3), mm: θ_k approximates it (§III); |θ_k − θ_r| measures the
    /// approximation's breakdown.
    pub theta_r: f64,
    /// QP status of the solve at k ("end" rows: solved with 0 iterations).
    pub status: QpStatus,
    /// Interior-point iterations at k.
    pub iterations: u32,
    /// Whether the fallback plan was applied.
    pub fallback: bool,
    /// Contraction handling at k.
    pub contraction: ContractionOutcome,
    /// Wall time of linearise + solve at k, s (0 on the final row).
    pub solve_time: f64,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunStatus {
    /// θ reached −δ: the path was traversed.
    Completed,
    /// The step cap was reached first.
    MaxSteps,
    /// `max_consecutive_failures` QP failures in a row: the axes were stopped (u = 0).
    SolverFailures {
        /// The step of the last failure.
        k: usize,
    },
    /// A non-finite value appeared.
    NonFinite {
        /// Where it arose.
        location: String,
        /// At which step.
        k: usize,
    },
}

/// The metrics of spec/table3.md.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// First k Ts at which θ_k ≥ −δ, s (None if never).
    pub traversal_time: Option<f64>,
    /// max_k |ε^c_k| (true contouring error (3)), mm.
    pub max_contour_error: f64,
    /// max_k |ε̂c_k| (approximation (5)), mm.
    pub max_contour_error_hat: f64,
    /// Path length / traversal time, mm/s (None if not traversed).
    pub mean_path_speed: Option<f64>,
    /// Controller steps taken.
    pub steps: usize,
    /// Steps whose QP did not solve.
    pub solver_failures: usize,
    /// Steps where the QCQP (20) was solved.
    pub qcqp_solves: usize,
    /// Steps where the QCQP solver failed on a problem not shown infeasible (QP solution applied).
    pub qcqp_failures: usize,
    /// Steps where the QCQP was proven infeasible (Assumption 3 violated; QP solution applied).
    pub qcqp_infeasible: usize,
    /// max_k |θ_k − θ_r(x_k, y_k)|, mm: how far the path parameter strayed from the projection.
    pub max_theta_mismatch: f64,
    /// First k at which |θ_k − θ_r| exceeded `SimulationSettings::lost_threshold`: the LTV
    /// approximation lost the path there (spec/table3.md, "Where the LTV scheme breaks down").
    pub path_lost_at: Option<usize>,
    /// Median wall time of linearise + solve, s.
    pub median_solve_time: f64,
    /// Largest wall time of linearise + solve, s.
    pub max_solve_time: f64,
}

impl Summary {
    /// The QCQP counts in one phrase, as `simulate`, `reproduce` and `sweep` print them:
    /// `QCQP (20) solved S, failed F, infeasible I`.
    pub fn qcqp_counts(&self) -> String {
        format!(
            "QCQP (20) solved {}, failed {}, infeasible {}",
            self.qcqp_solves, self.qcqp_failures, self.qcqp_infeasible
        )
    }
}

/// The contraction data of one block (Algorithm 1 step 2, at k = lN), for checking (19).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BlockRecord {
    /// l of (17).
    pub l: usize,
    /// k = lN.
    pub k: usize,
    /// θ_{lN}, mm.
    pub theta: f64,
    /// ‖ξ̃_{lN}, θ_{lN}‖_V of (18) (errata E5).
    pub v_norm: f64,
    /// The right-hand side of (19)/(20) for the block's end (l+1)N.
    pub bound: f64,
    /// θ̂*_{(l+1)N,lN}, the expansion point of (21).
    pub theta_hat_end: f64,
}

/// A closed-loop run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    /// The step log, k = 0..K.
    pub log: Vec<StepRecord>,
    /// Procedure 1's history at k = 0.
    pub procedure1: Procedure1Report,
    /// Metrics.
    pub summary: Summary,
    /// How it ended.
    pub status: RunStatus,
    /// One record per block l = 0, 1, … (if the contraction constraint is on): the data of
    /// Algorithm 1 step 2 at k = lN.
    pub blocks: Vec<BlockRecord>,
}

fn record(path: &dyn Path, k: usize, ts: f64, xi: &State, theta: f64) -> StepRecord {
    let e = contour_errors(path, xi[IX], xi[IY], theta);
    let pr = project(path, xi[IX], xi[IY]);
    let mut x = [0.0; NX];
    x.copy_from_slice(xi.as_slice());
    StepRecord {
        k,
        t: k as f64 * ts,
        xi: x,
        theta,
        u: [0.0; 2],
        v: 0.0,
        ec_hat: e.ec,
        el_hat: e.el,
        ec_true: pr.ec,
        theta_r: pr.theta_r,
        status: QpStatus::Solved,
        iterations: 0,
        fallback: false,
        contraction: ContractionOutcome::Off,
        solve_time: 0.0,
    }
}

/// The initial condition of §IV's runs: at rest at the path start (motor angle = load angle),
/// θ_0 = θs.
pub fn rest_at_start(path: &dyn Path, plant: &PlantParams) -> (State, f64) {
    let theta0 = path.theta_start();
    let start = path.point(theta0).pos;
    (plant.equilibrium(start.x, start.y), theta0)
}

/// Runs Control Algorithm 1 in closed loop from rest at the path start (θ_0 = θs, motor angle =
/// load angle, u_{−1} = 0, v_{−1} = 0) until θ_k ≥ −δ, the step cap, or a stop.
pub fn simulate(
    path: &dyn Path,
    sim: &SimulationSettings,
    settings: &ControllerSettings,
) -> Result<RunResult, ConfigError> {
    sim.validate()?;
    let (xi0, theta0) = rest_at_start(path, &sim.plant);
    simulate_from(path, sim, settings, xi0, theta0)
}

/// [`simulate`] from a given initial state (ξ_0, θ_0).
pub fn simulate_from(
    path: &dyn Path,
    sim: &SimulationSettings,
    settings: &ControllerSettings,
    xi0: State,
    theta0: f64,
) -> Result<RunResult, ConfigError> {
    simulate_observed(path, sim, settings, xi0, theta0, &mut |_, _| {})
}

/// [`simulate_from`] calling `progress(k, fraction of the path traversed)` after every step
/// (for progress bars; the run itself is unchanged).
pub fn simulate_observed(
    path: &dyn Path,
    sim: &SimulationSettings,
    settings: &ControllerSettings,
    xi0: State,
    theta0: f64,
    progress: &mut dyn FnMut(usize, f64),
) -> Result<RunResult, ConfigError> {
    sim.validate()?;
    let mut ctrl = Controller::new(path, sim.model, sim.model_discretisation, settings.clone())?;
    let plant = sim.plant.discrete(sim.plant_discretisation);
    let bd = sim.plant.disturbance_input(sim.plant_discretisation);
    let mut rng = sim.noise.map(|n| (Gaussian::new(n.seed), n.std));
    let ts = sim.plant.ts;
    let (mut xi, mut theta) = (xi0, theta0);
    let procedure1 = ctrl.initialise(&xi, theta);
    let mut log = Vec::new();
    let mut blocks = Vec::new();
    let mut status = RunStatus::MaxSteps;
    for k in 0..=sim.max_steps {
        let mut rec = record(path, k, ts, &xi, theta);
        if theta >= -sim.end_tolerance {
            log.push(rec);
            status = RunStatus::Completed;
            break;
        }
        if k == sim.max_steps {
            log.push(rec);
            break;
        }
        // the controller sees the measured state: positions with noise, if configured
        let mut measured = xi;
        if let Some((g, std)) = rng.as_mut() {
            measured[IX] += *std * g.sample();
            measured[IY] += *std * g.sample();
        }
        let out = ctrl.step(&measured, theta);
        if let (Some(v_norm), Some(soc), 0) = (out.v_norm_block, out.constraint, k % settings.horizon) {
            let l = k / settings.horizon;
            blocks.push(BlockRecord { l, k, theta, v_norm, bound: soc.rhs, theta_hat_end: soc.theta_hat });
        }
        rec.u = [out.u[0], out.u[1]];
        rec.v = out.v;
        rec.status = out.status;
        rec.iterations = out.iterations;
        rec.fallback = out.fallback;
        rec.contraction = out.contraction;
        rec.solve_time = out.solve_time;
        log.push(rec);
        if let Some(location) = out.non_finite {
            status = RunStatus::NonFinite { location: location.into(), k };
            break;
        }
        if ctrl.consecutive_failures() >= settings.max_consecutive_failures {
            status = RunStatus::SolverFailures { k };
            break;
        }
        xi = plant.step(&xi, &out.u);
        if let Some(d) = sim.disturbance.filter(|d| k >= d.start) {
            xi += bd * Input::new(d.torque[0], d.torque[1]);
        }
        theta += out.v;
        progress(k, ((theta - theta0) / (-theta0).max(1e-12)).clamp(0.0, 1.0));
        if !xi.iter().all(|v| v.is_finite()) || !theta.is_finite() {
            status = RunStatus::NonFinite { location: "plant state after applying u_k".into(), k };
            break;
        }
    }
    let summary = summarise(path, &log, ts, &status, sim.lost_threshold);
    Ok(RunResult { log, procedure1, summary, status, blocks })
}

/// The metrics of a step log (spec/table3.md, "Metrics").
pub fn summarise(path: &dyn Path, log: &[StepRecord], ts: f64, status: &RunStatus, lost_threshold: f64) -> Summary {
    let traversal_time = match (status, log.last()) {
        (RunStatus::Completed, Some(last)) => Some(last.k as f64 * ts),
        _ => None,
    };
    // The last row of a completed or capped run is the final state, with no control computed.
    let steps = match status {
        RunStatus::Completed | RunStatus::MaxSteps => log.len().saturating_sub(1),
        _ => log.len(),
    };
    let controlled = &log[..steps];
    let mut times: Vec<f64> = controlled.iter().map(|r| r.solve_time).collect();
    times.sort_by(f64::total_cmp);
    Summary {
        traversal_time,
        max_contour_error: log.iter().fold(0.0, |m, r| m.max(r.ec_true.abs())),
        max_contour_error_hat: log.iter().fold(0.0, |m, r| m.max(r.ec_hat.abs())),
        mean_path_speed: traversal_time.filter(|t| *t > 0.0).map(|t| path.length() / t),
        steps,
        solver_failures: controlled.iter().filter(|r| r.fallback).count(),
        qcqp_solves: log.iter().filter(|r| r.contraction == ContractionOutcome::QcqpSolved).count(),
        qcqp_failures: log.iter().filter(|r| r.contraction == ContractionOutcome::QcqpFailed).count(),
        qcqp_infeasible: log.iter().filter(|r| r.contraction == ContractionOutcome::Infeasible).count(),
        max_theta_mismatch: log.iter().fold(0.0, |m, r| m.max((r.theta - r.theta_r).abs())),
        path_lost_at: log.iter().find(|r| (r.theta - r.theta_r).abs() > lost_threshold).map(|r| r.k),
        median_solve_time: times.get(times.len() / 2).copied().unwrap_or(0.0),
        max_solve_time: times.last().copied().unwrap_or(0.0),
    }
}
