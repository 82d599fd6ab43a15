//! Trajectory approximation (§III-A-2): the shifted previous plan, and Procedure 1 for k = 0.
//!
//! ```
//! use mpcc::plan::Plan;
//! use mpcc::warm_start::shift;
//! let mut p = Plan::zeros(3, 2);
//! p.v = vec![0.1, 0.2, 0.3];
//! let s = shift(&p, &mpcc::Vector::zeros(2), 0.0); // drop the first, append û = 0, v̂ = 0
//! assert_eq!(s.v, vec![0.2, 0.3, 0.0]);
//! ```

use crate::error::{require_positive, OutOfRange};
use crate::model::Vector;
use crate::plan::Plan;
use crate::qp::{QpSolution, QpStatus};
use serde::{Deserialize, Serialize};

/// §III-A-2: drop the first element of the last optimal plan and append a feasible input
/// û*_{k+N−1} = `u_append`, v̂*_{k+N−1} = `v_append` (the paper: typically 0).
pub fn shift(plan: &Plan, u_append: &Vector, v_append: f64) -> Plan {
    let mut shifted = plan.clone();
    shift_in_place(&mut shifted, u_append, v_append);
    shifted
}

/// [`shift`] in place: no allocation.
pub fn shift_in_place(plan: &mut Plan, u_append: &Vector, v_append: f64) {
    if plan.is_empty() {
        return;
    }
    plan.u.rotate_left(1);
    plan.v.rotate_left(1);
    let n = plan.len();
    crate::plan::assign(&mut plan.u[n - 1], u_append);
    plan.v[n - 1] = v_append;
}

/// [`shift_in_place`] with the paper's typical û*_{k+N−1} = 0, v̂*_{k+N−1} = 0 appended.
pub fn shift_zero_in_place(plan: &mut Plan) {
    if plan.is_empty() {
        return;
    }
    plan.u.rotate_left(1);
    plan.v.rotate_left(1);
    let n = plan.len();
    plan.u[n - 1].fill(0.0);
    plan.v[n - 1] = 0.0;
}

/// Tolerances of Procedure 1 step 5.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Procedure1Settings {
    /// ε_u: stop when ‖u*ʲ − u*ʲ⁻¹‖ ≤ ε_u (A, Euclidean norm over the horizon).
    pub eps_u: f64,
    /// ε_v: stop when ‖v*ʲ − v*ʲ⁻¹‖ ≤ ε_v (mm per sample).
    pub eps_v: f64,
    /// Iteration cap; reaching it is reported, not an error.
    pub max_iter: usize,
}

impl Default for Procedure1Settings {
    fn default() -> Self {
        Procedure1Settings { eps_u: 1e-5, eps_v: 1e-6, max_iter: 50 }
    }
}

impl Procedure1Settings {
    /// ε_u, ε_v > 0 and at least one iteration.
    pub fn validate(&self) -> Result<(), OutOfRange> {
        require_positive("procedure1.eps_u", self.eps_u)?;
        require_positive("procedure1.eps_v", self.eps_v)?;
        if self.max_iter == 0 || self.max_iter > crate::limits::MAX_PROCEDURE1_ITER {
            return Err(OutOfRange::new(
                "procedure1.max_iter",
                self.max_iter,
                format!("in [1, {}]", crate::limits::MAX_PROCEDURE1_ITER),
            ));
        }
        Ok(())
    }
}

/// One iteration j of Procedure 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Procedure1Iteration {
    /// ‖u*ʲ − û*ʲ‖ (the step in u from the linearisation point).
    pub du: f64,
    /// ‖v*ʲ − v̂*ʲ‖.
    pub dv: f64,
    /// J^a of (13) at u*ʲ, v*ʲ.
    pub cost_ltv: f64,
    /// J of (7) at u*ʲ, v*ʲ (the nonlinear cost).
    pub cost_true: f64,
    /// QP outcome.
    pub status: QpStatus,
}

/// The history of Procedure 1.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Procedure1Report {
    /// One entry per iteration.
    pub iterations: Vec<Procedure1Iteration>,
    /// True if step 5's test was met before the cap.
    pub converged: bool,
}

/// Procedure 1: starting from `initial` (step 1), repeat steps 2-4 — linearise about the plan,
/// solve (14), take the solution as the new plan — until the plan moves by at most (ε_u, ε_v).
///
/// `solve_at(plan)` performs steps 2-3 and returns the QP solution with the true cost (7) of it.
/// A QP that does not solve stops the procedure with the last usable plan.
pub fn procedure_1(
    initial: Plan,
    settings: &Procedure1Settings,
    mut solve_at: impl FnMut(&Plan) -> (QpSolution, f64),
) -> (Plan, Procedure1Report) {
    let mut plan = initial;
    let mut report = Procedure1Report::default();
    for _ in 0..settings.max_iter {
        let (sol, cost_true) = solve_at(&plan);
        let (du, dv) = sol.plan.distance(&plan);
        report.iterations.push(Procedure1Iteration { du, dv, cost_ltv: sol.objective, cost_true, status: sol.status });
        if !sol.status.is_usable() {
            return (plan, report);
        }
        plan = sol.plan;
        if du <= settings.eps_u && dv <= settings.eps_v {
            report.converged = true;
            break;
        }
    }
    (plan, report)
}
