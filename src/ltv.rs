//! The linear time-varying approximation of §III-A-1: the rollout ξ̂*, Θ̂* of the warm-start
//! inputs from the current state, and the linearised errors (11)-(12) about it, which make the
//! cost (13).
//!
//! ```
//! use mpcc::ltv::linearise_at;
//! use mpcc::path::{Line, Path};
//! let line = Line::new([0.0, 0.0], [10.0, 0.0])?;
//! let st = linearise_at(&line, 3.0, -0.5, -6.0);
//! // exact at the linearisation point, and linear: ε̂c changes by −Δy
//! assert!((st.errors(3.0, -0.5, -6.0)[0] - 0.5).abs() < 1e-12);
//! assert!((st.errors(3.0, -1.5, -6.0)[0] - 1.5).abs() < 1e-12);
//! # Ok::<(), mpcc::error::PathError>(())
//! ```

use crate::contour::contour_errors;
use crate::model::{LinearModel, Vector};
use crate::path::Path;
use crate::plan::Plan;
use nalgebra::{Matrix2x3, Vector2, Vector3};

/// The linearised errors (11)-(12) at stage i: `[ε̂ᵃᶜ, ε̂ᵃˡ] = c + J (x_i, y_i, θ_i)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageCost {
    /// Affine part: ε̂(ŵ) − J ŵ with ŵ the linearisation point (errata E2).
    pub c: Vector2<f64>,
    /// Rows ∇ε̂c, ∇ε̂l with respect to (x, y, θ).
    pub j: Matrix2x3<f64>,
}

/// ξ̂*_{k+i,k}, θ̂*_{k+i,k} for i = 1..N: the states reached by applying `plan` to (1) and (4)
/// from ξ̂*_{k,k} = ξ_k, θ̂*_{k,k} = θ_k.
pub fn rollout(model: &LinearModel, xi0: &Vector, theta0: f64, plan: &Plan) -> (Vec<Vector>, Vec<f64>) {
    let mut xi = Vec::with_capacity(plan.len());
    let mut th = Vec::with_capacity(plan.len());
    let (mut x, mut t) = (xi0.clone(), theta0);
    for (u, v) in plan.u.iter().zip(&plan.v) {
        // sizes that do not fit the model give NaN states (LinearModel::step_into), not a panic
        let mut next = Vector::zeros(model.nx());
        model.step_into(&x, u, &mut next);
        x = next;
        t += v;
        xi.push(x.clone());
        th.push(t);
    }
    (xi, th)
}

/// ∇[ε̂c; ε̂l] with respect to (x, y, θ), from the gradients of (5)-(6).
fn jacobian(e: &crate::contour::ContourErrors) -> Matrix2x3<f64> {
    Matrix2x3::new(e.grad_ec[0], e.grad_ec[1], e.grad_ec[2], e.grad_el[0], e.grad_el[1], e.grad_el[2])
}

/// (11)-(12) at one linearisation point ŵ = (x̂, ŷ, θ̂):
/// `ε̂ᵃ(w) = ε̂(ŵ) + ∇ε̂(ŵ)(w − ŵ)` (errata E2: the printed form omits `− ŵ`).
pub fn linearise_at(path: &dyn Path, x: f64, y: f64, theta: f64) -> StageCost {
    let e = contour_errors(path, x, y, theta);
    let j = jacobian(&e);
    let w_hat = Vector3::new(x, y, theta);
    StageCost { c: Vector2::new(e.ec, e.el) - j * w_hat, j }
}

/// (11)-(12) as printed: `ε̂(ŵ) + ∇ε̂(ŵ) w`, kept for comparison (errata E2).
pub fn linearise_at_as_printed(path: &dyn Path, x: f64, y: f64, theta: f64) -> StageCost {
    let e = contour_errors(path, x, y, theta);
    let j = jacobian(&e);
    StageCost { c: Vector2::new(e.ec, e.el), j }
}

/// The stage data of (13) about the rollout of `plan`: one [`StageCost`] per i = 1..N.
pub fn linearise(path: &dyn Path, model: &LinearModel, xi0: &Vector, theta0: f64, plan: &Plan) -> Vec<StageCost> {
    let mut out = Vec::with_capacity(plan.len());
    let mut work = [Vector::zeros(model.nx()), Vector::zeros(model.nx())];
    linearise_into(path, model, xi0, theta0, plan, &mut out, &mut work);
    out
}

/// [`linearise`] into a reused vector, with two state-sized work vectors (no allocation once the
/// capacity of `out` is N).
pub fn linearise_into(
    path: &dyn Path,
    model: &LinearModel,
    xi0: &Vector,
    theta0: f64,
    plan: &Plan,
    out: &mut Vec<StageCost>,
    work: &mut [Vector; 2],
) {
    out.clear();
    let [x, next] = work;
    x.copy_from(xi0);
    let mut t = theta0;
    let [ix, iy] = model.position();
    for (u, v) in plan.u.iter().zip(&plan.v) {
        model.step_into(x, u, next);
        std::mem::swap(x, next);
        t += v;
        out.push(linearise_at(path, x[ix], x[iy], t));
    }
}

impl StageCost {
    /// The linearised errors (ε̂ᵃᶜ, ε̂ᵃˡ) at (x, y, θ).
    pub fn errors(&self, x: f64, y: f64, theta: f64) -> Vector2<f64> {
        self.c + self.j * Vector3::new(x, y, theta)
    }
}
