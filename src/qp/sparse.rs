//! The sparse staged form of (14)/(20): states kept as decision variables.

use super::{MpcProblem, Plan, SocConstraint};
use crate::model::{Matrix, Vector};

/// Sparse matrix entries (row, column, value); duplicates are summed on compression.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Triplets {
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// Entries.
    pub entries: Vec<(usize, usize, f64)>,
}

impl Triplets {
    /// An empty `rows × cols` matrix.
    pub fn new(rows: usize, cols: usize) -> Self {
        Triplets { rows, cols, entries: Vec::new() }
    }

    /// Adds `v` at (r, c).
    #[inline]
    pub fn push(&mut self, r: usize, c: usize, v: f64) {
        if v != 0.0 {
            self.entries.push((r, c, v));
        }
    }

    /// Compressed sparse column arrays (colptr, rowval, nzval) with duplicates summed.
    pub fn to_csc(&self) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
        let mut e = self.entries.clone();
        e.sort_by_key(|t| (t.1, t.0));
        let mut colptr = vec![0usize; self.cols + 1];
        let mut rowval = Vec::with_capacity(e.len());
        let mut nzval: Vec<f64> = Vec::with_capacity(e.len());
        let mut last: Option<(usize, usize)> = None;
        for (r, c, v) in e {
            if last == Some((r, c)) {
                if let Some(x) = nzval.last_mut() {
                    *x += v;
                }
            } else {
                rowval.push(r);
                nzval.push(v);
                colptr[c + 1] += 1;
                last = Some((r, c));
            }
        }
        for c in 0..self.cols {
            colptr[c + 1] += colptr[c];
        }
        (colptr, rowval, nzval)
    }

    /// y = M x.
    pub fn mul(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.rows];
        for &(r, c, v) in &self.entries {
            y[r] += v * x[c];
        }
        y
    }

    /// y = Mᵀ x.
    pub fn mul_transpose(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.cols];
        for &(r, c, v) in &self.entries {
            y[c] += v * x[r];
        }
        y
    }

    /// y = M x for M symmetric stored as its upper triangle.
    pub fn mul_symmetric_upper(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.rows];
        for &(r, c, v) in &self.entries {
            y[r] += v * x[c];
            if r != c {
                y[c] += v * x[r];
            }
        }
        y
    }
}

/// A cone of Clarabel's form `s ∈ 𝒦` for a block of rows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cone {
    /// s = 0 (equalities).
    Zero(usize),
    /// s ≥ 0 (inequalities).
    Nonneg(usize),
    /// s₀ ≥ ‖s₁..‖ (second-order cone of the given dimension).
    Soc(usize),
}

impl Cone {
    /// Number of rows.
    pub fn dim(self) -> usize {
        match self {
            Cone::Zero(n) | Cone::Nonneg(n) | Cone::Soc(n) => n,
        }
    }
}

/// `min ½xᵀPx + qᵀx + constant  s.t.  Ax + s = b, s ∈ 𝒦` (P stored as its upper triangle).
#[derive(Debug, Clone, PartialEq)]
pub struct SparseQp {
    /// Hessian, upper triangle.
    pub p: Triplets,
    /// Linear term.
    pub q: Vec<f64>,
    /// Constant term, so that the objective equals J^a of (13).
    pub constant: f64,
    /// Constraint matrix.
    pub a: Triplets,
    /// Constraint right-hand side.
    pub b: Vec<f64>,
    /// Cones, in row order.
    pub cones: Vec<Cone>,
}

impl SparseQp {
    /// Objective value ½xᵀPx + qᵀx + constant.
    pub fn objective(&self, x: &[f64]) -> f64 {
        let px = self.p.mul_symmetric_upper(x);
        0.5 * dot(x, &px) + dot(&self.q, x) + self.constant
    }

    /// The same QP (14) in the variable `δ = x − x̂`: `q + P x̂`, `b − A x̂` and the constant of x̂, so
    /// that `objective_shifted(δ) = objective(x̂ + δ)`. About a point near the optimum the data
    /// are of the size of the optimal step rather than of the positions (spec/s3a-ltv.md).
    pub fn shifted(&self, x_hat: &[f64]) -> SparseQp {
        let px = self.p.mul_symmetric_upper(x_hat);
        let ax = self.a.mul(x_hat);
        SparseQp {
            p: self.p.clone(),
            q: self.q.iter().zip(&px).map(|(q, p)| q + p).collect(),
            constant: self.objective(x_hat),
            a: self.a.clone(),
            b: self.b.iter().zip(&ax).map(|(b, a)| b - a).collect(),
            cones: self.cones.clone(),
        }
    }
}

pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Variable layout of the staged QP for n states and n_u inputs: stage i (0-based) holds
/// `[u_i (n_u), v_i, ξ_{i+1} (n), θ_{i+1}]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StageLayout {
    /// n.
    pub nx: usize,
    /// n_u.
    pub nu: usize,
}

impl StageLayout {
    /// The layout of `problem`.
    pub fn of(problem: &MpcProblem) -> Self {
        StageLayout { nx: problem.model.nx(), nu: problem.model.nu() }
    }

    /// Variables per stage: n_u + 1 + n + 1.
    #[inline]
    pub fn width(&self) -> usize {
        self.nu + 1 + self.nx + 1
    }
    /// Index of u_i\[j\].
    #[inline]
    pub fn u(&self, i: usize, j: usize) -> usize {
        self.width() * i + j
    }
    /// Index of v_i.
    #[inline]
    pub fn v(&self, i: usize) -> usize {
        self.width() * i + self.nu
    }
    /// Index of ξ_{i+1}\[j\].
    #[inline]
    pub fn xi(&self, i: usize, j: usize) -> usize {
        self.width() * i + self.nu + 1 + j
    }
    /// Index of θ_{i+1}.
    #[inline]
    pub fn theta(&self, i: usize) -> usize {
        self.width() * i + self.nu + 1 + self.nx
    }

    /// Writes stage i, `[u_i, v_i, ξ_{i+1}, θ_{i+1}]`, into a staged vector.
    #[inline]
    pub fn write_stage(&self, x: &mut [f64], i: usize, u: &Vector, v: f64, xi: &Vector, theta: f64) {
        for j in 0..self.nu {
            x[self.u(i, j)] = u[j];
        }
        x[self.v(i)] = v;
        for j in 0..self.nx {
            x[self.xi(i, j)] = xi[j];
        }
        x[self.theta(i)] = theta;
    }

    /// The staged vector of a plan and its predicted trajectories (the inverse of `unpack`).
    pub fn pack(&self, plan: &Plan, xi: &[Vector], theta: &[f64]) -> Vec<f64> {
        let mut x = vec![0.0; self.width() * plan.len()];
        for i in 0..plan.len() {
            self.write_stage(&mut x, i, &plan.u[i], plan.v[i], &xi[i], theta[i]);
        }
        x
    }

    /// Reads the plan and predicted trajectories of `n` stages from a staged solution vector.
    pub fn unpack(&self, x: &[f64], n: usize) -> (Plan, Vec<Vector>, Vec<f64>) {
        let mut plan = Plan::zeros(n, self.nu);
        let mut xi = vec![Vector::zeros(self.nx); n];
        let mut th = vec![0.0; n];
        for i in 0..n {
            for j in 0..self.nu {
                plan.u[i][j] = x[self.u(i, j)];
            }
            plan.v[i] = x[self.v(i)];
            for j in 0..self.nx {
                xi[i][j] = x[self.xi(i, j)];
            }
            th[i] = x[self.theta(i)];
        }
        (plan, xi, th)
    }
}

/// Adds `2 m` on the (a, b) block of the upper-triangular Hessian, a[i] and b[j] being indices:
/// a diagonal block (`ia == ib`, whose lower half mirrors the upper) or a block above the
/// diagonal (every index of `ia` below every index of `ib`, as the stages are ordered).
fn add_block(p: &mut Triplets, ia: &[usize], ib: &[usize], m: &Matrix) {
    for r in 0..ia.len() {
        for c in 0..ib.len() {
            let (i, j) = (ia[r], ib[c]);
            debug_assert!(ia == ib || i < j, "a block below the diagonal: ({i}, {j})");
            if i <= j {
                p.push(i, j, 2.0 * m[(r, c)]);
            }
        }
    }
}

impl MpcProblem {
    /// The staged vector of the plan that holds u_{k−1}, v_{k−1} over the horizon (Δ = 0) and
    /// its trajectory under (1) and (4): a point that satisfies the dynamics rows of
    /// [`MpcProblem::to_sparse`].
    pub fn hold_rollout(&self) -> Vec<f64> {
        let n = self.horizon();
        let plan = Plan { u: vec![self.u_prev.clone(); n], v: vec![self.v_prev; n] };
        let (xi, theta) = crate::ltv::rollout(&self.model, &self.xi0, self.theta0, &plan);
        StageLayout::of(self).pack(&plan, &xi, &theta)
    }

    /// A box `(lo, hi)` per variable of the staged layout that contains every point satisfying the
    /// dynamics and bounds of (10): u and v within their limits, θ within [θs, 0], and each
    /// ξ_{i+1} within the free response `A^{i+1}ξ_k` plus the least and greatest of
    /// `Σ_j A^{i−j}B u_j` over u_j ∈ 𝒰 (intersected with the state box, if any), each input at the
    /// bound that moves the row down or up. Used to check infeasibility certificates
    /// ([`super::kkt::farkas_certificate`]).
    pub fn variable_box(&self) -> Vec<(f64, f64)> {
        let n = self.horizon();
        let lay = StageLayout::of(self);
        let (nx, nu) = (lay.nx, lay.nu);
        let lim = &self.limits;
        let mut bounds = vec![(0.0, 0.0); lay.width() * n];
        // per state row, for d = 0..N−1: the least and greatest of A^d B u over u ∈ 𝒰
        let (a, b) = (self.model.a(), self.model.b());
        let mut ad_b = b.clone();
        let mut spread: Vec<(Vector, Vector)> = Vec::with_capacity(n);
        for _ in 0..n {
            let reach = |r: usize, pick: fn(f64, f64) -> f64| {
                (0..nu).map(|c| pick(ad_b[(r, c)] * lim.u_lower[c], ad_b[(r, c)] * lim.u_upper[c])).sum::<f64>()
            };
            spread
                .push((Vector::from_fn(nx, |r, _| reach(r, f64::min)), Vector::from_fn(nx, |r, _| reach(r, f64::max))));
            ad_b = a * ad_b;
        }
        let mut free = self.xi0.clone();
        for i in 0..n {
            for j in 0..nu {
                bounds[lay.u(i, j)] = (lim.u_lower[j], lim.u_upper[j]);
            }
            bounds[lay.v(i)] = (0.0, lim.v_max);
            bounds[lay.theta(i)] = (lim.theta_s, 0.0);
            free = a * free;
            for r in 0..nx {
                let down: f64 = spread[..=i].iter().map(|d| d.0[r]).sum();
                let up: f64 = spread[..=i].iter().map(|d| d.1[r]).sum();
                let (mut lo, mut hi) = (free[r] + down, free[r] + up);
                if let Some((blo, bhi)) = &lim.state_box {
                    lo = lo.max(blo[r]);
                    hi = hi.min(bhi[r]);
                }
                bounds[lay.xi(i, r)] = (lo, hi);
            }
        }
        bounds
    }

    /// The sparse staged QP of (14) (and the cone of (20) if `contraction` is set).
    pub fn to_sparse(&self) -> SparseQp {
        let lay = StageLayout::of(self);
        let (p, q, constant) = self.objective_terms(&lay);
        let mut a = Triplets::new(0, lay.width() * self.horizon());
        let mut b = Vec::new();
        let mut cones = Vec::new();
        let mut row = self.dynamics_rows(&lay, &mut a, &mut b);
        cones.push(super::Cone::Zero(row));
        let start = row;
        row = self.bound_rows(&lay, &mut a, &mut b, row);
        cones.push(super::Cone::Nonneg(row - start));
        if let Some(soc) = &self.contraction {
            push_soc(&mut a, &mut b, &mut row, soc, &lay);
            cones.push(super::Cone::Soc(lay.nx + 1));
        }
        a.rows = row;
        SparseQp { p, q, constant, a, b, cones }
    }

    /// The objective (13) in the staged layout: P (upper triangle as triplets), q and the
    /// constant, from the linearised errors, the progress reward and the Δ-penalties.
    fn objective_terms(&self, lay: &StageLayout) -> (Triplets, Vec<f64>, f64) {
        let n = self.horizon();
        let nu = lay.nu;
        let nv = lay.width() * n;
        let q_mat = self.weights.q_matrix();
        let r_mat = self.weights.r_matrix();
        let mut p = Triplets::new(nv, nv);
        let mut q = vec![0.0; nv];
        let mut constant = 0.0;
        let [ix, iy] = self.model.position();

        // (13): linearised errors at stages 1..N and the progress reward.
        for (i, st) in self.stages.iter().enumerate() {
            let idx = [lay.xi(i, ix), lay.xi(i, iy), lay.theta(i)];
            let h = st.j.transpose() * q_mat * st.j;
            add_block(&mut p, &idx, &idx, &Matrix::from_column_slice(3, 3, h.as_slice()));
            let g = st.j.transpose() * q_mat * st.c * 2.0;
            for r in 0..3 {
                q[idx[r]] += g[r];
            }
            q[idx[2]] -= self.weights.q_theta;
            constant += (st.c.transpose() * q_mat * st.c)[0];
        }
        // Δu, Δv penalties (errata E3): Δ_0 = w_0 − (u_{k−1}, v_{k−1}), Δ_i = w_i − w_{i−1}.
        let prev = Vector::from_fn(nu + 1, |r, _| if r < nu { self.u_prev[r] } else { self.v_prev });
        let w_idx = |i: usize| -> Vec<usize> { (0..nu).map(|j| lay.u(i, j)).chain([lay.v(i)]).collect() };
        for i in 0..n {
            let wi = w_idx(i);
            add_block(&mut p, &wi, &wi, &r_mat);
            if i == 0 {
                let g = &r_mat * &prev * -2.0;
                for r in 0..=nu {
                    q[wi[r]] += g[r];
                }
                constant += prev.dot(&(&r_mat * &prev));
            } else {
                let wp = w_idx(i - 1);
                add_block(&mut p, &wp, &wp, &r_mat);
                add_block(&mut p, &wp, &wi, &(-&r_mat));
            }
        }
        (p, q, constant)
    }

    /// The rows of the dynamics (1) and (4), ξ_{i+1} − A ξ_i − B u_i = 0 and
    /// θ_{i+1} − θ_i − v_i = 0, from row 0; returns the next row.
    fn dynamics_rows(&self, lay: &StageLayout, a: &mut Triplets, b: &mut Vec<f64>) -> usize {
        let (n, nx, nu) = (self.horizon(), lay.nx, lay.nu);
        let mut row = 0usize;
        let am = self.model.a();
        let bm = self.model.b();
        let axi0 = am * &self.xi0;
        for i in 0..n {
            for r in 0..nx {
                a.push(row + r, lay.xi(i, r), 1.0);
                for c in 0..nu {
                    a.push(row + r, lay.u(i, c), -bm[(r, c)]);
                }
                if i > 0 {
                    for c in 0..nx {
                        a.push(row + r, lay.xi(i - 1, c), -am[(r, c)]);
                    }
                }
                b.push(if i == 0 { axi0[r] } else { 0.0 });
            }
            a.push(row + nx, lay.theta(i), 1.0);
            a.push(row + nx, lay.v(i), -1.0);
            if i > 0 {
                a.push(row + nx, lay.theta(i - 1), -1.0);
            }
            b.push(if i == 0 { self.theta0 } else { 0.0 });
            row += nx + 1;
        }
        row
    }

    /// The bounds of (10) as rows `sign · x_col ≤ rhs` from `row` (the state box's finite sides
    /// only); returns the next row.
    fn bound_rows(&self, lay: &StageLayout, a: &mut Triplets, b: &mut Vec<f64>, mut row: usize) -> usize {
        let (n, nx, nu) = (self.horizon(), lay.nx, lay.nu);
        let lim = &self.limits;
        let mut bound = |a: &mut Triplets, b: &mut Vec<f64>, col: usize, sign: f64, rhs: f64| {
            a.push(row, col, sign);
            b.push(rhs);
            row += 1;
        };
        for i in 0..n {
            for j in 0..nu {
                bound(a, b, lay.u(i, j), 1.0, lim.u_upper[j]);
                bound(a, b, lay.u(i, j), -1.0, -lim.u_lower[j]);
            }
            bound(a, b, lay.v(i), 1.0, lim.v_max);
            bound(a, b, lay.v(i), -1.0, 0.0);
            bound(a, b, lay.theta(i), 1.0, 0.0);
            bound(a, b, lay.theta(i), -1.0, -lim.theta_s);
            if let Some((lo, hi)) = &lim.state_box {
                for j in 0..nx {
                    if hi[j].is_finite() {
                        bound(a, b, lay.xi(i, j), 1.0, hi[j]);
                    }
                    if lo[j].is_finite() {
                        bound(a, b, lay.xi(i, j), -1.0, -lo[j]);
                    }
                }
            }
        }
        row
    }
}

/// Rows of the cone `(rhs + p θ, L(ξ − ξ_d − g(θ − θ̂))) ∈ SOC` in the form `s = b − A x`.
fn push_soc(a: &mut Triplets, b: &mut Vec<f64>, row: &mut usize, soc: &SocConstraint, lay: &StageLayout) {
    let i = soc.stage - 1;
    let nx = lay.nx;
    // s_0 = rhs + p θ  (θ ≤ 0, so p|θ| = −pθ)
    a.push(*row, lay.theta(i), -soc.p);
    b.push(soc.rhs);
    *row += 1;
    let offset = &soc.xi_d - &soc.grad_xi_d * soc.theta_hat;
    let l_off = &soc.chol_upper * offset;
    let l_g = &soc.chol_upper * &soc.grad_xi_d;
    for r in 0..nx {
        // s_r = L ξ − L g θ − L offset
        for c in 0..nx {
            a.push(*row, lay.xi(i, c), -soc.chol_upper[(r, c)]);
        }
        a.push(*row, lay.theta(i), l_g[r]);
        b.push(-l_off[r]);
        *row += 1;
    }
}
