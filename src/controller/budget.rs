//! A budget per step of Control Algorithm 1: what the QP (14) and the QCQP (20) of one step may
//! spend together, kept by the backend (the Riccati one and Clarabel stop within one iteration
//! of it).
//! When it runs out the step's outcome says so ([`crate::qp::QpStatus::OverBudget`],
//! [`super::ContractionOutcome::OverBudget`]). A QP over budget applies its last iterate (the
//! Riccati backend's satisfies the dynamics and is interior to the bounds' slacks; Clarabel's
//! satisfies them to its primal residual), and the applied inputs are
//! projected onto 𝒰 and [0, v_max] as on every step; the shifted plan, the fallback of a failed
//! solve, is a step staler and let 10 over-budget steps in a row stop a Table III run at a budget
//! of 3. A QCQP over budget (or left no room by its QP) applies the QP's solution, as a failed
//! QCQP does.

use crate::error::{require_positive_at_most, OutOfRange};
use crate::limits::MAX_SOLVER_ITER;
use crate::qp::SolveBudget;
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

/// Longest step budget, ms: beyond it a budget is no real-time bound.
pub const MAX_BUDGET_MS: f64 = 10_000.0;

/// What one step may spend: factorisations, time, or both (the first to run out ends it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepBudget {
    /// Factorisations (interior-point iterations and polish rounds) per step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iterations: Option<u32>,
    /// Wall-clock time per step from its start (the linearisation included), ms, on a monotonic
    /// clock.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_ms: Option<f64>,
}

impl StepBudget {
    /// A budget of `iterations` factorisations per step.
    pub fn iterations(iterations: u32) -> Self {
        StepBudget { iterations: Some(iterations), time_ms: None }
    }

    /// A budget of `ms` milliseconds per step.
    pub fn time_ms(ms: f64) -> Self {
        StepBudget { iterations: None, time_ms: Some(ms) }
    }

    /// Checks the fields; errors name the field, the value and the range.
    pub fn validate(&self) -> Result<(), OutOfRange> {
        if self.iterations.is_none() && self.time_ms.is_none() {
            return Err(OutOfRange::new(
                "controller.step_budget",
                "neither `iterations` nor `time_ms`",
                "at least one of them",
            ));
        }
        if let Some(i) = self.iterations {
            if i == 0 || i > MAX_SOLVER_ITER {
                return Err(OutOfRange::new(
                    "controller.step_budget.iterations",
                    i,
                    format!("in [1, {MAX_SOLVER_ITER}]"),
                ));
            }
        }
        if let Some(t) = self.time_ms {
            require_positive_at_most("controller.step_budget.time_ms", t, MAX_BUDGET_MS)?;
        }
        Ok(())
    }

    /// The budget of a step that started at `t0`.
    pub fn starting_at(&self, t0: Instant) -> SolveBudget {
        SolveBudget {
            iterations: self.iterations.unwrap_or(u32::MAX),
            deadline: self.time_ms.map(|ms| t0 + Duration::from_secs_f64(ms * 1e-3)),
        }
    }
}
