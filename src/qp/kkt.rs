//! KKT residuals of a [`SparseQp`] solution, computed from the QP data alone.
//!
//! For `min ½xᵀPx + qᵀx s.t. Ax + s = b, s ∈ 𝒦` with multipliers z ∈ 𝒦*:
//! - primal: the distance of `b − Ax` from 𝒦 (zero rows: |·|, inequality rows: max(0, −·),
//!   cones: max(0, ‖s₁..‖ − s₀));
//! - stationarity: `Px + q + Aᵀz = 0`;
//! - dual feasibility: the distance of z from 𝒦*;
//! - complementarity: the duality gap `Σ sᵀz` over the cones with s = b − Ax (clipped to the
//!   cone for inequality rows), which bounds the objective's distance from the optimum.
//!
//! Each is reported relative to the data's scale (spec/s3a-ltv.md, "KKT scaling"):
//! primal by `1 + max(‖Ax‖∞, ‖b‖∞)`, stationarity by `1 + max(‖Px‖∞, ‖q‖∞, ‖Aᵀz‖∞)`,
//! dual feasibility by `1 + ‖z‖∞`, complementarity by `1 + |½xᵀPx + qᵀx|`.
//!
//! ```
//! use mpcc::qp::kkt::kkt_residuals;
//! use mpcc::qp::{Cone, SparseQp, Triplets};
//! // min ½x² − x s.t. x ≤ 0.5, i.e. x + s = 0.5 with s ≥ 0: x* = 0.5, z* = 0.5
//! let mut p = Triplets::new(1, 1);
//! p.push(0, 0, 1.0);
//! let mut a = Triplets::new(1, 1);
//! a.push(0, 0, 1.0);
//! let qp = SparseQp { p, q: vec![-1.0], constant: 0.0, a, b: vec![0.5], cones: vec![Cone::Nonneg(1)] };
//! assert!(kkt_residuals(&qp, &[0.5], &[0.5]).max() < 1e-15);
//! assert!(kkt_residuals(&qp, &[0.4], &[0.5]).stationarity > 0.01);
//! ```

use super::sparse::dot;
use super::{Cone, SparseQp};

/// Relative KKT residuals; see the module docs for the scaling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KktResiduals {
    /// Primal feasibility.
    pub primal: f64,
    /// Stationarity of the Lagrangian.
    pub stationarity: f64,
    /// Dual feasibility.
    pub dual: f64,
    /// Complementarity.
    pub complementarity: f64,
}

impl KktResiduals {
    /// The largest of the four.
    pub fn max(&self) -> f64 {
        self.primal.max(self.stationarity).max(self.dual).max(self.complementarity)
    }
}

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Computes [`KktResiduals`] of (x, z) for `qp`.
pub fn kkt_residuals(qp: &SparseQp, x: &[f64], z: &[f64]) -> KktResiduals {
    let ax = qp.a.mul(x);
    let s: Vec<f64> = qp.b.iter().zip(&ax).map(|(b, a)| b - a).collect();
    let px = qp.p.mul_symmetric_upper(x);
    let atz = qp.a.mul_transpose(z);
    let stat: Vec<f64> = (0..x.len()).map(|i| px[i] + qp.q[i] + atz[i]).collect();
    let (mut rp, mut rd, mut rc) = (0.0f64, 0.0f64, 0.0f64);
    let mut row = 0;
    for cone in &qp.cones {
        let k = cone.dim();
        let (sv, zv) = (&s[row..row + k], &z[row..row + k]);
        match cone {
            Cone::Zero(_) => rp = rp.max(inf_norm(sv)),
            Cone::Nonneg(_) => {
                for (si, zi) in sv.iter().zip(zv) {
                    rp = rp.max((-si).max(0.0));
                    rd = rd.max((-zi).max(0.0));
                    rc += si.max(0.0) * zi.max(0.0);
                }
            }
            Cone::Soc(_) => {
                let tail = |v: &[f64]| v[1..].iter().map(|a| a * a).sum::<f64>().sqrt();
                rp = rp.max((tail(sv) - sv[0]).max(0.0));
                rd = rd.max((tail(zv) - zv[0]).max(0.0));
                rc += dot(sv, zv).abs();
            }
        }
        row += k;
    }
    let obj = 0.5 * dot(x, &px) + dot(&qp.q, x);
    KktResiduals {
        primal: rp / (1.0 + inf_norm(&ax).max(inf_norm(&qp.b))),
        stationarity: inf_norm(&stat) / (1.0 + inf_norm(&px).max(inf_norm(&qp.q)).max(inf_norm(&atz))),
        dual: rd / (1.0 + inf_norm(z)),
        complementarity: rc / (1.0 + obj.abs()),
    }
}

/// A Farkas certificate of primal infeasibility, checked from the data alone. For z ∈ 𝒦* and every
/// x with `s = b − Ax ∈ 𝒦`, `0 ≤ zᵀs = bᵀz − (Aᵀz)ᵀx`; so if every x in a box known to contain the
/// feasible set has `(Aᵀz)ᵀx > bᵀz`, no x is feasible.
///
/// z is first projected onto 𝒦* (so the argument needs no dual tolerance) and normalised to
/// `bᵀz = −1`; `bounds[i] = (lo, hi)` must contain `x_i` for every feasible x (for (14)/(20):
/// [`crate::qp::MpcProblem::variable_box`]). The certificate holds when
/// `margin = min over the box of (Aᵀz)ᵀx − bᵀz` is positive, by more than the rounding of the sums
/// (`1e-9` relative). None if it does not.
pub fn farkas_certificate(qp: &SparseQp, z: &[f64], bounds: &[(f64, f64)]) -> Option<FarkasCertificate> {
    let mut zp = z.to_vec();
    let mut row = 0;
    for cone in &qp.cones {
        let k = cone.dim();
        let v = &mut zp[row..row + k];
        match cone {
            Cone::Zero(_) => {}
            Cone::Nonneg(_) => v.iter_mut().for_each(|zi| *zi = zi.max(0.0)),
            Cone::Soc(_) => project_soc(v),
        }
        row += k;
    }
    let btz = dot(&qp.b, &zp);
    if !(btz.is_finite() && btz < 0.0) {
        return None;
    }
    zp.iter_mut().for_each(|v| *v /= -btz);
    let atz = qp.a.mul_transpose(&zp);
    let mut min = 0.0;
    let mut size = 0.0;
    for (r, &(lo, hi)) in atz.iter().zip(bounds) {
        let term = (r * lo).min(r * hi);
        min += term;
        size += term.abs();
    }
    let margin = min + 1.0;
    let c = FarkasCertificate {
        margin,
        dual_projection: inf_norm(&z.iter().zip(&zp).map(|(a, b)| a / -btz - b).collect::<Vec<_>>()),
    };
    (margin.is_finite() && margin > 1e-9 * (1.0 + size)).then_some(c)
}

/// Projects `v = (t, w)` onto the second-order cone `t ≥ ‖w‖`.
fn project_soc(v: &mut [f64]) {
    let w = v[1..].iter().map(|a| a * a).sum::<f64>().sqrt();
    let t = v[0];
    if w <= t {
        return;
    }
    if w <= -t {
        v.iter_mut().for_each(|a| *a = 0.0);
        return;
    }
    let f = 0.5 * (t + w);
    v[0] = f;
    for a in &mut v[1..] {
        *a *= f / w;
    }
}

/// A checked certificate of infeasibility (see [`farkas_certificate`]), normalised to `bᵀz = −1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FarkasCertificate {
    /// `min over the box of (Aᵀz)ᵀx − bᵀz`: by how much every candidate x violates `zᵀ(b − Ax) ≥ 0`.
    pub margin: f64,
    /// How far the solver's z was from 𝒦* (∞-norm of the projection's change, normalised).
    pub dual_projection: f64,
}
