//! The checks of what a caller hands the controller (ξ, θ and a plan of the model's and the
//! horizon's sizes: `Controller::step`, `initialise`, `problem`, `true_cost`) and what a step
//! reports besides its inputs.

use super::{ContractionOutcome, Controller, NonFinite};
use crate::error::OutOfRange;
use crate::model::Vector;
use crate::plan::Plan;
use crate::qp::QpStatus;

impl Controller<'_> {
    /// ξ of the model's n entries and θ in [θs, 0] (within [`THETA_SLACK`]); with `finite`, every
    /// entry finite as well.
    pub(super) fn check_measurement(&self, xi: &Vector, theta: f64, finite: bool) -> Result<(), OutOfRange> {
        let nx = self.model.nx();
        if xi.len() != nx {
            return Err(OutOfRange::new(
                "xi",
                format!("{} entries", xi.len()),
                format!("{nx} entries (the model's state dimension n)"),
            ));
        }
        if finite {
            if let Some((i, v)) = xi.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(OutOfRange::new(format!("xi[{i}]"), v, "a finite number"));
            }
            crate::error::require_finite("theta", theta)?;
        }
        let ts = self.path.theta_start();
        if theta.is_finite() && !(ts - THETA_SLACK..=THETA_SLACK).contains(&theta) {
            return Err(OutOfRange::new(
                "theta",
                theta,
                format!("in [θs, 0] = [{}, 0] mm, the path's parameter range", crate::error::show(ts)),
            ));
        }
        Ok(())
    }

    /// A plan of the horizon's N inputs of n_u entries and N speeds.
    pub(super) fn check_plan(&self, plan: &Plan) -> Result<(), OutOfRange> {
        let (n, nu) = (self.settings.horizon, self.model.nu());
        if plan.u.len() != n || plan.v.len() != n {
            return Err(OutOfRange::new(
                "plan",
                format!("{} inputs and {} speeds", plan.u.len(), plan.v.len()),
                format!("{n} of each (the horizon N)"),
            ));
        }
        if let Some((i, u)) = plan.u.iter().enumerate().find(|(_, u)| u.len() != nu) {
            return Err(OutOfRange::new(format!("plan.u[{i}]"), format!("{} entries", u.len()), format!("{nu} (n_u)")));
        }
        Ok(())
    }
}

/// How far θ may lie outside [θs, 0] for [`Controller::step`], mm: the rounding of θ + v at the
/// path's end and of the solver's tolerance on θ ≤ 0.
pub const THETA_SLACK: f64 = 1e-6;

/// What a step reports besides the applied inputs.
pub(super) struct StepRecordParts {
    pub(super) status: QpStatus,
    pub(super) iterations: u32,
    pub(super) contraction: ContractionOutcome,
    pub(super) qcqp_solver: Option<&'static str>,
    pub(super) qp_solver: &'static str,
    pub(super) non_finite: Option<NonFinite>,
}
