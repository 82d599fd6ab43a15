//! The controller's settings: the paper's parameters of (7)-(10), (18)-(20) and the numerics,
//! validated against the model's sizes.

pub use super::input_bounds::InputBounds;
use crate::contraction::ContractionSettings;
use crate::cost::Weights;
use crate::error::{require_in, require_positive, require_positive_at_most, OutOfRange};
use crate::limits::{required_steps, MAX_HORIZON, MAX_SOLVER_ITER, MAX_STEPS, SOLVER_TOL};
use crate::qp::{BackendKind, SolverSettings};
use crate::warm_start::Procedure1Settings;
use serde::{Deserialize, Serialize};

/// Settings of the controller: the paper's parameters of (7)-(10), (18)-(20) and the numerics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSettings {
    /// Horizon N of (7) (§IV: 50).
    pub horizon: usize,
    /// Weights (8).
    pub weights: Weights,
    /// 𝒰 of (10): |u_j| ≤ u_max for every input (§IV: 1 A), or bounds per input.
    pub u_max: InputBounds,
    /// v_max of (4), mm per sample.
    pub v_max: f64,
    /// Optional state box 𝒳 of (10): (lower, upper) per state; ±∞ for none.
    #[serde(default)]
    pub state_box: Option<(Vec<f64>, Vec<f64>)>,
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
    /// What one step's QP and QCQP may spend together (None: `solver.max_iter` per solve, and
    /// the Riccati backend's fallbacks to Clarabel).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step_budget: Option<super::StepBudget>,
}

fn default_max_failures() -> usize {
    10
}

impl ControllerSettings {
    /// The settings for a model of any size from what has no default: N, the weights (8), 𝒰 and
    /// v_max. The rest take their defaults: no state box, no contraction constraint (set
    /// `contraction`), Procedure 1's and the solver's tolerances, the Clarabel backend (set
    /// `backend = BackendKind::Riccati` for real time), 10 failures in a row. Checked against the
    /// model when the controller is made.
    pub fn new(horizon: usize, weights: Weights, u_max: impl Into<InputBounds>, v_max: f64) -> Self {
        ControllerSettings {
            horizon,
            weights,
            u_max: u_max.into(),
            v_max,
            state_box: None,
            contraction: None,
            procedure1: Procedure1Settings::default(),
            backend: BackendKind::Clarabel,
            solver: SolverSettings::default(),
            max_consecutive_failures: default_max_failures(),
            step_budget: None,
        }
    }

    /// §IV's settings for a Table III weight pair: a preset of the XY table (two inputs), N = 50,
    /// |u| ≤ 1 A, without the contraction constraint.
    pub fn paper(q_c: f64, q_theta: f64, v_max: f64) -> Self {
        ControllerSettings::new(50, Weights::paper(q_c, q_theta), 1.0, v_max)
    }

    /// Checks every field for a model of `nx` states and `nu` inputs; errors name the field, value
    /// and allowed range.
    pub fn validate(&self, nx: usize, nu: usize) -> Result<(), OutOfRange> {
        if self.horizon == 0 || self.horizon > MAX_HORIZON {
            return Err(OutOfRange::new("controller.horizon", self.horizon, format!("in [1, {MAX_HORIZON}]")));
        }
        let work = self.horizon as f64 * ((nx + nu + 1) as f64).powi(3);
        if work > crate::limits::MAX_STAGE_WORK {
            let largest = (crate::limits::MAX_STAGE_WORK / ((nx + nu + 1) as f64).powi(3)).floor();
            return Err(OutOfRange::new(
                "controller.horizon",
                self.horizon,
                format!(
                    "at most {largest} for a model of {nx} states and {nu} inputs: N (n + n_u + 1)³ = {work:.3e} exceeds {:e}, beyond which one step takes seconds (crate::limits::MAX_STAGE_WORK)",
                    crate::limits::MAX_STAGE_WORK
                ),
            ));
        }
        self.weights.validate(nu)?;
        self.u_max.validate(nu)?;
        require_positive("controller.v_max", self.v_max)?;
        if let Some((lo, hi)) = &self.state_box {
            if lo.len() != nx || hi.len() != nx {
                return Err(OutOfRange::new(
                    "controller.state_box",
                    format!("{} and {} entries", lo.len(), hi.len()),
                    format!("{nx} entries each (one per state)"),
                ));
            }
            for i in 0..nx {
                if lo[i].is_nan() || hi[i].is_nan() || lo[i] > hi[i] {
                    return Err(OutOfRange::new(
                        format!("controller.state_box[{i}]"),
                        crate::error::show_point([lo[i], hi[i]]),
                        "lower <= upper, not NaN",
                    ));
                }
                // an infinite bound on the wrong side admits no state; the QP's builders drop
                // infinite bounds, so it would silently become no bound at all
                if lo[i] == f64::INFINITY {
                    return Err(OutOfRange::new(
                        format!("controller.state_box[{i}] lower bound"),
                        lo[i],
                        "below +inf (a lower bound of +inf admits no state; -inf for none)",
                    ));
                }
                if hi[i] == f64::NEG_INFINITY {
                    return Err(OutOfRange::new(
                        format!("controller.state_box[{i}] upper bound"),
                        hi[i],
                        "above -inf (an upper bound of -inf admits no state; +inf for none)",
                    ));
                }
            }
        }
        if let Some(c) = &self.contraction {
            c.validate(nx)?;
        }
        self.procedure1.validate()?;
        if let Some(b) = &self.step_budget {
            b.validate()?;
        }
        require_in("controller.solver.tol", self.solver.tol, SOLVER_TOL.0, SOLVER_TOL.1)?;
        require_positive_at_most("controller.solver.tol_gap_abs", self.solver.tol_gap_abs, 1.0)?;
        require_positive_at_most("controller.solver.tol_gap_rel", self.solver.tol_gap_rel, 1.0)?;
        if self.solver.max_iter == 0 || self.solver.max_iter > MAX_SOLVER_ITER {
            return Err(OutOfRange::new(
                "controller.solver.max_iter",
                self.solver.max_iter,
                format!("in [1, {MAX_SOLVER_ITER}]"),
            ));
        }
        if self.max_consecutive_failures == 0 || self.max_consecutive_failures > MAX_STEPS {
            return Err(OutOfRange::new(
                "controller.max_consecutive_failures",
                self.max_consecutive_failures,
                format!("in [1, {MAX_STEPS}]"),
            ));
        }
        if self.max_consecutive_failures == 0 {
            return Err(OutOfRange::new("controller.max_consecutive_failures", 0, ">= 1"));
        }
        Ok(())
    }

    /// The limits that depend on the path's length: v_max at most the length (one step cannot
    /// pass the whole path), and at least length / [`MAX_STEPS`] so that the path can be
    /// traversed within the step limit.
    pub fn validate_for_path(&self, length: f64) -> Result<(), OutOfRange> {
        if self.v_max > length {
            return Err(OutOfRange::new(
                "controller.v_max",
                self.v_max,
                format!("at most the path length {} mm per sample", crate::error::show(length)),
            ));
        }
        let needed = required_steps(length, self.v_max);
        if needed > MAX_STEPS {
            return Err(OutOfRange::new(
                "controller.v_max",
                self.v_max,
                format!(
                    "at least {:.3e} mm/sample: the {} mm path needs {needed:.3e} steps at this speed, more than the limit of {MAX_STEPS}",
                    length / MAX_STEPS as f64,
                    crate::error::show(length),
                ),
            ));
        }
        Ok(())
    }
}
