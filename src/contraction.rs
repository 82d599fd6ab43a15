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

/// The linearisation error of (21) at θ in the V-norm, `‖ξ_d(θ) − ξᵃ_d(θ), 0‖_V` with ξᵃ_d expanded
/// about θ̂: the left-hand side of Lemma 1 (22) for a nominal closed loop (model = plant), where the
/// predicted and true ξ at (l+1)N agree and only ξ_d is approximated, (23).
pub fn linearisation_error_21(
    c: &ContractionSettings,
    plant: &PlantParams,
    path: &dyn Path,
    theta_hat: f64,
    theta: f64,
) -> f64 {
    let lin = xi_d(plant, path, theta_hat) + grad_xi_d(plant, path, theta_hat) * (theta - theta_hat);
    c.v_norm(&(xi_d(plant, path, theta) - lin), 0.0)
}

/// (17): k = lN + m, m ∈ {0..N−1} (Table I).
pub fn block_index(k: usize, n: usize) -> (usize, usize) {
    (k / n, k % n)
}

/// Parameters of (18)-(20). P is given either by its diagonal (`p_diag`, as §IV's P = 1e-5 I) or in
/// full (`p_matrix`, any symmetric positive definite matrix); exactly one of the two.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContractionSettings {
    /// P of (18) as its diagonal, every entry > 0 (§IV: P = 1e-5 I).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_diag: Option<[f64; NX]>,
    /// P of (18) in full (rows), symmetric positive definite.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_matrix: Option<[[f64; NX]; NX]>,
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
        ContractionSettings { p_diag: Some([1e-5; NX]), p_matrix: None, p: 100.0, alpha: 0.997, alpha_tilde: 4.138 }
    }

    /// The same with P given in full.
    pub fn with_p_matrix(self, p: StateMatrix) -> Self {
        let rows = std::array::from_fn(|i| std::array::from_fn(|j| p[(i, j)]));
        ContractionSettings { p_diag: None, p_matrix: Some(rows), ..self }
    }

    /// P symmetric positive definite (exactly one of `p_diag`, `p_matrix`), p > 0, α ∈ (0, 1),
    /// α̃ > 0.
    pub fn validate(&self) -> Result<(), ConfigError> {
        match (&self.p_diag, &self.p_matrix) {
            (Some(d), None) => {
                for (i, v) in d.iter().enumerate() {
                    require_positive(&format!("contraction.p_diag[{i}]"), *v)?;
                }
            }
            (None, Some(m)) => {
                for (i, row) in m.iter().enumerate() {
                    for (j, v) in row.iter().enumerate() {
                        crate::error::require_finite(&format!("contraction.p_matrix[{i}][{j}]"), *v)?;
                    }
                }
                let pm = self.p_matrix();
                let scale = pm.abs().max();
                for i in 0..NX {
                    for j in 0..i {
                        if (pm[(i, j)] - pm[(j, i)]).abs() > 1e-12 * scale {
                            return Err(ConfigError::out_of_range(
                                format!("contraction.p_matrix[{i}][{j}]"),
                                pm[(i, j)],
                                format!("equal to p_matrix[{j}][{i}] = {} (P symmetric)", pm[(j, i)]),
                            ));
                        }
                    }
                }
                let lmin = pm.symmetric_eigenvalues().min();
                if !(pm.cholesky().is_some() && lmin > 0.0) {
                    return Err(ConfigError::out_of_range(
                        "contraction.p_matrix",
                        format!("smallest eigenvalue {lmin:e}"),
                        "positive definite (all eigenvalues > 0)",
                    ));
                }
            }
            (Some(_), Some(_)) => {
                return Err(ConfigError::out_of_range(
                    "contraction.p_matrix",
                    "given with contraction.p_diag",
                    "exactly one of p_diag and p_matrix",
                ))
            }
            (None, None) => {
                return Err(ConfigError::out_of_range(
                    "contraction.p_diag",
                    "missing",
                    "exactly one of p_diag (diagonal P) and p_matrix (full P)",
                ))
            }
        }
        require_positive("contraction.p", self.p)?;
        if !(self.alpha.is_finite() && self.alpha > 0.0 && self.alpha < 1.0) {
            return Err(ConfigError::out_of_range("contraction.alpha", self.alpha, "in (0, 1)"));
        }
        require_positive("contraction.alpha_tilde", self.alpha_tilde)?;
        Ok(())
    }

    /// P of (18) (NaN if neither form is given; [`ContractionSettings::validate`] rejects that).
    pub fn p_matrix(&self) -> StateMatrix {
        match (&self.p_diag, &self.p_matrix) {
            (_, Some(m)) => StateMatrix::from_fn(|i, j| m[i][j]),
            (Some(d), None) => StateMatrix::from_diagonal(&State::from_column_slice(d)),
            (None, None) => StateMatrix::from_element(f64::NAN),
        }
    }

    /// σ_max{P}: the largest eigenvalue of P (Lemma 1).
    pub fn sigma_max(&self) -> f64 {
        match (&self.p_diag, &self.p_matrix) {
            (Some(d), None) => d.iter().fold(0.0, |m, v| m.max(*v)),
            _ => self.p_matrix().symmetric_eigenvalues().max(),
        }
    }

    /// The upper Cholesky factor L with P = LᵀL (NaN if P is not positive definite, which
    /// [`ContractionSettings::validate`] rejects).
    pub fn chol_upper(&self) -> StateMatrix {
        match self.p_matrix().cholesky() {
            Some(c) => c.l().transpose(),
            None => StateMatrix::from_element(f64::NAN),
        }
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
