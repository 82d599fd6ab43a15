//! The active-set polish of a QP iterate: guess which bounds are active, solve (14) with those
//! held as equalities and the others dropped (one Riccati factorisation, two solves), and accept
//! the result only if it passes every test the interior-point iterations end on. From the
//! shifted warm start the guess is right on most steps, so most QPs end there, without
//! iterating μ down to the tolerance (spec/performance.md, "The active-set polish").
//!
//! The held bounds enter as an augmented Lagrangian: `−ẑ r + ρ/2 r²` in r = σ x_j − b, with ẑ
//! the iterate's multiplier. For the QP that is a quadratic, so one Newton step minimises it; it
//! leaves r ≈ (ẑ − z*)/ρ, and a second solve with ẑ ← ẑ − ρ r (the factors unchanged) takes r to
//! rounding. The Newton systems read the bounds only through [`Slack`]'s Hessian and gradient
//! terms, so a trial array of slacks carries the polish into them: a held bound is the slack
//! `s = 1/ρ, z = 1` (Hessian ρ), with `r_p = r` and `r_c = (1 − ẑ)/ρ`, whose gradient is
//! `σ(ρ r − ẑ)` with no cancellation of ρ-sized terms (writing ρ as z instead lost ε·ρ in it);
//! a dropped bound is `z = 0`, no term at all.
//!
//! The QCQP (20) is polished the same way with its cone held active, c(x) = s₀ − ‖s₁‖ = 0
//! ([`polish_qcqp`]). c is not linear, so each round is a step of sequential quadratic
//! programming: c linearised at the current point, its curvature weighted by the last
//! multiplier, the subproblem solved as above, the point moved to its solution; two rounds on
//! most QCQPs of the binding run, against eight interior-point iterations (spec/performance.md,
//! "The QCQP (20)"). Its held bounds and cone take a penalty of their own ([`RHO_QCQP`]).

use super::super::{past, QpStatus, SolverSettings};
use super::cone::SocSlack;
use super::newton::{Ended, Newton, Slack, StageBounds, CONE_GAP_FACTOR, MU_FACTOR_CONE};
use std::time::Instant;

/// The penalty on a held bound: at 1e8 the two solves left r at ~1e-11 (J 2e-7 below the
/// optimum, the bounds violated on 49 stages); at 1e12 the rounding of the Riccati recursion put
/// the dual residual over its tolerance on 94 % of the tries (spec/performance.md, "The active-set polish").
const RHO: f64 = 1e10;

/// When a polish is tried, and how it guesses.
#[derive(Debug, Clone, Copy)]
pub(super) struct PolishTry {
    /// Tried at the first iteration whose μ is at most this,
    pub mu: f64,
    /// or at the start, at a μ up to this, when the budget left covers its corrections and one
    /// iteration more: with less, a failed try would spend the budget, and a capped run would
    /// start each step from the same unprogressed iterate.
    pub mu_start: f64,
    /// A bound is guessed active when z > `ratio` · s.
    pub ratio: f64,
    /// Corrections of a wrong guess (primal-dual active set: release the bounds whose
    /// multiplier came out negative, hold those the solution violates), each one more
    /// factorisation.
    pub corrections: u32,
    /// Further corrections, each allowed only while the last one changed at most
    /// [`CREEP_CHANGES`] bounds: the end of a block of active bounds moving a stage or two a round.
    pub creeping: u32,
    /// A step budget's deadline: no round starts after it.
    pub deadline: Option<Instant>,
}

/// The most bounds a correction may change for the next to be one of [`PolishTry::creeping`].
const CREEP_CHANGES: u32 = 2;

/// The two tries (spec/performance.md, "The active-set polish"). The first is at
/// a warm start, where the floors of [`super::ipm::start`] leave an active bound at s ≤ 1e-4 with
/// its previous multiplier (z/s ≥ 6e4) and an inactive one at s z = 6e-4 (z/s > 1e4 only if
/// s < 2.4e-4), so z > 1e4 s is the shifted plan's active set. Its start threshold takes every
/// warm start (μ ≤ 4.8e-3 on both Table III runs and the binding run: a kept multiplier on a bound
/// whose slack grew adds up to ~0.8 to the sum) and no cold one (μ ≥ 1); at 1e-3 alone, 430 of
/// 2 343 warm starts iterated first, up to 10 iterations with μ rising to ~1 on the QPs after a
/// QCQP step. It creeps on for up to 4 more rounds: the longest creeps of both Table III runs end in
/// 6-8 rounds, against 5 rounds, 2-11 iterations and a second try of 1-3 before. The second try
/// is near the end of the iterations, where s z ≈ μ ≤ 1e-5 makes z > 100 s mean s < 3e-4.
pub(super) const TRIES: [PolishTry; 2] = [
    PolishTry { mu: 1e-3, mu_start: 0.1, ratio: 1e4, corrections: 4, creeping: 4, deadline: None },
    PolishTry { mu: 1e-5, mu_start: 1e-5, ratio: 1e2, corrections: 2, creeping: 0, deadline: None },
];

/// One try from the current iterate; `trial` is scratch of the slacks' length. On success the
/// iterate moves to the polished point (bounds' slacks and multipliers included) and the result is
/// true; otherwise the iterate is as it was (up to the rounding of moving back). Returns it with
/// the number of factorisations spent; `tols` are the primal, dual and μ tolerances, `skipped`
/// counts the rounds that skip their second solve ([`WRONG_BY`]).
// inlined into each structure's run, so that the AVX2 build's polish is built for AVX2 too
#[inline(always)]
pub(super) fn polish<S: Newton>(
    sys: &mut S,
    bounds: &StageBounds,
    slacks: &mut [Slack],
    trial: &mut [Slack],
    how: PolishTry,
    [tol_primal, tol_dual, tol_mu]: [f64; 3],
    skipped: &mut u32,
) -> (bool, u32) {
    guess(slacks, trial, how.ratio);
    let mut changes = 0;
    for round in 0..=how.corrections + how.creeping {
        // a correction of more bounds than there are stages is a guess of another plan, on which
        // the corrections cycle (k = 701 of (10, 10): 98 changes, then 4-61 a round for 12 more
        // rounds); the iterations get there in 6
        let creeping = round > how.corrections;
        if round > 0 && (changes > sys.stages() as u32 || creeping && changes > CREEP_CHANGES || past(how.deadline)) {
            return (false, round);
        }
        hold_guess(sys, bounds, trial, RHO);
        if !sys.factor(bounds, trial, None) {
            return (false, round + 1);
        }
        sys.solve(bounds, trial, None);
        // the multipliers' update, then the same factors again, unless a corrected guess is
        // still clearly wrong: then it is corrected again from this solve (not tested in the
        // first round, whose guess is right on most steps)
        if round == 0 {
            update_multipliers::<false, _>(sys, bounds, trial, 0.0, RHO);
        } else if update_multipliers::<true, _>(sys, bounds, trial, WRONG_BY * tol_dual, RHO) {
            changes = correct_guess(sys, bounds, trial, tol_primal);
            *skipped += 1;
            continue;
        }
        sys.solve(bounds, trial, None);
        let (right, gap, changed) = check_guess(sys, bounds, trial, tol_primal, tol_dual, RHO);
        // a wrong guess is corrected; a right one whose gap is over μ's target goes round again
        // with the multipliers just updated (a further augmented-Lagrangian step: returning
        // instead handed a half-circle QP of the corpus to Clarabel before the path was lost)
        changes = changed;
        let tol_gap = tol_mu * trial.len() as f64;
        if !right || gap > tol_gap {
            continue;
        }
        sys.advance(1.0);
        let rd = sys.dual_residual(bounds, trial, None);
        if rd <= tol_dual {
            accept(slacks, trial);
            return (true, round + 1);
        }
        // the step's rounding, amplified by ρ, can leave the dual residual over its tolerance on
        // a right guess: one more solve from the new point, with the same factors (iterative
        // refinement), takes it from ~1e-5 to ~1e-10 (spec/performance.md, "The active-set polish")
        sys.advance(-1.0);
        if changed == 0 && rd.is_finite() {
            sys.keep();
            sys.advance(1.0);
            if refine(sys, bounds, trial, tol_primal, tol_dual, tol_gap) {
                accept(slacks, trial);
                return (true, round + 1);
            }
            sys.back();
        }
        return (false, round + 1);
    }
    (false, how.corrections + how.creeping + 1)
}

/// One solve from the current point with the factors of the guess and the multipliers of its last
/// solve, then the tests of [`polish`] at the point it reaches (left there if they pass).
fn refine<S: Newton>(
    sys: &mut S,
    bounds: &StageBounds,
    trial: &mut [Slack],
    tol_primal: f64,
    tol_dual: f64,
    tol_gap: f64,
) -> bool {
    hold_guess(sys, bounds, trial, RHO);
    sys.solve(bounds, trial, None);
    let (right, gap, changed) = check_guess(sys, bounds, trial, tol_primal, tol_dual, RHO);
    if !right || changed > 0 || gap > tol_gap {
        return false;
    }
    sys.advance(1.0);
    sys.dual_residual(bounds, trial, None) <= tol_dual
}

/// The guess: a bound is held when z > `ratio` · s. `ds` marks a held bound and `dz` carries its
/// multiplier estimate ẑ (the trial array is the polish's own; the Newton systems read only s, z,
/// r_p, r_c and 1/s).
fn guess(slacks: &[Slack], trial: &mut [Slack], ratio: f64) {
    for (b, t) in slacks.iter().zip(trial.iter_mut()) {
        t.ds = if b.z > ratio * b.s { 1.0 } else { 0.0 };
        t.dz = b.z;
    }
}

/// The trial slacks of the guess at the current point: a held bound is `s = 1/ρ, z = 1` with
/// `r_p = r`, `r_c = (1 − ẑ)/ρ`; a dropped one has no term.
fn hold_guess<S: Newton>(sys: &S, bounds: &StageBounds, trial: &mut [Slack], rho: f64) {
    let n = sys.stages();
    for i in 0..n {
        let x = sys.x(i);
        let (list, range) = bounds.stage(i, n);
        for (bd, t) in list.iter().zip(&mut trial[range]) {
            let held = t.ds > 0.0;
            t.rp = if held { bd.sigma * x[bd.j] - bd.b } else { 0.0 };
            t.rc = if held { (1.0 - t.dz) / rho } else { 0.0 };
            t.z = if held { 1.0 } else { 0.0 };
            t.inv_s = if held { rho } else { 1.0 };
        }
    }
}

/// A guess is clearly wrong after its first solve when a held bound's updated multiplier ẑ − ρ r
/// is below minus `WRONG_BY` times the dual tolerance. The second solve moves z by ρ r: on the
/// 2 611 rounds of both Table III runs and the binding run whose guess was right, by less than 100
/// times the dual tolerance, so it would not change the decision, and skipping it saves one solve
/// of the three per wrong round. Only the multipliers are tested (the held
/// bounds' r is computed anyway): testing the dropped bounds' violations too read every bound's
/// state on the rounds whose guess is right, 3 k instructions more on the steps of two rounds,
/// and saved less on the tail (spec/performance.md, "The active-set polish").
const WRONG_BY: f64 = 1e4;

/// The held bounds' multipliers after a solve, ẑ ← ẑ − ρ r, for the next solve with the same
/// factors. With `TEST`, returns whether the guess is clearly wrong (an updated multiplier below
/// −`dual`, [`WRONG_BY`]); without, false.
fn update_multipliers<const TEST: bool, S: Newton>(
    sys: &S,
    bounds: &StageBounds,
    trial: &mut [Slack],
    dual: f64,
    rho: f64,
) -> bool {
    let mut wrong = false;
    each_bound(sys, bounds, trial, |r, t| {
        if t.ds > 0.0 {
            t.dz -= rho * r;
            t.rc = (1.0 - t.dz) / rho;
            wrong |= TEST && t.dz < -dual;
        }
    });
    wrong
}

/// The correction of a clearly wrong guess from its first solve, as [`check_guess`] corrects one
/// ([`update_multipliers`] has already taken the held bounds' multipliers to ẑ − ρ r): release
/// the held bounds whose multiplier is negative, hold the dropped ones violated. Returns how many
/// bounds it changed.
fn correct_guess<S: Newton>(sys: &S, bounds: &StageBounds, trial: &mut [Slack], tol_primal: f64) -> u32 {
    let mut changed = 0;
    each_bound(sys, bounds, trial, |r, t| {
        if t.ds > 0.0 {
            if t.dz < 0.0 {
                t.ds = 0.0;
                changed += 1;
            }
        } else if r < -tol_primal {
            t.ds = 1.0;
            t.dz = 0.0;
            changed += 1;
        }
    });
    changed
}

/// The tests of the iterations' end on the bounds at the step's end, primal feasibility and the
/// held bounds' dual feasibility, and the correction of a wrong guess for the next round (release
/// the bounds whose multiplier came out negative, hold those violated). Leaves each trial slack's
/// s and z at the step's end; returns whether the guess was right, the bounds' gap, and how many
/// bounds the correction changed (a held bound's multiplier within the tolerance below 0 releases
/// it in a right guess too).
fn check_guess<S: Newton>(
    sys: &S,
    bounds: &StageBounds,
    trial: &mut [Slack],
    tol_primal: f64,
    tol_dual: f64,
    rho: f64,
) -> (bool, f64, u32) {
    let mut right = true;
    let mut gap = 0.0;
    let mut changed = 0;
    each_bound(sys, bounds, trial, |r, t| {
        if t.ds > 0.0 {
            let z = t.dz - rho * r;
            right &= z >= -tol_dual && r.abs() <= tol_primal;
            gap += z.max(0.0) * r.max(0.0);
            t.z = z.max(0.0);
            if z < 0.0 {
                t.ds = 0.0;
                changed += 1;
            }
            t.dz = z;
        } else {
            right &= r >= -tol_primal;
            t.z = 0.0;
            if r < -tol_primal {
                t.ds = 1.0;
                t.dz = 0.0;
                changed += 1;
            }
        }
        t.s = r.max(0.0);
    });
    (right, gap, changed)
}

/// The polished point's bounds: each slack and multiplier from the trial's.
fn accept(slacks: &mut [Slack], trial: &[Slack]) {
    for (b, t) in slacks.iter_mut().zip(trial) {
        b.s = t.s;
        b.z = t.z;
    }
}

/// `f(r, trial slack)` for every bound, with r = σ(x + Δx)_j − b at the step's end.
#[inline(always)]
fn each_bound<S: Newton>(sys: &S, bounds: &StageBounds, trial: &mut [Slack], mut f: impl FnMut(f64, &mut Slack)) {
    let n = sys.stages();
    for i in 0..n {
        let (x, dx) = (sys.x(i), sys.dx(i));
        let (list, range) = bounds.stage(i, n);
        for (bd, t) in list.iter().zip(&mut trial[range]) {
            // σx − b first, exact where x is near its bound (Sterbenz): rounding x + Δx first
            // put ρ·ulp(b), ~2e-6 at b = 1, into a held bound's multiplier ẑ − ρr
            f((bd.sigma * x[bd.j] - bd.b) + bd.sigma * dx[bd.j], t);
        }
    }
}

/// A QCQP's polish round skips its second solve on a clearly wrong guess ([`WRONG_BY`]) only while
/// the cone is this far from active, |c| > `FAR_C`, at the round's start.
const FAR_C: f64 = 1e-3;

/// The penalty on the held cone (20) and on the held bounds in a QCQP's polish, in place of
/// [`RHO`]. Near the slot's end the cone binds while most inputs sit on their bounds, and the
/// multipliers' updates (ẑ − ρr, ν − ρ(c + ∇cᵀΔ)) then contract their error only by 1/(1 + ρλ)
/// a solve, λ ≈ 1e-10 the smallest eigenvalue of the held set's dual Hessian: at 1e10 by 0.5 a
/// round, so that a polish from the previous QCQP ran out of its 10 rounds with ν 2 % short and
/// the dual residual 1e4 times its tolerance (k = 1074-1079 of `slot (20)`); at 1e11 by 0.05-0.1.
/// The slot's factorisations, with the one-sided cone gap below and no chord rounds: 4314 at
/// 3e10, 4264 at 1e11, 4238 at 3e11, 4240 at 1e12 (the longest step 24-28); the QP's polish keeps
/// [`RHO`], whose 1e12 failed its dual residual (spec/performance.md, "The QCQP (20)").
const RHO_QCQP: f64 = 3e11;

/// The polish of a QCQP (20) from the current iterate (the previous step's QCQP shifted, or the
/// QP's solution): the bounds guessed as in [`polish`]
/// (`ratio`), the cone held active, c(x) = s₀ − ‖s₁‖ = 0 ([`SocSlack::hold`]). c is not linear, so
/// this is sequential quadratic programming: each round linearises c at the current point (with
/// its curvature weighted by the last multiplier ν), solves the subproblem as the QP polish does
/// (one factorisation, two solves, the multipliers updated between), corrects the bounds' guess
/// and moves to the subproblem's solution; it ends when the point passes the tests the QCQP's
/// iterations end on. `nu` is the start's multiplier of c (the previous QCQP's, or 0). The
/// iterate is left where the rounds took it whether or not they succeed (the caller restores its
/// copy on failure); the cone's s and z are the polished point's on success. Returns it with the
/// rounds spent (one factorisation each); `skipped` counts the rounds that skip their second
/// solve ([`FAR_C`]). Every round refactors: a chord round (the last factors kept once the guess
/// was stable and |c| ≤ 1e-6) weighted the cone's curvature by a stale ν and converged linearly,
/// and the slot's factorisations fell from 5074 to 4592 without it (spec/performance.md, "The
/// QCQP (20)").
#[allow(clippy::too_many_arguments)]
pub(super) fn polish_qcqp<S: Newton>(
    sys: &mut S,
    bounds: &StageBounds,
    slacks: &mut [Slack],
    trial: &mut [Slack],
    cone: &mut SocSlack,
    mut nu: f64,
    ratio: f64,
    rounds: u32,
    tol: QcqpTolerances,
    skipped: &mut u32,
) -> (bool, u32) {
    let stage = cone.stage;
    guess(slacks, trial, ratio);
    for round in 0..rounds {
        hold_guess(sys, bounds, trial, RHO_QCQP);
        if round > 0 && past(tol.deadline) {
            return (false, round);
        }
        let Some(c) = cone.hold(sys.x(stage), nu.max(0.0), RHO_QCQP) else { return (false, round) };
        if !sys.factor(bounds, trial, Some(cone)) {
            return (false, round + 1);
        }
        sys.solve(bounds, trial, Some(cone));
        let far = c.abs() > FAR_C;
        let wrong = if far {
            update_multipliers::<true, _>(sys, bounds, trial, WRONG_BY * tol.dual, RHO_QCQP)
        } else {
            update_multipliers::<false, _>(sys, bounds, trial, 0.0, RHO_QCQP)
        };
        nu -= RHO_QCQP * cone.held_after(c, sys.dx(stage));
        if wrong {
            // corrected from this solve, and the point moved to it (a new linearisation next)
            correct_guess(sys, bounds, trial, tol.primal);
            *skipped += 1;
            if nu < 0.0 {
                return (false, round + 1);
            }
            sys.advance(1.0);
            continue;
        }
        cone.set_hold_gradient(c, nu, RHO_QCQP);
        sys.solve(bounds, trial, Some(cone));
        nu -= RHO_QCQP * cone.held_after(c, sys.dx(stage));
        if nu < 0.0 {
            // the cone released: the solution would be the QP's, which violates (20); a wrong
            // linearisation, left to the iterations
            return (false, round + 1);
        }
        let (mut right, gap, _) = check_guess(sys, bounds, trial, tol.primal, tol.dual, RHO_QCQP);
        sys.advance(1.0);
        // the tests at the new point, where c is evaluated, not linearised
        let c = cone.set_held(sys.x(stage), nu);
        if !c.is_finite() {
            return (false, round + 1);
        }
        right &= c.abs() <= tol.primal;
        // the cone's gap on its slack side only, as the bounds' (z·max(r, 0)): a cone violated
        // within the primal tolerance is a primal residual, as the iterations' r_p is
        if !right || gap > tol.mu * trial.len() as f64 || nu * c.max(0.0) > tol.cone_gap {
            continue;
        }
        let rd = sys.dual_residual(bounds, trial, Some(cone));
        if rd.is_nan() || rd > tol.dual {
            continue;
        }
        accept(slacks, trial);
        return (true, round + 1);
    }
    (false, rounds)
}

/// Rounds (factorisations) the polish of a QCQP (20) may take ([`hold`]): over the 12 starts of
/// `examples/qcqp_iterations` it took a median of 2 and at most 8, from the QP's solution on the
/// first QCQP of a block, against 22-26 iterations there (spec/performance.md, "The QCQP (20)").
const QCQP_ROUNDS: u32 = 10;

/// The polish of a QCQP (20) from the current iterate (the previous step's QCQP shifted, or the
/// QP's solution; [`polish_qcqp`]), held to the tests the QCQP's iterations end on; `nu` is the start's
/// multiplier of the cone. Ends `Solved`, or `MaxIterations` with the iterate moved (the caller
/// restores it).
#[allow(clippy::too_many_arguments)]
pub(super) fn hold<S: Newton>(
    sys: &mut S,
    bounds: &StageBounds,
    slacks: &mut [Slack],
    trial: &mut [Slack],
    cone: &mut SocSlack,
    nu: f64,
    settings: &SolverSettings,
    deadline: Option<Instant>,
    theta_scale: f64,
    dual_scale: f64,
) -> Ended {
    let tols = QcqpTolerances::of(settings.tol, theta_scale, dual_scale, deadline);
    let rounds = QCQP_ROUNDS.min(settings.max_iter);
    let ratio = TRIES[0].ratio;
    let mut skipped = 0;
    let (done, iterations) = polish_qcqp(sys, bounds, slacks, trial, cone, nu, ratio, rounds, tols, &mut skipped);
    let status = if done {
        QpStatus::Solved
    } else if past(deadline) {
        QpStatus::OverBudget
    } else {
        QpStatus::MaxIterations
    };
    Ended { status, iterations, polished: None, skipped, near: None, cone_polished: false }
}

/// The tests a QCQP's polish ends on, those of the iterations.
#[derive(Debug, Clone, Copy)]
pub(super) struct QcqpTolerances {
    pub primal: f64,
    pub dual: f64,
    /// On the bounds' mean complementarity.
    pub mu: f64,
    /// On the cone's gap νc.
    pub cone_gap: f64,
    /// A step budget's deadline: no round starts after it.
    pub deadline: Option<Instant>,
}

impl QcqpTolerances {
    /// The tests of the QCQP's iterations at tolerance `tol`: the primal residual relative to
    /// `theta_scale`, the dual one to `dual_scale`, μ to `MU_FACTOR_CONE`, the cone's gap to
    /// `CONE_GAP_FACTOR`.
    pub fn of(tol: f64, theta_scale: f64, dual_scale: f64, deadline: Option<Instant>) -> Self {
        QcqpTolerances {
            primal: tol * theta_scale,
            dual: tol * dual_scale,
            mu: tol * MU_FACTOR_CONE,
            cone_gap: CONE_GAP_FACTOR * tol,
            deadline,
        }
    }
}
