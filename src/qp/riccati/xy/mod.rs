//! The fast structure of the Riccati backend: the XY table of (33), whose two axes are decoupled.
//!
//! The stage state `x_i = [ξ_i (8), θ_i, u_{i−1} (2), v_{i−1}]` (12) is permuted to (axis x, axis y,
//! (θ, v)), where F is block diagonal with blocks of 5, 5 and 2. The kernels are fixed-size array
//! loops that LLVM vectorises; on x86-64 the iterations also have an AVX2 build, picked at run time,
//! with bit-identical results. Per stage the factorisation keeps only `L` (Cholesky of
//! `R + GᵀPG`) and `Y = L⁻¹GᵀPF`.

// The loops index fixed-size arrays with constant bounds on purpose: LLVM unrolls and vectorises
// them (spec/performance.md).
#![allow(clippy::needless_range_loop)]

mod kernels;

use super::cone::SocSlack;
use super::newton::{Newton, Slack, StageBounds};
use crate::model::xy_table::{NU, NX};
use crate::qp::MpcProblem;
use kernels::*;

/// The workspace of the XY structure, sized for the horizon: iterates, steps and the factors.
#[derive(Debug, Clone, Default)]
pub(super) struct XyStages {
    dynamics: Dynamics,
    /// 2R of (7), row-major.
    r2: M3,
    n: usize,
    x: Vec<V>,   // x_0..x_N, permuted
    w: Vec<V3>,  // w_0..w_{N−1}
    dx: Vec<V>,  // Δx_0..Δx_N
    dw: Vec<V3>, // Δw_0..Δw_{N−1}
    factors: Vec<StageFactor>,
    t: Vec<V3>,  // L⁻¹ r_w of the backward vector pass
    q3: Vec<M3>, // stage Hessians Q_i on (x, y, θ) (without barrier), index i = 1..N
    qg: Vec<V>,  // stage gradients q_i
    /// The plan's first input (u_0, v_0) when its increments were set from a saved iterate (the
    /// states are then another iterate's); else x_1's.
    first_saved: Option<V3>,
    /// The iterate (x, w) of [`Newton::keep`], sized at load (a step allocates nothing).
    kept: (Vec<V>, Vec<V3>),
}

impl XyStages {
    /// The structure of `problem` if it has the XY table's shape (see [`Dynamics::from_model`]).
    pub fn applies(problem: &MpcProblem) -> bool {
        Dynamics::from_model(&problem.model).is_some()
    }

    /// Loads the problem's data, resizing for its horizon: None (and nothing loaded) unless the
    /// problem has the XY table's shape, else whether it resized, which makes the previous iterate
    /// unusable.
    pub fn load(&mut self, problem: &MpcProblem) -> Option<bool> {
        let dynamics = Dynamics::from_model(&problem.model)?;
        let n = problem.horizon();
        let resized = self.n != n || self.x.len() != n + 1;
        if resized {
            *self = XyStages {
                n,
                x: vec![[0.0; NS]; n + 1],
                dx: vec![[0.0; NS]; n + 1],
                w: vec![[0.0; NW]; n],
                dw: vec![[0.0; NW]; n],
                factors: vec![StageFactor::default(); n],
                t: vec![[0.0; NW]; n],
                q3: vec![[[0.0; 3]; 3]; n + 1],
                qg: vec![[0.0; NS]; n + 1],
                kept: (vec![[0.0; NS]; n + 1], vec![[0.0; NW]; n]),
                ..XyStages::default()
            };
        }
        self.dynamics = dynamics;
        let r = &problem.weights.r;
        for a in 0..NW {
            for b in 0..NW {
                self.r2[a][b] = 2.0 * r[a][b];
            }
        }
        let qm = problem.weights.q_matrix();
        // stage cost ½xᵀQx + qᵀx on (x, y, θ)
        for (i, st) in problem.stages.iter().enumerate() {
            let h = st.j.transpose() * qm * st.j * 2.0;
            let gq = st.j.transpose() * qm * st.c * 2.0;
            let qg = &mut self.qg[i + 1];
            qg.fill(0.0);
            for a in 0..3 {
                qg[C3[a]] = gq[a];
                for b in 0..3 {
                    self.q3[i + 1][a][b] = h[(a, b)];
                }
            }
            qg[PTH] -= problem.weights.q_theta;
        }
        Some(resized)
    }

    /// x_0 from the problem, permuted.
    pub fn initial_state(problem: &MpcProblem) -> V {
        let mut natural = [0.0; NS];
        natural[..NX].copy_from_slice(problem.xi0.as_slice());
        natural[ITH] = problem.theta0;
        natural[IU..IU + NU].copy_from_slice(problem.u_prev.as_slice());
        natural[IV] = problem.v_prev;
        std::array::from_fn(|p| natural[PERM[p]])
    }

    /// Writes the solution into the staged vectors of `out`.
    pub fn write_solution(&self, problem: &MpcProblem, out: &mut crate::qp::QpSolution) {
        // the staged rows `[u_i, v_i, ξ_{i+1}, θ_{i+1}]` of `StageLayout`, written as slices
        let width = crate::qp::StageLayout::of(problem).width();
        let stages = out.plan.u.iter_mut().zip(out.plan.v.iter_mut()).zip(out.xi.iter_mut()).zip(out.theta.iter_mut());
        for ((((u, v), xi), theta), (s, row)) in stages.zip(self.x[1..].iter().zip(out.x.chunks_exact_mut(width))) {
            let natural: [f64; NS] = std::array::from_fn(|k| s[STAGED[k]]);
            u.as_mut_slice().copy_from_slice(&natural[..NU]);
            *v = natural[NU];
            xi.as_mut_slice().copy_from_slice(&natural[NU + 1..NU + 1 + NX]);
            *theta = natural[NS - 1];
            row.copy_from_slice(&natural);
        }
    }

    /// Q_i x + q_i with Q_i nonzero only on (x, y, θ).
    #[inline(always)]
    fn stage_gradient(&self, i: usize, x: &V) -> V {
        let mut g = self.qg[i];
        let q = &self.q3[i];
        for a in 0..3 {
            g[C3[a]] = fma(q[a][2], x[C3[2]], fma(q[a][1], x[C3[1]], fma(q[a][0], x[C3[0]], g[C3[a]])));
        }
        g
    }

    /// Adds Q_i, the barrier's diagonal z/s of stage i and the cone's block, if it is on stage i,
    /// to `m`.
    #[inline(always)]
    fn add_stage_hessian(&self, i: usize, m: &mut M, bounds: &StageBounds, slacks: &[Slack], cone: Option<&SocSlack>) {
        for a in 0..3 {
            for b in 0..3 {
                m[C3[b]][C3[a]] += self.q3[i][a][b];
            }
        }
        let (list, range) = bounds.stage(i - 1, self.n);
        for (bd, b) in list.iter().zip(&slacks[range]) {
            m[bd.j][bd.j] += b.hessian();
        }
        if let Some(c) = cone.filter(|c| c.stage + 1 == i) {
            for (col, h) in m.iter_mut().zip(c.hessian.chunks_exact(NS)) {
                for (v, h) in col.iter_mut().zip(h) {
                    *v += h;
                }
            }
        }
    }

    /// The Hessian terms of each stage for [`super::trace`].
    #[cfg(feature = "trace")]
    fn trace_factor(&self, bounds: &StageBounds, slacks: &[Slack], cone: Option<&SocSlack>) {
        let terms = (1..=self.n)
            .map(|i| {
                let mut t: Vec<f64> = self.q3[i].iter().flatten().copied().collect();
                let (list, range) = bounds.stage(i - 1, self.n);
                t.extend(slacks[range].iter().take(list.len()).map(Slack::hessian));
                if let Some(c) = cone.filter(|c| c.stage + 1 == i) {
                    t.extend_from_slice(&c.hessian);
                }
                t
            })
            .collect();
        super::trace::factor(terms, cone.map(|c| c.stage + 1));
    }

    /// The stage vector's position of natural component j (the permutation of the cone's rows).
    pub fn position(j: usize) -> usize {
        INV[j]
    }

    /// The increments w_i (natural order [Δu, Δv], as in the dense structure).
    pub fn increments(&self) -> impl Iterator<Item = &[f64]> {
        self.w.iter().map(|w| w.as_slice())
    }

    /// The plan's first input (u_0, v_0), natural order as the increments.
    pub fn first_input(&self) -> V3 {
        self.first_saved.unwrap_or_else(|| std::array::from_fn(|r| self.x.get(1).map_or(0.0, |x| x[W[r]])))
    }

    /// Sets the increments of a plan whose first input is `first` (the rollout makes the states
    /// from them).
    pub fn set_increments<'a>(&mut self, w: impl Iterator<Item = &'a [f64]>, first: &[f64]) {
        for (mine, w) in self.w.iter_mut().zip(w) {
            mine.copy_from_slice(w);
        }
        self.first_saved = Some(std::array::from_fn(|r| first.get(r).copied().unwrap_or(0.0)));
    }
}

/// Position in the stage vector of each entry of a staged row `[u (2), v, ξ (8), θ]`.
const STAGED: [usize; NS] = [W[0], W[1], PV, INV[0], INV[1], INV[2], INV[3], INV[4], INV[5], INV[6], INV[7], PTH];

/// The bounds of (10) at the permuted positions.
pub(super) fn stage_bounds(problem: &MpcProblem, out: &mut StageBounds) {
    out.load(problem, |j| W[j], PV, PTH, |j| INV[j]);
}

impl Newton for XyStages {
    #[inline(always)]
    fn rollout(&mut self, x0: &[f64], warm: bool, shift: usize) {
        let n = self.n;
        // The shifted plan keeps its inputs: its first increment is re-based from the input the
        // plan had before stage `shift` to the one x_0 holds, the one applied (spec/performance.md, "Warm start")
        let mut rebase = [0.0; NW];
        if warm && shift > 0 && shift < n {
            let mut before = self.first_input();
            for w in &self.w[1..shift] {
                for r in 0..NW {
                    before[r] += w[r];
                }
            }
            rebase = std::array::from_fn(|r| before[r] - x0[W[r]]);
        }
        self.first_saved = None;
        self.x[0] = std::array::from_fn(|p| x0[p]);
        for i in 0..n {
            self.w[i] = if warm && i + shift < n { self.w[i + shift] } else { [0.0; NW] };
            if i == 0 {
                for r in 0..NW {
                    self.w[0][r] += rebase[r];
                }
            }
            self.x[i + 1] = self.dynamics.step(&self.x[i], &self.w[i]);
        }
    }

    fn dual_scale(&self) -> f64 {
        // a maximum per component, then across: the same maximum, in lanes (a flattened fold
        // took 21 k instructions at N = 50)
        let mut lanes = [0.0f64; NS];
        for q in &self.qg[1..=self.n] {
            for (m, v) in lanes.iter_mut().zip(q) {
                *m = m.max(v.abs());
            }
        }
        1.0 + lanes.iter().fold(0.0, |m: f64, v| m.max(*v))
    }

    #[inline(always)]
    fn stages(&self) -> usize {
        self.n
    }

    #[inline(always)]
    fn x(&self, i: usize) -> &[f64] {
        &self.x[i + 1]
    }

    #[inline(always)]
    fn dx(&self, i: usize) -> &[f64] {
        &self.dx[i + 1]
    }

    /// The matrix part of the Riccati recursion for the barrier-augmented Hessians (the
    /// [`StageFactor`]s).
    #[inline(always)]
    fn factor(&mut self, bounds: &StageBounds, slacks: &[Slack], cone: Option<&SocSlack>) -> bool {
        let n = self.n;
        #[cfg(feature = "trace")]
        self.trace_factor(bounds, slacks, cone);
        let mut p: M = [[0.0; NS]; NS];
        self.add_stage_hessian(n, &mut p, bounds, slacks, cone);
        let mut h: M = [[0.0; NS]; NS];
        for i in (0..n).rev() {
            self.dynamics.congruence(&p, &mut h);
            let mut mm = self.r2;
            for a in 0..NW {
                for b in 0..NW {
                    mm[a][b] += h[W[a.min(b)]][W[a.max(b)]];
                }
            }
            let Some(l) = Chol3::new(&mm) else { return false };
            // Y = L⁻¹ H[W, :], row by row (H symmetric: row W[r] is column W[r])
            let f = &mut self.factors[i];
            f.l = l;
            for g in (0..NS).step_by(4) {
                let y0 = mul4(ld(&h[W[0]], g), l.inv[0]);
                let y1 = mul4(fma4(y0, -l.l10, ld(&h[W[1]], g)), l.inv[1]);
                let y2 = mul4(fma4(y1, -l.l21, fma4(y0, -l.l20, ld(&h[W[2]], g))), l.inv[2]);
                st(&mut f.y[0], g, y0);
                st(&mut f.y[1], g, y1);
                st(&mut f.y[2], g, y2);
            }
            if i == 0 {
                break; // P_0 is not needed: x_0 is fixed
            }
            // only the lower block triangle and the diagonal blocks: all `congruence` reads
            let y = &f.y;
            for c in 0..NA {
                downdate::<0>(&mut p[c], &h[c], y, c);
            }
            for c in NA..PTH {
                downdate::<NA>(&mut p[c], &h[c], y, c);
            }
            for c in PTH..NS {
                downdate::<PTH>(&mut p[c], &h[c], y, c);
            }
            self.add_stage_hessian(i, &mut p, bounds, slacks, cone);
        }
        true
    }

    /// The vector part of the Riccati recursion and the forward pass for the current r_p, r_c.
    #[inline(always)]
    fn solve(&mut self, bounds: &StageBounds, slacks: &[Slack], cone: Option<&SocSlack>) {
        let n = self.n;
        #[cfg(feature = "trace")]
        super::trace::solve();
        let mut pv = [0.0; NS];
        for i in (0..=n).rev() {
            let mut qv = if i > 0 { self.stage_gradient(i, &self.x[i]) } else { [0.0; NS] };
            if i > 0 {
                let (list, range) = bounds.stage(i - 1, n);
                for (bd, b) in list.iter().zip(&slacks[range]) {
                    qv[bd.j] += b.gradient(bd);
                }
                if let Some(c) = cone.filter(|c| c.stage + 1 == i) {
                    for (q, g) in qv.iter_mut().zip(&c.gradient) {
                        *q += g;
                    }
                }
            }
            if i == n {
                pv = qv;
                continue;
            }
            let ftp = self.dynamics.apply_t(&pv);
            let mut rw = mul3(&self.r2, &self.w[i]);
            for r in 0..NW {
                rw[r] += ftp[W[r]];
            }
            let f = &self.factors[i];
            let t = f.l.solve_lower(&rw);
            self.t[i] = t;
            if i > 0 {
                for g in (0..NS).step_by(4) {
                    let yt = fma4(ld(&f.y[2], g), t[2], fma4(ld(&f.y[1], g), t[1], mul4(ld(&f.y[0], g), t[0])));
                    let (q, ft) = (ld(&qv, g), ld(&ftp, g));
                    st(&mut pv, g, std::array::from_fn(|k| q[k] + ft[k] - yt[k]));
                }
            }
        }
        // forward pass (x_0 fixed: Δx_0 = 0): Δw = −L⁻ᵀ (Y Δx + t)
        self.dx[0] = [0.0; NS];
        for i in 0..n {
            let f = &self.factors[i];
            let dx = &self.dx[i];
            let t = &self.t[i];
            let rhs = [dot(&f.y[0], dx) + t[0], dot(&f.y[1], dx) + t[1], dot(&f.y[2], dx) + t[2]];
            let u = f.l.solve_upper(&rhs);
            let dw = [-u[0], -u[1], -u[2]];
            self.dw[i] = dw;
            self.dx[i + 1] = self.dynamics.step(dx, &dw);
        }
    }

    /// ‖∇_w L‖∞ with the costates of the current iterate (x_0 fixed, dynamics satisfied).
    #[inline(always)]
    fn dual_residual(&mut self, bounds: &StageBounds, slacks: &[Slack], cone: Option<&SocSlack>) -> f64 {
        let mut ft_lam = [0.0; NS]; // Fᵀ λ_{i+2}
        let mut worst: f64 = 0.0;
        for i in (0..self.n).rev() {
            // costate at x_{i+1}: Q x + q − Cᵀz + Fᵀ λ_{i+2}
            let mut lam = self.stage_gradient(i + 1, &self.x[i + 1]);
            let (list, range) = bounds.stage(i, self.n);
            for (bd, b) in list.iter().zip(&slacks[range]) {
                lam[bd.j] -= b.multiplier(bd);
            }
            if let Some(c) = cone.filter(|c| c.stage == i) {
                for (l, m) in lam.iter_mut().zip(&c.multiplier) {
                    *l -= m;
                }
            }
            for r in 0..NS {
                lam[r] += ft_lam[r];
            }
            ft_lam = self.dynamics.apply_t(&lam);
            let rw = mul3(&self.r2, &self.w[i]);
            for r in 0..NW {
                worst = super::newton::max_or_nan(worst, (rw[r] + ft_lam[W[r]]).abs());
            }
        }
        worst
    }

    #[inline(always)]
    fn advance(&mut self, a: f64) {
        for (w, dw) in self.w.iter_mut().zip(&self.dw) {
            for r in 0..NW {
                w[r] = fma(a, dw[r], w[r]);
            }
        }
        for (x, dx) in self.x[1..].iter_mut().zip(&self.dx[1..]) {
            for g in (0..NS).step_by(4) {
                let l = fma4(ld(dx, g), a, ld(x, g));
                st(x, g, l);
            }
        }
    }

    fn keep(&mut self) {
        self.kept.0.copy_from_slice(&self.x);
        self.kept.1.copy_from_slice(&self.w);
    }

    fn back(&mut self) {
        self.x.copy_from_slice(&self.kept.0);
        self.w.copy_from_slice(&self.kept.1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_permutation_is_inverted_and_places_the_inputs_and_the_cost_variables() {
        for p in 0..NS {
            assert_eq!(INV[PERM[p]], p);
        }
        for (j, &w) in W.iter().enumerate() {
            assert_eq!(PERM[w], if j < NU { IU + j } else { IV });
        }
        assert_eq!([PERM[C3[0]], PERM[C3[1]], PERM[C3[2]]], [0, 1, ITH]);
    }
}
