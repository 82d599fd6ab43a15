//! The dense structure's factorisation and solve, compiled once for each common stage size
//! (n_s, n_w) as well as for any: with the sizes constants the loops over a stage's rows have
//! known lengths, which the compiler unrolls and vectorises (the two-axis plants: n_w = 3, n_s =
//! 8, 10 or 12 for 2, 3 or 4 states per axis). `NS = 0` (or `NW = 0`) takes the size at run time.

// The kernels index flat column-major arrays on purpose (the indices are the maths).
#![allow(clippy::needless_range_loop)]

use super::super::cone::SocSlack;
use super::super::newton::{Slack, StageBounds};
use super::cholesky::cholesky;
use super::DenseStages;

/// The size `N` when it is fixed at compile time, else the run-time one.
#[inline(always)]
pub(super) const fn size<const N: usize>(at_run_time: usize) -> usize {
    if N == 0 {
        at_run_time
    } else {
        N
    }
}

/// `o += v m`, in groups of four lanes: each group is one 256-bit multiply and add in the AVX2
/// build, which LLVM's loop vectoriser did not make of the plain loop.
#[inline(always)]
pub(super) fn axpy(o: &mut [f64], v: f64, m: &[f64]) {
    let mut o4 = o.chunks_exact_mut(4);
    let mut m4 = m.chunks_exact(4);
    for (oc, mc) in (&mut o4).zip(&mut m4) {
        let sum = [oc[0] + v * mc[0], oc[1] + v * mc[1], oc[2] + v * mc[2], oc[3] + v * mc[3]];
        oc.copy_from_slice(&sum);
    }
    for (o, m) in o4.into_remainder().iter_mut().zip(m4.remainder()) {
        *o += v * m;
    }
}

/// `out = start + Σ v m` over `terms` (v, m), each m a column as long as `out` (start: 0 when
/// None). With the size fixed (NS > 0) the sum is held in locals and stored once: each term is then
/// a multiply and an add per lane, where [`axpy`] also loads and stores `out` (about half of the
/// dense recursion's instructions). The operations and their order are those of `axpy` from
/// `start`, so the results are bit-identical to it.
#[inline(always)]
pub(super) fn combine<'a, const NS: usize>(
    out: &mut [f64],
    start: Option<&[f64]>,
    terms: impl Iterator<Item = (f64, &'a [f64])>,
) {
    if NS == 0 {
        match start {
            Some(s) => out.copy_from_slice(s),
            None => out.fill(0.0),
        }
        for (v, m) in terms {
            axpy(out, v, m);
        }
        return;
    }
    let mut acc = [0.0; NS];
    if let Some(s) = start {
        acc.copy_from_slice(s);
    }
    for (v, m) in terms {
        let m = &m[..NS];
        for i in 0..NS {
            acc[i] += v * m[i];
        }
    }
    out.copy_from_slice(&acc);
}

/// `M = 2R + H[W, W] = LLᵀ` into `l` (lower, column-major n_w×n_w) and `Yᵀ = H[:, W] L⁻ᵀ` into `yt`
/// (n_s×n_w column-major), W the positions of the inputs in H's order: false unless M is positive
/// definite. Column a of Yᵀ is row a of Y = L⁻¹ H[W, :], whose transpose H[:, w_a] is a column of
/// the symmetric H. Both recursions' (the whole stage's and the axes' split) input factor.
#[inline(always)]
pub(super) fn input_factor<const NS: usize>(
    l: &mut [f64],
    yt: &mut [f64],
    r2: &[f64],
    h: &[f64],
    w: &[usize],
    ns: usize,
) -> bool {
    let nw = w.len();
    for a in 0..nw {
        for b in 0..nw {
            l[b * nw + a] = r2[b * nw + a] + h[w[b] * ns + w[a]];
        }
    }
    if !cholesky(l, nw) {
        return false;
    }
    for a in 0..nw {
        let (done, col) = yt.split_at_mut(a * ns);
        let col = &mut col[..ns];
        let terms = (0..a).map(|b| (-l[b * nw + a], &done[b * ns..(b + 1) * ns]));
        combine::<NS>(col, Some(&h[w[a] * ns..(w[a] + 1) * ns]), terms);
        let d = l[a * nw + a];
        col.iter_mut().for_each(|v| *v /= d);
    }
    true
}

/// `t = L⁻¹ r_w`, r_w = 2R w + g with g(a) = (Fᵀp)[W_a] (L lower, column-major n_w×n_w): the
/// backward pass's input part, in both recursions' solves.
#[inline(always)]
pub(super) fn lower_input_solve(l: &[f64], r2: &[f64], w: &[f64], g: impl Fn(usize) -> f64, t: &mut [f64]) {
    let nw = w.len();
    for a in 0..nw {
        let mut v: f64 = (0..nw).map(|b| r2[b * nw + a] * w[b]).sum();
        v += g(a);
        for b in 0..a {
            v -= l[b * nw + a] * t[b];
        }
        t[a] = v / l[a * nw + a];
    }
}

/// `dw ← −L⁻ᵀ dw`: the forward pass's Δw from Y Δx + t, in both recursions' solves.
#[inline(always)]
pub(super) fn negated_upper_solve(l: &[f64], dw: &mut [f64]) {
    let nw = dw.len();
    for a in (0..nw).rev() {
        let mut v = dw[a];
        for b in a + 1..nw {
            v -= l[a * nw + b] * dw[b];
        }
        dw[a] = v / l[a * nw + a];
    }
    for v in dw.iter_mut() {
        *v = -*v;
    }
}

impl DenseStages {
    /// The backward recursion of `Newton::factor` at stage sizes (NS, NW), 0 taking the size at
    /// run time.
    #[inline(always)]
    pub(super) fn factor_sized<const NS: usize, const NW: usize, const NX: usize>(
        &mut self,
        bounds: &StageBounds,
        slacks: &[Slack],
        cone: Option<&SocSlack>,
    ) -> bool {
        let (n, ns, nw) = (self.n, size::<NS>(self.ns), size::<NW>(self.nw));
        let mut p = std::mem::take(&mut self.p);
        let mut pf = std::mem::take(&mut self.pf);
        let mut h = std::mem::take(&mut self.h);
        p.fill(0.0);
        self.add_stage_hessian(n, &mut p, |j| j, bounds, slacks, cone);
        let mut ok = true;
        for i in (0..n).rev() {
            self.f.congruence::<NS, NX>(ns, &p, &mut pf, &mut h);
            let l = &mut self.l[i * nw * nw..(i + 1) * nw * nw];
            let yt = &mut self.y[i * nw * ns..(i + 1) * nw * ns];
            if !input_factor::<NS>(l, yt, &self.r2, &h, &self.w_at, ns) {
                ok = false;
                break;
            }
            if i == 0 {
                break;
            }
            // P = H − YᵀY + Q_i + barrier, by columns: P[:, c] = H[:, c] − Σ_a Y[a, c] Yᵀ[:, a]
            // (each entry the same products in the same order as its mirror, so P is exactly
            // symmetric)
            for (c, (pc, hc)) in p.chunks_exact_mut(ns).zip(h.chunks_exact(ns)).enumerate() {
                let terms = yt.chunks_exact(ns).take(nw).map(|ya| (-ya[c], ya));
                combine::<NS>(pc, Some(hc), terms);
            }
            self.add_stage_hessian(i, &mut p, |j| j, bounds, slacks, cone);
        }
        self.p = p;
        self.pf = pf;
        self.h = h;
        ok
    }

    /// `Newton::solve` (the backward pass of the gradient and the forward pass of the step) at
    /// stage sizes (NS, NW) and model size n = NX (NS − NW − 1), as [`Self::factor_sized`].
    #[inline(always)]
    pub(super) fn solve_sized<const NS: usize, const NW: usize, const NX: usize>(
        &mut self,
        bounds: &StageBounds,
        slacks: &[Slack],
        cone: Option<&SocSlack>,
    ) {
        let (n, ns, nw) = (self.n, size::<NS>(self.ns), size::<NW>(self.nw));
        let mut pv = std::mem::take(&mut self.v1);
        let mut qv = std::mem::take(&mut self.v2);
        let mut ftp = std::mem::take(&mut self.v3);
        let (pv_, qv_, ftp_) = (&mut pv[..ns], &mut qv[..ns], &mut ftp[..ns]);
        for i in (0..=n).rev() {
            if i > 0 {
                self.newton_gradient::<NS>(i, &self.qg, |j| j, bounds, slacks, cone, qv_);
            }
            if i == n {
                pv_.copy_from_slice(qv_);
                continue;
            }
            self.f.apply_t::<NS, NX>(pv_, ftp_);
            let l = &self.l[i * nw * nw..(i + 1) * nw * nw];
            let t = &mut self.t[i * nw..(i + 1) * nw];
            let w = &self.w[i * nw..(i + 1) * nw];
            lower_input_solve(l, &self.r2, w, |a| ftp_[self.w_at[a]], t);
            if i > 0 {
                // p = q + Fᵀp − Yᵀ t
                let yt = &self.y[i * nw * ns..(i + 1) * nw * ns];
                for (f, q) in ftp_.iter_mut().zip(&*qv_) {
                    *f += q;
                }
                combine::<NS>(pv_, Some(ftp_), yt.chunks_exact(ns).zip(&*t).map(|(ya, ta)| (-ta, ya)).take(nw));
            }
        }
        // forward pass: Δw = −L⁻ᵀ (Y Δx + t), Δx_{i+1} = F(Δx_i + E Δw_i)
        self.dx[..ns].fill(0.0);
        for i in 0..n {
            let l = &self.l[i * nw * nw..(i + 1) * nw * nw];
            let yt = &self.y[i * nw * ns..(i + 1) * nw * ns];
            let dw = &mut self.dw[i * nw..(i + 1) * nw];
            let t = &self.t[i * nw..(i + 1) * nw];
            {
                let dx = &self.dx[i * ns..(i + 1) * ns];
                for ((d, ya), ta) in dw.iter_mut().zip(yt.chunks_exact(ns)).zip(t) {
                    *d = ya[..ns].iter().zip(dx).map(|(y, x)| y * x).sum::<f64>() + ta;
                }
            }
            negated_upper_solve(l, dw);
            let (head, tail) = self.dx.split_at_mut((i + 1) * ns);
            self.f.step::<NX>(&head[i * ns..(i + 1) * ns], &self.dw[i * nw..(i + 1) * nw], &mut tail[..ns]);
        }
        self.v1 = pv;
        self.v2 = qv;
        self.v3 = ftp;
    }
}
