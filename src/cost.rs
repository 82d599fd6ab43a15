//! The cost function (7) with the weights of (8).
//!
//! ```
//! use mpcc::cost::Weights;
//! let w = Weights::paper(10.0, 10.0); // Table III's first row, q_l = 1e3, R = diag{5, 5, 2000}
//! w.validate(2)?; // two inputs: R is 3×3
//! assert!(w.validate(3).is_err()); // a plant with three inputs needs a 4×4 R
//! # Ok::<(), mpcc::error::OutOfRange>(())
//! ```

use crate::contour::contour_errors;
use crate::error::{require_positive_at_most, OutOfRange};
use crate::limits::MAX_WEIGHT;
use crate::model::{Matrix, Vector};
use crate::path::Path;
use crate::plan::Plan;
use nalgebra::Matrix2;
use serde::{Deserialize, Serialize};

/// The weights of (7)-(8): Q = diag(q_c, q_l), q_θ, and R ∈ ℝ^{(n_u+1)×(n_u+1)}.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Weights {
    /// q_c > 0: contouring-error weight (Table III: 10 or 1000).
    pub q_c: f64,
    /// q_l > 0: lag-error weight, "chosen large" (§IV: 1e3).
    pub q_l: f64,
    /// q_θ > 0: path-progress reward (Table III: 10 or 0.1), per mm.
    pub q_theta: f64,
    /// R, (n_u + 1)×(n_u + 1) rows, symmetric positive definite, on [Δu, Δv] (§IV, n_u = 2:
    /// diag{5, 5, 2000}, units A⁻² and (mm/sample)⁻²).
    pub r: Vec<Vec<f64>>,
}

impl Weights {
    /// Q = diag(q_c, q_l), q_θ and R ((n_u + 1)×(n_u + 1) over [Δu, Δv]) for a model of any size;
    /// checked against the model when a controller is made ([`Weights::validate`]).
    pub fn new(q_c: f64, q_l: f64, q_theta: f64, r: &Matrix) -> Self {
        let r = (0..r.nrows()).map(|i| r.row(i).iter().copied().collect()).collect();
        Weights { q_c, q_l, q_theta, r }
    }

    /// §IV's weights with the given (q_c, q_θ) of Table III: a preset of the XY table (two
    /// inputs, R = diag{5, 5, 2000}).
    pub fn paper(q_c: f64, q_theta: f64) -> Self {
        Weights { q_c, q_l: 1e3, q_theta, r: vec![vec![5.0, 0.0, 0.0], vec![0.0, 5.0, 0.0], vec![0.0, 0.0, 2000.0]] }
    }

    /// Q of (8).
    pub fn q_matrix(&self) -> Matrix2<f64> {
        Matrix2::new(self.q_c, 0.0, 0.0, self.q_l)
    }

    /// R of (7)-(8) (NaN entries where the rows are ragged; [`Weights::validate`] rejects that).
    pub fn r_matrix(&self) -> Matrix {
        let n = self.r.len();
        Matrix::from_fn(n, n, |i, j| self.r[i].get(j).copied().unwrap_or(f64::NAN))
    }

    /// (8): q_c, q_l, q_θ > 0 and R symmetric positive definite, (n_u + 1)×(n_u + 1).
    pub fn validate(&self, nu: usize) -> Result<(), OutOfRange> {
        require_positive_at_most("weights.q_c", self.q_c, MAX_WEIGHT)?;
        require_positive_at_most("weights.q_l", self.q_l, MAX_WEIGHT)?;
        require_positive_at_most("weights.q_theta", self.q_theta, MAX_WEIGHT)?;
        let m = nu + 1;
        if self.r.len() != m || self.r.iter().any(|row| row.len() != m) {
            let shape: Vec<usize> = self.r.iter().map(Vec::len).collect();
            return Err(OutOfRange::new(
                "weights.r",
                format!("rows of lengths {shape:?}"),
                format!("{m} rows of {m} (n_u + 1 with n_u = {nu} inputs)"),
            ));
        }
        let r = self.r_matrix();
        if r.iter().any(|v| !(v.is_finite() && v.abs() <= MAX_WEIGHT)) {
            return Err(OutOfRange::new(
                "weights.r",
                format!("{:?}", self.r),
                format!("finite entries of at most {MAX_WEIGHT:e}"),
            ));
        }
        if (&r - r.transpose()).abs().max() > 1e-12 * r.abs().max() {
            return Err(OutOfRange::new("weights.r", format!("{:?}", self.r), "symmetric"));
        }
        if r.cholesky().is_none() {
            return Err(OutOfRange::new("weights.r", format!("{:?}", self.r), "positive definite"));
        }
        Ok(())
    }
}

/// The cost (7) of a predicted trajectory, with the index reading of errata E3:
/// errors at ξ_{k+1..k+N}, θ_{k+1..k+N}; increments Δu_{k+i−1} = u_{k+i−1} − u_{k+i−2} over the
/// inputs u_k..u_{k+N−1} actually decided, with u_{k−1}, v_{k−1} the last applied inputs.
///
/// `xi[i]`, `theta[i]` are the states at k+i+1 (x, y in the rows `position`); `plan.u[i]`,
/// `plan.v[i]` the inputs at k+i.
#[allow(clippy::too_many_arguments)]
pub fn cost_7(
    path: &dyn Path,
    weights: &Weights,
    position: [usize; 2],
    xi: &[Vector],
    theta: &[f64],
    plan: &Plan,
    u_prev: &Vector,
    v_prev: f64,
) -> f64 {
    let q = weights.q_matrix();
    let r = weights.r_matrix();
    let nu = u_prev.len();
    let mut j = 0.0;
    let mut prev = u_prev.clone();
    let mut vp = v_prev;
    let mut d = Vector::zeros(nu + 1);
    for i in 0..xi.len() {
        let e = contour_errors(path, xi[i][position[0]], xi[i][position[1]], theta[i]);
        let ev = nalgebra::Vector2::new(e.ec, e.el);
        for c in 0..nu {
            d[c] = plan.u[i][c] - prev[c];
        }
        d[nu] = plan.v[i] - vp;
        j += (ev.transpose() * q * ev)[0] - weights.q_theta * theta[i] + d.dot(&(&r * &d));
        prev.copy_from(&plan.u[i]);
        vp = plan.v[i];
    }
    j
}
