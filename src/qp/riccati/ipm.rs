//! The interior-point method shared by both Newton-system structures: bounds with their slacks and
//! multipliers, the warm start, and the Mehrotra predictor-corrector loop. The structure-specific
//! half (the stage states, the Riccati factorisation and solve, the dual residual) is the
//! [`Newton`] trait.

use super::super::{past, MpcProblem, QpStatus, SolverSettings};
use super::certificate;
use super::cone::SocSlack;
use super::newton::{max_or_nan, Ended, Newton, Slack, StageBounds, CONE_GAP_FACTOR, MU_FACTOR, MU_FACTOR_CONE};
use super::polish;
use std::time::Instant;

/// The corrector's centring target σμ is at least this times μ's target in a QP, and
/// `SIGMA_MU_FLOOR_CONE` times it in a QCQP: aimed below, z/s run away while the dual residual
/// sits at its rounding floor (spec/performance.md, "Steps").
const SIGMA_MU_FLOOR: f64 = 0.1;
const SIGMA_MU_FLOOR_CONE: f64 = 0.01;
/// Warm start: slacks and multipliers are floored at `FLOOR`, and every multiplier is raised so
/// that `s z ≥ MU_WARM`, so that the start is centred (spec/performance.md, "Warm start").
const FLOOR: f64 = 1e-4;
const MU_WARM: f64 = 6e-4;
/// The fraction to the boundary is `1 − ETA_SLOPE·μ`, clamped to [0.99, 1 − 1e-6].
const ETA_SLOPE: f64 = 1e2;
/// The cone's fraction to the boundary is at most this: its distance to the boundary,
/// s₀ − ‖s₁‖, is a difference of O(1) numbers, and a step to within 1e-6 of it leaves a
/// distance that rounding cannot resolve (the iterate then leaves the cone).
const CONE_ETA: f64 = 0.99;
/// A QCQP (20) whose iterations end without a solution, having passed a point that meets every
/// test but the dual residual's and that within this factor of its tolerance, ends on the best
/// such point as [`QpStatus::AlmostSolved`] (Clarabel's reduced tolerances are 1e4 times its full
/// ones). Near (20)'s optimum the cone's NT Hessian reaches 1e17, the Newton direction loses the
/// digits the dual residual needs and the steps shrink to 1e-11: on the 6-state slot's QCQP at
/// k = 1040 the residual stalls 1.2-460 times above tol while the primal residual, μ and the
/// cone's gap are met. 1e3 is 2.2 times the worst stall measured, and a tenth of Clarabel's
/// reduced-to-full ratio (spec/performance.md, "The QCQP (20)").
const REDUCED_DUAL_FACTOR: f64 = 1e3;
/// A QCQP's iterations try the polish of (20) once, when μ first falls to this (the QP's second
/// try's μ, [`polish::TRIES`]): there the iterate's active set is the solution's, and the polish's
/// rounds converge where the iterations stall at the cone's rounding floor. On `slot (20)` all 32
/// of its tries solve and no QCQP ends almost solved (102 factorisations on its longest step
/// without the try); the other thresholds measured are in spec/performance.md, "The QCQP (20)".
const CONE_POLISH_MU: f64 = 1e-5;
/// That try's rounds: the tries that solve on `slot (20)` take at most 5, and one that fails costs
/// all of them.
const CONE_POLISH_ROUNDS: u32 = 5;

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

/// Mehrotra predictor-corrector iterations from the current point. `theta_scale` and
/// `dual_scale` make the primal and dual tolerances relative. With a `cone` (the contraction
/// constraint (20)), its NT-scaled terms join the bounds' (the cone has degree 1 in μ). A QP
/// tries the active-set polish ([`polish::TRIES`], `trial` its scratch) when μ first falls to
/// each try's threshold (or, for a try whose start threshold is higher, at the start); its
/// factorisations count against `max_iter`. `kept` is the dual residual of an earlier run's
/// almost-solved point on the same QCQP, still in the kept copies (`sys`'s, `trial` and the
/// cone's): a run that does not solve ends there, unless it passed a better point. With
/// `cone_polish` a QCQP tries the polish of (20) once, when μ first falls to [`CONE_POLISH_MU`].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn iterate<S: Newton>(
    sys: &mut S,
    bounds: &StageBounds,
    slacks: &mut [Slack],
    trial: &mut [Slack],
    mut cone: Option<&mut SocSlack>,
    settings: &SolverSettings,
    deadline: Option<Instant>,
    [theta_scale, dual_scale]: [f64; 2],
    certify: Option<&MpcProblem>,
    kept: Option<f64>,
    cone_polish: bool,
) -> Ended {
    let m = slacks.len() as f64 + f64::from(u8::from(cone.is_some()));
    let mut probe_above = certificate::PROBE_FACTOR * dual_scale;
    let tol = settings.tol;
    let mu_factor = if cone.is_some() { MU_FACTOR_CONE } else { MU_FACTOR };
    let mut status = QpStatus::MaxIterations;
    let mut iterations = 0;
    let (mut tries, mut spent, mut polished, mut skipped) = (0, 0, None, 0);
    // the dual residual of the best point kept for `QpStatus::AlmostSolved`, an earlier run's
    // to begin with
    let mut near = kept;
    let (mut cone_polish_tried, mut cone_polished) = (!cone_polish, false);
    for it in 0..settings.max_iter {
        // what the last iteration's polish spent counts too
        iterations = it + spent;
        if iterations >= settings.max_iter {
            break;
        }
        if past(deadline) {
            status = QpStatus::OverBudget;
            break;
        }
        iterations += 1;
        let (rp_max, gap, cone_gap) = residuals(sys, bounds, slacks, cone.as_deref_mut());
        let mu = gap / m;
        // multipliers diverging: a QCQP's infeasibility, if they certify it
        if let (Some(problem), Some(c)) = (certify, cone.as_deref()) {
            let z = certificate::largest_multiplier(slacks, c);
            if z > probe_above {
                probe_above = 10.0 * z;
                if certificate::certifies_infeasibility(problem, bounds, slacks, c) {
                    status = QpStatus::Infeasible;
                    break;
                }
            }
        }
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
            // A QCQP's point that meets all but the dual residual, and that within the reduced
            // tolerance: kept (the polish, which uses `trial` and `keep`, is not tried in a QCQP)
            if let Some(c) = cone.as_deref_mut() {
                if rd <= REDUCED_DUAL_FACTOR * tol * dual_scale && near.map_or(true, |best| rd < best) {
                    sys.keep();
                    trial.copy_from_slice(slacks);
                    c.keep();
                    near = Some(rd);
                }
            }
        }
        // the polish's factorisations count against the budget: what is left after this one
        let left = settings.max_iter - (it + spent);
        let at = |how: polish::PolishTry| if it == 0 && left > how.corrections + 1 { how.mu_start } else { how.mu };
        if cone.is_none() && tries < polish::TRIES.len() && mu <= at(polish::TRIES[tries]) {
            let mut how = polish::TRIES[tries];
            how.deadline = deadline;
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
            if out_of_budget(it + spent, settings.max_iter, deadline, &mut status) {
                iterations = it + spent;
                break;
            }
        }
        if let Some(c) = cone.as_deref_mut() {
            // no try once an almost-solved point is kept: it is in the copies the try uses
            let ready = !cone_polish_tried && near.is_none() && mu <= CONE_POLISH_MU && left > 1;
            if ready && c.looks_active(polish::TRIES[1].ratio) {
                cone_polish_tried = true;
                let tols = polish::QcqpTolerances::of(tol, theta_scale, dual_scale, deadline);
                let rounds = CONE_POLISH_ROUNDS.min(left - 1);
                let (done, used) = polish_cone(sys, bounds, slacks, trial, c, rounds, tols, &mut skipped);
                spent += used;
                if done {
                    (status, iterations, cone_polished) = (QpStatus::Solved, it + spent, true);
                    break;
                }
                if out_of_budget(it + spent, settings.max_iter, deadline, &mut status) {
                    iterations = it + spent;
                    break;
                }
            }
        }
        if !mehrotra_step(sys, bounds, slacks, cone.as_deref_mut(), mu, gap, tol) {
            status = QpStatus::NumericalError;
            break;
        }
    }
    if let (Some(c), Some(_)) = (cone, near) {
        if !status.is_usable() {
            // the stall's best point, kept when it was met
            sys.back();
            slacks.copy_from_slice(trial);
            c.back();
            status = QpStatus::AlmostSolved;
        }
    }
    Ended { status, iterations, polished, skipped, near, cone_polished }
}

/// Whether a polish that did not solve left the iterations no budget, `total` factorisations in:
/// the cap `max_iter`, or the deadline passed (then `status` becomes `OverBudget`).
#[inline(always)]
fn out_of_budget(total: u32, max_iter: u32, deadline: Option<Instant>, status: &mut QpStatus) -> bool {
    let late = past(deadline);
    if late {
        *status = QpStatus::OverBudget;
    }
    late || total >= max_iter
}

/// The polish of a QCQP (20) from the iterations' current point, from the cone's own multiplier
/// ([`polish::polish_qcqp`]). A try that fails puts the point back (the structure's and the cone's
/// kept copies; the polish writes the bounds' slacks only on success, and neither their residuals
/// nor the cone's), so that the iterations go on as if it had not been tried (tested bit for bit).
/// Returns whether it solved, and the rounds.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn polish_cone<S: Newton>(
    sys: &mut S,
    bounds: &StageBounds,
    slacks: &mut [Slack],
    trial: &mut [Slack],
    cone: &mut SocSlack,
    rounds: u32,
    tols: polish::QcqpTolerances,
    skipped: &mut u32,
) -> (bool, u32) {
    sys.keep();
    cone.keep();
    let (nu, ratio) = (cone.z[0].max(0.0), polish::TRIES[1].ratio);
    let (done, used) = polish::polish_qcqp(sys, bounds, slacks, trial, cone, nu, ratio, rounds, tols, skipped);
    if !done {
        sys.back();
        cone.back();
    }
    (done, used)
}

/// The current point's primal residuals and gaps: max |r_p| over the bounds and the cone, the
/// total gap sᵀz, and the cone's own gap; also 1/s and 1/z of every bound, for the step. The
/// cone's gap is held to `CONE_GAP_FACTOR`·tol by itself: within the average μ it could keep (20)
/// slack by ~1e-9, which moved the first input by up to 1.9e-6 A.
#[inline(always)]
fn residuals<S: Newton>(
    sys: &S,
    bounds: &StageBounds,
    slacks: &mut [Slack],
    cone: Option<&mut SocSlack>,
) -> (f64, f64, f64) {
    let n = sys.stages();
    let mut rp_max: f64 = 0.0;
    let mut gap = 0.0;
    for i in 0..n {
        let x = sys.x(i);
        let (list, range) = bounds.stage(i, n);
        for (bd, b) in list.iter().zip(&mut slacks[range]) {
            b.rp = bd.sigma * x[bd.j] - bd.b - b.s;
            rp_max = max_or_nan(rp_max, b.rp.abs());
            gap += b.s * b.z;
            b.inv_s = 1.0 / b.s;
            b.inv_z = 1.0 / b.z;
        }
    }
    let mut cone_gap = 0.0;
    if let Some(c) = cone {
        let (r, g) = c.residual(sys.x(c.stage));
        rp_max = max_or_nan(rp_max, r);
        gap += g;
        cone_gap = g;
    }
    (rp_max, gap, cone_gap)
}

/// One Mehrotra predictor-corrector step from a point of gap `gap` (μ = `mu`): one factorisation
/// for both solves, the affine predictor, the centring, the corrector, the fraction to the
/// boundary, and the move. False when a factorisation (or the cone's scaling) fails.
#[inline(always)]
fn mehrotra_step<S: Newton>(
    sys: &mut S,
    bounds: &StageBounds,
    slacks: &mut [Slack],
    mut cone: Option<&mut SocSlack>,
    mu: f64,
    gap: f64,
    tol: f64,
) -> bool {
    // one factorisation per iteration serves predictor and corrector
    if let Some(c) = cone.as_deref_mut() {
        if !c.scale_and_hessian() {
            return false;
        }
    }
    if !sys.factor(bounds, slacks, cone.as_deref()) {
        return false;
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
    if let Some(c) = cone {
        c.advance(pa);
    }
    true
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
