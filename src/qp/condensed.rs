//! A second, independent construction of (14)/(20): the states are eliminated,
//! `ξ_{k+i} = Aⁱ ξ_k + Σ_{j<i} A^{i−1−j} B u_{k+j}`, `θ_{k+i} = θ_k + Σ_{j<i} v_{k+j}`, leaving the
//! 3N inputs as the only variables (dense Hessian). Used to cross-check the staged QP.

use super::clarabel_backend::solve_conic;
use super::{Cone, MpcProblem, Plan, QpStatus, SolverSettings, SparseQp, Triplets};
use crate::model::{Matrix, Vector};
use nalgebra::{DMatrix, DVector, Vector2, Vector3};

/// Solution of the condensed QP.
#[derive(Debug, Clone, PartialEq)]
pub struct CondensedSolution {
    /// Optimal inputs.
    pub plan: Plan,
    /// Objective J^a of (13), including constants.
    pub objective: f64,
    /// Outcome.
    pub status: QpStatus,
    /// The condensed QP itself (variables `[u_0, v_0, u_1, v_1, …]`).
    pub qp: SparseQp,
    /// Primal solution of `qp`.
    pub x: Vec<f64>,
    /// Dual solution of `qp`.
    pub z: Vec<f64>,
}

/// Builds the condensed QP of `problem` (variables `[u_0, v_0, u_1, v_1, …]`, n_u + 1 per step).
pub fn condense(problem: &MpcProblem) -> SparseQp {
    let c = Condensation::of(problem);
    let (h, q, constant) = c.objective(problem);
    let nz = c.nz;
    let mut p = Triplets::new(nz, nz);
    for col in 0..nz {
        for r in 0..=col {
            p.push(r, col, h[(r, col)]);
        }
    }
    let (at, b, cones) = c.constraints(problem);
    SparseQp { p, q: q.as_slice().to_vec(), constant, a: at, b, cones }
}

/// The prediction of ξ and θ as affine functions of the stacked inputs z = (u_i, v_i)_i.
struct Condensation {
    /// Inputs per stage, n_u + 1.
    w: usize,
    nu: usize,
    nz: usize,
    /// G[d] = A^d B.
    g: Vec<Matrix>,
    /// The free response f_i = A^i ξ0, i = 1..N.
    f: Vec<Vector>,
}

impl Condensation {
    fn of(problem: &MpcProblem) -> Self {
        let n = problem.horizon();
        let nu = problem.model.nu();
        let w = nu + 1;
        let a = problem.model.a();
        let mut g: Vec<Matrix> = Vec::with_capacity(n);
        let mut cur = problem.model.b().clone();
        for _ in 0..n {
            g.push(cur.clone());
            cur = a * cur;
        }
        let mut f: Vec<Vector> = Vec::with_capacity(n);
        let mut xf = problem.xi0.clone();
        for _ in 0..n {
            xf = a * xf;
            f.push(xf.clone());
        }
        Condensation { w, nu, nz: w * n, g, f }
    }

    /// The row of ξ_i[r] as a function of z (its free part is f_{i−1}[r]).
    fn xi_row(&self, i: usize, r: usize) -> DVector<f64> {
        let mut row = DVector::zeros(self.nz);
        for j in 0..i {
            for c in 0..self.nu {
                row[self.w * j + c] = self.g[i - 1 - j][(r, c)];
            }
        }
        row
    }

    /// The row of θ_i − θ_0 as a function of z.
    fn theta_row(&self, i: usize) -> DVector<f64> {
        let mut row = DVector::zeros(self.nz);
        for j in 0..i {
            row[self.w * j + self.nu] = 1.0;
        }
        row
    }

    /// The objective (13) in z: H (full), q and the constant.
    fn objective(&self, problem: &MpcProblem) -> (DMatrix<f64>, DVector<f64>, f64) {
        let (n, nz, w, nu) = (problem.horizon(), self.nz, self.w, self.nu);
        let qm = problem.weights.q_matrix();
        let rm = problem.weights.r_matrix();
        let [ix, iy] = problem.model.position();
        let mut h = DMatrix::<f64>::zeros(nz, nz);
        let mut q = DVector::<f64>::zeros(nz);
        let mut constant = 0.0;
        for (idx, st) in problem.stages.iter().enumerate() {
            let i = idx + 1;
            let mut m = DMatrix::<f64>::zeros(3, nz);
            m.row_mut(0).copy_from(&self.xi_row(i, ix).transpose());
            m.row_mut(1).copy_from(&self.xi_row(i, iy).transpose());
            m.row_mut(2).copy_from(&self.theta_row(i).transpose());
            let wbar = Vector3::new(self.f[idx][ix], self.f[idx][iy], problem.theta0);
            let c: Vector2<f64> = st.c + st.j * wbar;
            let jd = DMatrix::from_fn(2, 3, |r, cc| st.j[(r, cc)]);
            let k = &jd * &m;
            let qd = DMatrix::from_fn(2, 2, |r, cc| qm[(r, cc)]);
            h += k.transpose() * &qd * &k * 2.0;
            let cd = DVector::from_column_slice(c.as_slice());
            q += k.transpose() * (&qd * &cd) * 2.0;
            q -= self.theta_row(i) * problem.weights.q_theta;
            constant += (c.transpose() * qm * c)[0] - problem.weights.q_theta * problem.theta0;
        }
        let prev = Vector::from_fn(w, |r, _| if r < nu { problem.u_prev[r] } else { problem.v_prev });
        for i in 0..n {
            for r in 0..w {
                for c in 0..w {
                    h[(w * i + r, w * i + c)] += 2.0 * rm[(r, c)];
                    if i > 0 {
                        h[(w * (i - 1) + r, w * (i - 1) + c)] += 2.0 * rm[(r, c)];
                        h[(w * (i - 1) + r, w * i + c)] -= 2.0 * rm[(r, c)];
                        h[(w * i + r, w * (i - 1) + c)] -= 2.0 * rm[(r, c)];
                    }
                }
            }
        }
        let gprev = &rm * &prev * -2.0;
        for r in 0..w {
            q[r] += gprev[r];
        }
        constant += prev.dot(&(&rm * &prev));
        (h, q, constant)
    }

    /// The constraints (10) and, if set, (20) in z: the rows, right-hand sides and cones.
    fn constraints(&self, problem: &MpcProblem) -> (Triplets, Vec<f64>, Vec<Cone>) {
        let (n, nz, w, nu) = (problem.horizon(), self.nz, self.w, self.nu);
        let nx = problem.model.nx();
        let f = &self.f;
        let mut at = Triplets::new(0, nz);
        let mut b = Vec::new();
        let push_row = |at: &mut Triplets, b: &mut Vec<f64>, coeffs: &DVector<f64>, rhs: f64| {
            let row = b.len();
            for (c, v) in coeffs.iter().enumerate() {
                at.push(row, c, *v);
            }
            b.push(rhs);
        };
        let lim = &problem.limits;
        for i in 0..n {
            for j in 0..w {
                let mut e = DVector::zeros(nz);
                e[w * i + j] = 1.0;
                let (hi, lo) = if j < nu { (lim.u_upper[j], lim.u_lower[j]) } else { (lim.v_max, 0.0) };
                push_row(&mut at, &mut b, &e, hi);
                push_row(&mut at, &mut b, &(-&e), -lo);
            }
            let tr = self.theta_row(i + 1);
            push_row(&mut at, &mut b, &tr, -problem.theta0);
            push_row(&mut at, &mut b, &(-&tr), problem.theta0 - lim.theta_s);
            if let Some((lo, hi)) = &lim.state_box {
                for r in 0..nx {
                    let xr = self.xi_row(i + 1, r);
                    if hi[r].is_finite() {
                        push_row(&mut at, &mut b, &xr, hi[r] - f[i][r]);
                    }
                    if lo[r].is_finite() {
                        push_row(&mut at, &mut b, &(-&xr), f[i][r] - lo[r]);
                    }
                }
            }
        }
        let n_ineq = b.len();
        let mut cones = vec![Cone::Nonneg(n_ineq)];
        if let Some(soc) = &problem.contraction {
            let i = soc.stage;
            let tr = self.theta_row(i);
            push_row(&mut at, &mut b, &(-&tr * soc.p), soc.rhs + soc.p * problem.theta0);
            let offset = &soc.xi_d - &soc.grad_xi_d * soc.theta_hat;
            let resid0 = &soc.chol_upper * (&f[i - 1] - offset - &soc.grad_xi_d * problem.theta0);
            let lg = &soc.chol_upper * &soc.grad_xi_d;
            for r in 0..nx {
                let mut coeff = DVector::zeros(nz);
                for c in 0..nx {
                    coeff -= self.xi_row(i, c) * soc.chol_upper[(r, c)];
                }
                coeff += &tr * lg[r];
                push_row(&mut at, &mut b, &coeff, resid0[r]);
            }
            cones.push(Cone::Soc(nx + 1));
        }
        at.rows = b.len();
        (at, b, cones)
    }
}

/// Builds and solves the condensed QP with Clarabel.
pub fn solve_condensed(problem: &MpcProblem, settings: &SolverSettings) -> CondensedSolution {
    let qp = condense(problem);
    let r = solve_conic(&qp, settings);
    let n = problem.horizon();
    let nu = problem.model.nu();
    let w = nu + 1;
    let plan = Plan {
        u: (0..n).map(|i| Vector::from_column_slice(&r.x[w * i..w * i + nu])).collect(),
        v: (0..n).map(|i| r.x[w * i + nu]).collect(),
    };
    CondensedSolution { plan, objective: qp.objective(&r.x), status: r.status, qp, x: r.x, z: r.z }
}
