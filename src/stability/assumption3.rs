//! Assumption 3 — (20) is feasible for every k — as far as it can be checked (Remark 2: it cannot
//! be guaranteed a priori): a necessary condition at the start from (10) and (18)-(19)
//! ([`necessary_at_start`]), the least V reachable over the first block, an SOCP
//! ([`start_check`]), and a certificate of (19) along a closed-loop run ([`run_certificate`]).
//! spec/s3b-stability.md, "Assumption 3", derives each.

use crate::contraction::{grad_xi_d, xi_d, ContractionSettings};
use crate::controller::{ContractionOutcome, ControllerSettings};
use crate::model::{Model, Vector};
use crate::path::Path;
use crate::qp::clarabel_backend::solve_conic;
use crate::qp::{Cone, QpStatus, SolverSettings, SparseQp, Triplets};
use crate::simulation::RunResult;
use serde::{Deserialize, Serialize};

/// The necessary condition at the start: from rest on the path (ξ̃ = 0, so V_0 = p|θ_s|), V after
/// one block is at least p|θ_N| ≥ p(|θ_s| − min(N v_max, |θ_s|)), so the drop (19) demands,
/// V_0 − rhs(V_0), can be met only if it is at most p·min(N v_max, |θ_s|).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NecessaryCondition {
    /// V_0 = p|θ_s|, the norm (18) at the start.
    pub v_start: f64,
    /// V_0 − rhs(V_0): the drop over the first block that (19) demands (α̃ outside B_α̃).
    pub drop_demanded: f64,
    /// p·min(N v_max, |θ_s|): the largest drop that progress alone allows.
    pub drop_available: f64,
    /// drop_available − drop_demanded: positive when it holds.
    pub margin: f64,
    /// The drop demanded is at most the drop available.
    pub pass: bool,
}

/// The necessary condition of [`NecessaryCondition`] for horizon N, v_max and the path's θ_s.
pub fn necessary_at_start(theta_s: f64, horizon: usize, v_max: f64, c: &ContractionSettings) -> NecessaryCondition {
    let v_start = c.p * theta_s.abs();
    let drop_demanded = v_start - c.bound(v_start);
    let drop_available = c.p * (horizon as f64 * v_max).min(theta_s.abs());
    let margin = drop_available - drop_demanded;
    NecessaryCondition { v_start, drop_demanded, drop_available, margin, pass: margin >= 0.0 }
}

/// The least ‖ξ̃^a_N, θ_N‖_V of (20) that the bounds (10) allow over the first block from rest at
/// the start, against what (19) demands there: (20) at k = 0 is feasible exactly when
/// `least_v <= demanded` (for its own expansion point).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartCheck {
    /// V_0 = p|θ_s|.
    pub v_start: f64,
    /// rhs(V_0) of (19)-(20): the largest V at k = N that (20) admits.
    pub demanded: f64,
    /// The least V^a of (20) over the inputs and speeds that (10) allows, with ξ_d expanded about
    /// the minimiser's own θ_N (a fixed point: there V^a is the true V of (18) and the point is
    /// stationary for the true, non-convex problem).
    pub least_v: f64,
    /// The true V of (18) at that minimiser (equals `least_v` at a converged fixed point).
    pub least_v_true: f64,
    /// θ_N at the minimiser, mm.
    pub theta_n: f64,
    /// Re-linearisations until the expansion point moved by less than 1e-9 mm.
    pub linearisations: usize,
    /// The SOCP's status (a solver failure is reported, and the check fails).
    pub status: QpStatus,
    /// demanded − least_v: positive when (20) is feasible at the start.
    pub margin: f64,
    /// The SOCP was solved and `least_v <= demanded`.
    pub pass: bool,
}

/// The SOCP of [`StartCheck`]: variables (u_0 … u_{N−1}, v_0 … v_{N−1}, t); minimise t − p θ_N
/// subject to ‖L ξ̃^a_N‖ ≤ t, |u| ≤ u_max, v ∈ [0, v_max], θ_i ≤ 0 and the state box at every stage.
pub fn start_check(model: &Model, path: &dyn Path, settings: &ControllerSettings) -> Option<StartCheck> {
    let c = settings.contraction.as_ref()?;
    let (n, nu, nx) = (settings.horizon, model.nu(), model.nx());
    let theta0 = path.theta_start();
    let xi0 = model.at_rest(path, theta0);
    let v_start = c.p * theta0.abs();
    let demanded = c.bound(v_start);
    let (a, b) = (model.dynamics().a(), model.dynamics().b());
    // ξ_i = Φ_i ξ_0 + Σ_{j<i} Γ_{i,j} u_j: the free response and the input-to-state blocks
    let mut free = vec![xi0.clone()];
    for i in 0..n {
        free.push(a * &free[i]);
    }
    // impulse[d] = A^d B: the response d stages after an input
    let mut impulse = vec![b.clone()];
    for d in 1..n {
        impulse.push(a * &impulse[d - 1]);
    }
    let nvar = n * nu + n + 1;
    let (iv, it) = (n * nu, n * nu + n);
    let l = c.chol_upper();
    let solver = SolverSettings { max_iter: 200, tol: 1e-9, tol_gap_abs: 1e-9, tol_gap_rel: 1e-12 };
    let mut theta_hat = (theta0 + n as f64 * settings.v_max).min(0.0);
    let mut result = None;
    for linearisations in 1..=20 {
        let (xd, g) = (xi_d(model, path, theta_hat), grad_xi_d(model, path, theta_hat));
        let mut at = Triplets::new(0, nvar);
        let mut rhs = Vec::new();
        let mut row = 0;
        let mut cones = Vec::new();
        // u ∈ 𝒰 and 0 ≤ v ≤ v_max, as A x + s = b, s ≥ 0
        let mut nonneg = 0;
        let (lower, upper) = (settings.u_max.lower(nu), settings.u_max.upper(nu));
        for j in 0..n * nu {
            at.push(row, j, 1.0);
            at.push(row + 1, j, -1.0);
            rhs.extend([upper[j % nu], -lower[j % nu]]);
            row += 2;
            nonneg += 2;
        }
        for j in 0..n {
            at.push(row, iv + j, 1.0);
            at.push(row + 1, iv + j, -1.0);
            rhs.extend([settings.v_max, 0.0]);
            row += 2;
            nonneg += 2;
        }
        // θ_i = θ_0 + Σ_{j<i} v_j ≤ 0
        for i in 1..=n {
            for j in 0..i {
                at.push(row, iv + j, 1.0);
            }
            rhs.push(-theta0);
            row += 1;
            nonneg += 1;
        }
        if let Some((lo, hi)) = &settings.state_box {
            for i in 1..=n {
                for r in 0..nx {
                    for (sign, bound) in [(1.0, hi[r]), (-1.0, lo[r])] {
                        if !bound.is_finite() {
                            continue;
                        }
                        for j in 0..i {
                            for q in 0..nu {
                                at.push(row, j * nu + q, sign * impulse[i - 1 - j][(r, q)]);
                            }
                        }
                        rhs.push(sign * (bound - free[i][r]));
                        row += 1;
                        nonneg += 1;
                    }
                }
            }
        }
        cones.push(Cone::Nonneg(nonneg));
        // the cone (t, L ξ̃^a_N): −t + s_0 = 0, −L(Σ Γ u − g Σ v) + s = L(free_N − ξ_d + g θ̂ − g θ_0)
        at.push(row, it, -1.0);
        rhs.push(0.0);
        let offset = &free[n] - &xd - &g * (theta0 - theta_hat);
        let lo_ = &l * &offset;
        for r in 0..nx {
            let (lr, gr) = (l.row(r), (&l * &g)[r]);
            for j in 0..n {
                let blk = &impulse[n - 1 - j];
                for q in 0..nu {
                    let coef: f64 = (0..nx).map(|s| lr[s] * blk[(s, q)]).sum();
                    at.push(row + 1 + r, j * nu + q, -coef);
                }
                at.push(row + 1 + r, iv + j, gr);
            }
            rhs.push(lo_[r]);
        }
        cones.push(Cone::Soc(nx + 1));
        at.rows = row + 1 + nx;
        let mut q = vec![0.0; nvar];
        q[iv..iv + n].fill(-c.p);
        q[it] = 1.0;
        let qp = SparseQp { p: Triplets::new(nvar, nvar), q, constant: 0.0, a: at, b: rhs, cones };
        let sol = solve_conic(&qp, &solver);
        let theta_n = theta0 + sol.x[iv..iv + n].iter().sum::<f64>();
        let xi_n = {
            let mut x = free[n].clone();
            for j in 0..n {
                x += &impulse[n - 1 - j] * Vector::from_column_slice(&sol.x[j * nu..(j + 1) * nu]);
            }
            x
        };
        let lin = &xi_n - &xd - &g * (theta_n - theta_hat);
        let least_v = c.v_norm(&lin, theta_n);
        let least_v_true = c.v_norm(&(&xi_n - xi_d(model, path, theta_n)), theta_n);
        let solved = matches!(sol.status, QpStatus::Solved | QpStatus::AlmostSolved);
        let margin = demanded - least_v;
        let moved = (theta_n - theta_hat).abs();
        result = Some(StartCheck {
            v_start,
            demanded,
            least_v,
            least_v_true,
            theta_n,
            linearisations,
            status: sol.status,
            margin,
            pass: solved && margin >= 0.0,
        });
        if !solved || !moved.is_finite() || moved < 1e-9 {
            break;
        }
        theta_hat = theta_n;
    }
    result
}

/// (19) at one block end of a closed-loop run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BlockCheck {
    /// l of (17).
    pub l: usize,
    /// k = lN.
    pub k: usize,
    /// ‖ξ̃_{lN}, θ_{lN}‖_V.
    pub v_start: f64,
    /// rhs(V) of (19) for the block's end.
    pub bound: f64,
    /// ‖ξ̃_{(l+1)N}, θ_{(l+1)N}‖_V, measured.
    pub v_end: f64,
    /// bound − v_end: positive when (19) holds exactly.
    pub margin: f64,
    /// The linearisation error of (21) at the block end, ‖ξ_d(θ) − ξᵃ_d(θ), 0‖_V about the
    /// block's θ̂*: what (20) may leave of (19) on a nominal loop (Lemma 1, (22)-(23)).
    pub linearisation_error: f64,
    /// v_end ≤ bound (1 + CONE_TOL) + linearisation_error: (19) as (20) enforces it, up to the
    /// QCQP's acceptance tolerance.
    pub holds: bool,
    /// Steps of the block whose QCQP (20) was proven infeasible.
    pub infeasible_steps: usize,
    /// Steps of the block whose QCQP solver failed without a proof.
    pub failed_steps: usize,
}

/// The certificate of a run: (19) at every block end it reached, and the blocks where (20) was
/// infeasible. Assumption 3 held along the run when no step of it was infeasible or failed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunCertificate {
    /// Each block whose end the run reached.
    pub blocks: Vec<BlockCheck>,
    /// Blocks where (19) fails at the end ([`BlockCheck::holds`] false).
    pub violated: Vec<usize>,
    /// Blocks with at least one step whose QCQP was proven infeasible.
    pub infeasible_blocks: Vec<usize>,
    /// Steps whose QCQP was proven infeasible, over the run.
    pub infeasible_steps: usize,
    /// Steps whose QCQP solver failed without a proof, over the run.
    pub failed_steps: usize,
    /// The smallest margin of (19) over the checked block ends (+inf when none was reached).
    pub min_margin: f64,
    /// The run's final status.
    pub run_status: String,
    /// (19) holds at every block end and no QCQP was infeasible or failed.
    pub pass: bool,
}

/// The certificate of `run`, a closed loop of `model` on `path` with the contraction constraint
/// `c` on and horizon N.
pub fn run_certificate(
    run: &RunResult,
    model: &Model,
    path: &dyn Path,
    c: &ContractionSettings,
    horizon: usize,
) -> RunCertificate {
    // per block l: the steps whose QCQP was proven infeasible, and those whose solver failed, in
    // one pass over the log
    let mut per_block: Vec<(usize, usize)> = Vec::new();
    for r in run.log.iter().filter(|r| r.stepped) {
        let (infeasible, failed) = match r.contraction {
            ContractionOutcome::Infeasible => (1, 0),
            ContractionOutcome::QcqpFailed => (0, 1),
            _ => continue,
        };
        let l = r.k / horizon;
        if per_block.len() <= l {
            per_block.resize(l + 1, (0, 0));
        }
        per_block[l].0 += infeasible;
        per_block[l].1 += failed;
    }
    let in_block = |l: usize| per_block.get(l).copied().unwrap_or((0, 0));
    let blocks: Vec<BlockCheck> = run
        .blocks
        .windows(2)
        .map(|w| {
            let linearisation_error =
                crate::contraction::linearisation_error_21(c, model, path, w[0].theta_hat_end, w[1].theta);
            let tolerance = w[0].bound.abs() * crate::controller::CONE_TOL + linearisation_error;
            BlockCheck {
                l: w[0].l,
                k: w[0].k,
                v_start: w[0].v_norm,
                bound: w[0].bound,
                v_end: w[1].v_norm,
                margin: w[0].bound - w[1].v_norm,
                linearisation_error,
                holds: w[1].v_norm <= w[0].bound + tolerance,
                infeasible_steps: in_block(w[0].l).0,
                failed_steps: in_block(w[0].l).1,
            }
        })
        .collect();
    let violated: Vec<usize> = blocks.iter().filter(|b| !b.holds).map(|b| b.l).collect();
    let infeasible_blocks: Vec<usize> = (0..per_block.len()).filter(|&l| per_block[l].0 > 0).collect();
    let infeasible_steps = per_block.iter().map(|c| c.0).sum();
    let failed_steps = per_block.iter().map(|c| c.1).sum();
    RunCertificate {
        min_margin: blocks.iter().map(|b| b.margin).fold(f64::INFINITY, f64::min),
        pass: violated.is_empty() && infeasible_steps == 0 && failed_steps == 0,
        blocks,
        violated,
        infeasible_blocks,
        infeasible_steps,
        failed_steps,
        run_status: run.status.to_string(),
    }
}

/// Assumption 3 in the audit: what was checked, each with its verdict.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Assumption3Report {
    /// The necessary condition at the start (always checked).
    pub necessary: NecessaryCondition,
    /// The exact check at the start state (needs the input bounds: [`super::audit_controller`]).
    pub at_start: Option<StartCheck>,
    /// The certificate of a closed-loop run ([`super::AuditReport::with_run`], `mpcc audit --simulate`).
    pub along_run: Option<RunCertificate>,
}

impl Assumption3Report {
    /// Every check that was made passes.
    pub fn pass(&self) -> bool {
        self.necessary.pass
            && self.at_start.as_ref().map_or(true, |s| s.pass)
            && self.along_run.as_ref().map_or(true, |r| r.pass)
    }
}
