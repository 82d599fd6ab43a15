//! A structure-exploiting backend for (14): a primal-dual interior-point method (Mehrotra
//! predictor-corrector) whose Newton systems are solved by a Riccati recursion over the horizon,
//! in the manner of HPIPM. Chosen over a condensed dense solver because its cost grows linearly
//! with N (spec/performance.md).
//!
//! The state of stage i is `x_i = [ξ_i, θ_i, u_{i−1}, v_{i−1}]` and the input is
//! `w_i = [Δu_i, Δv_i]`, so the Δ-penalty of (7) is a plain input cost and every constraint of
//! (10) is a bound on a state component, handled by diagonal barrier terms:
//!
//! ```text
//! x_{i+1} = F (x_i + E w_i),   F = [A 0 B 0; 0 1 0 1; 0 0 I 0; 0 0 0 1],  E w = w placed at (u, v)
//! ```
//!
//! The layers, each using only those above it in this list:
//! - `cone`: the second-order cone of (20), its NT scaling and step length;
//! - `newton`: the shared vocabulary: bounds and their slacks, the `Newton` trait a structure
//!   implements (factor, solve, dual residual), how a solve ended, the ending tolerances;
//! - `xy` (the XY table of (33): fixed-size kernels over its decoupled axes, the real-time path)
//!   and `dense` (any other model, F by its nonzeros; where its axes split into one block per
//!   input, factored in F's block order): the two structures;
//! - `polish`: the active-set polish of a QP and of the QCQP (20);
//! - `ipm`: the warm start and the Mehrotra predictor-corrector loop, which tries the polish;
//! - `attempt` (methods of `RiccatiBackend`): one start of a solve on either structure, and the
//!   saved iterates;
//! - `certificate`: a QCQP's infeasibility proven by the iterations' own multipliers, tested as
//!   they diverge and when the iterations fail;
//! - `strategy`: the QP's and the QCQP's starts, and the fallbacks: a certified infeasibility,
//!   else Clarabel;
//! - this module: `RiccatiBackend`, which picks the structure, runs the QP and the QCQP
//!   strategy, and hands what the iterations can neither solve nor certify to Clarabel.
//!
//! The iterates satisfy the dynamics exactly; all work arrays are allocated once per horizon
//! length and reused (spec/performance.md, "The Riccati backend").
//!
//! ```
//! use mpcc::qp::{QpBackend, RiccatiBackend, SolverSettings};
//! use mpcc::reference::{reference_path, settings_for, ReproduceOptions, TABLE_III};
//! use mpcc::path::Path;
//! use mpcc::{Controller, Discretisation, PlantParams};
//! let path = reference_path();
//! let settings = settings_for(&TABLE_III[0], &ReproduceOptions { contraction: false, ..Default::default() });
//! let model = PlantParams::table_ii().model(Discretisation::Zoh);
//! let controller = Controller::new(&path, model.clone(), settings.clone())?;
//! let xi = model.at_rest(&path, path.theta_start());
//! let problem = controller.problem(&xi, path.theta_start(), controller.warm_start())?;
//! let solution = RiccatiBackend::new(SolverSettings::default()).solve(&problem);
//! assert!(solution.status.is_usable());
//! # Ok::<(), mpcc::error::SetupError>(())
//! ```

mod attempt;
mod certificate;
mod cone;
mod counters;
mod dense;
#[cfg(all(test, feature = "cli"))]
pub(crate) mod faults;
mod ipm;
mod layout;
mod newton;
mod polish;
mod strategy;
#[cfg(feature = "trace")]
pub mod trace;
mod xy;

use super::clarabel_backend::ClarabelBackend;
use super::{MpcProblem, QpBackend, QpSolution, QpStatus, SolveBudget, SolverSettings, SparseQp, StageLayout};
use crate::model::Vector;
use attempt::SavedIterate;
use cone::SocSlack;
use dense::DenseStages;
use nalgebra::DVector;
use newton::{Slack, StageBounds};
use xy::XyStages;

/// The instruction sets the iterations are compiled for; chosen once, at construction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Simd {
    /// The target's baseline (SSE2 on x86-64, whose fused multiply-adds are library calls).
    Baseline,
    /// 256-bit vectors with fused multiply-add (x86-64 with AVX2 and FMA, detected at run time).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    Avx2,
}

impl Simd {
    fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            return Simd::Avx2;
        }
        Simd::Baseline
    }
}

/// Which structure solved the last problem (and so holds its warm start).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Structure {
    Xy,
    Dense,
}

/// The Riccati interior-point backend.
#[derive(Debug, Clone)]
pub struct RiccatiBackend {
    settings: SolverSettings,
    full_duals: bool,
    /// The structure whose w and slacks hold the last usable or capped iterate (the warm start).
    warm: Option<Structure>,
    /// x_0 of the last solve: a problem with the same one is not shifted.
    x0_last: Vec<f64>,
    fallback: ClarabelBackend,
    simd: Simd,
    xy: XyStages,
    dense: DenseStages,
    bounds: StageBounds,
    /// The buffer this problem's bounds are loaded into, while `bounds` keeps the previous
    /// problem's (which the slacks are laid out for); the two swap at the end of a solve.
    bounds_spare: StageBounds,
    slacks: Vec<Slack>, // per bound, stage-major
    /// The active-set polish's scratch, the slacks' length.
    trial: Vec<Slack>,
    x0: Vec<f64>,
    cone: SocSlack,
    /// The QP's iterate, kept while the QCQP (20) runs: restored after it, so that the next
    /// step's QP starts from it whether the QCQP was solved or failed.
    saved: SavedIterate,
    /// Time steps seen: a new initial state starts one.
    step: u64,
    /// The QCQPs' own warm-start chain, apart from the QPs'.
    chain: QcqpChain,
    /// Whether a QCQP (20) tries the polish before the iterations, and near their end.
    qcqp_polish: bool,
    /// Whether, with `qcqp_polish`, it also tries it near their end.
    late_qcqp_polish: bool,
    /// Whether every problem takes the general structure, the XY table's too.
    general_only: bool,
    /// What the next solves may spend ([`QpBackend::set_budget`]).
    budget: Option<SolveBudget>,
    /// What the backend counts since construction (`counters.rs`).
    counts: Counts,
    /// Failures injected into the general structure's Newton steps (`faults.rs`, tests only).
    #[cfg(all(test, feature = "cli"))]
    faults: Option<faults::Faults>,
}

/// The last solved QCQP (20): the next step's QCQP starts from it, shifted by one stage, rather
/// than from its own QP's iterate, which sits on the bounds that the cone moves
/// (spec/performance.md, "The QCQP (20)").
#[derive(Debug, Clone, Default)]
struct QcqpChain {
    /// Its time step and structure.
    step: Option<(u64, Structure)>,
    /// Its iterate.
    iterate: SavedIterate,
    /// Its cone's stage (`SocSlack::stage`): the next step's cone continues its block one stage
    /// earlier.
    stage: usize,
    /// The cone's multiplier at the start of this step's QCQP, for its second start.
    cone_z0: Vec<f64>,
    /// Whether the cone's multiplier is from a solved QCQP of an earlier step.
    cone_warm: bool,
}

/// The backend's counters since construction, read through `RiccatiBackend`'s accessors.
#[derive(Debug, Clone, Default)]
struct Counts {
    /// QPs whose solution the polish gave, by its try.
    polished: [u64; 2],
    /// The polish's rounds that skipped their second solve.
    skipped_solves: u64,
    /// QCQPs (20) this backend could not solve and handed to Clarabel.
    qcqp_fallbacks: u64,
    /// QPs (14) that ended in a numerical error here and went to Clarabel.
    qp_fallbacks: u64,
    /// QCQPs started a second time, from their QP's iterate, after the first start failed.
    qcqp_retries: u64,
    /// QCQPs (20) the polish solved.
    qcqp_polished: u64,
    /// QCQPs (20) the polish solved near the end of their iterations.
    qcqp_polished_late: u64,
    /// QCQPs (20) the iterations did not solve whose multipliers certified infeasibility.
    qcqp_certified: u64,
    /// QCQPs (20) proven infeasible from their data (`SocConstraint::unreachable_margin`).
    qcqp_unreachable: u64,
}

impl RiccatiBackend {
    /// Its [`QpBackend::name`].
    pub const NAME: &'static str = "riccati";

    /// A backend with the given settings (the same tolerance meaning as Clarabel's).
    pub fn new(settings: SolverSettings) -> Self {
        RiccatiBackend {
            settings,
            full_duals: false,
            warm: None,
            x0_last: Vec::new(),
            fallback: ClarabelBackend::new(settings),
            simd: Simd::detect(),
            xy: XyStages::default(),
            dense: DenseStages::default(),
            bounds: StageBounds::default(),
            bounds_spare: StageBounds::default(),
            slacks: Vec::new(),
            trial: Vec::new(),
            x0: Vec::new(),
            cone: SocSlack::default(),
            saved: SavedIterate::default(),
            step: 0,
            qcqp_polish: true,
            late_qcqp_polish: true,
            general_only: false,
            #[cfg(all(test, feature = "cli"))]
            faults: None,
            budget: None,
            counts: Counts::default(),
            chain: QcqpChain::default(),
        }
    }

    /// Also return the staged QP's equality multipliers in [`QpSolution::z`] (by
    /// [`complete_duals`], which builds the sparse QP: for checks, not for the real-time loop).
    /// Without it `z` holds only the bound multipliers, stage-major.
    pub fn with_full_duals(mut self) -> Self {
        self.full_duals = true;
        self
    }

    /// Always run the baseline build of the iterations, whatever the CPU has (to check that the
    /// vector builds give bit-identical results).
    pub fn with_baseline_simd(mut self) -> Self {
        self.simd = Simd::Baseline;
        self
    }

    /// Solve every QCQP (20) by the interior-point iterations alone, without the polish first or
    /// near their end (to compare the two, and to check the iterations' own second start and
    /// their almost-solved ending).
    pub fn without_qcqp_polish(mut self) -> Self {
        self.qcqp_polish = false;
        self
    }

    /// Keep the polish before a QCQP (20)'s iterations, but not the one near their end (to check that
    /// a try that fails leaves the iterations as they were).
    pub fn without_late_qcqp_polish(mut self) -> Self {
        self.late_qcqp_polish = false;
        self
    }

    /// Solve every problem on the general (dense) structure, the XY table's too (to compare the
    /// two structures on the same problems: same solutions, different cost).
    pub fn with_general_structure(mut self) -> Self {
        self.general_only = true;
        self
    }

    /// Run the general structure's kernels with the stage sizes taken at run time, also where a
    /// build for fixed sizes exists (to check that those give bit-identical results, and to
    /// measure what they save).
    pub fn with_run_time_sizes(mut self) -> Self {
        self.dense.run_time_sizes = true;
        self
    }

    /// Factor and solve the general structure's stages whole, also where the plant's axes split
    /// into F's blocks (`dense/axes/`; to check the two recursions against each other, and to
    /// measure what the split saves).
    pub fn without_axis_split(mut self) -> Self {
        self.dense.without_split = true;
        self
    }

    /// The general structure's Newton steps with `faults` injected (tests only; `faults.rs`).
    #[cfg(all(test, feature = "cli"))]
    pub(crate) fn with_faults(mut self, faults: faults::Faults) -> Self {
        self.faults = Some(faults);
        self
    }

    /// How often the injected faults struck (tests only).
    #[cfg(all(test, feature = "cli"))]
    pub(crate) fn faults_struck(&self) -> u32 {
        self.faults.as_ref().map_or(0, |f| f.struck)
    }

    /// The injected faults, with every run of the iterations since construction counted (tests
    /// only; `faults.rs`).
    #[cfg(all(test, feature = "cli"))]
    pub(crate) fn faults(&self) -> Option<&faults::Faults> {
        self.faults.as_ref()
    }

    /// Which build of the iterations runs on this CPU: "avx2" (AVX2 and FMA) or "baseline".
    pub fn simd(&self) -> &'static str {
        match self.simd {
            Simd::Baseline => "baseline",
            Simd::Avx2 => "avx2",
        }
    }

    /// Which structure solves `problem`, with or without the cone (20): "xy" (the XY table's
    /// decoupled axes, fixed-size kernels) or "dense" (any other model).
    pub fn structure_for(problem: &MpcProblem) -> &'static str {
        if XyStages::applies(problem) {
            "xy"
        } else {
            "dense"
        }
    }
}

impl QpBackend for RiccatiBackend {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }

    fn as_any_mut(&mut self) -> Option<&mut dyn std::any::Any> {
        Some(self)
    }

    fn solve(&mut self, problem: &MpcProblem) -> QpSolution {
        let mut out = QpSolution::empty();
        self.solve_into(problem, &mut out);
        out
    }

    fn set_budget(&mut self, budget: Option<SolveBudget>) -> bool {
        self.budget = budget;
        true
    }

    fn solve_into(&mut self, problem: &MpcProblem, out: &mut QpSolution) {
        if let Some(soc) = &problem.contraction {
            if soc.unreachable_margin(problem.theta0, problem.limits.v_max).is_some() {
                // proven from the data (`SocConstraint::unreachable_margin`): no iteration, no
                // Clarabel; the current iterate stays the QP's, the next step's warm start
                self.chain.cone_warm = false;
                self.counts.qcqp_unreachable += 1;
                unsolved_into(out, QpStatus::Infeasible, 0);
                return;
            }
        }
        let mut loaded = self.load(problem);
        let (status, iterations) =
            if loaded.with_cone { self.solve_qcqp(problem, &mut loaded) } else { self.solve_qp(&mut loaded) };
        self.finish(problem, out, loaded, status, iterations);
    }
}

impl RiccatiBackend {
    /// The documented fallback: Clarabel's solution, with the iterations spent here added.
    fn clarabel_into(&mut self, problem: &MpcProblem, out: &mut QpSolution, iterations: u32) {
        *out = self.fallback.solve(problem);
        out.iterations += iterations;
        out.solver = ClarabelBackend::NAME;
    }
}

/// A QCQP (20) that ends here without a solution: its status and the iterations spent; the
/// controller applies the QP's solution instead, so nothing else of `out` is written.
fn unsolved_into(out: &mut QpSolution, status: QpStatus, iterations: u32) {
    out.status = status;
    out.iterations = iterations;
    out.solver = RiccatiBackend::NAME;
}

/// Sizes the plan, trajectories and staged vector of `out` for `problem` (no allocation when they
/// already fit).
fn size_solution(problem: &MpcProblem, out: &mut QpSolution) {
    let (n, nx, nu) = (problem.horizon(), problem.model.nx(), problem.model.nu());
    let fits = out.plan.u.len() == n
        && out.plan.u.iter().all(|u| u.len() == nu)
        && out.xi.len() == n
        && out.xi.iter().all(|x| x.len() == nx);
    if !fits {
        out.plan.u = vec![Vector::zeros(nu); n];
        out.xi = vec![Vector::zeros(nx); n];
    }
    out.plan.v.resize(n, 0.0);
    out.theta.resize(n, 0.0);
    out.x.resize(StageLayout::of(problem).width() * n, 0.0);
}

/// The multipliers of the staged QP (`to_sparse` row order) for a primal point and the bound
/// multipliers: the dynamics rows' duals by back-substitution of stationarity in ξ and θ, so that
/// [`super::kkt::kkt_residuals`] can check the solution against the staged QP independently.
pub fn complete_duals(problem: &MpcProblem, x: &[f64], z_bounds: &[f64], nb: usize) -> Vec<f64> {
    let qp = problem.to_sparse();
    let px = qp.p.mul_symmetric_upper(x);
    let g: Vec<f64> = px.iter().zip(&qp.q).map(|(a, b)| a + b).collect();
    complete_duals_with(problem, &qp, &g, z_bounds, nb)
}

/// [`complete_duals`] without the objective (P x + q taken as 0): the dynamics rows' multipliers
/// that make Aᵀz vanish on ξ and θ, as a Farkas certificate's must.
/// `qp` is `problem.to_sparse()`, which the caller has built.
pub(super) fn complete_duals_homogeneous(problem: &MpcProblem, qp: &SparseQp, z_bounds: &[f64], nb: usize) -> Vec<f64> {
    let g = vec![0.0; qp.q.len()];
    complete_duals_with(problem, qp, &g, z_bounds, nb)
}

/// The duals of the staged QP `qp` for the bound multipliers `z_bounds`, the dynamics rows' by
/// back-substitution of stationarity in ξ and θ with objective gradient `g` (= P x + q).
fn complete_duals_with(problem: &MpcProblem, qp: &SparseQp, g: &[f64], z_bounds: &[f64], nb: usize) -> Vec<f64> {
    let n = problem.horizon();
    let lay = StageLayout::of(problem);
    let nx = lay.nx;
    let neq = (nx + 1) * n;
    let mut z = vec![0.0; qp.b.len()];
    // the bounds' multipliers, then the cone's (20) if it is there
    let given = z_bounds.len().min(qp.b.len() - neq);
    z[neq..neq + given].copy_from_slice(&z_bounds[..given]);
    debug_assert!(given >= n * nb);
    // Aᵀz restricted to the bound rows
    let at_b = qp.a.mul_transpose(&z);
    // stationarity in ξ_{i+1}: (Px+q) + ν_i − Aᵀν_{i+1} + (bounds) = 0; θ likewise with 1.
    let a = problem.model.a();
    let mut nu_next = DVector::<f64>::zeros(nx + 1);
    for i in (0..n).rev() {
        let mut nu = DVector::<f64>::zeros(nx + 1);
        let at_nu = a.transpose() * nu_next.rows(0, nx);
        for j in 0..nx {
            let c = lay.xi(i, j);
            nu[j] = -(g[c] + at_b[c]) + at_nu[j];
        }
        let c = lay.theta(i);
        nu[nx] = -(g[c] + at_b[c]) + nu_next[nx];
        for r in 0..=nx {
            z[(nx + 1) * i + r] = nu[r];
        }
        nu_next = nu;
    }
    z
}
