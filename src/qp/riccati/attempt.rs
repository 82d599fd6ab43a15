//! One run of the interior-point iterations from the backend's current iterate, on the widest
//! vector build this CPU has, and the saved iterates that the QP and QCQP warm starts restore.

use super::dense::DenseStages;
use super::ipm;
use super::newton::{Ended, Newton, Slack, StageBounds};
use super::polish;
use super::xy::XyStages;
use super::{RiccatiBackend, Simd, Structure};
use crate::qp::riccati::cone::SocSlack;
use crate::qp::{MpcProblem, SolverSettings};

impl RiccatiBackend {
    /// One run of at most `max_iter` iterations from the current iterate (warm, shifted by
    /// `shift` stages).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn attempt(
        &mut self,
        structure: Structure,
        bounds: &StageBounds,
        x0: &[f64],
        cone: Option<&mut SocSlack>,
        start: Start,
        max_iter: u32,
        theta_scale: f64,
        hold: Option<f64>,
        certify: Option<&MpcProblem>,
    ) -> Ended {
        let settings = SolverSettings { max_iter, ..self.settings };
        let trial = &mut self.trial;
        let deadline = self.budget.and_then(|b| b.deadline);
        let (cone_warm, cone_polish) = (self.chain.cone_warm, self.qcqp_polish && self.late_qcqp_polish);
        let settings = &settings;
        let run =
            Run { bounds, trial, cone, start, cone_warm, settings, deadline, theta_scale, hold, certify, cone_polish };
        let ended = match structure {
            #[cfg(target_arch = "x86_64")]
            Structure::Xy if self.simd == Simd::Avx2 => {
                // SAFETY: `Simd::Avx2` is set only where the CPU was detected to have AVX2 and FMA.
                unsafe { run_xy_avx2(&mut self.xy, &mut self.slacks, x0, run) }
            }
            Structure::Xy => run_on(&mut self.xy, &mut self.slacks, x0, run),
            #[cfg(all(test, feature = "cli"))]
            Structure::Dense if self.faults.is_some() => {
                let faults = self.faults.as_mut().expect("tested above");
                faults.now = self.step;
                let (mut sys, qcqp) = (super::faults::Faulty::new(&mut self.dense, faults), run.cone.is_some());
                let ended = run_on(&mut sys, &mut self.slacks, x0, run);
                sys.record(&ended, max_iter, hold.is_some(), qcqp);
                ended
            }
            #[cfg(target_arch = "x86_64")]
            Structure::Dense if self.simd == Simd::Avx2 => {
                // SAFETY: as for the XY structure.
                unsafe { run_dense_avx2(&mut self.dense, &mut self.slacks, x0, run) }
            }
            Structure::Dense => run_on(&mut self.dense, &mut self.slacks, x0, run),
        };
        self.counts.skipped_solves += u64::from(ended.skipped);
        ended
    }
}

/// Where a run starts: the current iterate (`warm`) shifted by `shift` stages, or cold.
#[derive(Debug, Clone, Copy)]
pub(super) struct Start {
    pub warm: bool,
    pub shift: usize,
    /// The dual residual of an almost-solved point of an earlier run on the same QCQP, still in
    /// the structure's and the cone's kept copies: this run ends there unless it solves the
    /// QCQP or passes a better point ([`ipm::iterate`]).
    pub kept: Option<f64>,
}

/// What a run of the iterations needs besides the structure's workspace.
struct Run<'a> {
    bounds: &'a StageBounds,
    /// The polish's scratch slacks.
    trial: &'a mut [Slack],
    cone: Option<&'a mut SocSlack>,
    start: Start,
    /// Whether the cone's multiplier is a previous QCQP's.
    cone_warm: bool,
    settings: &'a SolverSettings,
    /// A step budget's deadline: no iteration starts after it.
    deadline: Option<std::time::Instant>,
    theta_scale: f64,
    /// The polish of a QCQP (20) instead of the iterations ([`polish::hold`]), from the cone's
    /// multiplier given.
    hold: Option<f64>,
    /// The QCQP whose infeasibility the iterations test their diverging multipliers for.
    certify: Option<&'a MpcProblem>,
    /// Whether a QCQP's iterations try the polish of (20) near their end ([`ipm::iterate`]).
    cone_polish: bool,
}

/// A run on either structure: the rollout, the start and the iterations. Inlined, so that the XY
/// structure's run is compiled whole into each vector build and every product with F is fused the
/// same way (the builds are bit-identical; tested).
#[inline(always)]
fn run_on<S: Newton>(sys: &mut S, slacks: &mut [Slack], x0: &[f64], run: Run) -> Ended {
    let Run { bounds, trial, mut cone, start, cone_warm, settings, deadline, theta_scale, hold, certify, cone_polish } =
        run;
    sys.rollout(x0, start.warm, start.shift);
    let dual_scale = sys.dual_scale();
    if let (Some(nu), Some(c)) = (hold, cone.as_deref_mut()) {
        ipm::start(sys, bounds, slacks, start.warm, start.shift);
        return polish::hold(sys, bounds, slacks, trial, c, nu, settings, deadline, theta_scale, dual_scale);
    }
    ipm::start(sys, bounds, slacks, start.warm, start.shift);
    if let Some(c) = cone.as_mut() {
        c.start(sys.x(c.stage), cone_warm);
    }
    let scales = [theta_scale, dual_scale];
    ipm::iterate(sys, bounds, slacks, trial, cone, settings, deadline, scales, certify, start.kept, cone_polish)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_xy_avx2(xy: &mut XyStages, slacks: &mut [Slack], x0: &[f64], run: Run) -> Ended {
    run_on(&mut Avx2(xy), slacks, x0, run)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_dense_avx2(dense: &mut DenseStages, slacks: &mut [Slack], x0: &[f64], run: Run) -> Ended {
    run_on(&mut Avx2(dense), slacks, x0, run)
}

/// A structure in the AVX2 build, with its factorisation and solve compiled as functions of
/// their own: inlined into the one function of the whole run, their register allocation (and
/// 8-9 % of the XY structure's instructions) moved with any change to the bounds' loops around
/// them (spec/performance.md, "Layout").
#[cfg(target_arch = "x86_64")]
struct Avx2<'a, S>(&'a mut S);

#[cfg(target_arch = "x86_64")]
impl<S: Newton> Newton for Avx2<'_, S> {
    #[inline(always)]
    fn rollout(&mut self, x0: &[f64], warm: bool, shift: usize) {
        self.0.rollout(x0, warm, shift);
    }

    #[inline(always)]
    fn dual_scale(&self) -> f64 {
        self.0.dual_scale()
    }

    #[inline(always)]
    fn stages(&self) -> usize {
        self.0.stages()
    }

    #[inline(always)]
    fn x(&self, i: usize) -> &[f64] {
        self.0.x(i)
    }

    #[inline(always)]
    fn dx(&self, i: usize) -> &[f64] {
        self.0.dx(i)
    }

    #[inline(always)]
    fn factor(&mut self, bounds: &StageBounds, slacks: &[Slack], cone: Option<&SocSlack>) -> bool {
        // SAFETY: an `Avx2` exists only inside `run_xy_avx2` and `run_dense_avx2`, which run only
        // where the CPU was detected to have AVX2 and FMA.
        unsafe { factor_avx2(self.0, bounds, slacks, cone) }
    }

    #[inline(always)]
    fn solve(&mut self, bounds: &StageBounds, slacks: &[Slack], cone: Option<&SocSlack>) {
        // SAFETY: as for `factor`.
        unsafe { solve_avx2(self.0, bounds, slacks, cone) }
    }

    #[inline(always)]
    fn dual_residual(&mut self, bounds: &StageBounds, slacks: &[Slack], cone: Option<&SocSlack>) -> f64 {
        self.0.dual_residual(bounds, slacks, cone)
    }

    #[inline(always)]
    fn advance(&mut self, a: f64) {
        self.0.advance(a);
    }

    fn keep(&mut self) {
        self.0.keep();
    }

    fn back(&mut self) {
        self.0.back();
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline(never)]
fn factor_avx2<S: Newton>(sys: &mut S, bounds: &StageBounds, slacks: &[Slack], cone: Option<&SocSlack>) -> bool {
    sys.factor(bounds, slacks, cone)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline(never)]
fn solve_avx2<S: Newton>(sys: &mut S, bounds: &StageBounds, slacks: &[Slack], cone: Option<&SocSlack>) {
    sys.solve(bounds, slacks, cone);
}

/// A copy of an iterate of the iterations: every stage's increments and the bounds' slacks and
/// multipliers (the states follow from the increments by the rollout, and every other field of a
/// [`Slack`] is recomputed from s and z before it is read: copying the whole slacks was 40 k
/// instructions a copy on the binding run, four copies per QCQP step). Kept without allocating
/// once sized.
#[derive(Debug, Clone, Default)]
pub(super) struct SavedIterate {
    w: Vec<f64>,
    /// The plan's first input (the rollout re-bases the increments from it).
    first: Vec<f64>,
    /// (s, z) of every bound.
    sz: Vec<[f64; 2]>,
}

impl SavedIterate {
    pub fn save(&mut self, xy: &XyStages, dense: &DenseStages, structure: Structure, slacks: &[Slack]) {
        self.w.clear();
        self.first.clear();
        match structure {
            Structure::Xy => {
                self.w.extend(xy.increments().flatten());
                self.first.extend(xy.first_input());
            }
            Structure::Dense => {
                self.w.extend(dense.increments().flatten());
                self.first.extend(dense.first_input());
            }
        }
        self.sz.clear();
        self.sz.extend(slacks.iter().map(|b| [b.s, b.z]));
    }

    /// The number of bounds saved.
    pub fn bounds(&self) -> usize {
        self.sz.len()
    }

    pub fn restore(
        &self,
        xy: &mut XyStages,
        dense: &mut DenseStages,
        structure: Structure,
        n: usize,
        slacks: &mut Vec<Slack>,
    ) {
        let nw = self.w.len() / n.max(1);
        match structure {
            Structure::Xy => xy.set_increments(self.w.chunks_exact(nw), &self.first),
            Structure::Dense => dense.set_increments(self.w.chunks_exact(nw), &self.first),
        }
        slacks.resize(self.sz.len(), Slack::default());
        for (b, &[s, z]) in slacks.iter_mut().zip(&self.sz) {
            b.s = s;
            b.z = z;
        }
    }
}
