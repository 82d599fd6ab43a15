//! The general structure of the Riccati backend: any model (1) of n states and n_u inputs.
//!
//! The stage state is `x_i = [ξ_i (n), θ_i, u_{i−1} (n_u), v_{i−1}]` (n_s = n + n_u + 2) and the
//! input `w_i = [Δu_i, Δv_i]` (n_w = n_u + 1), in their natural order, with
//! `x_{i+1} = F (x_i + E w_i)`, `F = [A 0 B 0; 0 1 0 1; 0 0 I 0; 0 0 0 1]`. The recursion is the
//! one of the XY structure with dense n_s×n_s blocks: `H = FᵀPF`, `M = 2R + H[W, W] = LLᵀ`,
//! `Y = L⁻¹H[W, :]` (kept as Yᵀ), `P ← Q + barrier + H − YᵀY`, all in preallocated column-major
//! arrays. Where the plant's axes split into one block of F per input, the factorisation and the
//! solve run in that block order instead (`axes`).

// The kernels index flat column-major arrays on purpose (the indices are the maths).
#![allow(clippy::needless_range_loop)]

mod axes;
mod cholesky;
mod sized;
mod transition;

use super::cone::SocSlack;
use super::newton::{Newton, Slack, StageBounds};
use super::MpcProblem;
use axes::Axes;
use transition::Transition;

/// The workspace of the dense structure.
#[derive(Debug, Clone, Default)]
pub(super) struct DenseStages {
    n: usize,
    nx: usize,
    nu: usize,
    ns: usize,
    nw: usize,
    /// Take the kernels' sizes at run time even where a fixed-size build exists
    /// ([`super::RiccatiBackend::with_run_time_sizes`]).
    pub run_time_sizes: bool,
    /// Leave a split of the axes unused (the whole stage's recursion on any plant; for tests that
    /// compare the two).
    pub without_split: bool,
    /// F, by its nonzeros.
    f: Transition,
    /// The split of F into the axes' blocks, where the plant has one.
    axes: Axes,
    /// 2R, column-major n_w×n_w.
    r2: Vec<f64>,
    /// Positions of the inputs' targets in x (u_{i−1}, v_{i−1}): E w places w there.
    w_at: Vec<usize>,
    /// Positions of x, y, θ: the variables of the stage cost (13).
    c3: [usize; 3],
    x: Vec<f64>,  // x_0..x_N, n_s each
    dx: Vec<f64>, // Δx_0..Δx_N
    w: Vec<f64>,  // w_0..w_{N−1}, n_w each
    dw: Vec<f64>,
    /// The plan's first input (u_0, v_0) when its increments were set from a saved iterate (the
    /// states are then another iterate's); else x_1's.
    first: Vec<f64>,
    first_saved: bool,
    l: Vec<f64>, // per stage: the Cholesky factor of M, n_w×n_w column-major (lower)
    y: Vec<f64>, // per stage: Yᵀ, Y = L⁻¹H[W, :], n_s×n_w column-major
    t: Vec<f64>, // per stage: L⁻¹ r_w
    q3: Vec<[[f64; 3]; 3]>,
    qg: Vec<f64>, // stage gradients q_i, n_s each, i = 0..N
    /// The q_i in the block order of `axes`, where the plant splits (its solve's).
    qg_blocks: Vec<f64>,
    // scratch
    p: Vec<f64>,
    /// The congruence's scratch (a column of p F).
    pf: Vec<f64>,
    h: Vec<f64>,
    v1: Vec<f64>,
    v2: Vec<f64>,
    v3: Vec<f64>,
    /// The iterate (x, w) of [`Newton::keep`], sized at load (a step allocates nothing).
    kept: (Vec<f64>, Vec<f64>),
}

impl DenseStages {
    /// Loads the problem's data, resizing for its sizes (true if it resized).
    pub fn load(&mut self, problem: &MpcProblem) -> bool {
        let (n, nx, nu) = (problem.horizon(), problem.model.nx(), problem.model.nu());
        let (ns, nw) = (nx + nu + 2, nu + 1);
        let resized = (self.n, self.nx, self.nu) != (n, nx, nu);
        if resized {
            *self = DenseStages {
                n,
                nx,
                nu,
                ns,
                nw,
                run_time_sizes: self.run_time_sizes,
                without_split: self.without_split,
                f: Transition::with_capacity(ns),
                axes: Axes::with_capacity(ns),
                r2: vec![0.0; nw * nw],
                w_at: (nx + 1..nx + 1 + nu).chain([ns - 1]).collect(),
                c3: [0, 0, nx],
                x: vec![0.0; (n + 1) * ns],
                dx: vec![0.0; (n + 1) * ns],
                w: vec![0.0; n * nw],
                dw: vec![0.0; n * nw],
                first: vec![0.0; nw],
                first_saved: false,
                l: vec![0.0; n * nw * nw],
                y: vec![0.0; n * nw * ns],
                t: vec![0.0; n * nw],
                q3: vec![[[0.0; 3]; 3]; n + 1],
                qg: vec![0.0; (n + 1) * ns],
                qg_blocks: vec![0.0; (n + 1) * ns],
                p: vec![0.0; ns * ns],
                pf: vec![0.0; ns],
                h: vec![0.0; ns * ns],
                v1: vec![0.0; ns],
                v2: vec![0.0; ns],
                v3: vec![0.0; ns],
                kept: (vec![0.0; (n + 1) * ns], vec![0.0; n * nw]),
            };
        }
        let [ix, iy] = problem.model.position();
        self.c3 = [ix, iy, nx];
        self.f.load(problem.model.a(), problem.model.b());
        self.axes.load(problem.model.a(), problem.model.b());
        for a in 0..nw {
            for b in 0..nw {
                self.r2[b * nw + a] = 2.0 * problem.weights.r[a][b];
            }
        }
        let qm = problem.weights.q_matrix();
        for (i, st) in problem.stages.iter().enumerate() {
            let h = st.j.transpose() * qm * st.j * 2.0;
            let gq = st.j.transpose() * qm * st.c * 2.0;
            let qg = &mut self.qg[(i + 1) * ns..(i + 2) * ns];
            qg.fill(0.0);
            for a in 0..3 {
                qg[self.c3[a]] = gq[a];
                for b in 0..3 {
                    self.q3[i + 1][a][b] = h[(a, b)];
                }
            }
            qg[nx] -= problem.weights.q_theta;
        }
        if self.axes.active {
            for (b, q) in self.qg_blocks.chunks_exact_mut(ns).zip(self.qg.chunks_exact(ns)) {
                self.axes.gather(q, b);
            }
        }
        resized
    }

    /// x_0 = [ξ_k, θ_k, u_{k−1}, v_{k−1}].
    pub fn initial_state(problem: &MpcProblem, out: &mut Vec<f64>) {
        out.clear();
        out.extend(problem.xi0.iter());
        out.push(problem.theta0);
        out.extend(problem.u_prev.iter());
        out.push(problem.v_prev);
    }

    /// Writes the solution into `out`.
    pub fn write_solution(&self, problem: &MpcProblem, out: &mut super::super::QpSolution) {
        let lay = super::super::StageLayout::of(problem);
        let (nx, nu, ns) = (self.nx, self.nu, self.ns);
        for i in 0..self.n {
            let s = &self.x[(i + 1) * ns..(i + 2) * ns];
            for j in 0..nu {
                out.plan.u[i][j] = s[nx + 1 + j];
            }
            out.plan.v[i] = s[ns - 1];
            for j in 0..nx {
                out.xi[i][j] = s[j];
            }
            out.theta[i] = s[nx];
            lay.write_stage(&mut out.x, i, &out.plan.u[i], s[ns - 1], &out.xi[i], s[nx]);
        }
    }

    /// `out = Q_i x + q_i` (Q_i on (x, y, θ)), x in the natural order, `out` in the order whose
    /// position `pos(j)` is component j, with `qg` the q_i in that order.
    #[inline(always)]
    fn stage_gradient<const NS: usize>(
        &self,
        i: usize,
        x: &[f64],
        qg: &[f64],
        pos: impl Fn(usize) -> usize,
        out: &mut [f64],
    ) {
        let ns = sized::size::<NS>(self.ns);
        out[..ns].copy_from_slice(&qg[i * ns..(i + 1) * ns]);
        let q = &self.q3[i];
        let c = self.c3;
        for a in 0..3 {
            out[pos(c[a])] += q[a][0] * x[c[0]] + q[a][1] * x[c[1]] + q[a][2] * x[c[2]];
        }
    }

    /// The solve's gradient of stage i: [`Self::stage_gradient`] plus the barrier's and, if it is on
    /// stage i, the cone's, in the order whose position `pos(j)` is component j.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn newton_gradient<const NS: usize>(
        &self,
        i: usize,
        qg: &[f64],
        pos: impl Fn(usize) -> usize,
        bounds: &StageBounds,
        slacks: &[Slack],
        cone: Option<&SocSlack>,
        out: &mut [f64],
    ) {
        let ns = sized::size::<NS>(self.ns);
        self.stage_gradient::<NS>(i, &self.x[i * ns..(i + 1) * ns], qg, &pos, out);
        let (list, range) = bounds.stage(i - 1, self.n);
        for (bd, s) in list.iter().zip(&slacks[range]) {
            out[pos(bd.j)] += s.gradient(bd);
        }
        if let Some(c) = cone.filter(|c| c.stage + 1 == i) {
            for (j, g) in c.gradient.iter().enumerate() {
                out[pos(j)] += g;
            }
        }
    }

    /// Adds Q_i, the barrier's diagonal of stage i and the cone's block, if it is on stage i, to
    /// the n_s×n_s matrix `m`, whose row and column `pos(j)` are component j of the stage state.
    #[inline(always)]
    fn add_stage_hessian(
        &self,
        i: usize,
        m: &mut [f64],
        pos: impl Fn(usize) -> usize,
        bounds: &StageBounds,
        slacks: &[Slack],
        cone: Option<&SocSlack>,
    ) {
        let ns = self.ns;
        let c = self.c3.map(&pos);
        for a in 0..3 {
            for b in 0..3 {
                m[c[b] * ns + c[a]] += self.q3[i][a][b];
            }
        }
        let (list, range) = bounds.stage(i - 1, self.n);
        for (bd, s) in list.iter().zip(&slacks[range]) {
            let j = pos(bd.j);
            m[j * ns + j] += s.hessian();
        }
        if let Some(cn) = cone.filter(|cn| cn.stage + 1 == i) {
            for (col, hc) in cn.hessian.chunks_exact(ns).enumerate() {
                let pc = pos(col);
                for (r, h) in hc.iter().enumerate() {
                    m[pc * ns + pos(r)] += h;
                }
            }
        }
    }

    /// The increments w_i ([Δu, Δv]).
    pub fn increments(&self) -> impl Iterator<Item = &[f64]> {
        self.w.chunks_exact(self.nw)
    }

    /// Component r of the plan's first input (u_0, v_0), natural order as the increments.
    fn first_at(&self, r: usize) -> f64 {
        if self.first_saved {
            self.first[r]
        } else {
            self.x[self.ns + self.w_at[r]]
        }
    }

    /// The plan's first input.
    pub fn first_input(&self) -> impl Iterator<Item = f64> + '_ {
        (0..self.nw).map(|r| self.first_at(r))
    }

    /// Sets the increments of a plan whose first input is `first` (the rollout makes the states
    /// from them).
    pub fn set_increments<'a>(&mut self, w: impl Iterator<Item = &'a [f64]>, first: &[f64]) {
        for (mine, w) in self.w.chunks_exact_mut(self.nw).zip(w) {
            mine.copy_from_slice(w);
        }
        self.first.iter_mut().zip(first).for_each(|(mine, f)| *mine = *f);
        self.first_saved = true;
    }

    /// n_s.
    pub fn stage_width(&self) -> usize {
        self.ns
    }
}

impl Newton for DenseStages {
    #[inline(always)]
    fn rollout(&mut self, x0: &[f64], warm: bool, shift: usize) {
        let (n, ns, nw) = (self.n, self.ns, self.nw);
        self.x[..ns].copy_from_slice(x0);
        for i in 0..n {
            for r in 0..nw {
                self.w[i * nw + r] = if warm && i + shift < n { self.w[(i + shift) * nw + r] } else { 0.0 };
                if i == 0 && warm && shift > 0 && shift < n {
                    // the shifted plan keeps its inputs, as in the XY structure (spec/performance.md, "Warm start"); x_1 and
                    // w_1.. are still the previous plan's here
                    let before = self.first_at(r) + (1..shift).map(|k| self.w[k * nw + r]).sum::<f64>();
                    self.w[r] += before - x0[self.w_at[r]];
                }
            }
            let (head, tail) = self.x.split_at_mut((i + 1) * ns);
            self.f.step::<0>(&head[i * ns..], &self.w[i * nw..(i + 1) * nw], &mut tail[..ns]);
        }
        self.first_saved = false;
    }

    fn dual_scale(&self) -> f64 {
        1.0 + self.qg[self.ns..].iter().fold(0.0, |m: f64, v| m.max(v.abs()))
    }

    fn stages(&self) -> usize {
        self.n
    }

    fn x(&self, i: usize) -> &[f64] {
        &self.x[(i + 1) * self.ns..(i + 2) * self.ns]
    }

    fn dx(&self, i: usize) -> &[f64] {
        &self.dx[(i + 1) * self.ns..(i + 2) * self.ns]
    }

    #[inline(always)]
    fn factor(&mut self, bounds: &StageBounds, slacks: &[Slack], cone: Option<&SocSlack>) -> bool {
        if self.axes.active && !self.without_split {
            return match (self.ns, self.axes.sizes) {
                _ if self.run_time_sizes => self.factor_axes::<0, 0>(bounds, slacks, cone),
                (8, [3, 3]) => self.factor_axes::<8, 3>(bounds, slacks, cone),
                (10, [4, 4]) => self.factor_axes::<10, 4>(bounds, slacks, cone),
                (12, [5, 5]) => self.factor_axes::<12, 5>(bounds, slacks, cone),
                _ => self.factor_axes::<0, 0>(bounds, slacks, cone),
            };
        }
        match (self.ns, self.nw) {
            _ if self.run_time_sizes => self.factor_sized::<0, 0, 0>(bounds, slacks, cone),
            (8, 3) => self.factor_sized::<8, 3, 4>(bounds, slacks, cone),
            (10, 3) => self.factor_sized::<10, 3, 6>(bounds, slacks, cone),
            (12, 3) => self.factor_sized::<12, 3, 8>(bounds, slacks, cone),
            _ => self.factor_sized::<0, 0, 0>(bounds, slacks, cone),
        }
    }

    #[inline(always)]
    fn solve(&mut self, bounds: &StageBounds, slacks: &[Slack], cone: Option<&SocSlack>) {
        if self.axes.active && !self.without_split {
            return match (self.ns, self.axes.sizes) {
                _ if self.run_time_sizes => self.solve_axes::<0, 0>(bounds, slacks, cone),
                (8, [3, 3]) => self.solve_axes::<8, 3>(bounds, slacks, cone),
                (10, [4, 4]) => self.solve_axes::<10, 4>(bounds, slacks, cone),
                (12, [5, 5]) => self.solve_axes::<12, 5>(bounds, slacks, cone),
                _ => self.solve_axes::<0, 0>(bounds, slacks, cone),
            };
        }
        match (self.ns, self.nw) {
            _ if self.run_time_sizes => self.solve_sized::<0, 0, 0>(bounds, slacks, cone),
            (8, 3) => self.solve_sized::<8, 3, 4>(bounds, slacks, cone),
            (10, 3) => self.solve_sized::<10, 3, 6>(bounds, slacks, cone),
            (12, 3) => self.solve_sized::<12, 3, 8>(bounds, slacks, cone),
            _ => self.solve_sized::<0, 0, 0>(bounds, slacks, cone),
        }
    }

    #[inline(always)]
    fn dual_residual(&mut self, bounds: &StageBounds, slacks: &[Slack], cone: Option<&SocSlack>) -> f64 {
        let (n, ns, nw) = (self.n, self.ns, self.nw);
        let mut ft_lam = std::mem::take(&mut self.v1);
        let mut lam = std::mem::take(&mut self.v2);
        ft_lam.fill(0.0);
        let mut worst: f64 = 0.0;
        for i in (0..n).rev() {
            self.stage_gradient::<0>(i + 1, &self.x[(i + 1) * ns..(i + 2) * ns], &self.qg, |j| j, &mut lam);
            let (list, range) = bounds.stage(i, n);
            for (bd, s) in list.iter().zip(&slacks[range]) {
                lam[bd.j] -= s.multiplier(bd);
            }
            if let Some(c) = cone.filter(|c| c.stage == i) {
                for (l, m) in lam.iter_mut().zip(&c.multiplier) {
                    *l -= m;
                }
            }
            for r in 0..ns {
                lam[r] += ft_lam[r];
            }
            self.f.apply_t::<0, 0>(&lam, &mut ft_lam);
            for a in 0..nw {
                let rw: f64 = (0..nw).map(|b| self.r2[b * nw + a] * self.w[i * nw + b]).sum();
                worst = super::newton::max_or_nan(worst, (rw + ft_lam[self.w_at[a]]).abs());
            }
        }
        self.v1 = ft_lam;
        self.v2 = lam;
        worst
    }

    #[inline(always)]
    fn advance(&mut self, a: f64) {
        for (w, dw) in self.w.iter_mut().zip(&self.dw) {
            *w += a * dw;
        }
        let ns = self.ns;
        for (x, dx) in self.x[ns..].iter_mut().zip(&self.dx[ns..]) {
            *x += a * dx;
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

/// The bounds of (10) at their natural positions.
pub(super) fn stage_bounds(problem: &MpcProblem, out: &mut StageBounds) {
    let (nx, nu) = (problem.model.nx(), problem.model.nu());
    out.load(problem, |j| nx + 1 + j, nx + nu + 1, nx, |j| j);
}
