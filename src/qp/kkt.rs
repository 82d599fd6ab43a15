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
