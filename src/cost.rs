//! The cost function (7) with the weights of (8).

use crate::contour::contour_errors;
use crate::error::{require_positive, ConfigError};
use crate::path::Path;
use crate::plant::{Input, State, IX, IY};
use crate::qp::Plan;
use nalgebra::{Matrix2, Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// The weights of (7)-(8): Q = diag(q_c, q_l), q_θ, and R ∈ ℝ^{(n_u+1)×(n_u+1)}.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Weights {
    /// q_c > 0: contouring-error weight (Table III: 10 or 1000).
    pub q_c: f64,
    /// q_l > 0: lag-error weight, "chosen large" (§IV: 1e3).
    pub q_l: f64,
    /// q_θ > 0: path-progress reward (Table III: 10 or 0.1), per mm.
    pub q_theta: f64,
    /// R, symmetric positive definite, on [Δu_x, Δu_y, Δv] (§IV: diag{5, 5, 2000});
    /// units A⁻² and (mm/sample)⁻².
    pub r: [[f64; 3]; 3],
}

impl Weights {
    /// §IV's weights with the given (q_c, q_θ) of Table III.
    pub fn paper(q_c: f64, q_theta: f64) -> Self {
        Weights { q_c, q_l: 1e3, q_theta, r: [[5.0, 0.0, 0.0], [0.0, 5.0, 0.0], [0.0, 0.0, 2000.0]] }
    }

    /// Q of (8).
    pub fn q_matrix(&self) -> Matrix2<f64> {
        Matrix2::new(self.q_c, 0.0, 0.0, self.q_l)
    }

    /// R of (7)-(8).
    pub fn r_matrix(&self) -> Matrix3<f64> {
        Matrix3::from_fn(|i, j| self.r[i][j])
    }

    /// (8): q_c, q_l, q_θ > 0 and R symmetric positive definite.
    pub fn validate(&self) -> Result<(), ConfigError> {
        require_positive("weights.q_c", self.q_c)?;
        require_positive("weights.q_l", self.q_l)?;
        require_positive("weights.q_theta", self.q_theta)?;
        let r = self.r_matrix();
        if r.iter().any(|v| !v.is_finite()) {
            return Err(ConfigError::out_of_range("weights.r", format!("{:?}", self.r), "finite entries"));
        }
        if (r - r.transpose()).abs().max() > 1e-12 * r.abs().max() {
            return Err(ConfigError::out_of_range("weights.r", format!("{:?}", self.r), "symmetric"));
        }
        if r.cholesky().is_none() {
            return Err(ConfigError::out_of_range("weights.r", format!("{:?}", self.r), "positive definite"));
        }
        Ok(())
    }
}

/// The cost (7) of a predicted trajectory, with the index reading of errata E3:
/// errors at ξ_{k+1..k+N}, θ_{k+1..k+N}; increments Δu_{k+i−1} = u_{k+i−1} − u_{k+i−2} over the
/// inputs u_k..u_{k+N−1} actually decided, with u_{k−1}, v_{k−1} the last applied inputs.
///
/// `xi[i]`, `theta[i]` are the states at k+i+1; `plan.u[i]`, `plan.v[i]` the inputs at k+i.
pub fn cost_7(
    path: &dyn Path,
    weights: &Weights,
    xi: &[State],
    theta: &[f64],
    plan: &Plan,
    u_prev: &Input,
    v_prev: f64,
) -> f64 {
    let q = weights.q_matrix();
    let r = weights.r_matrix();
    let mut j = 0.0;
    let (mut up, mut vp) = (*u_prev, v_prev);
    for i in 0..xi.len() {
        let e = contour_errors(path, xi[i][IX], xi[i][IY], theta[i]);
        let ev = nalgebra::Vector2::new(e.ec, e.el);
        let (u, v) = (plan.u[i], plan.v[i]);
        let d = Vector3::new(u[0] - up[0], u[1] - up[1], v - vp);
        j += (ev.transpose() * q * ev)[0] - weights.q_theta * theta[i] + (d.transpose() * r * d)[0];
        up = u;
        vp = v;
    }
    j
}
