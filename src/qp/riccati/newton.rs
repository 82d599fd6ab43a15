//! The vocabulary the interior-point loop ([`super::ipm`]) and the active-set polish
//! ([`super::polish`]) share, below both: the bounds and their slacks, the structure's Newton
//! system ([`Newton`]), how a solve ended, and the tolerances both end on.

use super::super::{MpcProblem, QpStatus};
use super::cone::SocSlack;

/// μ must fall to `MU_FACTOR · tol`: 1e-1 keeps the first input within 5e-7 A of the condensed
/// QP (1e1 drifts to 7e-6 A for 4 % of speed).
pub(super) const MU_FACTOR: f64 = 1e-1;
/// In a QCQP (20) μ must fall to `MU_FACTOR_CONE · tol` only, the cone's gap being held by
/// `CONE_GAP_FACTOR`: at `MU_FACTOR` a QCQP whose cone had converged kept iterating for the bounds
/// and wandered off a good point (spec/performance.md, "The QCQP (20)").
pub(super) const MU_FACTOR_CONE: f64 = 1.0;
/// The cone's own duality gap must fall to `CONE_GAP_FACTOR · tol`: near (20)'s optimum its NT
/// Hessian reaches 1e17 and the gap stalls just above tol, so 1 × tol was met by luck; 2 is the
/// least that keeps every QCQP of the binding run in the backend within 1e-6 A of Clarabel
/// (spec/performance.md, "The QCQP (20)").
pub(super) const CONE_GAP_FACTOR: f64 = 2.0;

/// Whether the bound θ ≥ θs of (10) is implied by the others on every stage of `problem`: θ
/// advances by the stage's v (θ_{i+1} = θ_i + v_{i+1} in the stage vectors, (4)), and v ≥ 0 is
/// a bound of every stage, so θ_i ≥ θ_0 over the horizon, and θ_0 ≥ θs makes it redundant.
pub(super) fn theta_start_implied(problem: &MpcProblem) -> bool {
    problem.theta0 >= problem.limits.theta_s
}

/// One bound `σ x[j] ≥ b` on a stage state (j a position in the structure's stage vector), and
/// its row among the stage's bound rows of [`crate::qp::MpcProblem::to_sparse`].
#[derive(Debug, Clone, Copy)]
pub(super) struct Bound {
    pub j: usize,
    pub sigma: f64,
    pub b: f64,
    pub row: usize,
}

/// The bounds of (10) that the iterations keep, per stage: `each` on every stage but the last,
/// `last` (the same, then θ ≤ 0) on the last; their slacks are stage-major. Since θ advances by
/// v ≥ 0 over the horizon, θ ≤ 0 on the last stage implies it on the others, and θ ≥ θs is
/// implied everywhere from θ_0 ≥ θs ([`theta_start_implied`]; else it stays on every stage):
/// the feasible set, and so the optimum, is that of (10), and the multipliers of the bounds left
/// out are reported as 0 in their rows. Kept in, θ ≥ θs's slack θ_i − θs (up to the path's
/// length) times the start's multiplier floor made up most of the starting μ, and θ ≤ 0 and
/// v ≥ 0, both active on the stages past the path's end, made those steps degenerate
/// (spec/performance.md, "Layout").
#[derive(Debug, Clone, Default)]
pub(super) struct StageBounds {
    pub each: Vec<Bound>,
    pub last: Vec<Bound>,
    /// Bound rows per stage in `to_sparse`.
    pub rows: usize,
}

impl StageBounds {
    /// Loads the bounds of `problem` at the stage vector positions of its natural components:
    /// u_j at `u(j)`, v at `v`, θ at `theta`, ξ_j at `xi(j)`.
    pub fn load(
        &mut self,
        problem: &MpcProblem,
        u: impl Fn(usize) -> usize,
        v: usize,
        theta: usize,
        xi: impl Fn(usize) -> usize,
    ) {
        let l = &problem.limits;
        let each = &mut self.each;
        each.clear();
        // the bounds in `to_sparse`'s row order, each numbered by its row
        let mut row = 0;
        let mut next = |j: usize, sigma: f64, b: f64| {
            row += 1;
            Bound { j, sigma, b, row: row - 1 }
        };
        for j in 0..problem.u_prev.len() {
            each.push(next(u(j), -1.0, -l.u_upper[j]));
            each.push(next(u(j), 1.0, l.u_lower[j]));
        }
        each.push(next(v, -1.0, -l.v_max));
        each.push(next(v, 1.0, 0.0));
        // θ ≤ 0 is kept for the last stage only
        let theta_max = next(theta, -1.0, 0.0);
        let theta_min = next(theta, 1.0, l.theta_s);
        if !theta_start_implied(problem) {
            each.push(theta_min);
        }
        // `to_sparse` has rows only for the box's finite sides
        if let Some((lo, hi)) = &l.state_box {
            for j in 0..lo.len() {
                if hi[j].is_finite() {
                    each.push(next(xi(j), -1.0, -hi[j]));
                }
                if lo[j].is_finite() {
                    each.push(next(xi(j), 1.0, lo[j]));
                }
            }
        }
        self.rows = row;
        self.last.clone_from(&self.each);
        self.last.push(theta_max);
    }

    /// Stage i's bounds (of N) and the range of their slacks.
    #[inline(always)]
    pub fn stage(&self, i: usize, n: usize) -> (&[Bound], std::ops::Range<usize>) {
        let list = if i + 1 == n { &self.last } else { &self.each };
        let start = i * self.each.len();
        (list, start..start + list.len())
    }

    /// The multipliers of `slacks` (N stages) in `to_sparse`'s bound rows, 0 in those of the
    /// bounds left out (implied), then the cone's, if there is one: `out` is overwritten.
    pub fn multipliers_into(&self, slacks: &[Slack], n: usize, cone: Option<&SocSlack>, out: &mut Vec<f64>) {
        out.clear();
        out.resize(n * self.rows, 0.0);
        for i in 0..n {
            let (list, range) = self.stage(i, n);
            for (bd, s) in list.iter().zip(&slacks[range]) {
                out[i * self.rows + bd.row] = s.z;
            }
        }
        if let Some(c) = cone {
            out.extend(c.unscaled_multipliers());
        }
    }

    /// The slacks of N stages.
    pub fn count(&self, n: usize) -> usize {
        n.saturating_sub(1) * self.each.len() + if n > 0 { self.last.len() } else { 0 }
    }
}

/// The interior-point quantities of one bound `σ x[j] − b = s ≥ 0` with multiplier z ≥ 0: the
/// iterate, its Newton step, the residuals r_p (primal) and r_c (complementarity), and 1/s, 1/z
/// (two divisions per bound and iteration instead of seven).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Slack {
    pub s: f64,
    pub z: f64,
    pub ds: f64,
    pub dz: f64,
    pub rp: f64,
    pub rc: f64,
    pub inv_s: f64,
    pub inv_z: f64,
}

impl Slack {
    /// The barrier's Hessian entry z/s on its state component.
    #[inline(always)]
    pub fn hessian(&self) -> f64 {
        self.z * self.inv_s
    }

    /// The bound's term in the right-hand side of the reduced Newton system (gradient of the
    /// Lagrangian with r_p and r_c eliminated).
    #[inline(always)]
    pub fn gradient(&self, bd: &Bound) -> f64 {
        bd.sigma * (-self.z + (self.z * self.rp + self.rc) * self.inv_s)
    }

    /// The bound's contribution −σz to the costate (dual residual).
    #[inline(always)]
    pub fn multiplier(&self, bd: &Bound) -> f64 {
        bd.sigma * self.z
    }
}

/// The larger of `a` and `b`, and NaN once either is: `f64::max` returns the other operand for a
/// NaN, so a residual's maximum over a non-finite iterate would read as small and pass the tests
/// the iterations end on (found by `faults.rs`: a NaN iterate polished as solved).
#[inline(always)]
pub(super) fn max_or_nan(a: f64, b: f64) -> f64 {
    if b > a || b.is_nan() {
        b
    } else {
        a
    }
}

/// The structure-dependent half of the method. Stage i (0-based) of the bounds is the state
/// x_{i+1}; the iterates satisfy the dynamics exactly (they start from a rollout and every Newton
/// step satisfies the same, linear, dynamics).
pub(super) trait Newton {
    /// x_0 (permuted as the structure's stage vector), and the rollout of the previous iterate's
    /// increments shifted by `shift` stages (or of w = 0 when `warm` is false).
    fn rollout(&mut self, x0: &[f64], warm: bool, shift: usize);
    /// 1 + max |q_i|: the scale of the dual tolerance.
    fn dual_scale(&self) -> f64;
    /// N.
    fn stages(&self) -> usize;
    /// The state x_{i+1} seen by the bounds of stage i.
    fn x(&self, i: usize) -> &[f64];
    /// Its Newton step Δx_{i+1}.
    fn dx(&self, i: usize) -> &[f64];
    /// Factorises the barrier-augmented Newton system (with the cone's Hessian term
    /// [`SocSlack::hessian`] at its stage, if any); false if a pivot fails.
    fn factor(&mut self, bounds: &StageBounds, slacks: &[Slack], cone: Option<&SocSlack>) -> bool;
    /// Solves it for the current r_p, r_c (and the cone's [`SocSlack::gradient`]), filling Δx and Δw.
    fn solve(&mut self, bounds: &StageBounds, slacks: &[Slack], cone: Option<&SocSlack>);
    /// ‖∇_w L‖∞ at the current iterate, with the costates of its backward pass (and the cone's
    /// [`SocSlack::multiplier`]).
    fn dual_residual(&mut self, bounds: &StageBounds, slacks: &[Slack], cone: Option<&SocSlack>) -> f64;
    /// x += a Δx, w += a Δw.
    fn advance(&mut self, a: f64);
    /// Copies the iterate (x, w) aside, for [`Newton::back`].
    fn keep(&mut self);
    /// Returns to the iterate last kept.
    fn back(&mut self);
}

/// How a run of the iterations ended.
#[derive(Debug, Clone, Copy)]
pub(super) struct Ended {
    pub status: QpStatus,
    /// Iterations plus the polish's factorisations (each costs about one iteration).
    pub iterations: u32,
    /// Which of the active-set polish's tries gave the solution, if one did.
    pub polished: Option<usize>,
    /// The polish's rounds that skipped their second solve on a clearly wrong guess.
    pub skipped: u32,
    /// Whether a QCQP's polish near the iterations' end gave the solution.
    pub cone_polished: bool,
    /// A QCQP's almost-solved point: the dual residual of the best one kept.
    pub near: Option<f64>,
}
