//! The contraction constraint of §III-B: the desired state ξ_d(θ) of (15) with η_d of
//! Assumption 1, the V-norm (18), the constraint (19), the block index (17) and the LTV
//! approximation (20)-(21).

use crate::error::{require_positive, ConfigError};
use crate::path::Path;
use crate::plant::{PlantParams, State, StateMatrix, NX};
use crate::qp::SocConstraint;
use serde::{Deserialize, Serialize};

/// ξ_d(θ) = [x_d, y_d, η_d] of (15), with η_d on the equilibrium manifold of (1) (Assumption 1):
/// motor angle = load angle = position/τ, all velocities 0.
pub fn xi_d(plant: &PlantParams, path: &dyn Path, theta: f64) -> State {
    let p = path.point(theta).pos;
    plant.equilibrium(p.x, p.y)
}

/// ∇ξ_d(θ): η_d is linear in (x_d, y_d), so ∇ξ_d = the equilibrium map applied to ∇(x_d, y_d).
pub fn grad_xi_d(plant: &PlantParams, path: &dyn Path, theta: f64) -> State {
    let d = path.point(theta).d1;
    plant.equilibrium(d.x, d.y)
}

/// ∇²ξ_d(θ), used for G of Assumption 4.
pub fn hess_xi_d(plant: &PlantParams, path: &dyn Path, theta: f64) -> State {
    let d = path.point(theta).d2;
    plant.equilibrium(d.x, d.y)
}

/// ξ̃ = ξ − ξ_d(θ) of (15).
pub fn xi_tilde(plant: &PlantParams, path: &dyn Path, xi: &State, theta: f64) -> State {
    xi - xi_d(plant, path, theta)
}

/// (17): k = lN + m, m ∈ {0..N−1} (Table I).
pub fn block_index(k: usize, n: usize) -> (usize, usize) {
    (k / n, k % n)
}

/// Parameters of (18)-(20).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContractionSettings {
    /// Diagonal of P of (18), positive (§IV: P = 1e-5 I).
    pub p_diag: [f64; NX],
    /// p of (18), > 0 (§IV: 100).
    pub p: f64,
    /// α of (19), in (0, 1) (§IV: 0.997).
    pub alpha: f64,
    /// α̃ of (19), > 0 (§IV: 4.138).
    pub alpha_tilde: f64,
}

impl ContractionSettings {
    /// §IV's values: P = 1e-5 I, p = 100, α = 0.997, α̃ = 4.138.
    pub fn paper() -> Self {
        ContractionSettings { p_diag: [1e-5; NX], p: 100.0, alpha: 0.997, alpha_tilde: 4.138 }
    }

    /// P positive definite, p > 0, α ∈ (0, 1), α̃ > 0.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (i, v) in self.p_diag.iter().enumerate() {
            require_positive(&format!("contraction.p_diag[{i}]"), *v)?;
        }
        require_positive("contraction.p", self.p)?;
        if !(self.alpha.is_finite() && self.alpha > 0.0 && self.alpha < 1.0) {
            return Err(ConfigError::out_of_range("contraction.alpha", self.alpha, "in (0, 1)"));
        }
        require_positive("contraction.alpha_tilde", self.alpha_tilde)?;
        Ok(())
    }

    /// P of (18).
    pub fn p_matrix(&self) -> StateMatrix {
        StateMatrix::from_diagonal(&State::from_column_slice(&self.p_diag))
    }

    /// σ_max{P}.
    pub fn sigma_max(&self) -> f64 {
        self.p_diag.iter().fold(0.0, |m, v| m.max(*v))
    }

    /// L with P = LᵀL (P diagonal: L = diag(√P_ii)).
    pub fn chol_upper(&self) -> StateMatrix {
        StateMatrix::from_diagonal(&State::from_iterator(self.p_diag.iter().map(|v| v.sqrt())))
    }

    /// (18) in the reading used by the code (errata E5): `‖ξ̃, θ‖_V = √(ξ̃ᵀPξ̃) + p|θ|`, a norm.
    pub fn v_norm(&self, xi_tilde: &State, theta: f64) -> f64 {
        (self.chol_upper() * xi_tilde).norm() + self.p * theta.abs()
    }

    /// (18) as printed: `ξ̃ᵀPξ̃ + p|θ|` (not a norm; kept for comparison, errata E5).
    pub fn v_norm_as_printed(&self, xi_tilde: &State, theta: f64) -> f64 {
        (xi_tilde.transpose() * self.p_matrix() * xi_tilde)[0] + self.p * theta.abs()
    }

    /// The right-hand side of (19) given ‖ξ̃_{lN}, θ_{lN}‖_V: α‖·‖ inside B_α̃, ‖·‖ − α̃ outside.
    pub fn bound(&self, v_ln: f64) -> f64 {
        if v_ln <= self.alpha_tilde {
            self.alpha * v_ln
        } else {
            v_ln - self.alpha_tilde
        }
    }

    /// The linearised constraint (20)-(21) for time k = lN + m: it binds horizon stage N − m
    /// (time (l+1)N), with ξ_d expanded about `theta_hat_end` = θ̂*_{(l+1)N,lN}.
    pub fn linearise(
        &self,
        plant: &PlantParams,
        path: &dyn Path,
        horizon: usize,
        m: usize,
        theta_hat_end: f64,
        v_ln: f64,
    ) -> SocConstraint {
        SocConstraint {
            stage: horizon - m,
            chol_upper: self.chol_upper(),
            xi_d: xi_d(plant, path, theta_hat_end),
            grad_xi_d: grad_xi_d(plant, path, theta_hat_end),
            theta_hat: theta_hat_end,
            p: self.p,
            rhs: self.bound(v_ln),
        }
    }
}
