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
//! x_{i+1} = F x_i + G w_i,   F = [A 0 B 0; 0 1 0 1; 0 0 I 0; 0 0 0 1],  G = [B 0; 0 1; I 0; 0 1]
//! ```
//!
//! The iterates satisfy the dynamics exactly (they start from the rollout of w = 0 and every
//! Newton step satisfies the linearised, i.e. the same, dynamics). All work arrays are allocated
//! once per horizon length and reused. The contraction QCQP (20) is delegated to Clarabel: it is
//! rarely needed (never in the Table III runs).

use super::clarabel_backend::ClarabelBackend;
use super::{MpcProblem, Plan, QpBackend, QpSolution, QpStatus, SolverSettings, StageLayout};
use crate::plant::{Input, State, NU, NX};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

const NS: usize = NX + 1 + NU + 1; // 12
/// μ must fall to `MU_FACTOR · tol`: 1e-1 keeps the first input within 5e-7 A of the condensed
/// QP (at 1e1 it drifts to 7e-6 A for a 4 % gain in speed; spec/performance.md).
const MU_FACTOR: f64 = 1e-1;
const NW: usize = NU + 1; // 3
const ITH: usize = NX; // θ
/// The state components the stage cost (13) touches: x, y, θ.
const IDX3: [usize; 3] = [0, 1, ITH];
const IU: usize = NX + 1; // u
const IV: usize = NX + 1 + NU; // v

type Sx = SVector<f64, NS>;
type Sw = SVector<f64, NW>;
type Mss = SMatrix<f64, NS, NS>;
type Msw = SMatrix<f64, NS, NW>;
type Mws = SMatrix<f64, NW, NS>;
type Mww = SMatrix<f64, NW, NW>;

/// One bound `σ x[j] ≥ b` on a stage state, in the row order of [`MpcProblem::to_sparse`].
#[derive(Debug, Clone, Copy)]
struct Bound {
    j: usize,
    sigma: f64,
    b: f64,
}

/// The Riccati interior-point backend.
#[derive(Debug, Clone)]
pub struct RiccatiBackend {
    settings: SolverSettings,
    full_duals: bool,
    /// Whether w and z hold the last usable solution (for the shifted warm start).
    warm: bool,
    fallback: ClarabelBackend,
    // workspace, sized for the horizon
    n: usize,
    x: Vec<Sx>,  // x_0..x_N
    w: Vec<Sw>,  // w_0..w_{N−1}
    dx: Vec<Sx>, // Δx_0..Δx_N
    dw: Vec<Sw>,
    p: Vec<Mss>,                    // Riccati P_i
    k: Vec<Mws>,                    // feedback K_i
    kv: Vec<Sw>,                    // feedforward k_i
    f_cols: Vec<Vec<(usize, f64)>>, // nonzeros (row, value) of each column of F
    a: crate::plant::StateMatrix,   // A of (1), for the structured products with F
    b: crate::plant::InputMatrix,   // B of (1)
    minv: Vec<Mww>,                 // (R + GᵀP_{i+1}G)⁻¹
    pftg: Vec<Msw>,                 // (P_{i+1}F)ᵀG
    q3: Vec<Matrix3<f64>>,          // stage Hessians Q_i on (x, y, θ) (without barrier), index i = 1..N
    qg: Vec<Sx>,                    // stage gradients q_i
    bounds: Vec<Bound>,             // per stage, the same list
    s: Vec<f64>,                    // slacks, stage-major
    z: Vec<f64>,
    ds: Vec<f64>,
    dz: Vec<f64>,
    rp: Vec<f64>,
    rc: Vec<f64>,
}

impl RiccatiBackend {
    /// A backend with the given settings (the same tolerance meaning as Clarabel's).
    pub fn new(settings: SolverSettings) -> Self {
        RiccatiBackend {
            settings,
            full_duals: false,
            warm: false,
            fallback: ClarabelBackend::new(settings),
            n: 0,
            x: Vec::new(),
            w: Vec::new(),
            dx: Vec::new(),
            dw: Vec::new(),
            p: Vec::new(),
            k: Vec::new(),
            kv: Vec::new(),
            f_cols: vec![Vec::new(); NS],
            a: crate::plant::StateMatrix::zeros(),
            b: crate::plant::InputMatrix::zeros(),
            minv: Vec::new(),
            pftg: Vec::new(),
            q3: Vec::new(),
            qg: Vec::new(),
            bounds: Vec::new(),
            s: Vec::new(),
            z: Vec::new(),
            ds: Vec::new(),
            dz: Vec::new(),
            rp: Vec::new(),
            rc: Vec::new(),
        }
    }

    /// Also return the staged QP's equality multipliers in [`QpSolution::z`] (by
    /// [`complete_duals`], which builds the sparse QP: for checks, not for the real-time loop).
    /// Without it `z` holds only the bound multipliers, stage-major.
    pub fn with_full_duals(mut self) -> Self {
        self.full_duals = true;
        self
    }

    fn resize(&mut self, n: usize, nb: usize) {
        if self.n != n || self.s.len() != n * nb {
            self.warm = false;
            self.n = n;
            self.x = vec![Sx::zeros(); n + 1];
            self.dx = vec![Sx::zeros(); n + 1];
            self.w = vec![Sw::zeros(); n];
            self.dw = vec![Sw::zeros(); n];
            self.p = vec![Mss::zeros(); n + 1];
            self.k = vec![Mws::zeros(); n];
            self.kv = vec![Sw::zeros(); n];
            self.minv = vec![Mww::zeros(); n];
            self.pftg = vec![Msw::zeros(); n];
            self.q3 = vec![Matrix3::zeros(); n + 1];
            self.qg = vec![Sx::zeros(); n + 1];
            for v in [&mut self.s, &mut self.z, &mut self.ds, &mut self.dz, &mut self.rp, &mut self.rc] {
                *v = vec![0.0; n * nb];
            }
        }
    }
}

fn dynamics(problem: &MpcProblem) -> (Mss, Msw) {
    let mut f = Mss::zeros();
    let mut g = Msw::zeros();
    f.fixed_view_mut::<NX, NX>(0, 0).copy_from(&problem.model.a);
    f.fixed_view_mut::<NX, NU>(0, IU).copy_from(&problem.model.b);
    g.fixed_view_mut::<NX, NU>(0, 0).copy_from(&problem.model.b);
    f[(ITH, ITH)] = 1.0;
    f[(ITH, IV)] = 1.0;
    g[(ITH, NU)] = 1.0;
    for j in 0..NU {
        f[(IU + j, IU + j)] = 1.0;
        g[(IU + j, j)] = 1.0;
    }
    f[(IV, IV)] = 1.0;
    g[(IV, NU)] = 1.0;
    (f, g)
}

/// The bounds of (10) on one stage state, in the row order of `to_sparse`.
fn stage_bounds(problem: &MpcProblem, out: &mut Vec<Bound>) {
    out.clear();
    let l = &problem.limits;
    for j in 0..NU {
        out.push(Bound { j: IU + j, sigma: -1.0, b: -l.u_max });
        out.push(Bound { j: IU + j, sigma: 1.0, b: -l.u_max });
    }
    out.push(Bound { j: IV, sigma: -1.0, b: -l.v_max });
    out.push(Bound { j: IV, sigma: 1.0, b: 0.0 });
    out.push(Bound { j: ITH, sigma: -1.0, b: 0.0 });
    out.push(Bound { j: ITH, sigma: 1.0, b: l.theta_s });
    if let Some((lo, hi)) = &l.state_box {
        for j in 0..NX {
            if hi[j].is_finite() {
                out.push(Bound { j, sigma: -1.0, b: -hi[j] });
            }
            if lo[j].is_finite() {
                out.push(Bound { j, sigma: 1.0, b: lo[j] });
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
        if problem.contraction.is_some() {
            *out = self.fallback.solve(problem);
            return;
        }
        let n = problem.horizon();
        let mut bounds = std::mem::take(&mut self.bounds);
        stage_bounds(problem, &mut bounds);
        let nb = bounds.len();
        self.resize(n, nb);
        let (f, g) = dynamics(problem);
        // G = F[:, IU..]: the Riccati products below use F's nonzeros only.
        debug_assert_eq!(g, f.fixed_view::<NS, NW>(0, IU).into_owned());
        self.a = problem.model.a;
        self.b = problem.model.b;
        for (c, col) in self.f_cols.iter_mut().enumerate() {
            col.clear();
            col.extend((0..NS).filter(|&r| f[(r, c)] != 0.0).map(|r| (r, f[(r, c)])));
        }
        let r2: Mww = problem.weights.r_matrix() * 2.0;
        let qm = problem.weights.q_matrix();
        // stage cost ½xᵀQx + qᵀx on (x, y, θ)
        for (i, st) in problem.stages.iter().enumerate() {
            let h = st.j.transpose() * qm * st.j * 2.0;
            let gq = st.j.transpose() * qm * st.c * 2.0;
            self.q3[i + 1] = h;
            let qg = &mut self.qg[i + 1];
            qg.fill(0.0);
            for a in 0..3 {
                qg[IDX3[a]] = gq[a];
            }
            qg[ITH] -= problem.weights.q_theta;
        }
        // Initial point: the rollout of the previous solution's increments shifted by one
        // stage (receding horizon), or of w = 0; it satisfies the dynamics exactly. Slacks are
        // the rollout's, floored; duals the previous ones shifted, floored (or 1).
        let mut x0 = Sx::zeros();
        x0.fixed_rows_mut::<NX>(0).copy_from(&problem.xi0);
        x0[ITH] = problem.theta0;
        x0.fixed_rows_mut::<NU>(IU).copy_from(&problem.u_prev);
        x0[IV] = problem.v_prev;
        self.x[0] = x0;
        let warm = self.warm;
        for i in 0..n {
            self.w[i] = if warm && i + 1 < n { self.w[i + 1] } else { Sw::zeros() };
            self.x[i + 1] = self.f_apply(&self.x[i], &self.w[i]);
        }
        const FLOOR: f64 = 1e-4;
        for i in 0..n {
            for (r, bd) in bounds.iter().enumerate() {
                let k = i * nb + r;
                let slack = bd.sigma * self.x[i + 1][bd.j] - bd.b;
                self.s[k] = if warm { slack.max(FLOOR) } else { slack.max(1.0) };
                self.z[k] = if warm { self.z[(k + nb).min(n * nb - nb + r)].max(FLOOR) } else { 1.0 };
            }
        }
        let m = (n * nb) as f64;
        let tol = self.settings.tol;
        let dual_scale = 1.0 + self.qg[1..=n].iter().map(|v| v.amax()).fold(0.0, f64::max);
        let mut status = QpStatus::MaxIterations;
        let mut iterations = 0;
        for it in 0..self.settings.max_iter {
            iterations = it + 1;
            // residuals
            let mut rp_max: f64 = 0.0;
            let mut gap = 0.0;
            for i in 0..n {
                for (r, bd) in bounds.iter().enumerate() {
                    let k = i * nb + r;
                    self.rp[k] = bd.sigma * self.x[i + 1][bd.j] - bd.b - self.s[k];
                    rp_max = rp_max.max(self.rp[k].abs());
                    gap += self.s[k] * self.z[k];
                }
            }
            let mu = gap / m;
            if !(mu.is_finite() && rp_max.is_finite()) {
                status = QpStatus::NumericalError;
                break;
            }
            // the dual residual costs a backward pass: evaluate it only once the cheap tests pass
            if rp_max <= tol * (1.0 + problem.limits.theta_s.abs()) && mu <= tol * MU_FACTOR {
                let rd = self.dual_residual(&r2, &bounds);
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
            if !self.factor(&r2, &bounds) {
                status = QpStatus::NumericalError;
                break;
            }
            // predictor (affine): r_c = s∘z
            for k in 0..n * nb {
                self.rc[k] = self.s[k] * self.z[k];
            }
            self.solve_newton(&r2, &bounds);
            let a_aff = self.step_length(1.0);
            let mut gap_aff = 0.0;
            for k in 0..n * nb {
                gap_aff += (self.s[k] + a_aff * self.ds[k]) * (self.z[k] + a_aff * self.dz[k]);
            }
            let sigma = (gap_aff / gap).powi(3).clamp(0.0, 1.0);
            // corrector: r_c = s∘z + Δs_aff∘Δz_aff − σμ
            for k in 0..n * nb {
                self.rc[k] = self.s[k] * self.z[k] + self.ds[k] * self.dz[k] - sigma * mu;
            }
            self.solve_newton(&r2, &bounds);
            let a = self.step_length(0.99);
            for i in 0..n {
                self.w[i] += self.dw[i] * a;
                self.x[i + 1] += self.dx[i + 1] * a;
            }
            for k in 0..n * nb {
                self.s[k] += a * self.ds[k];
                self.z[k] += a * self.dz[k];
            }
        }
        self.bounds = bounds;
        self.warm = status.is_usable();
        self.solution_into(problem, status, iterations, out);
    }
}

impl RiccatiBackend {
    /// F x + G w = [A ξ + B (u + Δu); θ + v + Δv; u + Δu; v + Δv] with 8×8 and 8×2 products
    /// instead of a 12×12 one.
    #[inline]
    fn f_apply(&self, x: &Sx, w: &Sw) -> Sx {
        let u = x.fixed_rows::<NU>(IU) + w.fixed_rows::<NU>(0);
        let v = x[IV] + w[NU];
        let xi = self.a * x.fixed_rows::<NX>(0) + self.b * u;
        let mut out = Sx::zeros();
        out.fixed_rows_mut::<NX>(0).copy_from(&xi);
        out[ITH] = x[ITH] + v;
        out.fixed_rows_mut::<NU>(IU).copy_from(&u);
        out[IV] = v;
        out
    }

    /// Fᵀ v = [Aᵀ v_ξ; v_θ; Bᵀ v_ξ + v_u; v_θ + v_v]; its last three entries are Gᵀ v.
    #[inline]
    fn ft_apply(&self, v: &Sx) -> Sx {
        let vxi = v.fixed_rows::<NX>(0);
        let mut out = Sx::zeros();
        out.fixed_rows_mut::<NX>(0).copy_from(&self.a.tr_mul(&vxi));
        out[ITH] = v[ITH];
        out.fixed_rows_mut::<NU>(IU).copy_from(&(self.b.tr_mul(&vxi) + v.fixed_rows::<NU>(IU)));
        out[IV] = v[ITH] + v[IV];
        out
    }

    /// Q_i x + q_i with Q_i nonzero only on (x, y, θ).
    #[inline]
    fn stage_gradient(&self, i: usize, x: &Sx) -> Sx {
        let mut g = self.qg[i];
        let q = self.q3[i] * Vector3::new(x[IDX3[0]], x[IDX3[1]], x[IDX3[2]]);
        for a in 0..3 {
            g[IDX3[a]] += q[a];
        }
        g
    }

    /// Adds Q_i and the barrier's diagonal z/s of stage i to `m`.
    #[inline]
    fn add_stage_hessian(&self, i: usize, m: &mut Mss, bounds: &[Bound]) {
        let nb = bounds.len();
        for a in 0..3 {
            for b in 0..3 {
                m[(IDX3[a], IDX3[b])] += self.q3[i][(a, b)];
            }
        }
        for (r, bd) in bounds.iter().enumerate() {
            let k = (i - 1) * nb + r;
            m[(bd.j, bd.j)] += self.z[k] / self.s[k];
        }
    }

    /// ‖∇_w L‖∞ with the costates of the current iterate (x_0 fixed, dynamics satisfied).
    // `&a * &b` on purpose: by value, nalgebra copies each 12×12 operand (memmove was 13 % of the
    // solve time under perf).
    #[allow(clippy::op_ref)]
    fn dual_residual(&mut self, r2: &Mww, bounds: &[Bound]) -> f64 {
        let n = self.n;
        let nb = bounds.len();
        let mut lam = Sx::zeros();
        let mut worst: f64 = 0.0;
        for i in (0..n).rev() {
            // costate at x_{i+1}: Q x + q − Cᵀz + Fᵀ λ_{i+2}
            let mut gx = self.stage_gradient(i + 1, &self.x[i + 1]);
            for (r, bd) in bounds.iter().enumerate() {
                gx[bd.j] -= bd.sigma * self.z[i * nb + r];
            }
            lam = gx + self.ft_apply(&lam);
            let gw = r2 * self.w[i] + self.ft_apply(&lam).fixed_rows::<NW>(IU);
            worst = worst.max(gw.amax());
        }
        worst
    }

    /// The matrix part of the Riccati recursion for the barrier-augmented Hessians:
    /// P_i, K_i, (R + GᵀP_{i+1}G)⁻¹ and (P_{i+1}F)ᵀG. Returns false if a factorisation fails.
    fn factor(&mut self, r2: &Mww, bounds: &[Bound]) -> bool {
        let n = self.n;
        for i in (0..=n).rev() {
            if i == n {
                let mut q = Mss::zeros();
                self.add_stage_hessian(i, &mut q, bounds);
                self.p[i] = q;
                continue;
            }
            // H = FᵀP_{i+1}F by column axpys over F's nonzeros: X = P F column by column, then
            // H = XᵀF = Σ_k F[k][c] (row k of X), i.e. axpys on the columns of Xᵀ. Since G is F's
            // last three columns, GᵀPG, GᵀPF and PᵀFG are blocks of H.
            let pn = &self.p[i + 1];
            let mut x = Mss::zeros();
            for (c, col) in self.f_cols.iter().enumerate() {
                let mut xc = x.column_mut(c);
                for &(r, v) in col {
                    xc.axpy(v, &pn.column(r), 1.0);
                }
            }
            let xt = x.transpose();
            let mut h = Mss::zeros();
            for (c, col) in self.f_cols.iter().enumerate() {
                let mut hc = h.column_mut(c);
                for &(r, v) in col {
                    hc.axpy(v, &xt.column(r), 1.0);
                }
            }
            let pftg: Msw = h.fixed_view::<NS, NW>(0, IU).into_owned();
            let mm: Mww = r2 + h.fixed_view::<NW, NW>(IU, IU);
            let Some(minv) = mm.try_inverse() else { return false };
            let kk = -minv * pftg.transpose();
            // P_i = Q_i + barrier + H + H[:, u v] K, symmetrised in place
            let mut q = h;
            if i > 0 {
                self.add_stage_hessian(i, &mut q, bounds);
            }
            q.gemm(1.0, &pftg, &kk, 1.0);
            for c in 0..NS {
                for r in 0..c {
                    let m = 0.5 * (q[(r, c)] + q[(c, r)]);
                    q[(r, c)] = m;
                    q[(c, r)] = m;
                }
            }
            self.p[i] = q;
            self.k[i] = kk;
            self.minv[i] = minv;
            self.pftg[i] = pftg;
        }
        true
    }

    /// The vector part of the Riccati recursion and the forward pass for the current r_p, r_c;
    /// fills dx, dw, ds, dz.
    #[allow(clippy::op_ref)] // see dual_residual
    fn solve_newton(&mut self, r2: &Mww, bounds: &[Bound]) {
        let n = self.n;
        let nb = bounds.len();
        let mut pv_next = Sx::zeros();
        for i in (0..=n).rev() {
            let mut qv = if i > 0 { self.stage_gradient(i, &self.x[i]) } else { Sx::zeros() };
            if i > 0 {
                for (r, bd) in bounds.iter().enumerate() {
                    let k = (i - 1) * nb + r;
                    let (s, z) = (self.s[k], self.z[k]);
                    qv[bd.j] += bd.sigma * (-z + (z * self.rp[k] + self.rc[k]) / s);
                }
            }
            if i == n {
                pv_next = qv;
                continue;
            }
            let ftp = self.ft_apply(&pv_next);
            let rw = r2 * self.w[i] + ftp.fixed_rows::<NW>(IU);
            let kv = -(&self.minv[i] * rw);
            self.kv[i] = kv;
            pv_next = qv + ftp + &self.pftg[i] * kv;
        }
        // forward pass (x_0 fixed: Δx_0 = 0)
        self.dx[0] = Sx::zeros();
        for i in 0..n {
            self.dw[i] = &self.k[i] * &self.dx[i] + self.kv[i];
            self.dx[i + 1] = self.f_apply(&self.dx[i], &self.dw[i]);
        }
        for i in 0..n {
            for (r, bd) in bounds.iter().enumerate() {
                let k = i * nb + r;
                let cdx = bd.sigma * self.dx[i + 1][bd.j];
                self.ds[k] = cdx + self.rp[k];
                self.dz[k] = -(self.z[k] * (cdx + self.rp[k]) + self.rc[k]) / self.s[k];
            }
        }
    }

    /// Largest step in (0, 1] keeping s, z ≥ (1 − fraction)·current.
    fn step_length(&self, fraction: f64) -> f64 {
        let mut a: f64 = 1.0;
        for k in 0..self.s.len() {
            if self.ds[k] < 0.0 {
                a = a.min(-fraction * self.s[k] / self.ds[k]);
            }
            if self.dz[k] < 0.0 {
                a = a.min(-fraction * self.z[k] / self.dz[k]);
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
            out.plan.u[i] = Input::new(s[IU], s[IU + 1]);
            out.plan.v[i] = s[IV];
            out.xi[i] = s.fixed_rows::<NX>(0).into_owned();
            out.theta[i] = s[ITH];
            out.x[StageLayout::u(i, 0)] = s[IU];
            out.x[StageLayout::u(i, 1)] = s[IU + 1];
            out.x[StageLayout::v(i)] = s[IV];
            for j in 0..NX {
                out.x[StageLayout::xi(i, j)] = s[j];
            }
            out.x[StageLayout::theta(i)] = s[ITH];
        }
        if self.full_duals {
            out.z = complete_duals(problem, &out.x, &self.z[..n * nb], nb);
        } else {
            out.z.clear();
            out.z.extend_from_slice(&self.z[..n * nb]);
        }
        out.objective = objective_13(problem, &out.plan, &out.xi, &out.theta);
        out.status = status;
        out.iterations = iterations;
    }
}

/// J^a of (13) for a plan and its predicted trajectory.
pub fn objective_13(problem: &MpcProblem, plan: &Plan, xi: &[State], theta: &[f64]) -> f64 {
    let qm = problem.weights.q_matrix();
    let rm = problem.weights.r_matrix();
    let mut j = 0.0;
    let mut prev = nalgebra::Vector3::new(problem.u_prev[0], problem.u_prev[1], problem.v_prev);
    for i in 0..problem.horizon() {
        let e = problem.stages[i].errors(xi[i][0], xi[i][1], theta[i]);
        let cur = nalgebra::Vector3::new(plan.u[i][0], plan.u[i][1], plan.v[i]);
        let d = cur - prev;
        j += (e.transpose() * qm * e)[0] - problem.weights.q_theta * theta[i] + (d.transpose() * rm * d)[0];
        prev = cur;
    }
    j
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
