//! Failures injected into the general structure's Newton steps (tests only): a failed pivot, a
//! non-finite dual residual or a non-finite iterate on chosen time steps, so that the safeguards
//! and fallbacks that no real run reaches are exercised through the whole backend (the polish's
//! and the iterations' exits, the QP's and the QCQP's fallbacks, the budget's "nothing to
//! Clarabel"). Every run's Newton steps are counted beside the count it reports, so that the
//! budget's accounting is tested against what the iterations did. The tests are
//! `crate::safeguard_tests`, on the 6-state slot.

use std::time::Duration;

use super::cone::SocSlack;
use super::newton::{Ended, Newton, Slack, StageBounds};
use crate::qp::QpStatus;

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
    /// The first factorisation between the structure's `keep` and its `back` (in a QCQP's
    /// iterations, the polish near their end, [`super::ipm::iterate`]) takes this much longer,
    /// so that a step budget's deadline passes during it; the factorisations after it on the same
    /// time step are counted ([`Faults::after_stall`]).
    Stall(Duration),
    /// Never strikes: the runs are only counted.
    Nothing,
}

/// One run of the iterations (or of a QCQP's polish alone), as it reported itself and as the
/// Newton steps it took were counted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RunRecord {
    /// The backend's time step.
    pub step: u64,
    /// The polish of a QCQP (20) instead of the iterations ([`super::polish::hold`]).
    pub hold: bool,
    /// The run's own cap.
    pub max_iter: u32,
    pub status: QpStatus,
    /// The iterations the run reported ([`Ended::iterations`]).
    pub reported: u32,
    /// The Newton steps it took: factorisations, and any solve with no factorisation since the
    /// iterate last moved (a round that kept its factors).
    pub taken: u32,
    /// Its factorisations between the structure's `keep` and `back`.
    pub kept_factors: u32,
    /// A run of the QCQP (20), and whether its polish near the iterations' end solved it.
    pub qcqp: bool,
    pub cone_polished: bool,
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
    /// Every run of the iterations, in order.
    pub runs: Vec<RunRecord>,
    /// The factorisations on the stalled time step after the stall.
    pub after_stall: u32,
}

impl Faults {
    /// `fault` on the backend's time steps `steps` (1 at the first controller step).
    pub(crate) fn new(fault: Fault, steps: Vec<u64>) -> Self {
        Faults { fault, steps, now: 0, struck: 0, runs: Vec::new(), after_stall: 0 }
    }

    /// No fault: every run is only counted.
    pub(crate) fn counting() -> Self {
        Faults::new(Fault::Nothing, Vec::new())
    }

    fn armed(&self, fault: Fault) -> bool {
        self.fault == fault && self.steps.contains(&self.now)
    }
}

/// A Newton system with [`Faults`], for one run.
pub(super) struct Faulty<'a, S> {
    inner: &'a mut S,
    faults: &'a mut Faults,
    moved: bool,
    /// Newton steps taken, and whether the current one has begun (a factorisation or a solve
    /// since the iterate last moved).
    taken: u32,
    open: bool,
    /// Between `keep` and `back`, and the factorisations there.
    kept: bool,
    kept_factors: u32,
}

impl<'a, S: Newton> Faulty<'a, S> {
    pub fn new(inner: &'a mut S, faults: &'a mut Faults) -> Self {
        Faulty { inner, faults, moved: false, taken: 0, open: false, kept: false, kept_factors: 0 }
    }

    /// Records the run that ended as `ended`, under the cap `max_iter`.
    pub fn record(self, ended: &Ended, max_iter: u32, hold: bool, qcqp: bool) {
        let (status, reported, taken, kept_factors) = (ended.status, ended.iterations, self.taken, self.kept_factors);
        let (step, cone_polished) = (self.faults.now, ended.cone_polished);
        let run = RunRecord { step, hold, max_iter, status, reported, taken, kept_factors, qcqp, cone_polished };
        self.faults.runs.push(run);
    }
}

impl<S: Newton> Newton for Faulty<'_, S> {
    fn rollout(&mut self, x0: &[f64], warm: bool, shift: usize) {
        (self.moved, self.open) = (false, false);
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
        (self.taken, self.open) = (self.taken + 1, true);
        self.kept_factors += u32::from(self.kept);
        if let Fault::Stall(by) = self.faults.fault {
            if self.faults.armed(self.faults.fault) {
                if self.faults.struck > 0 {
                    self.faults.after_stall += 1;
                } else if self.kept {
                    self.faults.struck += 1;
                    std::thread::sleep(by);
                }
            }
        }
        if self.faults.armed(Fault::Pivot) || cone.is_some() && self.faults.armed(Fault::ConePivot) {
            self.faults.struck += 1;
            return false;
        }
        self.inner.factor(bounds, slacks, cone)
    }
    fn solve(&mut self, bounds: &StageBounds, slacks: &[Slack], cone: Option<&SocSlack>) {
        if !self.open && cone.is_some() {
            (self.taken, self.open) = (self.taken + 1, true);
        }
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
        self.open = false;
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
        self.kept = true;
        self.inner.keep();
    }
    fn back(&mut self) {
        (self.kept, self.open) = (false, false);
        self.inner.back();
    }
}
