//! The cone (20) held active by the QCQP's polish ([`super::super::polish::polish_qcqp`]):
//! c(x) = s₀ − ‖s₁‖ = 0, its Newton terms, and the multiplier on the cone's boundary.

use super::{norm, SocSlack};

impl SocSlack {
    /// The cone held active, c(x) = s₀ − ‖s₁‖ = 0 with s = G x + h, as the polish holds a bound
    /// ([`super::super::polish::polish_qcqp`]): its terms of the Newton step of the penalised
    /// subproblem `−ν̂ (c + ∇cᵀΔ) + ρ/2 (c + ∇cᵀΔ)² + ν̂/2 Δᵀ(−∇²c)Δ` at the stage state x, that
    /// is the Hessian `ρ ∇c∇cᵀ + ν̂ G₁ᵀ(I − uuᵀ)G₁/‖s₁‖` (u = s₁/‖s₁‖; −∇²c is positive
    /// semidefinite, c being concave) and the gradient `(ρc − ν̂) ∇c`. Returns c, or None where
    /// s₁ = 0 (c has no gradient there).
    pub fn hold(&mut self, x: &[f64], nu_hat: f64, rho: f64) -> Option<f64> {
        let (m, ns) = (self.m, self.ns);
        self.affine(x);
        let n1 = norm(&self.s[1..]);
        if !(n1 > 0.0 && n1.is_finite() && nu_hat.is_finite()) {
            return None;
        }
        for r in 1..m {
            self.u[r] = self.s[r] / n1;
        }
        let c = self.s[0] - n1;
        self.grad_c.fill(0.0);
        for &i in &self.cols {
            self.ug[i] = (1..m).map(|r| self.u[r] * self.g[r * ns + i]).sum();
            self.grad_c[i] = self.g[i] - self.ug[i];
        }
        self.hold_hessian(nu_hat, rho, n1);
        self.set_hold_gradient(c, nu_hat, rho);
        Some(c)
    }

    fn hold_hessian(&mut self, nu_hat: f64, rho: f64, n1: f64) {
        let (m, ns) = (self.m, self.ns);
        self.hessian.fill(0.0);
        for (a, &j) in self.cols.iter().enumerate() {
            let (gj, uj) = (self.grad_c[j], self.ug[j]);
            for (b, &i) in self.cols.iter().enumerate() {
                let curvature = self.gg[a * m + b] - self.ug[i] * uj;
                self.hessian[j * ns + i] = rho * self.grad_c[i] * gj + nu_hat * curvature / n1;
            }
        }
    }

    /// The held cone's gradient term `(ρc − ν̂) ∇c` for a new ν̂ (the same factors).
    pub fn set_hold_gradient(&mut self, c: f64, nu_hat: f64, rho: f64) {
        self.gradient.fill(0.0);
        for &i in &self.cols {
            self.gradient[i] = (rho * c - nu_hat) * self.grad_c[i];
        }
    }

    /// c + ∇cᵀΔx: the held cone's linearisation at the step's end.
    pub fn held_after(&self, c: f64, dx: &[f64]) -> f64 {
        c + self.cols.iter().map(|&i| self.grad_c[i] * dx[i]).sum::<f64>()
    }

    /// Ends a hold at the stage state x with multiplier ν: s = G x + h, z = ν (1, −s₁/‖s₁‖) (on
    /// the cone's boundary, the multiplier of c(x) ≥ 0 as a vector of 𝒦), Gᵀz in `multiplier`.
    /// Returns c(x).
    pub fn set_held(&mut self, x: &[f64], nu: f64) -> f64 {
        self.affine(x);
        let n1 = norm(&self.s[1..]);
        self.z[0] = nu;
        for r in 1..self.m {
            self.z[r] = -nu * self.s[r] / n1;
        }
        self.set_multiplier();
        self.s[0] - n1
    }
}
