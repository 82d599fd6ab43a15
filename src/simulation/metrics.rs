//! The step log of a closed-loop run and the metrics of §IV (spec/table3.md, "Metrics").

use crate::contour::theta_mismatch;
use crate::controller::{ContractionOutcome, NonFinite};
use crate::path::Path;
use crate::qp::{ClarabelBackend, QpStatus};
use crate::warm_start::Procedure1Report;
use serde::{Deserialize, Serialize};

/// One row of the step log: the state at time k and the input applied over [k, k+1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// Time index k.
    pub k: usize,
    /// t = k Ts, s.
    pub t: f64,
    /// ξ_k.
    pub xi: Vec<f64>,
    /// θ_k, mm.
    pub theta: f64,
    /// u_k (zero on the final row).
    pub u: Vec<f64>,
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
    /// x_k, y_k (the model's position rows of ξ_k), mm.
    pub position: [f64; 2],
    /// Whether the controller stepped at k: false on the final row (θ_K ≥ −δ or the step cap),
    /// where no QP is solved, the inputs are 0 and `status` means nothing.
    pub stepped: bool,
    /// QP status of the solve at k.
    pub status: QpStatus,
    /// Interior-point iterations at k.
    pub iterations: u32,
    /// Whether the fallback plan was applied.
    pub fallback: bool,
    /// Contraction handling at k.
    pub contraction: ContractionOutcome,
    /// The [`crate::QpBackend::name`] of the solver of the QCQP (20) at k, if one was solved
    /// (not read back by deserialisation).
    #[serde(skip_deserializing)]
    pub qcqp_solver: Option<&'static str>,
    /// The [`crate::QpBackend::name`] of the solver of the QP (14) at k (None on the final row):
    /// the Riccati backend hands a QP that ends in a numerical error to Clarabel (not read back
    /// by deserialisation).
    #[serde(skip_deserializing)]
    pub qp_solver: Option<&'static str>,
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
    /// The caller finished the run before it ended ([`super::ClosedLoop::finish`] mid-way).
    Interrupted {
        /// The next step that would have run.
        k: usize,
    },
    /// A non-finite value appeared.
    NonFinite {
        /// Where it arose.
        location: NonFinite,
        /// At which step.
        k: usize,
    },
}

impl std::fmt::Display for RunStatus {
    /// The variant's name, and where the run stopped: one token without commas, so that it is a
    /// single cell of `sweep.csv` (the Debug form of `NonFinite { location, k }` has a comma).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunStatus::Completed => f.write_str("Completed"),
            RunStatus::MaxSteps => f.write_str("MaxSteps"),
            RunStatus::SolverFailures { k } => write!(f, "SolverFailures at step {k}"),
            RunStatus::Interrupted { k } => write!(f, "Interrupted at step {k}"),
            RunStatus::NonFinite { location, k } => write!(f, "NonFinite ({location}) at step {k}"),
        }
    }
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
    /// Steps whose QCQP Clarabel solved: all of them with the Clarabel backend, the Riccati
    /// backend's fallbacks with it.
    #[serde(default)]
    pub qcqp_by_clarabel: usize,
    /// Steps whose QP (14) Clarabel solved: all with the Clarabel backend, the Riccati backend's
    /// fallbacks with it.
    #[serde(default)]
    pub qp_by_clarabel: usize,
    /// max_k |θ_k − θ_r(x_k, y_k)|, mm (modulo the length on a closed path): how far the path
    /// parameter strayed from the tracked projection.
    pub max_theta_mismatch: f64,
    /// First k at which |θ_k − θ_r| exceeded the lost threshold: the LTV approximation lost the
    /// path there (spec/table3.md, "Where the LTV scheme breaks down").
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
    /// One record per block l = 0, 1, … (if the contraction constraint is on).
    pub blocks: Vec<BlockRecord>,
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
    let count = |o: ContractionOutcome| log.iter().filter(|r| r.contraction == o).count();
    Summary {
        traversal_time,
        max_contour_error: log.iter().fold(0.0, |m, r| m.max(r.ec_true.abs())),
        max_contour_error_hat: log.iter().fold(0.0, |m, r| m.max(r.ec_hat.abs())),
        mean_path_speed: traversal_time.filter(|t| *t > 0.0).map(|t| path.length() / t),
        steps,
        solver_failures: controlled.iter().filter(|r| r.fallback).count(),
        qcqp_solves: count(ContractionOutcome::QcqpSolved),
        qcqp_failures: count(ContractionOutcome::QcqpFailed),
        qcqp_infeasible: count(ContractionOutcome::Infeasible),
        qcqp_by_clarabel: log.iter().filter(|r| r.qcqp_solver == Some(ClarabelBackend::NAME)).count(),
        qp_by_clarabel: log.iter().filter(|r| r.qp_solver == Some(ClarabelBackend::NAME)).count(),
        max_theta_mismatch: log.iter().fold(0.0, |m, r| m.max(theta_mismatch(path, r.theta, r.theta_r).abs())),
        path_lost_at: log.iter().find(|r| theta_mismatch(path, r.theta, r.theta_r).abs() > lost_threshold).map(|r| r.k),
        median_solve_time: times.get(times.len() / 2).copied().unwrap_or(0.0),
        max_solve_time: times.last().copied().unwrap_or(0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_status_is_one_csv_cell() {
        let all = [
            RunStatus::Completed,
            RunStatus::MaxSteps,
            RunStatus::SolverFailures { k: 12 },
            RunStatus::Interrupted { k: 3 },
            RunStatus::NonFinite { location: NonFinite::PlantState, k: 7 },
        ];
        for s in &all {
            assert!(!s.to_string().contains(',') && !s.to_string().contains('\n'), "{s}");
        }
        // the Debug form that sweep.csv wrote before had one
        assert!(format!("{:?}", all[4]).contains(','));
        assert_eq!(all[4].to_string(), "NonFinite (plant state after applying u_k) at step 7");
        assert_eq!(all[0].to_string(), "Completed");
    }
}
