//! The active-set polish of a QP iterate: guess which bounds are active, solve (14) with those
//! held as equalities and the others dropped (one Riccati factorisation, two solves), and accept
//! the result only if it passes every test the interior-point iterations end on. From the
//! shifted warm start the guess is right on most steps, so most QPs end there, without
//! iterating μ down to the tolerance (spec/performance.md, item 29).
//!
//! The held bounds enter as an augmented Lagrangian: `−ẑ r + ρ/2 r²` in r = σ x_j − b, with ẑ
//! the iterate's multiplier. For the QP that is a quadratic, so one Newton step minimises it; it
//! leaves r ≈ (ẑ − z*)/ρ, and a second solve with ẑ ← ẑ − ρ r (the factors unchanged) takes r to
//! rounding. The Newton systems read the bounds only through [`Slack`]'s Hessian and gradient
//! terms, so a trial array of slacks carries the polish into them: a held bound is the slack
//! `s = 1/ρ, z = 1` (Hessian ρ), with `r_p = r` and `r_c = (1 − ẑ)/ρ`, whose gradient is
//! `σ(ρ r − ẑ)` with no cancellation of ρ-sized terms (writing ρ as z instead lost ε·ρ in it);
//! a dropped bound is `z = 0`, no term at all.

use super::ipm::{Newton, Slack, StageBounds};

/// The penalty on a held bound: at 1e8 the two solves left r at ~1e-11 (J 2e-7 below the
/// optimum, the bounds violated on 49 stages); at 1e12 the rounding of the Riccati recursion put
/// the dual residual over its tolerance on 94 % of the tries (spec/performance.md, item 29).
const RHO: f64 = 1e10;

/// When a polish is tried, and how it guesses.
#[derive(Debug, Clone, Copy)]
pub(super) struct PolishTry {
    /// Tried at the first iteration whose μ is at most this.
    pub mu: f64,
    /// A bound is guessed active when z > `ratio` · s.
    pub ratio: f64,
    /// Corrections of a wrong guess (primal-dual active set: release the bounds whose
    /// multiplier came out negative, hold those the solution violates), each one more
    /// factorisation.
    pub corrections: u32,
}

/// The two tries, chosen by the sweeps of spec/performance.md (item 29). The first is at the
/// warm start, where the floors of [`super::ipm::start`] leave an active bound at s ≤ 1e-4 with
/// its previous multiplier (z/s ≥ 6e4) and an inactive one at s z = 6e-4 (z/s > 1e4 only if
/// s < 2.4e-4), so z > 1e4 s is the shifted plan's active set. The second is near the end of
/// the iterations, where s z ≈ μ ≤ 1e-5 makes z > 100 s mean s < 3e-4.
pub(super) const TRIES: [PolishTry; 2] =
    [PolishTry { mu: 1e-3, ratio: 1e4, corrections: 4 }, PolishTry { mu: 1e-5, ratio: 1e2, corrections: 2 }];

/// One try from the current iterate; `trial` is scratch of the slacks' length. On success the
/// iterate moves to the polished point (bounds' slacks and multipliers included) and the result is
/// true; otherwise the iterate is as it was (up to the rounding of moving back). Returns it with
/// the number of factorisations spent.
#[allow(clippy::too_many_arguments)]
pub(super) fn polish<S: Newton>(
    sys: &mut S,
    bounds: &StageBounds,
    slacks: &mut [Slack],
    trial: &mut [Slack],
    how: PolishTry,
    tol_primal: f64,
    tol_dual: f64,
    tol_mu: f64,
) -> (bool, u32) {
    let n = sys.stages();
    // the guess: `ds` marks a held bound and `dz` carries its multiplier estimate ẑ (the trial
    // array is the polish's own; the Newton systems read only s, z, r_p, r_c and 1/s)
    for (b, t) in slacks.iter().zip(trial.iter_mut()) {
        t.ds = if b.z > how.ratio * b.s { 1.0 } else { 0.0 };
        t.dz = b.z;
    }
    for round in 0..=how.corrections {
        for i in 0..n {
            let x = sys.x(i);
            let (list, range) = bounds.stage(i, n);
            for (bd, t) in list.iter().zip(&mut trial[range]) {
                let held = t.ds > 0.0;
                t.rp = if held { bd.sigma * x[bd.j] - bd.b } else { 0.0 };
                t.rc = if held { (1.0 - t.dz) / RHO } else { 0.0 };
                t.z = if held { 1.0 } else { 0.0 };
                t.inv_s = if held { RHO } else { 1.0 };
            }
        }
        if !sys.factor(bounds, trial, None) {
            return (false, round + 1);
        }
        sys.solve(bounds, trial, None);
        // the multipliers' update, then the same factors again
        each_bound(sys, bounds, trial, |r, t| {
            if t.ds > 0.0 {
                t.dz -= RHO * r;
                t.rc = (1.0 - t.dz) / RHO;
            }
        });
        sys.solve(bounds, trial, None);
        // the tests of the iterations' end: primal feasibility, dual feasibility of the held
        // bounds; a wrong guess is corrected for the next round
        let mut right = true;
        let mut gap = 0.0;
        each_bound(sys, bounds, trial, |r, t| {
            if t.ds > 0.0 {
                let z = t.dz - RHO * r;
                right &= z >= -tol_dual && r.abs() <= tol_primal;
                gap += z.max(0.0) * r.max(0.0);
                t.z = z.max(0.0);
                if z < 0.0 {
                    t.ds = 0.0;
                }
                t.dz = z;
            } else {
                right &= r >= -tol_primal;
                t.z = 0.0;
                if r < -tol_primal {
                    t.ds = 1.0;
                    t.dz = 0.0;
                }
            }
            t.s = r.max(0.0);
        });
        // a wrong guess is corrected; a right one whose gap is over μ's target goes round again
        // with the multipliers just updated (a further augmented-Lagrangian step: returning
        // instead handed a half-circle QP of the corpus to Clarabel before the path was lost)
        if !right || gap > tol_mu * trial.len() as f64 {
            continue;
        }
        sys.advance(1.0);
        let rd = sys.dual_residual(bounds, trial, None);
        if rd.is_nan() || rd > tol_dual {
            sys.advance(-1.0);
            return (false, round + 1);
        }
        for (b, t) in slacks.iter_mut().zip(trial.iter()) {
            b.s = t.s;
            b.z = t.z;
        }
        return (true, round + 1);
    }
    (false, how.corrections + 1)
}

/// `f(r, trial slack)` for every bound, with r = σ(x + Δx)_j − b at the step's end.
#[inline(always)]
fn each_bound<S: Newton>(sys: &S, bounds: &StageBounds, trial: &mut [Slack], mut f: impl FnMut(f64, &mut Slack)) {
    let n = sys.stages();
    for i in 0..n {
        let (x, dx) = (sys.x(i), sys.dx(i));
        let (list, range) = bounds.stage(i, n);
        for (bd, t) in list.iter().zip(&mut trial[range]) {
            f(bd.sigma * (x[bd.j] + dx[bd.j]) - bd.b, t);
        }
    }
}
