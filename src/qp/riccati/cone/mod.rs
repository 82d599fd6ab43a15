//! The second-order cone of the contraction constraint (20) inside the interior-point method:
//! `s = G x_j + h ∈ 𝒦 = {s : s₀ ≥ ‖s₁‖}` on one stage state x_j, with Nesterov-Todd scaling as in
//! ECOS and Clarabel (spec/performance.md, "The QCQP (20)").
//!
//! With the NT scaling W (W z = W⁻¹ s = λ), the linearised complementarity
//! `λ ∘ (W Δz + W⁻¹ Δs) = −r_c` gives `Δz = −W⁻² Δs − W⁻¹ (λ \ r_c)` and `Δs = G Δx + r_p`, so the
//! cone adds `Gᵀ W⁻² G` to the stage's Hessian block and `Gᵀ (−z + W⁻² r_p + W⁻¹ (λ \ r_c))` to its
//! gradient: the Riccati recursion is unchanged elsewhere.

// Small dense row-major blocks indexed as in the maths.
#![allow(clippy::needless_range_loop)]

use crate::qp::SocConstraint;

mod hold;

/// The cone's data and its interior-point quantities. m = n + 1 rows on a stage vector of n_s.
#[derive(Debug, Clone, Default)]
pub(super) struct SocSlack {
    /// The bounds' stage index of the cone (its stage state is `Newton::x(stage)`).
    pub stage: usize,
    m: usize,
    ns: usize,
    /// G, m×n_s row-major, and h.
    g: Vec<f64>,
    h: Vec<f64>,
    /// The stage components G touches (ξ and θ): the only nonzero rows and columns of `GᵀW⁻²G`.
    cols: Vec<usize>,
    /// 1/p: the rows are scaled by it (θ's coefficient 1, as in the Clarabel backend).
    scale: f64,
    pub s: Vec<f64>,
    pub z: Vec<f64>,
    pub ds: Vec<f64>,
    pub dz: Vec<f64>,
    pub rp: Vec<f64>,
    pub rc: Vec<f64>,
    /// NT scaling W, W⁻¹ and W⁻² (m×m row-major, symmetric) and λ = W z.
    w: Vec<f64>,
    winv: Vec<f64>,
    winv2: Vec<f64>,
    lambda: Vec<f64>,
    /// λ \ r_c of the current right-hand side.
    t: Vec<f64>,
    /// What the structure adds at the cone's stage: `Gᵀ W⁻² G` (n_s×n_s column-major), the
    /// gradient term and the multiplier term Gᵀz.
    pub hessian: Vec<f64>,
    pub gradient: Vec<f64>,
    pub multiplier: Vec<f64>,
    v1: Vec<f64>,
    v2: Vec<f64>,
    /// The polish's hold of the cone as an equality ([`SocSlack::hold`]): the direction
    /// s₁/‖s₁‖ (from index 1) and the gradient of c(x) = s₀ − ‖s₁‖ on the stage vector.
    u: Vec<f64>,
    grad_c: Vec<f64>,
    /// uᵀG₁ on the stage vector, and G₁ᵀG₁ on the components G touches (m×m, in `cols`' order;
    /// fixed by the load).
    ug: Vec<f64>,
    gg: Vec<f64>,
    /// (s, z) set aside by [`SocSlack::keep`].
    kept: Vec<f64>,
}

impl SocSlack {
    /// Loads (20) on a stage vector of length `ns` where natural component j (ξ, then θ) sits at
    /// `position(j)`, with the rows scaled by 1/p.
    pub fn load(&mut self, soc: &SocConstraint, ns: usize, position: impl Fn(usize) -> usize) {
        let n = soc.xi_d.len();
        let m = n + 1;
        if (self.m, self.ns) != (m, ns) {
            *self = SocSlack {
                m,
                ns,
                g: vec![0.0; m * ns],
                h: vec![0.0; m],
                cols: Vec::with_capacity(m),
                s: vec![0.0; m],
                z: vec![0.0; m],
                ds: vec![0.0; m],
                dz: vec![0.0; m],
                rp: vec![0.0; m],
                rc: vec![0.0; m],
                w: vec![0.0; m * m],
                winv: vec![0.0; m * m],
                winv2: vec![0.0; m * m],
                lambda: vec![0.0; m],
                t: vec![0.0; m],
                hessian: vec![0.0; ns * ns],
                gradient: vec![0.0; ns],
                multiplier: vec![0.0; ns],
                v1: vec![0.0; m],
                v2: vec![0.0; m],
                u: vec![0.0; m],
                grad_c: vec![0.0; ns],
                ug: vec![0.0; ns],
                gg: vec![0.0; m * m],
                kept: Vec::with_capacity(2 * m),
                ..SocSlack::default()
            };
        }
        self.stage = soc.stage - 1;
        let scale = if soc.p > 0.0 { 1.0 / soc.p } else { 1.0 };
        self.scale = scale;
        self.g.fill(0.0);
        // s₀ = rhs + p θ (θ ≤ 0), s₁ = L (ξ − ξ_d − g (θ − θ̂)), all times 1/p
        self.cols.clear();
        self.cols.extend((0..=n).map(&position));
        self.g[position(n)] = soc.p * scale;
        self.h[0] = soc.rhs * scale;
        let l = &soc.chol_upper;
        for r in 0..n {
            let mut lg = 0.0;
            let mut loff = 0.0;
            for c in 0..n {
                self.g[(r + 1) * ns + position(c)] = l[(r, c)] * scale;
                lg += l[(r, c)] * soc.grad_xi_d[c];
                loff += l[(r, c)] * (soc.xi_d[c] - soc.grad_xi_d[c] * soc.theta_hat);
            }
            self.g[(r + 1) * ns + position(n)] = -lg * scale;
            self.h[r + 1] = -loff * scale;
        }
        for (a, &i) in self.cols.iter().enumerate() {
            for (b, &j) in self.cols.iter().enumerate() {
                self.gg[a * m + b] = (1..m).map(|r| self.g[r * ns + i] * self.g[r * ns + j]).sum();
            }
        }
    }

    /// The start: s = G x + h moved into the cone's interior along e; z the last solve's
    /// multiplier when `warm` (the cone of the next step of a block is the same constraint one
    /// stage earlier), raised into the interior, else e.
    pub fn start(&mut self, x: &[f64], warm: bool) {
        self.affine(x);
        let gap = norm(&self.s[1..]) - self.s[0];
        let margin = 1e-1 * (1.0 + norm(&self.s[1..]));
        self.s[0] += gap.max(0.0) + margin;
        if warm && self.z[0].is_finite() && self.z[0] > 0.0 {
            let n1 = norm(&self.z[1..]);
            self.z[0] = self.z[0].max(n1) + 1e-1 * (1.0 + n1);
        } else {
            self.z.fill(0.0);
            self.z[0] = 1.0;
        }
    }

    /// s ← G x + h (into `s`).
    fn affine(&mut self, x: &[f64]) {
        for r in 0..self.m {
            self.s[r] = self.h[r] + dot(&self.g[r * self.ns..(r + 1) * self.ns], x);
        }
    }

    /// r_p = G x + h − s; returns ‖r_p‖∞ and the cone's duality gap sᵀz.
    pub fn residual(&mut self, x: &[f64]) -> (f64, f64) {
        let mut worst: f64 = 0.0;
        for r in 0..self.m {
            self.rp[r] = self.h[r] + dot(&self.g[r * self.ns..(r + 1) * self.ns], x) - self.s[r];
            worst = super::newton::max_or_nan(worst, self.rp[r].abs());
        }
        (worst, dot(&self.s, &self.z))
    }

    /// The NT scaling at (s, z) and the Hessian term `Gᵀ W⁻² G`; false if s or z has left the
    /// cone's interior.
    pub fn scale_and_hessian(&mut self) -> bool {
        let m = self.m;
        let (ds, dz) = (det(&self.s), det(&self.z));
        if !(ds > 0.0 && dz > 0.0 && self.s[0] > 0.0 && self.z[0] > 0.0) {
            return false;
        }
        let (ss, zs) = (ds.sqrt(), dz.sqrt());
        let eta = (ss / zs).sqrt();
        let sz: f64 = (0..m).map(|r| self.s[r] * self.z[r]).sum::<f64>() / (ss * zs);
        let gamma = ((1.0 + sz) / 2.0).sqrt();
        // w̄ = (s̄ + J z̄) / (2γ)
        let w0 = (self.s[0] / ss + self.z[0] / zs) / (2.0 * gamma);
        for r in 1..m {
            self.v1[r] = (self.s[r] / ss - self.z[r] / zs) / (2.0 * gamma);
        }
        let c = 1.0 / (1.0 + w0);
        for a in 0..m {
            for b in 0..m {
                let (wv, wi) = match (a, b) {
                    (0, 0) => (w0, w0),
                    (0, b) => (self.v1[b], -self.v1[b]),
                    (a, 0) => (self.v1[a], -self.v1[a]),
                    (a, b) => {
                        let v = f64::from(u8::from(a == b)) + c * self.v1[a] * self.v1[b];
                        (v, v)
                    }
                };
                self.w[a * m + b] = eta * wv;
                self.winv[a * m + b] = wi / eta;
            }
        }
        for a in 0..m {
            for b in 0..m {
                self.winv2[a * m + b] = (0..m).map(|k| self.winv[a * m + k] * self.winv[k * m + b]).sum();
            }
            self.lambda[a] = (0..m).map(|k| self.w[a * m + k] * self.z[k]).sum();
        }
        // Gᵀ W⁻² G, column-major n_s×n_s (symmetric), on the components G touches (zero elsewhere)
        let ns = self.ns;
        self.hessian.fill(0.0);
        for &j in &self.cols {
            // v2 = W⁻² G[:, j]
            for a in 0..m {
                self.v2[a] = (0..m).map(|b| self.winv2[a * m + b] * self.g[b * ns + j]).sum();
            }
            for &i in &self.cols {
                self.hessian[j * ns + i] = (0..m).map(|a| self.g[a * ns + i] * self.v2[a]).sum();
            }
        }
        true
    }

    /// r_c = λ∘λ (the predictor).
    pub fn predictor_rc(&mut self) {
        jordan(&self.lambda, &self.lambda, &mut self.rc);
    }

    /// r_c = λ∘λ + (W⁻¹Δs)∘(WΔz) − σμ e from the predictor's Δs, Δz (the corrector).
    pub fn corrector_rc(&mut self, sigma_mu: f64) {
        let m = self.m;
        for a in 0..m {
            self.v1[a] = (0..m).map(|b| self.winv[a * m + b] * self.ds[b]).sum();
            self.v2[a] = (0..m).map(|b| self.w[a * m + b] * self.dz[b]).sum();
        }
        jordan(&self.lambda, &self.lambda, &mut self.rc);
        self.rc[0] += dot(&self.v1, &self.v2) - sigma_mu;
        for a in 1..m {
            self.rc[a] += self.v1[0] * self.v2[a] + self.v2[0] * self.v1[a];
        }
    }

    /// The gradient term `Gᵀ (−z + W⁻² r_p + W⁻¹ (λ \ r_c))` for the current r_p, r_c.
    pub fn set_gradient(&mut self) {
        let m = self.m;
        jordan_div(&self.lambda, &self.rc, &mut self.t);
        for a in 0..m {
            self.v1[a] = -self.z[a]
                + (0..m).map(|b| self.winv2[a * m + b] * self.rp[b] + self.winv[a * m + b] * self.t[b]).sum::<f64>();
        }
        self.transpose_g(true);
    }

    /// Gᵀ z (the cone's part of the costate).
    pub fn set_multiplier(&mut self) {
        self.v1.copy_from_slice(&self.z);
        self.transpose_g(false);
    }

    fn transpose_g(&mut self, into_gradient: bool) {
        let ns = self.ns;
        let out = if into_gradient { &mut self.gradient } else { &mut self.multiplier };
        for j in 0..ns {
            out[j] = (0..self.m).map(|a| self.g[a * ns + j] * self.v1[a]).sum();
        }
    }

    /// Δs = G Δx + r_p and Δz = −W⁻² Δs − W⁻¹ (λ \ r_c), from the stage's Δx.
    pub fn step(&mut self, dx: &[f64]) {
        let m = self.m;
        for r in 0..m {
            self.ds[r] = dot(&self.g[r * self.ns..(r + 1) * self.ns], dx) + self.rp[r];
        }
        for a in 0..m {
            self.dz[a] =
                -(0..m).map(|b| self.winv2[a * m + b] * self.ds[b] + self.winv[a * m + b] * self.t[b]).sum::<f64>();
        }
    }

    /// The largest step in (0, 1] that keeps s and z in the cone, times `fraction`.
    pub fn step_length(&self, fraction: f64) -> f64 {
        (fraction * boundary_step(&self.s, &self.ds).min(boundary_step(&self.z, &self.dz))).min(1.0)
    }

    /// Whether s + a Δs and z + a Δz are both in the cone's interior as computed: the step length
    /// is exact only in exact arithmetic, and near the boundary s₀ − ‖s₁‖ is at rounding level.
    pub fn interior_after(&self, a: f64) -> bool {
        let inside = |u: &[f64], d: &[f64]| {
            let u0 = u[0] + a * d[0];
            let n1 = (1..self.m).map(|r| (u[r] + a * d[r]).powi(2)).sum::<f64>().sqrt();
            u0 > 0.0 && (u0 - n1) * (u0 + n1) > 0.0
        };
        inside(&self.s, &self.ds) && inside(&self.z, &self.dz)
    }

    /// (s + a Δs)ᵀ(z + a Δz).
    pub fn gap_at(&self, a: f64) -> f64 {
        (0..self.m).map(|r| (self.s[r] + a * self.ds[r]) * (self.z[r] + a * self.dz[r])).sum()
    }

    /// s += a Δs, z += a Δz.
    pub fn advance(&mut self, a: f64) {
        for r in 0..self.m {
            self.s[r] += a * self.ds[r];
            self.z[r] += a * self.dz[r];
        }
    }

    /// Whether the cone looks active at the current point, as a bound does to the polish's guess
    /// (z > ratio · s): its multiplier's z₀ above `ratio` times its slack's distance to the
    /// boundary, s₀ − ‖s₁‖.
    pub fn looks_active(&self, ratio: f64) -> bool {
        self.z[0] > ratio * (self.s[0] - norm(&self.s[1..]))
    }

    /// Sets (s, z) aside, for [`SocSlack::back`].
    pub fn keep(&mut self) {
        self.kept.clear();
        self.kept.extend_from_slice(&self.s);
        self.kept.extend_from_slice(&self.z);
    }

    /// Returns to the (s, z) last kept.
    pub fn back(&mut self) {
        let m = self.m;
        self.s.copy_from_slice(&self.kept[..m]);
        self.z.copy_from_slice(&self.kept[m..]);
    }

    /// The multipliers of the unscaled cone rows (`to_sparse` order): z/p.
    pub fn unscaled_multipliers(&self) -> impl Iterator<Item = f64> + '_ {
        self.z.iter().map(move |z| z * self.scale)
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// u₀² − ‖u₁‖².
fn det(u: &[f64]) -> f64 {
    (u[0] - norm(&u[1..])) * (u[0] + norm(&u[1..]))
}

/// The Jordan product u∘v = (uᵀv, u₀v₁ + v₀u₁).
fn jordan(u: &[f64], v: &[f64], out: &mut [f64]) {
    out[0] = dot(u, v);
    for r in 1..u.len() {
        out[r] = u[0] * v[r] + v[0] * u[r];
    }
}

/// x with λ∘x = r (λ in the cone's interior).
fn jordan_div(lambda: &[f64], r: &[f64], out: &mut [f64]) {
    let d = det(lambda);
    out[0] = (lambda[0] * r[0] - dot(&lambda[1..], &r[1..])) / d;
    for k in 1..lambda.len() {
        out[k] = (r[k] - out[0] * lambda[k]) / lambda[0];
    }
}

/// The largest a ≥ 0 with u + a d in the cone (u in its interior), or ∞: the smallest positive
/// root of (u₀ + a d₀)² − ‖u₁ + a d₁‖² (the set of such a is an interval, the cone being convex).
fn boundary_step(u: &[f64], d: &[f64]) -> f64 {
    let a = det(d);
    let b = 2.0 * (u[0] * d[0] - dot(&u[1..], &d[1..]));
    let c = det(u).max(0.0);
    let mut best = f64::INFINITY;
    if d[0] < 0.0 {
        best = -u[0] / d[0];
    }
    let roots = if a.abs() <= 1e-14 * (b.abs() + c) {
        [if b < 0.0 { -c / b } else { f64::INFINITY }, f64::INFINITY]
    } else {
        let disc = b * b - 4.0 * a * c;
        if disc < 0.0 {
            [f64::INFINITY; 2]
        } else {
            let q = -0.5 * (b + b.signum() * disc.sqrt());
            [q / a, if q != 0.0 { c / q } else { f64::INFINITY }]
        }
    };
    for r in roots {
        if r > 0.0 {
            best = best.min(r);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn slack_at(s: &[f64], z: &[f64]) -> SocSlack {
        let m = s.len();
        let mut c = SocSlack { m, ns: m, g: vec![0.0; m * m], cols: (0..m).collect(), ..SocSlack::default() };
        for r in 0..m {
            c.g[r * m + r] = 1.0;
        }
        c.s = s.to_vec();
        c.z = z.to_vec();
        for v in [&mut c.w, &mut c.winv, &mut c.winv2] {
            *v = vec![0.0; m * m];
        }
        for v in [&mut c.lambda, &mut c.t, &mut c.v1, &mut c.v2, &mut c.rc, &mut c.rp, &mut c.ds, &mut c.dz] {
            *v = vec![0.0; m];
        }
        c.hessian = vec![0.0; m * m];
        c.gradient = vec![0.0; m];
        c.multiplier = vec![0.0; m];
        c
    }

    #[test]
    fn nt_scaling_maps_z_and_s_to_the_same_lambda() {
        // W z = W⁻¹ s = λ and W W⁻¹ = I define the NT scaling (Nesterov-Todd 1997)
        let (s, z) = ([3.0, 1.0, -2.0, 0.5], [2.0, -0.3, 0.8, 1.1]);
        let mut c = slack_at(&s, &z);
        assert!(c.scale_and_hessian());
        let m = 4;
        for a in 0..m {
            let winv_s: f64 = (0..m).map(|b| c.winv[a * m + b] * s[b]).sum();
            assert!((winv_s - c.lambda[a]).abs() < 1e-13, "{a}: {winv_s} vs {}", c.lambda[a]);
            for b in 0..m {
                let id: f64 = (0..m).map(|k| c.w[a * m + k] * c.winv[k * m + b]).sum();
                assert!((id - f64::from(u8::from(a == b))).abs() < 1e-13);
            }
        }
        // with G = I, Gᵀ W⁻² G = W⁻², which maps s to z (W⁻²s = W⁻¹λ = z)
        for a in 0..m {
            let v: f64 = (0..m).map(|b| c.hessian[b * m + a] * s[b]).sum();
            assert!((v - z[a]).abs() < 1e-12);
        }
    }

    #[test]
    fn the_cone_looks_active_where_z0_exceeds_ratio_times_the_slacks_distance_to_the_boundary() {
        // s = (1.25, 0.75, 0) is 0.5 from the boundary, exactly in binary: at ratio 100 the
        // threshold is 50, and on it the cone is not active (the test is strict)
        let at = |z0: f64| slack_at(&[1.25, 0.75, 0.0], &[z0, 0.0, 0.0]).looks_active(100.0);
        assert!(at(60.0));
        assert!(!at(50.0));
        assert!(!at(40.0));
    }

    #[test]
    fn jordan_division_inverts_the_product() {
        let (l, r) = ([2.0, 0.5, -1.0], [0.3, -0.7, 1.9]);
        let mut x = [0.0; 3];
        jordan_div(&l, &r, &mut x);
        let mut back = [0.0; 3];
        jordan(&l, &x, &mut back);
        for k in 0..3 {
            assert!((back[k] - r[k]).abs() < 1e-14);
        }
    }

    #[test]
    fn boundary_step_lands_on_the_cone() {
        let u = [2.0, 1.0, 0.5];
        for d in [[-1.0, 0.3, 0.2], [0.1, 2.0, -1.0], [-3.0, -1.0, 0.0], [0.0, 1.0, 0.0]] {
            let a = boundary_step(&u, &d);
            let p: Vec<f64> = u.iter().zip(&d).map(|(u, d)| u + a * d).collect();
            assert!(a.is_finite() && a > 0.0, "{d:?}");
            assert!((p[0] - norm(&p[1..])).abs() < 1e-12, "{d:?}: {p:?}");
        }
        // a direction into the cone never leaves it
        assert_eq!(boundary_step(&u, &[1.0, 0.1, 0.0]), f64::INFINITY);
    }
}
