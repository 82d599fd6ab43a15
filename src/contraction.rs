//! The contraction constraint of §III-B: the desired state ξ_d(θ) of (15) with η_d of
//! Assumption 1, the V-norm (18), the constraint (19), the block index (17) and the LTV
//! approximation (20)-(21).
//!
//! ```
//! use mpcc::contraction::ContractionSettings;
//! let c = ContractionSettings::paper(); // §IV: P = 1e-5 I, p = 100, α = 0.997, α̃ = 4.138
//! c.validate(8)?;
//! // (19): outside B_α̃ the norm must fall by α̃ per block, inside it by the factor α
//! assert_eq!(c.bound(100.0), 100.0 - 4.138);
//! assert_eq!(c.bound(4.0), 0.997 * 4.0);
//! # Ok::<(), mpcc::error::OutOfRange>(())
//! ```

use crate::error::{require_positive, OutOfRange};
use crate::limits::MAX_WEIGHT;
use crate::model::{Matrix, Model, Vector};
use crate::path::Path;
use crate::qp::SocConstraint;
use serde::{Deserialize, Serialize};

/// ξ_d(θ) = [x_d, y_d, η_d] of (15), with η_d of Assumption 1 from the model.
pub fn xi_d(model: &Model, path: &dyn Path, theta: f64) -> Vector {
    model.desired(path, theta, 0)
}

/// ∇ξ_d(θ), used by (21).
pub fn grad_xi_d(model: &Model, path: &dyn Path, theta: f64) -> Vector {
    model.desired(path, theta, 1)
}

/// ∇²ξ_d(θ), the function that G of Assumption 4 bounds.
pub fn hess_xi_d(model: &Model, path: &dyn Path, theta: f64) -> Vector {
    model.desired(path, theta, 2)
}

/// ξ̃ = ξ − ξ_d(θ) of (15).
pub fn xi_tilde(model: &Model, path: &dyn Path, xi: &Vector, theta: f64) -> Vector {
    xi - xi_d(model, path, theta)
}

/// The linearisation error of (21) at θ in the V-norm, `‖ξ_d(θ) − ξᵃ_d(θ), 0‖_V` with ξᵃ_d expanded
/// about θ̂: the left-hand side of Lemma 1 (22) for a nominal closed loop (model = plant), where the
/// predicted and true ξ at (l+1)N agree and only ξ_d is approximated, (23).
pub fn linearisation_error_21(
    c: &ContractionSettings,
    model: &Model,
    path: &dyn Path,
    theta_hat: f64,
    theta: f64,
) -> f64 {
    let lin = xi_d(model, path, theta_hat) + grad_xi_d(model, path, theta_hat) * (theta - theta_hat);
    c.v_norm(&(xi_d(model, path, theta) - lin), 0.0)
}

/// (17): k = lN + m, m ∈ {0..N−1} (Table I).
pub fn block_index(k: usize, n: usize) -> (usize, usize) {
    (k / n, k % n)
}

/// Parameters of (18)-(20). P is given either by its diagonal (`p_diag`, as §IV's P = 1e-5 I) or in
/// full (`p_matrix`, any symmetric positive definite matrix, as rows); exactly one of the two, of
/// the model's state dimension.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContractionSettings {
    /// P of (18) as its diagonal, every entry > 0 (§IV: P = 1e-5 I).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_diag: Option<Vec<f64>>,
    /// P of (18) in full (rows), symmetric positive definite.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_matrix: Option<Vec<Vec<f64>>>,
    /// p of (18), > 0 (§IV: 100).
    pub p: f64,
    /// α of (19), in (0, 1) (§IV: 0.997).
    pub alpha: f64,
    /// α̃ of (19), > 0 (§IV: 4.138).
    pub alpha_tilde: f64,
}

impl ContractionSettings {
    /// (18)-(20) with P = diag(`p_diag`), one entry per state of the model.
    pub fn diagonal(p_diag: &[f64], p: f64, alpha: f64, alpha_tilde: f64) -> Self {
        ContractionSettings { p_diag: Some(p_diag.to_vec()), p_matrix: None, p, alpha, alpha_tilde }
    }

    /// (18)-(20) with P in full (n × n, symmetric positive definite).
    pub fn full(p_matrix: &Matrix, p: f64, alpha: f64, alpha_tilde: f64) -> Self {
        ContractionSettings::diagonal(&[], p, alpha, alpha_tilde).with_p_matrix(p_matrix)
    }

    /// §IV's values for the XY table's 8 states: P = 1e-5 I, p = 100, α = 0.997, α̃ = 4.138 (a
    /// preset of the XY table: another model needs its own P, [`ContractionSettings::diagonal`]).
    pub fn paper() -> Self {
        ContractionSettings { p_diag: Some(vec![1e-5; 8]), p_matrix: None, p: 100.0, alpha: 0.997, alpha_tilde: 4.138 }
    }

    /// The same with P given in full.
    pub fn with_p_matrix(self, p: &Matrix) -> Self {
        let rows = (0..p.nrows()).map(|i| p.row(i).iter().copied().collect()).collect();
        ContractionSettings { p_diag: None, p_matrix: Some(rows), ..self }
    }

    /// The same with P = diag(`d`).
    pub fn with_p_diag(self, d: &[f64]) -> Self {
        ContractionSettings { p_diag: Some(d.to_vec()), p_matrix: None, ..self }
    }

    /// P symmetric positive definite of size n (exactly one of `p_diag`, `p_matrix`), p > 0,
    /// α ∈ (0, 1), α̃ > 0.
    pub fn validate(&self, nx: usize) -> Result<(), OutOfRange> {
        match (&self.p_diag, &self.p_matrix) {
            (Some(d), None) => {
                if d.len() != nx {
                    return Err(OutOfRange::new(
                        "contraction.p_diag",
                        format!("{} entries", d.len()),
                        format!("{nx} entries (one per state)"),
                    ));
                }
                for (i, v) in d.iter().enumerate() {
                    crate::error::require_positive_at_most(&format!("contraction.p_diag[{i}]"), *v, MAX_WEIGHT)?;
                }
            }
            (None, Some(m)) => {
                if m.len() != nx || m.iter().any(|r| r.len() != nx) {
                    let shape: Vec<usize> = m.iter().map(Vec::len).collect();
                    return Err(OutOfRange::new(
                        "contraction.p_matrix",
                        format!("rows of lengths {shape:?}"),
                        format!("{nx} rows of {nx} (one per state)"),
                    ));
                }
                for (i, row) in m.iter().enumerate() {
                    for (j, v) in row.iter().enumerate() {
                        crate::error::require_in(
                            &format!("contraction.p_matrix[{i}][{j}]"),
                            *v,
                            -MAX_WEIGHT,
                            MAX_WEIGHT,
                        )?;
                    }
                }
                let pm = self.p_matrix();
                let scale = pm.abs().max();
                for i in 0..nx {
                    for j in 0..i {
                        if (pm[(i, j)] - pm[(j, i)]).abs() > 1e-12 * scale {
                            return Err(OutOfRange::new(
                                format!("contraction.p_matrix[{i}][{j}]"),
                                pm[(i, j)],
                                format!("equal to p_matrix[{j}][{i}] = {} (P symmetric)", pm[(j, i)]),
                            ));
                        }
                    }
                }
                // Cholesky's success decides; the smallest eigenvalue only names the failure
                // (it is positive exactly where Cholesky succeeds, down to rounding: tested)
                if pm.clone().cholesky().is_none() {
                    let lmin = pm.symmetric_eigenvalues().min();
                    return Err(OutOfRange::new(
                        "contraction.p_matrix",
                        format!("smallest eigenvalue {lmin:e}"),
                        "positive definite (all eigenvalues > 0)",
                    ));
                }
            }
            (Some(_), Some(_)) => {
                return Err(OutOfRange::new(
                    "contraction.p_matrix",
                    "given with contraction.p_diag",
                    "exactly one of p_diag and p_matrix",
                ))
            }
            (None, None) => {
                return Err(OutOfRange::new(
                    "contraction.p_diag",
                    "missing",
                    "exactly one of p_diag (diagonal P) and p_matrix (full P)",
                ))
            }
        }
        crate::error::require_positive_at_most("contraction.p", self.p, MAX_WEIGHT)?;
        if !(self.alpha.is_finite() && self.alpha > 0.0 && self.alpha < 1.0) {
            return Err(OutOfRange::new("contraction.alpha", self.alpha, "in (0, 1)"));
        }
        require_positive("contraction.alpha_tilde", self.alpha_tilde)?;
        Ok(())
    }

    /// P of (18) (NaN where the rows are ragged, 0×0 if neither form is given;
    /// [`ContractionSettings::validate`] rejects both).
    pub fn p_matrix(&self) -> Matrix {
        match (&self.p_diag, &self.p_matrix) {
            (_, Some(m)) => Matrix::from_fn(m.len(), m.len(), |i, j| m[i].get(j).copied().unwrap_or(f64::NAN)),
            (Some(d), None) => Matrix::from_diagonal(&Vector::from_column_slice(d)),
            (None, None) => Matrix::zeros(0, 0),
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
    pub fn chol_upper(&self) -> Matrix {
        let p = self.p_matrix();
        let n = p.nrows();
        match p.cholesky() {
            Some(c) => c.l().transpose(),
            None => Matrix::from_element(n, n, f64::NAN),
        }
    }

    /// (18) in the reading used by the code (errata E5): `‖ξ̃, θ‖_V = √(ξ̃ᵀPξ̃) + p|θ|`, a norm.
    pub fn v_norm(&self, xi_tilde: &Vector, theta: f64) -> f64 {
        v_norm_with(&self.chol_upper(), self.p, xi_tilde, theta)
    }

    /// (18) as printed: `ξ̃ᵀPξ̃ + p|θ|` (not a norm; kept for comparison, errata E5).
    pub fn v_norm_as_printed(&self, xi_tilde: &Vector, theta: f64) -> f64 {
        xi_tilde.dot(&(self.p_matrix() * xi_tilde)) + self.p * theta.abs()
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
        model: &Model,
        path: &dyn Path,
        horizon: usize,
        m: usize,
        theta_hat_end: f64,
        v_ln: f64,
    ) -> SocConstraint {
        SocConstraint {
            stage: horizon - m,
            chol_upper: self.chol_upper(),
            xi_d: xi_d(model, path, theta_hat_end),
            grad_xi_d: grad_xi_d(model, path, theta_hat_end),
            theta_hat: theta_hat_end,
            p: self.p,
            rhs: self.bound(v_ln),
        }
    }
}

/// `‖L e‖ + p|θ|` without allocating: (18) with P = LᵀL for the vector e = ξ̃.
pub fn v_norm_with(l: &Matrix, p: f64, e: &Vector, theta: f64) -> f64 {
    let n = e.len();
    let mut sum = 0.0;
    for r in 0..n {
        let mut acc = 0.0;
        for c in 0..n {
            acc += l[(r, c)] * e[c];
        }
        sum += acc * acc;
    }
    sum.sqrt() + p * theta.abs()
}
