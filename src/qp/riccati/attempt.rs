//! One run of the interior-point iterations from the backend's current iterate, on the widest
//! vector build this CPU has, and the saved iterates that the QP and QCQP warm starts restore.

use super::dense::DenseStages;
use super::ipm::{self, Bound, Newton, Slack};
use super::xy::XyStages;
use super::{RiccatiBackend, Simd, Structure};
use crate::qp::riccati::cone::SocSlack;
use crate::qp::{QpStatus, SolverSettings};

impl RiccatiBackend {
    /// One run of at most `max_iter` iterations from the current iterate (warm, shifted by
    /// `shift` stages).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn attempt(
        &mut self,
        structure: Structure,
        bounds: &[Bound],
        x0: &[f64],
        cone: Option<&mut SocSlack>,
        start: Start,
        max_iter: u32,
        theta_scale: f64,
    ) -> (QpStatus, u32) {
        let settings = SolverSettings { max_iter, ..self.settings };
        let run = Run { bounds, cone, start, cone_warm: self.cone_warm, settings: &settings, theta_scale };
        match structure {
            Structure::Xy => {
                #[cfg(target_arch = "x86_64")]
                if self.simd == Simd::Avx2 {
                    // SAFETY: `Simd::Avx2` is set only where the CPU was detected to have AVX2 and FMA.
                    return unsafe { run_xy_avx2(&mut self.xy, &mut self.slacks, x0, run) };
                }
                run_on(&mut self.xy, &mut self.slacks, x0, run)
            }
            Structure::Dense => run_on(&mut self.dense, &mut self.slacks, x0, run),
        }
    }
}

/// Where a run starts: the current iterate (`warm`) shifted by `shift` stages, or cold.
#[derive(Debug, Clone, Copy)]
pub(super) struct Start {
    pub warm: bool,
    pub shift: usize,
}

/// What a run of the iterations needs besides the structure's workspace.
struct Run<'a> {
    bounds: &'a [Bound],
    cone: Option<&'a mut SocSlack>,
    start: Start,
    /// Whether the cone's multiplier is a previous QCQP's.
    cone_warm: bool,
    settings: &'a SolverSettings,
    theta_scale: f64,
}

/// A run on either structure: the rollout, the start and the iterations. Inlined, so that the XY
/// structure's run is compiled whole into each vector build and every product with F is fused the
/// same way (the builds are bit-identical; tested).
#[inline(always)]
fn run_on<S: Newton>(sys: &mut S, slacks: &mut [Slack], x0: &[f64], run: Run) -> (QpStatus, u32) {
    let Run { bounds, mut cone, start, cone_warm, settings, theta_scale } = run;
    sys.rollout(x0, start.warm, start.shift);
    ipm::start(sys, bounds, slacks, start.warm, start.shift);
    if let Some(c) = cone.as_mut() {
        c.start(sys.x(c.stage), cone_warm);
    }
    let dual_scale = sys.dual_scale();
    ipm::iterate(sys, bounds, slacks, cone, settings, theta_scale, dual_scale)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_xy_avx2(xy: &mut XyStages, slacks: &mut [Slack], x0: &[f64], run: Run) -> (QpStatus, u32) {
    run_on(xy, slacks, x0, run)
}

/// A copy of an iterate of the iterations: every stage's increments and the bounds' slacks (the
/// states follow from the increments by the rollout). Kept without allocating once sized.
#[derive(Debug, Clone, Default)]
pub(super) struct SavedIterate {
    w: Vec<f64>,
    pub slacks: Vec<Slack>,
}

impl SavedIterate {
    pub fn save(&mut self, xy: &XyStages, dense: &DenseStages, structure: Structure, slacks: &[Slack]) {
        self.w.clear();
        match structure {
            Structure::Xy => self.w.extend(xy.increments().flatten()),
            Structure::Dense => self.w.extend(dense.increments().flatten()),
        }
        self.slacks.clear();
        self.slacks.extend_from_slice(slacks);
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
            Structure::Xy => xy.set_increments(self.w.chunks_exact(nw)),
            Structure::Dense => dense.set_increments(self.w.chunks_exact(nw)),
        }
        slacks.clone_from(&self.slacks);
    }
}
