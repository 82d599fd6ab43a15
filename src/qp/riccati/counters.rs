//! What the Riccati backend counts since construction, for the step log's readers and the tests
//! of its fallbacks (reached from a controller by `Controller::backend_as::<RiccatiBackend>()`).

use super::RiccatiBackend;

impl RiccatiBackend {
    /// QCQPs (20) that the interior-point method did not solve and that went to Clarabel (the
    /// documented fallback), since construction.
    pub fn qcqp_fallbacks(&self) -> u64 {
        self.counts.qcqp_fallbacks
    }

    /// QCQPs (20) whose first start (from the previous step's QCQP) failed and that were started
    /// again from their QP's iterate, since construction; those that failed again are among
    /// [`Self::qcqp_fallbacks`].
    pub fn qcqp_retries(&self) -> u64 {
        self.counts.qcqp_retries
    }

    /// QCQPs (20) proven infeasible from their data before any iteration
    /// ([`crate::qp::SocConstraint::unreachable_margin`]), since construction.
    pub fn qcqp_unreachable(&self) -> u64 {
        self.counts.qcqp_unreachable
    }

    /// QCQPs (20) whose iterations' multipliers, as they diverged or when the iterations failed,
    /// passed [`crate::qp::kkt::farkas_certificate`] from the data: infeasible, without Clarabel,
    /// since construction.
    pub fn qcqp_certified(&self) -> u64 {
        self.counts.qcqp_certified
    }

    /// QCQPs (20) the polish solved, without interior-point iterations.
    pub fn qcqp_polished(&self) -> u64 {
        self.counts.qcqp_polished
    }

    /// QCQPs (20) whose iterations the polish ended, tried once near their end (μ ≤ 1e-5, the cone
    /// active), since construction; with [`Self::qcqp_polished`] every QCQP the polish solved.
    pub fn qcqp_polished_late(&self) -> u64 {
        self.counts.qcqp_polished_late
    }

    /// QPs (14) whose solution the active-set polish gave (the guessed active set held as
    /// equalities, checked by every test the iterations end on), since construction: by its first
    /// try (at the warm start, before any iteration) and by its second (near the iterations' end).
    pub fn polished(&self) -> [u64; 2] {
        self.counts.polished
    }

    /// Rounds of the polish, of a QP (14) or a QCQP (20), that corrected a clearly wrong guess
    /// from their first solve and skipped the second (one solve of three), since construction
    /// (spec/performance.md, "The active-set polish").
    pub fn skipped_solves(&self) -> u64 {
        self.counts.skipped_solves
    }

    /// QPs (14) that ended in a numerical error and went to Clarabel, since construction.
    pub fn qp_fallbacks(&self) -> u64 {
        self.counts.qp_fallbacks
    }
}
