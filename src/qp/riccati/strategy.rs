//! One solve of (14) or (20) by [`RiccatiBackend`]: the structure and the warm start loaded, then
//! the QP, or the QCQP's strategy (the polish, a first start, a second start), then the
//! documented fallbacks and the solution written out.

use super::attempt::Start;
use super::cone::SocSlack;
use super::newton::{Slack, StageBounds};
use super::{
    complete_duals, dense, layout, size_solution, unsolved_into, xy, DenseStages, RiccatiBackend, Structure, XyStages,
};
use crate::qp::{MpcProblem, QpSolution, QpStatus};

/// A problem loaded into a structure: what the starts share. The bounds, x_0 and the cone are
/// the backend's buffers, taken for the solve and put back by [`RiccatiBackend::finish`].
pub(super) struct Loaded {
    /// N.
    n: usize,
    structure: Structure,
    bounds: StageBounds,
    x0: Vec<f64>,
    /// Start from the current iterate (shifted by `shift` stages).
    warm: bool,
    shift: usize,
    theta_scale: f64,
    cone: SocSlack,
    pub(super) with_cone: bool,
    /// A QCQP whose previous step also solved one: it starts from that QCQP, shifted.
    from_qcqp: bool,
}

impl RiccatiBackend {
    /// Loads `problem` into its structure (the XY one when the model has its shape), sizes the
    /// slacks (relaying a warm start across a change of the bound layout), and decides the shift.
    pub(super) fn load(&mut self, problem: &MpcProblem) -> Loaded {
        let n = problem.horizon();
        let mut bounds = std::mem::take(&mut self.bounds_spare);
        let mut x0 = std::mem::take(&mut self.x0);
        let xy = if self.general_only { None } else { self.xy.load(problem) };
        let (structure, resized) = match xy {
            Some(resized) => {
                xy::stage_bounds(problem, &mut bounds);
                x0.clear();
                x0.extend_from_slice(&XyStages::initial_state(problem));
                (Structure::Xy, resized)
            }
            None => {
                dense::stage_bounds(problem, &mut bounds);
                DenseStages::initial_state(problem, &mut x0);
                (Structure::Dense, self.dense.load(problem))
            }
        };
        let n_slacks = bounds.count(n);
        let mut warm = self.warm == Some(structure) && !resized;
        if self.slacks.len() != n_slacks {
            let old = std::mem::replace(&mut self.slacks, vec![Slack::default(); n_slacks]);
            self.trial = vec![Slack::default(); n_slacks];
            if warm && old.len() == self.bounds.count(n) {
                layout::relay(&self.bounds, &bounds, n, &old, &mut self.slacks);
            } else {
                (self.warm, warm) = (None, false);
            }
        }
        // Receding horizon: shift by one stage, unless this is the same time step again (the
        // same initial state: Procedure 1's iterations, the first step after it, and the QCQP
        // (20) after its QP).
        let shift = usize::from(self.x0_last != x0);
        self.step += shift as u64;
        self.x0_last.clone_from(&x0);
        let theta_scale = 1.0 + problem.limits.theta_s.abs();
        // (20): the cone on its stage; this step's QP iterate is kept for the next step's QP
        let mut cone = std::mem::take(&mut self.cone);
        if let Some(soc) = &problem.contraction {
            match structure {
                Structure::Xy => cone.load(soc, 12, XyStages::position),
                Structure::Dense => cone.load(soc, self.dense.stage_width(), |j| j),
            }
            self.saved.save(&self.xy, &self.dense, structure, &self.slacks);
        }
        let with_cone = problem.contraction.is_some();
        if with_cone {
            // kept on every QCQP, so that the buffer is sized by the first (no allocation after it)
            self.chain.cone_z0.clone_from(&cone.z);
        }
        let from_qcqp = with_cone
            && self.chain.step == Some((self.step.wrapping_sub(1), structure))
            && self.chain.iterate.bounds() == self.slacks.len()
            // the same block's cone, one stage earlier: the first QCQP of a new block (its cone on
            // the last stage) does not start from the last block's plan
            && self.chain.stage == cone.stage + 1;
        Loaded { n, structure, bounds, x0, warm, shift, theta_scale, cone, with_cone, from_qcqp }
    }

    /// The QP (14): one run of the iterations (which try the polish themselves) within `max_iter`.
    pub(super) fn solve_qp(&mut self, l: &mut Loaded) -> (QpStatus, u32) {
        let start = Start { warm: l.warm, shift: l.shift, kept: None };
        let cap = self.cap();
        let ended = self.attempt(l.structure, &l.bounds, &l.x0, None, start, cap, l.theta_scale, None, None);
        if let Some(i) = ended.polished {
            self.counts.polished[i] += 1;
        }
        (ended.status, ended.iterations)
    }

    /// The QCQP (20): first the polish, from the previous step's QCQP shifted where there is one,
    /// else from the QP's solution (far outside the cone, where its linearisation is poor: 9
    /// rounds there against 3 from a QCQP); if it fails, the iterations from the iterate they
    /// would have started from, with half the budget when that is the previous QCQP, and the rest
    /// for a second start from this step's QP iterate (spec/performance.md, "The QCQP (20)").
    /// Together they keep to `max_iter`.
    pub(super) fn solve_qcqp(&mut self, problem: &MpcProblem, l: &mut Loaded) -> (QpStatus, u32) {
        let n = l.n;
        let cap = self.cap();
        let (structure, theta_scale) = (l.structure, l.theta_scale);
        let mut spent = 0;
        if self.qcqp_polish && (l.from_qcqp || l.warm) {
            let nu = if self.chain.cone_warm { l.cone.z[0].max(0.0) } else { 0.0 };
            let here = self.qcqp_start(l);
            let ended =
                self.attempt(structure, &l.bounds, &l.x0, Some(&mut l.cone), here, cap, theta_scale, Some(nu), None);
            if ended.status == QpStatus::Solved {
                self.counts.qcqp_polished += 1;
                return (ended.status, ended.iterations);
            }
            spent = ended.iterations;
            // the iterations' start: the previous QCQP's, restored below, or the QP's
            if !l.from_qcqp {
                self.saved.restore(&mut self.xy, &mut self.dense, structure, n, &mut self.slacks);
            }
            l.cone.z.clone_from(&self.chain.cone_z0);
        }
        let first = self.qcqp_start(l);
        let left = cap - spent;
        let budget = if l.from_qcqp { left.div_ceil(2) } else { left };
        let certify = Some(problem);
        let ended =
            self.attempt(structure, &l.bounds, &l.x0, Some(&mut l.cone), first, budget, theta_scale, None, certify);
        if let Some(i) = ended.polished {
            self.counts.polished[i] += 1;
        }
        self.counts.qcqp_polished_late += u64::from(ended.cone_polished);
        let (mut status, mut iterations) = (ended.status, spent + ended.iterations);
        // a start that ended almost solved is tried once more for the full tolerance, and keeps
        // its point unless the second start solves or betters it
        if l.from_qcqp && !matches!(status, QpStatus::Solved | QpStatus::Infeasible) && iterations < cap {
            self.counts.qcqp_retries += 1;
            self.saved.restore(&mut self.xy, &mut self.dense, structure, n, &mut self.slacks);
            l.cone.z.clone_from(&self.chain.cone_z0);
            let second = Start { warm: l.warm, shift: l.shift, kept: ended.near };
            let again = self.attempt(
                structure,
                &l.bounds,
                &l.x0,
                Some(&mut l.cone),
                second,
                cap - iterations,
                theta_scale,
                None,
                certify,
            );
            self.counts.qcqp_polished_late += u64::from(again.cone_polished);
            status = again.status;
            iterations += again.iterations;
        }
        (status, iterations)
    }

    /// The iterations a solve may spend: `max_iter`, or less under a budget.
    fn cap(&self) -> u32 {
        self.budget.map_or(self.settings.max_iter, |b| b.iterations.min(self.settings.max_iter))
    }

    /// Where a QCQP's polish and its first start begin: the previous step's QCQP, restored and
    /// shifted by one stage, where there is one; else the current (QP) iterate as loaded.
    fn qcqp_start(&mut self, l: &Loaded) -> Start {
        if l.from_qcqp {
            self.chain.iterate.restore(&mut self.xy, &mut self.dense, l.structure, l.n, &mut self.slacks);
            Start { warm: true, shift: 1, kept: None }
        } else {
            Start { warm: l.warm, shift: l.shift, kept: None }
        }
    }

    /// Puts the buffers back, applies the documented fallbacks (Clarabel for a QCQP not solved
    /// and for a QP that ended in a numerical error; an iteration cap is the caller's bound and
    /// is kept), and writes the solution with its multipliers in `to_sparse`'s rows.
    pub(super) fn finish(
        &mut self,
        problem: &MpcProblem,
        out: &mut QpSolution,
        l: Loaded,
        status: QpStatus,
        iterations: u32,
    ) {
        let Loaded { n, structure, bounds, x0, cone, with_cone, .. } = l;
        self.bounds_spare = std::mem::replace(&mut self.bounds, bounds);
        self.x0 = x0;
        // A cap that is the budget's is reported as such.
        let budgeted = self.budget.is_some();
        let status = match self.budget {
            Some(b) if status == QpStatus::MaxIterations && iterations >= b.iterations => QpStatus::OverBudget,
            _ => status,
        };
        if with_cone && !status.is_usable() {
            // An infeasible QCQP drives the iterations' multipliers along a Farkas direction: if
            // they certify infeasibility from the data, it is infeasible, without Clarabel.
            let certified = status == QpStatus::Infeasible
                || super::certificate::certifies_infeasibility(problem, &self.bounds, &self.slacks, &cone);
            // The QP's iterate is restored for the next step's warm start. The documented
            // fallback is Clarabel, which also proves infeasibility; under a budget (which
            // Clarabel would not keep) the QCQP is reported as it ended.
            self.saved.restore(&mut self.xy, &mut self.dense, structure, n, &mut self.slacks);
            self.cone = cone;
            self.chain.cone_warm = false;
            if certified {
                self.counts.qcqp_certified += 1;
                unsolved_into(out, QpStatus::Infeasible, iterations);
            } else if budgeted {
                unsolved_into(out, status, iterations);
            } else {
                self.counts.qcqp_fallbacks += 1;
                self.clarabel_into(problem, out, iterations);
            }
            return;
        }
        if !with_cone && !budgeted && status == QpStatus::NumericalError {
            // A QP the iterations lost their grip on (a failed pivot or a non-finite residual;
            // the half circle of tests/backend_corpus.rs at v_max = 1): Clarabel, the same
            // fallback. An iteration cap is not handed over: it is the caller's real-time bound.
            self.cone = cone;
            self.warm = None;
            self.counts.qp_fallbacks += 1;
            self.clarabel_into(problem, out, iterations);
            return;
        }
        // An iterate stopped by the iteration cap is still interior and satisfies the dynamics:
        // the next problem starts from it (a cold start needs 10-17 iterations on average here,
        // so discarding it would make one capped step the first of a run of them).
        self.warm = (status.is_usable() || matches!(status, QpStatus::MaxIterations | QpStatus::OverBudget))
            .then_some(structure);
        size_solution(problem, out);
        match structure {
            Structure::Xy => self.xy.write_solution(problem, out),
            Structure::Dense => self.dense.write_solution(problem, out),
        }
        self.bounds.multipliers_into(&self.slacks, n, with_cone.then_some(&cone), &mut out.z);
        // the last solved QCQP's multiplier stays the start of the next (the QPs between leave it)
        self.chain.cone_warm |= with_cone;
        if with_cone && status.is_usable() {
            self.chain.iterate.save(&self.xy, &self.dense, structure, &self.slacks);
            self.chain.step = Some((self.step, structure));
            self.chain.stage = cone.stage;
            // The next step's QP starts from this step's QP, not from the QCQP: the cone holds
            // the QCQP's plan away from the QP's optimum, and a QP started there took a median
            // of 19-20 iterations instead of 4 (spec/performance.md, "The QCQP (20)").
            self.saved.restore(&mut self.xy, &mut self.dense, structure, n, &mut self.slacks);
        }
        self.cone = cone;
        if self.full_duals {
            out.z = complete_duals(problem, &out.x, &out.z, self.bounds.rows);
        }
        out.objective = problem.objective_13(&out.plan, &out.xi, &out.theta);
        out.status = status;
        out.iterations = iterations;
        out.solver = Self::NAME;
    }
}
