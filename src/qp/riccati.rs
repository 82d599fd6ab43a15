//! A structure-exploiting backend for (14): a primal-dual interior-point method (Mehrotra
//! predictor-corrector) whose Newton systems are solved by a Riccati recursion over the horizon,
//! in the manner of HPIPM. Chosen over a condensed dense solver because its cost grows linearly
//! with N (spec/performance.md).
//!
//! Layout: the state of stage i is `x_i = [ξ_i (8), θ_i, u_{i−1} (2), v_{i−1}]` (12) and the input
//! is `w_i = [Δu_i (2), Δv_i]` (3), so the Δ-penalty of (7) is a plain input cost and every
//! constraint of (10) is a bound on a state component, handled by diagonal barrier terms:
//!
//! ```text
//! x_{i+1} = F (x_i + E w_i),   F = [A 0 B 0; 0 1 0 1; 0 0 I 0; 0 0 0 1],  E w = w placed at (u, v)
//! ```
//!
//! Internally the state is permuted to (axis x, axis y, (θ, v)), where F is block diagonal with
//! blocks of 5, 5 and 2 (the axes of (33) are decoupled; a model that couples them goes to
//! Clarabel). The kernels are fixed-size array loops that LLVM vectorises; on x86-64 the
//! iterations also have an AVX2 build, picked at run time, with bit-identical results. Per stage
//! the factorisation keeps only `L` (Cholesky of `R + GᵀPG`) and `Y = L⁻¹GᵀPF`.
//!
//! The iterates satisfy the dynamics exactly (they start from the rollout of w = 0 and every
//! Newton step satisfies the linearised, i.e. the same, dynamics). All work arrays are allocated
//! once per horizon length and reused. The contraction QCQP (20) is delegated to Clarabel: it is
//! rarely needed (never in the Table III runs).

// The kernels index fixed-size arrays with constant bounds on purpose: LLVM unrolls and
// vectorises them (spec/performance.md).
#![allow(clippy::needless_range_loop)]

use super::clarabel_backend::ClarabelBackend;
use super::{MpcProblem, QpBackend, QpSolution, QpStatus, SolverSettings, StageLayout};
use crate::plant::{Input, State, NU, NX};
use nalgebra::{SMatrix, SVector};

/// Stage state dimension: ξ (8), θ, u_{i−1} (2), v_{i−1}.
const NS: usize = NX + 1 + NU + 1;
/// Stage input dimension: Δu (2), Δv.
const NW: usize = NU + 1;
/// One axis block of the permuted state: position, ψ, ψ̇, φ̇, u.
const NA: usize = 5;
/// μ must fall to `MU_FACTOR · tol`: 1e-1 keeps the first input within 5e-7 A of the condensed
/// QP (at 1e1 it drifts to 7e-6 A for a 4 % gain in speed; spec/performance.md).
const MU_FACTOR: f64 = 1e-1;
/// Warm start: slacks and multipliers are floored at `FLOOR`, and every multiplier is raised so
/// that `s z ≥ MU_WARM`: without the second floor the shifted multipliers of inactive bounds
/// (~1e-13) leave the start badly off-centre, and the steps where the active set changes took
/// up to 18 iterations (spec/performance.md has the sweep that chose both values).
const FLOOR: f64 = 1e-4;
const MU_WARM: f64 = 3e-4;
/// The fraction to the boundary is `1 − ETA_SLOPE·μ`, clamped to [0.99, 1 − 1e-6].
const ETA_SLOPE: f64 = 1e2;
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

/// One bound `σ x[j] ≥ b` on a stage state (j a permuted position), in the row order of
/// [`MpcProblem::to_sparse`].
#[derive(Debug, Clone, Copy)]
struct Bound {
    j: usize,
    sigma: f64,
    b: f64,
}

/// The interior-point quantities of one bound `σ x[j] − b = s ≥ 0` with multiplier z ≥ 0: the
/// iterate, its Newton step and the residuals r_p (primal) and r_c (complementarity).
#[derive(Debug, Clone, Copy, Default)]
struct Slack {
    s: f64,
    z: f64,
    ds: f64,
    dz: f64,
    rp: f64,
    rc: f64,
}

/// F of the permuted stage, `F = diag(F_x, F_y, [1 1; 0 1])` with `F_a = [A_a B_a; 0 1]`.
#[derive(Debug, Clone, Copy, Default)]
struct Dynamics {
    /// The 4×4 blocks A_a of the two axes, column-major: `a[axis][c][r]`.
    a: [[[f64; 4]; 4]; 2],
    /// The input columns B_a.
    b: [[f64; 4]; 2],
}

impl Dynamics {
    /// The blocks of the model's F, or None if the model couples the axes (then the block
    /// products would be wrong and the backend hands the problem to Clarabel).
    fn from_model(problem: &MpcProblem) -> Option<Self> {
        let (a, b) = (&problem.model.a, &problem.model.b);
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
enum Simd {
    /// The target's baseline (SSE2 on x86-64).
    Baseline,
    /// 256-bit vectors (x86-64 with AVX2, detected at run time).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    Avx2,
}

impl Simd {
    fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            return Simd::Avx2;
        }
        Simd::Baseline
    }
}

/// The Riccati interior-point backend.
#[derive(Debug, Clone)]
pub struct RiccatiBackend {
    settings: SolverSettings,
    full_duals: bool,
    /// Whether w and z hold the last usable or capped iterate (for the warm start).
    warm: bool,
    /// x_0 of the last solve, permuted: a problem with the same one is not shifted.
    x0_last: V,
    fallback: ClarabelBackend,
    simd: Simd,
    dynamics: Dynamics,
    /// 2R of (7), row-major.
    r2: M3,
    // workspace, sized for the horizon
    n: usize,
    x: Vec<V>,   // x_0..x_N, permuted
    w: Vec<V3>,  // w_0..w_{N−1}
    dx: Vec<V>,  // Δx_0..Δx_N
    dw: Vec<V3>, // Δw_0..Δw_{N−1}
    factors: Vec<StageFactor>,
    t: Vec<V3>,         // L⁻¹ r_w of the backward vector pass
    q3: Vec<M3>,        // stage Hessians Q_i on (x, y, θ) (without barrier), index i = 1..N
    qg: Vec<V>,         // stage gradients q_i
    bounds: Vec<Bound>, // per stage, the same list
    slacks: Vec<Slack>, // per bound, stage-major
}

impl RiccatiBackend {
    /// A backend with the given settings (the same tolerance meaning as Clarabel's).
    pub fn new(settings: SolverSettings) -> Self {
        RiccatiBackend {
            settings,
            full_duals: false,
            warm: false,
            x0_last: [f64::NAN; NS],
            fallback: ClarabelBackend::new(settings),
            simd: Simd::detect(),
            dynamics: Dynamics::default(),
            r2: [[0.0; 3]; 3],
            n: 0,
            x: Vec::new(),
            w: Vec::new(),
            dx: Vec::new(),
            dw: Vec::new(),
            factors: Vec::new(),
            t: Vec::new(),
            q3: Vec::new(),
            qg: Vec::new(),
            bounds: Vec::new(),
            slacks: Vec::new(),
        }
    }

    /// Also return the staged QP's equality multipliers in [`QpSolution::z`] (by
    /// [`complete_duals`], which builds the sparse QP: for checks, not for the real-time loop).
    /// Without it `z` holds only the bound multipliers, stage-major.
    pub fn with_full_duals(mut self) -> Self {
        self.full_duals = true;
        self
    }

    /// Always run the baseline build of the iterations, whatever the CPU has (to check that the
    /// vector builds give bit-identical results).
    pub fn with_baseline_simd(mut self) -> Self {
        self.simd = Simd::Baseline;
        self
    }

    /// Which build of the iterations runs on this CPU: "avx2" or "baseline".
    pub fn simd(&self) -> &'static str {
        match self.simd {
            Simd::Baseline => "baseline",
            Simd::Avx2 => "avx2",
        }
    }

    fn resize(&mut self, n: usize, nb: usize) {
        if self.n != n || self.slacks.len() != n * nb {
            self.warm = false;
            self.n = n;
            self.x = vec![[0.0; NS]; n + 1];
            self.dx = vec![[0.0; NS]; n + 1];
            self.w = vec![[0.0; NW]; n];
            self.dw = vec![[0.0; NW]; n];
            self.factors = vec![StageFactor::default(); n];
            self.t = vec![[0.0; NW]; n];
            self.q3 = vec![[[0.0; 3]; 3]; n + 1];
            self.qg = vec![[0.0; NS]; n + 1];
            self.slacks = vec![Slack::default(); n * nb];
        }
    }
}

/// The bounds of (10) on one stage state, in the row order of `to_sparse`.
fn stage_bounds(problem: &MpcProblem, out: &mut Vec<Bound>) {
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

impl QpBackend for RiccatiBackend {
    fn name(&self) -> &'static str {
        "riccati"
    }

    fn solve(&mut self, problem: &MpcProblem) -> QpSolution {
        let mut out = QpSolution::empty();
        self.solve_into(problem, &mut out);
        out
    }

    fn solve_into(&mut self, problem: &MpcProblem, out: &mut QpSolution) {
        let dynamics = match Dynamics::from_model(problem) {
            Some(d) if problem.contraction.is_none() => d,
            _ => {
                *out = self.fallback.solve(problem);
                self.warm = false;
                return;
            }
        };
        self.dynamics = dynamics;
        let n = problem.horizon();
        let mut bounds = std::mem::take(&mut self.bounds);
        stage_bounds(problem, &mut bounds);
        let nb = bounds.len();
        self.resize(n, nb);
        let r = problem.weights.r_matrix();
        for a in 0..NW {
            for b in 0..NW {
                self.r2[a][b] = 2.0 * r[(a, b)];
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
        // Initial point: the rollout of the previous iterate's increments (shifted below), or of
        // w = 0; it satisfies the dynamics exactly. Slacks are the rollout's, floored; duals the
        // previous ones, shifted likewise, floored and raised to s z ≥ MU_WARM (or 1).
        let mut natural = [0.0; NS];
        natural[..NX].copy_from_slice(problem.xi0.as_slice());
        natural[ITH] = problem.theta0;
        natural[IU..IU + NU].copy_from_slice(problem.u_prev.as_slice());
        natural[IV] = problem.v_prev;
        for p in 0..NS {
            self.x[0][p] = natural[PERM[p]];
        }
        let warm = self.warm;
        // Receding horizon: shift by one stage, unless this is the same time step again (the
        // same initial state: Procedure 1's iterations, and the first step after it).
        let shift = usize::from(self.x0_last != self.x[0]);
        self.x0_last = self.x[0];
        for i in 0..n {
            self.w[i] = if warm && i + shift < n { self.w[i + shift] } else { [0.0; NW] };
            self.x[i + 1] = self.dynamics.step(&self.x[i], &self.w[i]);
        }

        for i in 0..n {
            for (r, bd) in bounds.iter().enumerate() {
                let k = i * nb + r;
                let slack = bd.sigma * self.x[i + 1][bd.j] - bd.b;
                let z_next = self.slacks[(k + shift * nb).min(n * nb - nb + r)].z;
                let b = &mut self.slacks[k];
                b.s = if warm { slack.max(FLOOR) } else { slack.max(1.0) };
                b.z = if warm { z_next.max(FLOOR).max(MU_WARM / b.s) } else { 1.0 };
            }
        }
        let theta_scale = 1.0 + problem.limits.theta_s.abs();
        let (status, iterations) = self.iterate_dispatch(&bounds, theta_scale);
        self.bounds = bounds;
        // An iterate stopped by the iteration cap is still interior and satisfies the dynamics:
        // the next problem starts from it (a cold start needs 10-17 iterations on average here,
        // so discarding it would make one capped step the first of a run of them).
        self.warm = status.is_usable() || status == QpStatus::MaxIterations;
        self.solution_into(problem, status, iterations, out);
    }
}

impl RiccatiBackend {
    /// The interior-point iterations from the current point, on the CPU's widest vector unit
    /// this backend has a build of. The same operations in the same order either way, so the
    /// results are bit-identical (tested); only the width of the vector instructions differs.
    fn iterate_dispatch(&mut self, bounds: &[Bound], theta_scale: f64) -> (QpStatus, u32) {
        #[cfg(target_arch = "x86_64")]
        if self.simd == Simd::Avx2 {
            // SAFETY: `Simd::Avx2` is set only where the CPU was detected to have AVX2.
            return unsafe { self.iterate_avx2(bounds, theta_scale) };
        }
        self.iterate(bounds, theta_scale)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn iterate_avx2(&mut self, bounds: &[Bound], theta_scale: f64) -> (QpStatus, u32) {
        self.iterate(bounds, theta_scale)
    }

    /// Mehrotra predictor-corrector iterations; returns the status and the iteration count.
    #[inline(always)]
    fn iterate(&mut self, bounds: &[Bound], theta_scale: f64) -> (QpStatus, u32) {
        let n = self.n;
        let nb = bounds.len();
        let m = (n * nb) as f64;
        let tol = self.settings.tol;
        let dual_scale = 1.0 + self.qg[1..=n].iter().flatten().fold(0.0, |m: f64, v| m.max(v.abs()));
        let mut status = QpStatus::MaxIterations;
        let mut iterations = 0;
        for it in 0..self.settings.max_iter {
            iterations = it + 1;
            // residuals
            let mut rp_max: f64 = 0.0;
            let mut gap = 0.0;
            for (x, stage) in self.x[1..].iter().zip(self.slacks.chunks_exact_mut(nb)) {
                for (bd, b) in bounds.iter().zip(stage) {
                    b.rp = bd.sigma * x[bd.j] - bd.b - b.s;
                    rp_max = rp_max.max(b.rp.abs());
                    gap += b.s * b.z;
                }
            }
            let mu = gap / m;
            if !(mu.is_finite() && rp_max.is_finite()) {
                status = QpStatus::NumericalError;
                break;
            }
            // the dual residual costs a backward pass: evaluate it only once the cheap tests pass
            if rp_max <= tol * theta_scale && mu <= tol * MU_FACTOR {
                let rd = self.dual_residual(bounds);
                if !rd.is_finite() {
                    status = QpStatus::NumericalError;
                    break;
                }
                if rd <= tol * dual_scale {
                    status = QpStatus::Solved;
                    iterations = it;
                    break;
                }
            }
            // one factorisation per iteration serves predictor and corrector
            if !self.factor(bounds) {
                status = QpStatus::NumericalError;
                break;
            }
            // predictor (affine): r_c = s∘z
            for b in &mut self.slacks {
                b.rc = b.s * b.z;
            }
            self.solve_newton(bounds);
            let a_aff = self.step_length(1.0);
            let gap_aff: f64 = self.slacks.iter().map(|b| (b.s + a_aff * b.ds) * (b.z + a_aff * b.dz)).sum();
            let sigma = (gap_aff / gap).powi(3).clamp(0.0, 1.0);
            // corrector: r_c = s∘z + Δs_aff∘Δz_aff − σμ
            for b in &mut self.slacks {
                b.rc = b.s * b.z + b.ds * b.dz - sigma * mu;
            }
            self.solve_newton(bounds);
            // fraction to the boundary: 0.99 far from the optimum, closer to 1 as μ → 0, so that
            // the last iterations are not held to a 100-fold reduction of μ each
            let eta = (1.0 - ETA_SLOPE * mu).clamp(0.99, 1.0 - 1e-6);
            let a = self.step_length(eta);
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
            for b in &mut self.slacks {
                b.s += a * b.ds;
                b.z += a * b.dz;
            }
        }
        (status, iterations)
    }
}

impl RiccatiBackend {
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
    fn add_stage_hessian(&self, i: usize, m: &mut M, bounds: &[Bound]) {
        let nb = bounds.len();
        for a in 0..3 {
            for b in 0..3 {
                m[C3[b]][C3[a]] += self.q3[i][a][b];
            }
        }
        for (bd, b) in bounds.iter().zip(&self.slacks[(i - 1) * nb..i * nb]) {
            m[bd.j][bd.j] += b.z / b.s;
        }
    }

    /// ‖∇_w L‖∞ with the costates of the current iterate (x_0 fixed, dynamics satisfied).
    #[inline(always)]
    fn dual_residual(&self, bounds: &[Bound]) -> f64 {
        let nb = bounds.len();
        let mut ft_lam = [0.0; NS]; // Fᵀ λ_{i+2}
        let mut worst: f64 = 0.0;
        for i in (0..self.n).rev() {
            // costate at x_{i+1}: Q x + q − Cᵀz + Fᵀ λ_{i+2}
            let mut lam = self.stage_gradient(i + 1, &self.x[i + 1]);
            for (bd, b) in bounds.iter().zip(&self.slacks[i * nb..(i + 1) * nb]) {
                lam[bd.j] -= bd.sigma * b.z;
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

    /// The matrix part of the Riccati recursion for the barrier-augmented Hessians (the
    /// [`StageFactor`]s). Returns false if a factorisation fails.
    #[inline(always)]
    fn factor(&mut self, bounds: &[Bound]) -> bool {
        let n = self.n;
        let mut p: M = [[0.0; NS]; NS];
        self.add_stage_hessian(n, &mut p, bounds);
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
            self.add_stage_hessian(i, &mut p, bounds);
        }
        true
    }

    /// The vector part of the Riccati recursion and the forward pass for the current r_p, r_c;
    /// fills dx, dw, ds, dz.
    #[inline(always)]
    fn solve_newton(&mut self, bounds: &[Bound]) {
        let n = self.n;
        let nb = bounds.len();
        let mut pv = [0.0; NS];
        for i in (0..=n).rev() {
            let mut qv = if i > 0 { self.stage_gradient(i, &self.x[i]) } else { [0.0; NS] };
            if i > 0 {
                for (bd, b) in bounds.iter().zip(&self.slacks[(i - 1) * nb..i * nb]) {
                    qv[bd.j] += bd.sigma * (-b.z + (b.z * b.rp + b.rc) / b.s);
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
        for (dx, stage) in self.dx[1..].iter().zip(self.slacks.chunks_exact_mut(nb)) {
            for (bd, b) in bounds.iter().zip(stage) {
                b.ds = bd.sigma * dx[bd.j] + b.rp;
                b.dz = -(b.z * b.ds + b.rc) / b.s;
            }
        }
    }

    /// Largest step in (0, 1] keeping s, z ≥ (1 − fraction)·current.
    #[inline(always)]
    fn step_length(&self, fraction: f64) -> f64 {
        let mut a: f64 = 1.0;
        for b in &self.slacks {
            if b.ds < 0.0 {
                a = a.min(-fraction * b.s / b.ds);
            }
            if b.dz < 0.0 {
                a = a.min(-fraction * b.z / b.dz);
            }
        }
        a
    }

    fn solution_into(&self, problem: &MpcProblem, status: QpStatus, iterations: u32, out: &mut QpSolution) {
        let n = self.n;
        let nb = self.bounds.len();
        out.plan.u.resize(n, Input::zeros());
        out.plan.v.resize(n, 0.0);
        out.xi.resize(n, State::zeros());
        out.theta.resize(n, 0.0);
        out.x.resize(StageLayout::WIDTH * n, 0.0);
        for i in 0..n {
            let s = &self.x[i + 1];
            let u = Input::new(s[W[0]], s[W[1]]);
            let xi = State::from_fn(|j, _| s[INV[j]]);
            out.plan.u[i] = u;
            out.plan.v[i] = s[PV];
            out.xi[i] = xi;
            out.theta[i] = s[PTH];
            StageLayout::write_stage(&mut out.x, i, &u, s[PV], &xi, s[PTH]);
        }
        out.z.clear();
        out.z.extend(self.slacks[..n * nb].iter().map(|b| b.z));
        if self.full_duals {
            out.z = complete_duals(problem, &out.x, &out.z, nb);
        }
        out.objective = problem.objective_13(&out.plan, &out.xi, &out.theta);
        out.status = status;
        out.iterations = iterations;
    }
}

/// The multipliers of the staged QP (`to_sparse` row order) for a primal point and the bound
/// multipliers: the dynamics rows' duals by back-substitution of stationarity in ξ and θ, so that
/// [`super::kkt::kkt_residuals`] can check the solution against the staged QP independently.
pub fn complete_duals(problem: &MpcProblem, x: &[f64], z_bounds: &[f64], nb: usize) -> Vec<f64> {
    let n = problem.horizon();
    let qp = problem.to_sparse();
    let px = qp.p.mul_symmetric_upper(x);
    let neq = (NX + 1) * n;
    let mut z = vec![0.0; qp.b.len()];
    z[neq..neq + n * nb].copy_from_slice(&z_bounds[..n * nb]);
    // Aᵀz restricted to the bound rows
    let at_b = qp.a.mul_transpose(&z);
    // stationarity in ξ_{i+1}: (Px+q) + ν_i − Aᵀν_{i+1} + (bounds) = 0; θ likewise with 1.
    let a = problem.model.a;
    let mut nu_next = SVector::<f64, { NX + 1 }>::zeros();
    for i in (0..n).rev() {
        let mut nu = SVector::<f64, { NX + 1 }>::zeros();
        let at_nu = a.transpose() * nu_next.fixed_rows::<NX>(0);
        for j in 0..NX {
            let c = StageLayout::xi(i, j);
            nu[j] = -(px[c] + qp.q[c] + at_b[c]) + at_nu[j];
        }
        let c = StageLayout::theta(i);
        nu[NX] = -(px[c] + qp.q[c] + at_b[c]) + nu_next[NX];
        for r in 0..=NX {
            z[(NX + 1) * i + r] = nu[r];
        }
        nu_next = nu;
    }
    z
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
