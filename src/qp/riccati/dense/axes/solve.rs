//! `Newton::solve` in the block order of [`Axes`], with the factors [`DenseStages::factor_axes`]
//! keeps (Yᵀ in the block order): the costate p and the step Δx are carried in the block order,
//! where Fᵀp and F(Δx + EΔw) are each block's own small F_a (and θ, v's two additions) instead of
//! F's whole ξ rows, and every sum is a fused multiply-add. The data the rest of the method reads
//! stay in the natural order: the stage gradients are gathered into the block order, and each Δx
//! is scattered back.

// The kernels index flat column-major arrays on purpose (the indices are the maths).
#![allow(clippy::needless_range_loop)]

use super::super::super::cone::SocSlack;
use super::super::super::newton::{Slack, StageBounds};
use super::super::sized::{lower_input_solve, negated_upper_solve, size};
use super::super::DenseStages;
use super::{combine_len, Axes};

impl DenseStages {
    /// The backward pass of the gradient and the forward pass of the step in the block order, at
    /// stage width NS and axis blocks of NA (0: at run time), as [`DenseStages::factor_axes`].
    #[inline(always)]
    pub(in super::super) fn solve_axes<const NS: usize, const NA: usize>(
        &mut self,
        bounds: &StageBounds,
        slacks: &[Slack],
        cone: Option<&SocSlack>,
    ) {
        let (n, ns, nw) = (self.n, size::<NS>(self.ns), 3);
        let ax = std::mem::take(&mut self.axes);
        let nb = [size::<NA>(ax.sizes[0]), size::<NA>(ax.sizes[1])];
        let th = nb[0] + nb[1];
        let iv = th + 1;
        let wb = [nb[0] - 1, th - 1, iv];
        let (perm, inv) = (&ax.perm[..ns], &ax.inv[..ns]);
        let mut pv = std::mem::take(&mut self.v1);
        let mut qv = std::mem::take(&mut self.v2);
        let mut ftp = std::mem::take(&mut self.v3);
        let (pb, qv_, ftp_) = (&mut pv[..ns], &mut qv[..ns], &mut ftp[..ns]);
        for i in (0..=n).rev() {
            if i > 0 {
                // q = Q_i x + q_i + the barrier's and the cone's gradients, in the block order
                self.newton_gradient::<NS>(i, &self.qg_blocks, |j| inv[j], bounds, slacks, cone, qv_);
            }
            if i == n {
                pb.copy_from_slice(qv_);
                continue;
            }
            ax.apply_t::<NA>(nb, pb, ftp_);
            let l = &self.l[i * nw * nw..(i + 1) * nw * nw];
            let t = &mut self.t[i * nw..(i + 1) * nw];
            let w = &self.w[i * nw..(i + 1) * nw];
            lower_input_solve(l, &self.r2, w, |a| ftp_[wb[a]], t);
            if i > 0 {
                // p = q + Fᵀp − Yᵀ t
                let yt = &self.y[i * nw * ns..(i + 1) * nw * ns];
                for (f, q) in ftp_.iter_mut().zip(&*qv_) {
                    *f += q;
                }
                let terms = yt.chunks_exact(ns).zip(&*t).map(|(ya, ta)| (-ta, ya)).take(nw);
                combine_len::<NS>(pb, ns, Some(ftp_), terms);
            }
        }
        // forward pass: Δw = −L⁻ᵀ (Y Δx + t), Δx_{i+1} = F(Δx_i + E Δw_i), Δx in the block order
        // (`pb`, the next one in `ftp`) and scattered into the natural order's `dx`
        self.dx[..ns].fill(0.0);
        pb.fill(0.0);
        for i in 0..n {
            let l = &self.l[i * nw * nw..(i + 1) * nw * nw];
            let yt = &self.y[i * nw * ns..(i + 1) * nw * ns];
            let dw = &mut self.dw[i * nw..(i + 1) * nw];
            let t = &self.t[i * nw..(i + 1) * nw];
            for ((d, ya), ta) in dw.iter_mut().zip(yt.chunks_exact(ns)).zip(t) {
                let ya = &ya[..ns];
                let mut s = 0.0;
                for r in 0..ns {
                    s = ya[r].mul_add(pb[r], s);
                }
                *d = s + ta;
            }
            negated_upper_solve(l, dw);
            for (&at, d) in wb.iter().zip(&*dw) {
                pb[at] += d;
            }
            ax.step::<NA>(nb, pb, ftp_);
            let next = &mut self.dx[(i + 1) * ns..(i + 2) * ns];
            for (v, &j) in ftp_.iter().zip(perm) {
                next[j] = *v;
            }
            pb.copy_from_slice(ftp_);
        }
        self.v1 = pv;
        self.v2 = qv;
        self.v3 = ftp;
        self.axes = ax;
    }
}

impl Axes {
    /// `out = Fᵀ v` in the block order: each block's F_aᵀ v_a, a combination of F_a's rows, and
    /// (Fᵀv)_θ = v_θ, (Fᵀv)_v = v_θ + v_v.
    #[inline(always)]
    fn apply_t<const NA: usize>(&self, nb: [usize; 2], v: &[f64], out: &mut [f64]) {
        let mut o = 0;
        for (blk, &na) in nb.iter().enumerate() {
            let ft = &self.ft[blk][..na * na];
            let terms = ft.chunks_exact(na).zip(&v[o..o + na]).map(|(r, v)| (*v, r));
            combine_len::<NA>(&mut out[o..o + na], na, None, terms);
            o += na;
        }
        out[o] = v[o];
        out[o + 1] = v[o] + v[o + 1];
    }

    /// `out = F x` in the block order: each block's F_a x_a, a combination of F_a's columns, and
    /// θ' = θ + v, v' = v.
    #[inline(always)]
    fn step<const NA: usize>(&self, nb: [usize; 2], x: &[f64], out: &mut [f64]) {
        let mut o = 0;
        for (blk, &na) in nb.iter().enumerate() {
            let f = &self.f[blk][..na * na];
            let terms = f.chunks_exact(na).zip(&x[o..o + na]).map(|(c, v)| (*v, c));
            combine_len::<NA>(&mut out[o..o + na], na, None, terms);
            o += na;
        }
        out[o] = x[o] + x[o + 1];
        out[o + 1] = x[o + 1];
    }
}
