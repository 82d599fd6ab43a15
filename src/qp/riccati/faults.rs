//! Failures injected into the general structure's Newton steps (tests only): a failed pivot, a
//! non-finite dual residual or a non-finite iterate on chosen time steps, so that the safeguards
//! and fallbacks that no real run reaches are exercised through the whole backend (the polish's
//! and the iterations' exits, the QP's and the QCQP's fallbacks, the budget's "nothing to
//! Clarabel"). The tests are `crate::safeguard_tests`, on the 6-state slot.

use super::cone::SocSlack;
use super::newton::{Newton, Slack, StageBounds};

/// What goes wrong.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Fault {
    /// Every factorisation reports a failed pivot.
    Pivot,
    /// Every factorisation that holds the cone (20) reports a failed pivot (a QCQP's polish and
    /// starts fail, its QP does not).
    ConePivot,
    /// Every dual residual is NaN.
    DualResidual,
    /// The first move of the iterate is by a NaN step length: x and w become NaN.
    Iterate,
}

/// Where and how often a fault struck.
#[derive(Debug, Clone)]
pub(crate) struct Faults {
    fault: Fault,
    /// The backend's time steps (1 at the first controller step) on which it strikes.
    steps: Vec<u64>,
    /// The current time step, set before each run of the iterations.
    pub now: u64,
    /// How often it struck.
    pub struck: u32,
}

impl Faults {
    /// `fault` on the backend's time steps `steps` (1 at the first controller step).
    pub(crate) fn new(fault: Fault, steps: Vec<u64>) -> Self {
        Faults { fault, steps, now: 0, struck: 0 }
    }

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
        if self.faults.armed(Fault::Pivot) || cone.is_some() && self.faults.armed(Fault::ConePivot) {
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
