//! A proof of a QCQP's (20) infeasibility from the iterations' own multipliers: on an infeasible
//! problem they grow along a Farkas direction, and once completed on the dynamics rows they are
//! checked from the data alone by [`crate::qp::kkt::farkas_certificate`].

use super::cone::SocSlack;
use super::newton::{Slack, StageBounds};
use super::{complete_duals_homogeneous, MpcProblem};

/// Multipliers above this many times the problem's dual scale (1 + max |q_i|) are tested as a
/// certificate, and again at each tenfold growth: a QCQP's optimal multipliers are of the size of
/// its gradients. On the binding run's first QCQP with (20)'s bound moved above the reach bound
/// they grow slowly for ~35 iterations, then tenfold an iteration, and certify at iteration
/// 41-43 (39-42 when tested from 10 times the scale: the Farkas direction forms only as they
/// diverge; 64-100 when tested only after the iterations fail).
pub(super) const PROBE_FACTOR: f64 = 1e3;

/// The largest multiplier of the bounds and of the cone.
pub(super) fn largest_multiplier(slacks: &[Slack], cone: &SocSlack) -> f64 {
    slacks.iter().map(|s| s.z.abs()).chain(cone.unscaled_multipliers().map(f64::abs)).fold(0.0, f64::max)
}

/// Whether the multipliers of `slacks` (the bounds') and of `cone`, in `to_sparse`'s rows with
/// the dynamics rows' completed so that Aᵀz vanishes on ξ and θ ([`complete_duals_homogeneous`]),
/// pass [`crate::qp::kkt::farkas_certificate`] over the problem's variable box. It allocates (the
/// staged QP is built, once): it runs only where multipliers diverge or the iterations failed.
pub(super) fn certifies_infeasibility(
    problem: &MpcProblem,
    bounds: &StageBounds,
    slacks: &[Slack],
    cone: &SocSlack,
) -> bool {
    let mut z = Vec::new();
    bounds.multipliers_into(slacks, problem.horizon(), Some(cone), &mut z);
    if !z.iter().all(|v| v.is_finite()) {
        return false;
    }
    let qp = problem.to_sparse();
    let z = complete_duals_homogeneous(problem, &qp, &z, bounds.rows);
    crate::qp::kkt::farkas_certificate(&qp, &z, &problem.variable_box()).is_some()
}
