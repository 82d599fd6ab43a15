//! The interior-point method shared by both Newton-system structures: bounds with their slacks and
//! multipliers, the warm start, and the Mehrotra predictor-corrector loop. The structure-specific
//! half (the stage states, the Riccati factorisation and solve, the dual residual) is the
//! [`Newton`] trait.

use super::super::{MpcProblem, QpStatus, SolverSettings};
use super::cone::SocSlack;
use super::polish;

/// μ must fall to `MU_FACTOR · tol`: 1e-1 keeps the first input within 5e-7 A of the condensed
/// QP (1e1 drifts to 7e-6 A for 4 % of speed).
pub(super) const MU_FACTOR: f64 = 1e-1;
/// In a QCQP (20) μ must fall to `MU_FACTOR_CONE · tol` only, the cone's gap being held by
/// `CONE_GAP_FACTOR`: at `MU_FACTOR` a QCQP whose cone had converged kept iterating for the bounds
/// and wandered off a good point (spec/performance.md, "The QCQP (20)").
pub(super) const MU_FACTOR_CONE: f64 = 1.0;
/// The corrector's centring target σμ is at least this times μ's target in a QP, and
/// `SIGMA_MU_FLOOR_CONE` times it in a QCQP: aimed below, z/s run away while the dual residual
/// sits at its rounding floor (spec/performance.md, "Steps").
const SIGMA_MU_FLOOR: f64 = 0.1;
const SIGMA_MU_FLOOR_CONE: f64 = 0.01;
/// Warm start: slacks and multipliers are floored at `FLOOR`, and every multiplier is raised so
/// that `s z ≥ MU_WARM`, so that the start is centred (spec/performance.md, "Warm start").
const FLOOR: f64 = 1e-4;
const MU_WARM: f64 = 6e-4;
/// The cone's own duality gap must fall to `CONE_GAP_FACTOR · tol`: near (20)'s optimum its NT
/// Hessian reaches 1e17 and the gap stalls just above tol, so 1 × tol was met by luck; 2 is the
/// least that keeps every QCQP of the binding run in the backend within 1e-6 A of Clarabel
/// (spec/performance.md, "The QCQP (20)").
pub(super) const CONE_GAP_FACTOR: f64 = 2.0;
/// The fraction to the boundary is `1 − ETA_SLOPE·μ`, clamped to [0.99, 1 − 1e-6].
const ETA_SLOPE: f64 = 1e2;
/// The cone's fraction to the boundary is at most this: its distance to the boundary,
/// s₀ − ‖s₁‖, is a difference of O(1) numbers, and a step to within 1e-6 of it leaves a
/// distance that rounding cannot resolve (the iterate then leaves the cone).
const CONE_ETA: f64 = 0.99;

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

/// Slacks of the rollout and multipliers for a start. On a warm start each multiplier is the
/// larger of the previous one shifted by `shift` stages and the previous one of the same stage,
/// and s z ≥ MU_WARM: the slack of an active bound is floored at `min(FLOOR, MU_WARM / z)`, every
/// multiplier at `max(FLOOR, MU_WARM / s)`. On a cold start s = max(slack, 1), z = 1.
///
/// Why the larger of the two: an active bound's multiplier moves with the horizon's end as much
/// as with time, and one started too small blocks the predictor at the bound (Δs = −s (1 + Δz/z),
/// α = 0.5 when z must double); one started too large does not (spec/performance.md, "Warm start").
pub(super) fn start<S: Newton + ?Sized>(sys: &S, bounds: &StageBounds, slacks: &mut [Slack], warm: bool, shift: usize) {
    let (n, nb) = (sys.stages(), bounds.each.len());
    for i in 0..n {
        let x = sys.x(i);
        let (list, range) = bounds.stage(i, n);
        let from = (i + shift).min(n - 1) * nb;
        for (r, bd) in list.iter().enumerate() {
            let k = range.start + r;
            let slack = bd.sigma * x[bd.j] - bd.b;
            // the last stage's own bounds (past `nb`) are not shifted
            let shifted = if r < nb { from + r } else { k };
            let z_prev = slacks[shifted].z.max(slacks[k].z);
            let b = &mut slacks[k];
            if warm {
                b.s = slack.max(FLOOR.min(MU_WARM / z_prev));
                b.z = z_prev.max(FLOOR).max(MU_WARM / b.s);
            } else {
                b.s = slack.max(1.0);
                b.z = 1.0;
            }
        }
    }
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
}

/// Mehrotra predictor-corrector iterations from the current point. `theta_scale` and
/// `dual_scale` make the primal and dual tolerances relative. With a `cone` (the contraction
/// constraint (20)), its NT-scaled terms join the bounds' (the cone has degree 1 in μ). A QP
/// tries the active-set polish ([`polish::TRIES`], `trial` its scratch) when μ first falls to
/// each try's threshold (or, for a try whose start threshold is higher, at the start); its
/// factorisations count against `max_iter`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn iterate<S: Newton>(
    sys: &mut S,
    bounds: &StageBounds,
    slacks: &mut [Slack],
    trial: &mut [Slack],
    mut cone: Option<&mut SocSlack>,
    settings: &SolverSettings,
    theta_scale: f64,
    dual_scale: f64,
) -> Ended {
    let n = sys.stages();
    let m = slacks.len() as f64 + f64::from(u8::from(cone.is_some()));
    let tol = settings.tol;
    let mu_factor = if cone.is_some() { MU_FACTOR_CONE } else { MU_FACTOR };
    let mut status = QpStatus::MaxIterations;
    let mut iterations = 0;
    let (mut tries, mut spent, mut polished, mut skipped) = (0, 0, None, 0);
    for it in 0..settings.max_iter {
        if it + spent >= settings.max_iter {
            break;
        }
        iterations = it + spent + 1;
        // residuals
        let mut rp_max: f64 = 0.0;
        let mut gap = 0.0;
        for i in 0..n {
            let x = sys.x(i);
            let (list, range) = bounds.stage(i, n);
            for (bd, b) in list.iter().zip(&mut slacks[range]) {
                b.rp = bd.sigma * x[bd.j] - bd.b - b.s;
                rp_max = rp_max.max(b.rp.abs());
                gap += b.s * b.z;
                b.inv_s = 1.0 / b.s;
                b.inv_z = 1.0 / b.z;
            }
        }
        // the cone's own gap sᵀz is held to `CONE_GAP_FACTOR`·tol by itself: within the average
        // μ it could keep (20) slack by ~1e-9, which moved the first input by up to 1.9e-6 A
        let mut cone_gap = 0.0;
        if let Some(c) = cone.as_deref_mut() {
            let (r, g) = c.residual(sys.x(c.stage));
            rp_max = rp_max.max(r);
            gap += g;
            cone_gap = g;
        }
        let mu = gap / m;
        if !(mu.is_finite() && rp_max.is_finite()) {
            status = QpStatus::NumericalError;
            break;
        }
        // the dual residual costs a backward pass: evaluate it only once the cheap tests pass
        if rp_max <= tol * theta_scale && mu <= tol * mu_factor && cone_gap <= CONE_GAP_FACTOR * tol {
            if let Some(c) = cone.as_deref_mut() {
                c.set_multiplier();
            }
            let rd = sys.dual_residual(bounds, slacks, cone.as_deref());
            if !rd.is_finite() {
                status = QpStatus::NumericalError;
                break;
            }
            if rd <= tol * dual_scale {
                status = QpStatus::Solved;
                iterations = it + spent;
                break;
            }
        }
        // the polish's factorisations count against the budget: what is left after this one
        let left = settings.max_iter - (it + spent);
        let at = |how: polish::PolishTry| if it == 0 && left > how.corrections + 1 { how.mu_start } else { how.mu };
        if cone.is_none() && tries < polish::TRIES.len() && mu <= at(polish::TRIES[tries]) {
            let mut how = polish::TRIES[tries];
            how.corrections = how.corrections.min(left - 1);
            how.creeping = how.creeping.min(left - 1 - how.corrections);
            tries += 1;
            let (tol_primal, tol_dual, tol_mu) = (tol * theta_scale, tol * dual_scale, tol * MU_FACTOR);
            let (done, used) =
                polish::polish(sys, bounds, slacks, trial, how, [tol_primal, tol_dual, tol_mu], &mut skipped);
            spent += used;
            if done {
                (status, iterations, polished) = (QpStatus::Solved, it + spent, Some(tries - 1));
                break;
            }
            if it + spent >= settings.max_iter {
                iterations = it + spent;
                break;
            }
        }
        // one factorisation per iteration serves predictor and corrector
        if let Some(c) = cone.as_deref_mut() {
            if !c.scale_and_hessian() {
                status = QpStatus::NumericalError;
                break;
            }
        }
        if !sys.factor(bounds, slacks, cone.as_deref()) {
            status = QpStatus::NumericalError;
            break;
        }
        // predictor (affine): r_c = s∘z
        for b in slacks.iter_mut() {
            b.rc = b.s * b.z;
        }
        if let Some(c) = cone.as_deref_mut() {
            c.predictor_rc();
        }
        newton_step(sys, bounds, slacks, cone.as_deref_mut());
        let (pa, da) = step_lengths(slacks, 1.0, cone.as_deref().map(|c| c.step_length(1.0)));
        let mut gap_aff: f64 = slacks.iter().map(|b| (b.s + pa * b.ds) * (b.z + da * b.dz)).sum();
        gap_aff += cone.as_deref().map_or(0.0, |c| c.gap_at(pa));
        // Mehrotra's centring, but never aimed far below μ's target: past it, the
        // iterations only drive z/s towards 1e22-1e26 while the dual residual sits at its
        // rounding floor, until a pivot fails (the horizon sweep at N = 100 handed two steps to
        // Clarabel so), and a QCQP's cone stalls there (spec/performance.md, "Steps")
        let sigma = (gap_aff / gap).powi(3).clamp(0.0, 1.0);
        let floor = if cone.is_some() { SIGMA_MU_FLOOR_CONE } else { SIGMA_MU_FLOOR };
        let sigma = sigma.max(floor * tol * MU_FACTOR / mu);
        // corrector: r_c = s∘z + Δs_aff∘Δz_aff − σμ
        for b in slacks.iter_mut() {
            b.rc = b.s * b.z + b.ds * b.dz - sigma * mu;
        }
        if let Some(c) = cone.as_deref_mut() {
            c.corrector_rc(sigma * mu);
        }
        newton_step(sys, bounds, slacks, cone.as_deref_mut());
        // fraction to the boundary: 0.99 far from the optimum, closer to 1 as μ → 0, so that
        // the last iterations are not held to a 100-fold reduction of μ each; and closer to 1
        // when the predictor would cut the gap by more than 100 (to within that factor of the
        // boundary: 211 of 1 564 steps of both Table III runs take 2 iterations instead of 3)
        let by_mu = (1.0 - ETA_SLOPE * mu).clamp(0.99, 1.0 - 1e-6);
        let by_predictor = (1.0 - gap_aff / gap).clamp(0.99, 1.0 - 1e-6);
        let eta = by_mu.max(by_predictor);
        let (mut pa, mut da) = step_lengths(slacks, eta, cone.as_deref().map(|c| c.step_length(eta.min(CONE_ETA))));
        if let Some(c) = cone.as_deref() {
            // rounding can still put the cone's iterate on its boundary: shorten the step
            let mut tries = 0;
            while !c.interior_after(pa) && tries < 30 {
                pa *= 0.5;
                tries += 1;
            }
            da = pa;
        }
        sys.advance(pa);
        for b in slacks.iter_mut() {
            b.s += pa * b.ds;
            b.z += da * b.dz;
        }
        if let Some(c) = cone.as_deref_mut() {
            c.advance(pa);
        }
    }
    Ended { status, iterations, polished, skipped }
}

/// The structure's solve, then Δs, Δz of every bound (and of the cone) from Δx.
#[inline(always)]
fn newton_step<S: Newton>(sys: &mut S, bounds: &StageBounds, slacks: &mut [Slack], mut cone: Option<&mut SocSlack>) {
    if let Some(c) = cone.as_deref_mut() {
        c.set_gradient();
    }
    sys.solve(bounds, slacks, cone.as_deref());
    let n = sys.stages();
    for i in 0..n {
        let dx = sys.dx(i);
        let (list, range) = bounds.stage(i, n);
        for (bd, b) in list.iter().zip(&mut slacks[range]) {
            b.ds = bd.sigma * dx[bd.j] + b.rp;
            b.dz = -(b.z * b.ds + b.rc) * b.inv_s;
        }
    }
    if let Some(c) = cone {
        let stage = c.stage;
        c.step(sys.dx(stage));
    }
}

/// The largest steps in (0, 1] keeping s ≥ (1 − fraction)·s (primal: x, w and s move by it) and
/// z ≥ (1 − fraction)·z (dual: z moves by it), each `fraction / max(−Δv/v)` with neither a
/// division nor a branch per bound (the branches on the sign of Δs and Δz were unpredictable),
/// over four running maxima to keep the dependency chains short. With the cone (20), whose
/// step `cone` is a single one for its s and z, one step for all: the smallest of the three.
///
/// Separate steps are sound here because the Newton step is computed from the current iterate
/// alone, the costates included (they are not iterates: the backward pass forms them), so a
/// primal and a dual point that moved by different amounts are as good a start as any. Both Table
/// III runs: mean iterations 4.20 → 4.06, max 17 → 13, steps of 10 or more 26 → 15.
#[inline(always)]
fn step_lengths(slacks: &[Slack], fraction: f64, cone: Option<f64>) -> (f64, f64) {
    let mut primal = [0.0f64; 4];
    let mut dual = [0.0f64; 4];
    let chunks = slacks.chunks_exact(4);
    let rest = chunks.remainder();
    for chunk in chunks {
        for ((p, d), b) in primal.iter_mut().zip(dual.iter_mut()).zip(chunk) {
            *p = p.max(-b.ds * b.inv_s);
            *d = d.max(-b.dz * b.inv_z);
        }
    }
    for b in rest {
        primal[0] = primal[0].max(-b.ds * b.inv_s);
        dual[0] = dual[0].max(-b.dz * b.inv_z);
    }
    let step = |w: [f64; 4]| {
        let worst = w[0].max(w[1]).max(w[2].max(w[3]));
        if worst <= fraction {
            1.0
        } else {
            fraction / worst
        }
    };
    let (p, d) = (step(primal), step(dual));
    match cone {
        Some(c) => {
            let a = p.min(d).min(c);
            (a, a)
        }
        None => (p, d),
    }
}
