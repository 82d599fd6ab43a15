//! What one step of Control Algorithm 1 reports: the applied inputs, the solver's status, the
//! contraction outcome and where a non-finite value was met.

use crate::model::Vector;
use crate::qp::QpStatus;
use serde::{Deserialize, Serialize};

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
    /// The step's budget ([`crate::controller::StepBudget`]) ran out before the QCQP (20) was
    /// solved: the QP's solution was applied, as for a failed QCQP.
    OverBudget,
}

impl ContractionOutcome {
    /// All outcomes, in the order of the summaries.
    pub const ALL: [ContractionOutcome; 7] = [
        ContractionOutcome::Off,
        ContractionOutcome::QpFailed,
        ContractionOutcome::SatisfiedByQp,
        ContractionOutcome::QcqpSolved,
        ContractionOutcome::QcqpFailed,
        ContractionOutcome::Infeasible,
        ContractionOutcome::OverBudget,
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
            ContractionOutcome::OverBudget => "over_budget",
        }
    }

    /// The outcome of a name (the inverse of [`ContractionOutcome::name`]).
    pub fn from_name(s: &str) -> Option<Self> {
        ContractionOutcome::ALL.into_iter().find(|o| o.name() == s)
    }
}

impl std::fmt::Display for ContractionOutcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Where a non-finite value was met.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NonFinite {
    /// The measured state handed to [`Controller::step`](super::Controller::step).
    MeasuredState,
    /// The stage data of (11)-(12).
    Linearisation,
    /// A solution the solver reported usable.
    QpSolution,
    /// The simulated plant's state after applying u_k.
    PlantState,
}

impl std::fmt::Display for NonFinite {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            NonFinite::MeasuredState => "measured state",
            NonFinite::Linearisation => "linearisation (11)-(12)",
            NonFinite::QpSolution => "QP solution",
            NonFinite::PlantState => "plant state after applying u_k",
        })
    }
}

/// The contraction data of the block a step belongs to (Algorithm 1 step 2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BlockInfo {
    /// l of (17).
    pub l: usize,
    /// ‖ξ̃_{lN}, θ_{lN}‖_V of (18) (errata E5).
    pub v_norm: f64,
    /// The right-hand side of (19)/(20) for the block's end (l+1)N.
    pub bound: f64,
    /// θ̂*_{(l+1)N,lN}, the expansion point of (21) (errata E8).
    pub theta_hat_end: f64,
}

/// The outcome of one [`Controller::step`](super::Controller::step).
#[derive(Debug, Clone, PartialEq)]
pub struct StepOutput {
    /// Applied u_k.
    pub u: Vector,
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
    /// The [`crate::QpBackend::name`] of the solver of the QCQP (20), if one was solved.
    pub qcqp_solver: Option<&'static str>,
    /// The [`crate::QpBackend::name`] of the solver of the QP (14): the Riccati backend hands a
    /// QP that ends in a numerical error to Clarabel.
    pub qp_solver: &'static str,
    /// The block's contraction data (if the constraint is on).
    pub block: Option<BlockInfo>,
    /// Wall time of linearise + solve, s.
    pub solve_time: f64,
    /// Where a non-finite value was met in this step, if anywhere; the fallback was applied.
    pub non_finite: Option<NonFinite>,
}
