//! Failures injected into the general structure's Newton steps (tests only): a failed pivot, a
//! non-finite dual residual or a non-finite iterate on chosen time steps, so that the safeguards
//! and fallbacks that no real run reaches are exercised through the whole backend (the polish's
//! and the iterations' exits, the QP's and the QCQP's fallbacks, the budget's "nothing to
//! Clarabel"). The tests run the 6-state slot (configs/slot_three_state_axes.toml).

use super::cone::SocSlack;
use super::newton::{Newton, Slack, StageBounds};

/// What goes wrong.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Fault {
    /// Every factorisation reports a failed pivot.
    Pivot,
    /// Every dual residual is NaN.
    DualResidual,
    /// The first move of the iterate is by a NaN step length: x and w become NaN.
    Iterate,
}

/// Where and how often a fault struck.
#[derive(Debug, Clone)]
pub(super) struct Faults {
    fault: Fault,
    /// The backend's time steps (1 at the first controller step) on which it strikes.
    steps: Vec<u64>,
    /// The current time step, set before each run of the iterations.
    pub now: u64,
    /// How often it struck.
    pub struck: u32,
}

impl Faults {
    fn armed(&self, fault: Fault) -> bool {
        self.fault == fault && self.steps.contains(&self.now)
    }
}

/// A Newton system with [`Faults`].
pub(super) struct Faulty<'a, S> {
    inner: &'a mut S,
    faults: &'a mut Faults,
    moved: bool,
}

impl<'a, S: Newton> Faulty<'a, S> {
    pub fn new(inner: &'a mut S, faults: &'a mut Faults) -> Self {
        Faulty { inner, faults, moved: false }
    }
}

impl<S: Newton> Newton for Faulty<'_, S> {
    fn rollout(&mut self, x0: &[f64], warm: bool, shift: usize) {
        self.moved = false;
        self.inner.rollout(x0, warm, shift);
    }
    fn dual_scale(&self) -> f64 {
        self.inner.dual_scale()
    }
    fn stages(&self) -> usize {
        self.inner.stages()
    }
    fn x(&self, i: usize) -> &[f64] {
        self.inner.x(i)
    }
    fn dx(&self, i: usize) -> &[f64] {
        self.inner.dx(i)
    }
    fn factor(&mut self, bounds: &StageBounds, slacks: &[Slack], cone: Option<&SocSlack>) -> bool {
        if self.faults.armed(Fault::Pivot) {
            self.faults.struck += 1;
            return false;
        }
        self.inner.factor(bounds, slacks, cone)
    }
    fn solve(&mut self, bounds: &StageBounds, slacks: &[Slack], cone: Option<&SocSlack>) {
        self.inner.solve(bounds, slacks, cone);
    }
    fn dual_residual(&mut self, bounds: &StageBounds, slacks: &[Slack], cone: Option<&SocSlack>) -> f64 {
        if self.faults.armed(Fault::DualResidual) {
            self.faults.struck += 1;
            return f64::NAN;
        }
        self.inner.dual_residual(bounds, slacks, cone)
    }
    fn advance(&mut self, a: f64) {
        let poisoned = self.faults.armed(Fault::Iterate) && !self.moved;
        self.moved = true;
        if poisoned {
            self.faults.struck += 1;
            self.inner.advance(f64::NAN);
        } else {
            self.inner.advance(a);
        }
    }
    fn keep(&mut self) {
        self.inner.keep();
    }
    fn back(&mut self) {
        self.inner.back();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::RunConfig;
    use crate::controller::{ContractionOutcome, Controller, StepBudget};
    use crate::qp::{ClarabelBackend, QpStatus, RiccatiBackend};
    use crate::simulation::{rest_at_start, ClosedLoop, Plant, RunOptions, StepRecord};

    /// What a run with `faults` logged, and the backend's (QP, QCQP) fallbacks and the strikes.
    fn slot_run(faults: Option<Faults>, budget: Option<StepBudget>) -> (Vec<StepRecord>, [u64; 3]) {
        let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/slot_three_state_axes.toml");
        let mut cfg = RunConfig::read(&file).unwrap();
        cfg.controller.step_budget = budget;
        let path = cfg.path.build().unwrap();
        let model = cfg.controller_model().unwrap();
        let (xi, th) = rest_at_start(path.as_ref(), &model);
        let mut backend = RiccatiBackend::new(cfg.controller.solver);
        backend.faults = faults;
        let c = Controller::new(path.as_ref(), model.clone(), cfg.controller.clone()).unwrap();
        let options = RunOptions { max_steps: Some(150), ..RunOptions::default() };
        let mut run =
            ClosedLoop::new(c.with_backend(Box::new(backend)), Plant::nominal(&model), options, xi, th).unwrap();
        while run.has_next_step() {
            run.advance();
        }
        let b = run.controller().backend_as::<RiccatiBackend>().unwrap();
        let counts = [b.qp_fallbacks(), b.qcqp_fallbacks(), b.faults.as_ref().map_or(0, |f| u64::from(f.struck))];
        (run.finish().log, counts)
    }

    /// The first step (k) whose QCQP the backend solved itself, and the first that solved no
    /// QCQP (the QP satisfied (20)), in the run without faults.
    fn steps_of_interest() -> (usize, usize) {
        let (log, counts) = slot_run(None, None);
        assert_eq!(counts, [0, 0, 0]);
        let solved = |r: &&StepRecord| r.contraction == ContractionOutcome::QcqpSolved;
        let qcqp = log.iter().filter(solved).find(|r| r.qcqp_solver == Some(RiccatiBackend::NAME)).unwrap().k;
        let qp = log.iter().find(|r| r.contraction == ContractionOutcome::SatisfiedByQp).unwrap().k;
        (qcqp, qp)
    }

    fn faults(fault: Fault, k: usize) -> Option<Faults> {
        // the backend's time step of controller step k (Procedure 1 shares the first)
        Some(Faults { fault, steps: vec![k as u64 + 1], now: 0, struck: 0 })
    }

    #[test]
    fn a_failed_pivot_hands_the_step_to_clarabel_and_the_run_goes_on() {
        let (k_qcqp, k_qp) = steps_of_interest();
        // a QP step: the polish's factorisation and the iterations' fail, the QP goes to Clarabel
        let (log, [qp, qcqp, struck]) = slot_run(faults(Fault::Pivot, k_qp), None);
        let r = &log[k_qp];
        assert!(struck >= 1 && (qp, qcqp) == (1, 0), "{qp} {qcqp} {struck}");
        assert_eq!((r.qp_solver, r.contraction), (Some(ClarabelBackend::NAME), ContractionOutcome::SatisfiedByQp));
        assert!(r.status.is_usable() && log[k_qp + 1].qp_solver == Some(RiccatiBackend::NAME));
        // a QCQP step: the QP, then the QCQP's polish (its factorisation's exit), both starts
        let (log, [qp, qcqp, _]) = slot_run(faults(Fault::Pivot, k_qcqp), None);
        let r = &log[k_qcqp];
        assert_eq!((qp, qcqp), (1, 1));
        assert_eq!((r.qcqp_solver, r.contraction), (Some(ClarabelBackend::NAME), ContractionOutcome::QcqpSolved));
        assert!(r.status.is_usable());
    }

    #[test]
    fn a_non_finite_dual_residual_or_iterate_is_a_numerical_error_not_a_solution() {
        let (k_qcqp, _) = steps_of_interest();
        for fault in [Fault::DualResidual, Fault::Iterate] {
            let (log, [qp, qcqp, struck]) = slot_run(faults(fault, k_qcqp), None);
            let r = &log[k_qcqp];
            assert!(struck >= 1 && (qp, qcqp) == (1, 1), "{fault:?}: {qp} {qcqp} {struck}");
            assert_eq!((r.qp_solver, r.qcqp_solver), (Some(ClarabelBackend::NAME), Some(ClarabelBackend::NAME)));
            assert!(r.u.iter().all(|u| u.is_finite()) && r.status.is_usable(), "{fault:?}: {r:?}");
        }
    }

    #[test]
    fn under_a_step_budget_a_failed_pivot_is_reported_and_nothing_goes_to_clarabel() {
        let (k_qcqp, _) = steps_of_interest();
        let budget = Some(StepBudget { iterations: Some(100), time_ms: None });
        let (log, [qp, qcqp, struck]) = slot_run(faults(Fault::Pivot, k_qcqp), budget);
        let r = &log[k_qcqp];
        assert!(struck >= 1 && (qp, qcqp) == (0, 0), "{qp} {qcqp} {struck}");
        // the QP failed: the step applies its fallback plan, and the QCQP is not tried
        assert_eq!((r.status, r.contraction), (QpStatus::NumericalError, ContractionOutcome::QpFailed));
        assert_eq!(r.qcqp_solver, None);
        assert!(log[k_qcqp + 1].status.is_usable());
    }
}
