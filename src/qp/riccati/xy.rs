//! The fast structure of the Riccati backend: the XY table of (33), whose two axes are decoupled.
//!
//! The stage state `x_i = [ξ_i (8), θ_i, u_{i−1} (2), v_{i−1}]` (12) is permuted to (axis x, axis y,
//! (θ, v)), where F is block diagonal with blocks of 5, 5 and 2. The kernels are fixed-size array
//! loops that LLVM vectorises; on x86-64 the iterations also have an AVX2 build, picked at run time,
//! with bit-identical results. Per stage the factorisation keeps only `L` (Cholesky of
//! `R + GᵀPG`) and `Y = L⁻¹GᵀPF`.

// The kernels index fixed-size arrays with constant bounds on purpose: LLVM unrolls and
// vectorises them (spec/performance.md).
#![allow(clippy::needless_range_loop)]

use super::ipm::{Bound, Newton, Slack};
use super::MpcProblem;
use crate::model::xy_table::{NU, NX};
use crate::model::LinearModel;
use nalgebra::SMatrix;

/// Stage state dimension: ξ (8), θ, u_{i−1} (2), v_{i−1}.
const NS: usize = NX + 1 + NU + 1;
/// Stage input dimension: Δu (2), Δv.
const NW: usize = NU + 1;
/// One axis block of the permuted state: position, ψ, ψ̇, φ̇, u.
const NA: usize = 5;
/// Indices of θ, u and v in the natural stage order `[ξ, θ, u, v]`.
const ITH: usize = NX;
const IU: usize = NX + 1;
const IV: usize = NX + 1 + NU;

/// Position p of the permuted stage state holds component `PERM[p]` of `[ξ, θ, u, v]`:
/// axis x (x, ψx, ψ̇x, φ̇x, ux), axis y (y, ψy, ψ̇y, φ̇y, uy), then (θ, v). In this order F is
/// block diagonal with blocks of 5, 5 and 2, and every product with F is three small dense ones.
const PERM: [usize; NS] = [0, 2, 3, 4, IU, 1, 5, 6, 7, IU + 1, ITH, IV];
/// The inverse of [`PERM`]: component j of `[ξ, θ, u, v]` is at position `INV[j]`.
const INV: [usize; NS] = [0, 5, 1, 2, 3, 6, 7, 8, 10, 4, 9, 11];
/// Offsets of the two axis blocks.
const AXES: [usize; 2] = [0, NA];
/// Positions of θ and v.
const PTH: usize = 2 * NA;
const PV: usize = 2 * NA + 1;
/// Positions of u_x, u_y, v: the input enters as G = F[:, W] (w increments u and v).
const W: [usize; NW] = [NA - 1, 2 * NA - 1, PV];
/// Positions of x, y, θ, the variables of the stage cost (13).
const C3: [usize; 3] = [0, NA, PTH];

/// A permuted stage vector.
type V = [f64; NS];
/// A 12×12 matrix, column-major: `m[c][r]`.
type M = [[f64; NS]; NS];
type V3 = [f64; NW];
type M3 = [[f64; 3]; 3];

/// F of the permuted stage, `F = diag(F_x, F_y, [1 1; 0 1])` with `F_a = [A_a B_a; 0 1]`.
#[derive(Debug, Clone, Copy, Default)]
struct Dynamics {
    /// The 4×4 blocks A_a of the two axes, column-major: `a[axis][c][r]`.
    a: [[[f64; 4]; 4]; 2],
    /// The input columns B_a.
    b: [[f64; 4]; 2],
}

impl Dynamics {
    /// The blocks of the model's F, or None unless the model is the XY table's shape (8 states in
    /// the order of (33), 2 inputs, x and y in rows 0 and 1) with decoupled axes: then the block
    /// products would be wrong and the backend uses its dense structure.
    fn from_model(model: &LinearModel) -> Option<Self> {
        if model.nx() != NX || model.nu() != NU || model.position() != [0, 1] {
            return None;
        }
        let (a, b) = (model.a(), model.b());
        // F in the natural order [ξ, θ, u, v]: x_{i+1} = F (x_i + E w_i)
        let mut full = SMatrix::<f64, NS, NS>::zeros();
        full.fixed_view_mut::<NX, NX>(0, 0).copy_from(a);
        full.fixed_view_mut::<NX, NU>(0, IU).copy_from(b);
        full[(ITH, ITH)] = 1.0;
        full[(ITH, IV)] = 1.0;
        for j in 0..NU {
            full[(IU + j, IU + j)] = 1.0;
        }
        full[(IV, IV)] = 1.0;
        let block = |p: usize| p.min(PTH) / NA;
        let mut d = Dynamics::default();
        for pc in 0..NS {
            for pr in 0..NS {
                let v = full[(PERM[pr], PERM[pc])];
                let (ax, r, c) = (block(pr), pr % NA, pc % NA);
                if ax != block(pc) {
                    if v != 0.0 {
                        return None;
                    }
                } else if pr < PTH && r < 4 {
                    if c < 4 {
                        d.a[ax][c][r] = v;
                    } else {
                        d.b[ax][r] = v;
                    }
                }
            }
        }
        Some(d)
    }

    /// F x.
    #[inline(always)]
    fn apply(&self, x: &V) -> V {
        let mut out = [0.0; NS];
        for (ax, &o) in AXES.iter().enumerate() {
            for r in 0..4 {
                out[o + r] = self.b[ax][r] * x[o + 4];
            }
            for c in 0..4 {
                let xc = x[o + c];
                for r in 0..4 {
                    out[o + r] += self.a[ax][c][r] * xc;
                }
            }
            out[o + 4] = x[o + 4];
        }
        out[PTH] = x[PTH] + x[PV];
        out[PV] = x[PV];
        out
    }

    /// F (x + E w): the step of the stage dynamics.
    #[inline(always)]
    fn step(&self, x: &V, w: &V3) -> V {
        let mut xe = *x;
        for r in 0..NW {
            xe[W[r]] += w[r];
        }
        self.apply(&xe)
    }

    /// `out[axis] = F_aᵀ v[axis]` for one axis block.
    #[inline(always)]
    fn axis_t(&self, ax: usize, v: &V, out: &mut V) {
        let o = AXES[ax];
        for c in 0..4 {
            let mut acc = 0.0;
            for r in 0..4 {
                acc += self.a[ax][c][r] * v[o + r];
            }
            out[o + c] = acc;
        }
        let mut acc = v[o + 4];
        for r in 0..4 {
            acc += self.b[ax][r] * v[o + r];
        }
        out[o + 4] = acc;
    }

    /// `out[(θ, v)] = [1 0; 1 1] v[(θ, v)]`.
    #[inline(always)]
    fn theta_t(v: &V, out: &mut V) {
        out[PTH] = v[PTH];
        out[PV] = v[PTH] + v[PV];
    }

    /// Fᵀ v; its entries at W are Gᵀ v.
    #[inline(always)]
    fn apply_t(&self, v: &V) -> V {
        let mut out = [0.0; NS];
        self.axis_t(0, v, &mut out);
        self.axis_t(1, v, &mut out);
        Self::theta_t(v, &mut out);
        out
    }

    /// Column c of axis `ax` of P F, rows `R0..`: `Σ_k F_a[k][c] P[:, o + k]`.
    #[inline(always)]
    fn pf_column<const R0: usize>(&self, p: &M, ax: usize, c: usize) -> V {
        let o = AXES[ax];
        let mut x = [0.0; NS];
        let f = if c < 4 {
            &self.a[ax][c]
        } else {
            x[R0..].copy_from_slice(&p[o + 4][R0..]);
            &self.b[ax]
        };
        for k in 0..4 {
            for r in R0..NS {
                x[r] += f[k] * p[o + k][r];
            }
        }
        x
    }

    /// The lower block triangle and the diagonal blocks of H = Fᵀ P F from those of P (the
    /// upper blocks of P are never read), plus columns W of H in full; the diagonal blocks
    /// symmetrised.
    #[inline(always)]
    fn congruence(&self, p: &M, h: &mut M) {
        // columns of axis x: every row
        for c in 0..NA {
            let x = self.pf_column::<0>(p, 0, c);
            h[c] = self.apply_t(&x);
        }
        // columns of axis y: rows of axis y and (θ, v)
        for c in 0..NA {
            let x = self.pf_column::<NA>(p, 1, c);
            self.axis_t(1, &x, &mut h[NA + c]);
            Self::theta_t(&x, &mut h[NA + c]);
        }
        // columns θ and v: rows (θ, v); F[:, θ] = e_θ, F[:, v] = e_θ + e_v
        let x = p[PTH];
        Self::theta_t(&x, &mut h[PTH]);
        let mut x = p[PTH];
        for r in PTH..NS {
            x[r] += p[PV][r];
        }
        Self::theta_t(&x, &mut h[PV]);
        // the upper rows of columns u_y and v, which Y = L⁻¹H[W, :] reads
        for i in 0..NA {
            h[W[1]][i] = h[i][W[1]];
        }
        for i in 0..PTH {
            h[PV][i] = h[i][PV];
        }
        for (lo, hi) in [(0, NA), (NA, PTH), (PTH, NS)] {
            for c in lo..hi {
                for r in lo..c {
                    let m = 0.5 * (h[c][r] + h[r][c]);
                    h[c][r] = m;
                    h[r][c] = m;
                }
            }
        }
    }
}

/// The Cholesky factor of a 3×3 positive definite matrix, with reciprocal pivots.
#[derive(Debug, Clone, Copy, Default)]
struct Chol3 {
    l10: f64,
    l20: f64,
    l21: f64,
    inv: V3,
}

impl Chol3 {
    /// None unless every pivot is positive and finite.
    #[inline(always)]
    fn new(m: &M3) -> Option<Self> {
        let ok = |d: f64| (d > 0.0 && d.is_finite()).then(|| 1.0 / d.sqrt());
        let i0 = ok(m[0][0])?;
        let (l10, l20) = (m[1][0] * i0, m[2][0] * i0);
        let i1 = ok(m[1][1] - l10 * l10)?;
        let l21 = (m[2][1] - l20 * l10) * i1;
        let i2 = ok(m[2][2] - l20 * l20 - l21 * l21)?;
        Some(Chol3 { l10, l20, l21, inv: [i0, i1, i2] })
    }

    /// L⁻¹ b.
    #[inline(always)]
    fn solve_lower(&self, b: &V3) -> V3 {
        let t0 = b[0] * self.inv[0];
        let t1 = (b[1] - self.l10 * t0) * self.inv[1];
        let t2 = (b[2] - self.l20 * t0 - self.l21 * t1) * self.inv[2];
        [t0, t1, t2]
    }

    /// L⁻ᵀ t.
    #[inline(always)]
    fn solve_upper(&self, t: &V3) -> V3 {
        let x2 = t[2] * self.inv[2];
        let x1 = (t[1] - self.l21 * x2) * self.inv[1];
        let x0 = (t[0] - self.l10 * x1 - self.l20 * x2) * self.inv[0];
        [x0, x1, x2]
    }
}

/// What the factorisation keeps of stage i: with `M_i = R + GᵀP_{i+1}G = LLᵀ` and
/// `Y = L⁻¹ GᵀP_{i+1}F`, the feedback is `K = −L⁻ᵀY` and `P_i = Q_i + FᵀP_{i+1}F − YᵀY`.
#[derive(Debug, Clone, Copy)]
struct StageFactor {
    y: [V; NW],
    l: Chol3,
}

impl Default for StageFactor {
    fn default() -> Self {
        StageFactor { y: [[0.0; NS]; NW], l: Chol3::default() }
    }
}

/// Rows `R0..` of column c of `H − YᵀY`.
#[inline(always)]
fn downdate<const R0: usize>(pc: &mut V, hc: &V, y: &[V; NW], c: usize) {
    let (a, b, d) = (y[0][c], y[1][c], y[2][c]);
    for r in R0..NS {
        pc[r] = hc[r] - (a * y[0][r] + b * y[1][r] + d * y[2][r]);
    }
}

#[inline(always)]
fn dot(a: &V, b: &V) -> f64 {
    let mut s = 0.0;
    for r in 0..NS {
        s += a[r] * b[r];
    }
    s
}

#[inline(always)]
fn mul3(m: &M3, v: &V3) -> V3 {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

/// The instruction sets the iterations are compiled for; chosen once, at construction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Simd {
    /// The target's baseline (SSE2 on x86-64).
    Baseline,
    /// 256-bit vectors (x86-64 with AVX2, detected at run time).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    Avx2,
}

impl Simd {
    pub(super) fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            return Simd::Avx2;
        }
        Simd::Baseline
    }
}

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
}

impl XyStages {
    /// The structure of `problem` if it has the XY table's shape (see [`Dynamics::from_model`]).
    pub fn applies(problem: &MpcProblem) -> bool {
        Dynamics::from_model(&problem.model).is_some()
    }

    /// Loads the problem's data, resizing for its horizon (returns true if it resized, which makes
    /// the previous iterate unusable).
    pub fn load(&mut self, problem: &MpcProblem) -> bool {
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
                ..XyStages::default()
            };
        }
        if let Some(d) = Dynamics::from_model(&problem.model) {
            self.dynamics = d;
        }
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
        resized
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

    /// The initial point: x_0, and the rollout of the previous iterate's increments shifted by
    /// `shift` stages (or of w = 0 when `warm` is false).
    pub fn rollout(&mut self, x0: &V, warm: bool, shift: usize) {
        let n = self.n;
        self.x[0] = *x0;
        for i in 0..n {
            self.w[i] = if warm && i + shift < n { self.w[i + shift] } else { [0.0; NW] };
            self.x[i + 1] = self.dynamics.step(&self.x[i], &self.w[i]);
        }
    }

    /// 1 + max |q_i|: the scale of the dual tolerance.
    pub fn dual_scale(&self) -> f64 {
        1.0 + self.qg[1..=self.n].iter().flatten().fold(0.0, |m: f64, v| m.max(v.abs()))
    }

    /// Writes the solution into the staged vectors of `out`.
    pub fn write_solution(&self, problem: &MpcProblem, out: &mut super::super::QpSolution) {
        let lay = super::super::StageLayout::of(problem);
        for i in 0..self.n {
            let s = &self.x[i + 1];
            out.plan.u[i][0] = s[W[0]];
            out.plan.u[i][1] = s[W[1]];
            out.plan.v[i] = s[PV];
            for j in 0..NX {
                out.xi[i][j] = s[INV[j]];
            }
            out.theta[i] = s[PTH];
            lay.write_stage(&mut out.x, i, &out.plan.u[i], s[PV], &out.xi[i], s[PTH]);
        }
    }

    /// Q_i x + q_i with Q_i nonzero only on (x, y, θ).
    #[inline(always)]
    fn stage_gradient(&self, i: usize, x: &V) -> V {
        let mut g = self.qg[i];
        let q = &self.q3[i];
        for a in 0..3 {
            g[C3[a]] += q[a][0] * x[C3[0]] + q[a][1] * x[C3[1]] + q[a][2] * x[C3[2]];
        }
        g
    }

    /// Adds Q_i and the barrier's diagonal z/s of stage i to `m`.
    #[inline(always)]
    fn add_stage_hessian(&self, i: usize, m: &mut M, bounds: &[Bound], slacks: &[Slack]) {
        let nb = bounds.len();
        for a in 0..3 {
            for b in 0..3 {
                m[C3[b]][C3[a]] += self.q3[i][a][b];
            }
        }
        for (bd, b) in bounds.iter().zip(&slacks[(i - 1) * nb..i * nb]) {
            m[bd.j][bd.j] += b.hessian();
        }
    }
}

/// The bounds of (10) on one stage state, in the row order of `to_sparse`, at the permuted
/// positions.
pub(super) fn stage_bounds(problem: &MpcProblem, out: &mut Vec<Bound>) {
    out.clear();
    let l = &problem.limits;
    for j in 0..NU {
        out.push(Bound { j: W[j], sigma: -1.0, b: -l.u_max });
        out.push(Bound { j: W[j], sigma: 1.0, b: -l.u_max });
    }
    out.push(Bound { j: PV, sigma: -1.0, b: -l.v_max });
    out.push(Bound { j: PV, sigma: 1.0, b: 0.0 });
    out.push(Bound { j: PTH, sigma: -1.0, b: 0.0 });
    out.push(Bound { j: PTH, sigma: 1.0, b: l.theta_s });
    if let Some((lo, hi)) = &l.state_box {
        for j in 0..NX {
            if hi[j].is_finite() {
                out.push(Bound { j: INV[j], sigma: -1.0, b: -hi[j] });
            }
            if lo[j].is_finite() {
                out.push(Bound { j: INV[j], sigma: 1.0, b: lo[j] });
            }
        }
    }
}

impl Newton for XyStages {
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
    fn factor(&mut self, bounds: &[Bound], slacks: &[Slack]) -> bool {
        let n = self.n;
        let mut p: M = [[0.0; NS]; NS];
        self.add_stage_hessian(n, &mut p, bounds, slacks);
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
            for j in 0..NS {
                f.y[0][j] = h[W[0]][j] * l.inv[0];
            }
            for j in 0..NS {
                f.y[1][j] = (h[W[1]][j] - l.l10 * f.y[0][j]) * l.inv[1];
            }
            for j in 0..NS {
                f.y[2][j] = (h[W[2]][j] - l.l20 * f.y[0][j] - l.l21 * f.y[1][j]) * l.inv[2];
            }
            if i == 0 {
                break; // P_0 is not needed: x_0 is fixed
            }
            // only the lower block triangle and the diagonal blocks: all `congruence` reads
            let y = f.y;
            for c in 0..NA {
                downdate::<0>(&mut p[c], &h[c], &y, c);
            }
            for c in NA..PTH {
                downdate::<NA>(&mut p[c], &h[c], &y, c);
            }
            for c in PTH..NS {
                downdate::<PTH>(&mut p[c], &h[c], &y, c);
            }
            self.add_stage_hessian(i, &mut p, bounds, slacks);
        }
        true
    }

    /// The vector part of the Riccati recursion and the forward pass for the current r_p, r_c.
    #[inline(always)]
    fn solve(&mut self, bounds: &[Bound], slacks: &[Slack]) {
        let n = self.n;
        let nb = bounds.len();
        let mut pv = [0.0; NS];
        for i in (0..=n).rev() {
            let mut qv = if i > 0 { self.stage_gradient(i, &self.x[i]) } else { [0.0; NS] };
            if i > 0 {
                for (bd, b) in bounds.iter().zip(&slacks[(i - 1) * nb..i * nb]) {
                    qv[bd.j] += b.gradient(bd);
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
                for r in 0..NS {
                    pv[r] = qv[r] + ftp[r] - (f.y[0][r] * t[0] + f.y[1][r] * t[1] + f.y[2][r] * t[2]);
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
    fn dual_residual(&mut self, bounds: &[Bound], slacks: &[Slack]) -> f64 {
        let nb = bounds.len();
        let mut ft_lam = [0.0; NS]; // Fᵀ λ_{i+2}
        let mut worst: f64 = 0.0;
        for i in (0..self.n).rev() {
            // costate at x_{i+1}: Q x + q − Cᵀz + Fᵀ λ_{i+2}
            let mut lam = self.stage_gradient(i + 1, &self.x[i + 1]);
            for (bd, b) in bounds.iter().zip(&slacks[i * nb..(i + 1) * nb]) {
                lam[bd.j] -= b.multiplier(bd);
            }
            for r in 0..NS {
                lam[r] += ft_lam[r];
            }
            ft_lam = self.dynamics.apply_t(&lam);
            let rw = mul3(&self.r2, &self.w[i]);
            for r in 0..NW {
                worst = worst.max((rw[r] + ft_lam[W[r]]).abs());
            }
        }
        worst
    }

    #[inline(always)]
    fn advance(&mut self, a: f64) {
        for (w, dw) in self.w.iter_mut().zip(&self.dw) {
            for r in 0..NW {
                w[r] += a * dw[r];
            }
        }
        for (x, dx) in self.x[1..].iter_mut().zip(&self.dx[1..]) {
            for r in 0..NS {
                x[r] += a * dx[r];
            }
        }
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
