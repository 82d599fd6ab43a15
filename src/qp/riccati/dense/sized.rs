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

impl DenseStages {
    /// The backward recursion of `Newton::factor` at stage sizes (NS, NW), 0 taking the size at
    /// run time.
    #[inline(always)]
    pub(super) fn factor_sized<const NS: usize, const NW: usize>(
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
        self.add_stage_hessian(n, &mut p, bounds, slacks, cone);
        let mut ok = true;
        for i in (0..n).rev() {
            self.f.congruence::<NS>(ns, &p, &mut pf, &mut h);
            // M = 2R + H[W, W] and its Cholesky factor L (lower, column-major)
            let l = &mut self.l[i * nw * nw..(i + 1) * nw * nw];
            for a in 0..nw {
                for b in 0..nw {
                    l[b * nw + a] = self.r2[b * nw + a] + h[self.w_at[b] * ns + self.w_at[a]];
                }
            }
            if !cholesky(l, nw) {
                ok = false;
                break;
            }
            // Y = L⁻¹ H[W, :]
            let y = &mut self.y[i * nw * ns..(i + 1) * nw * ns];
            for j in 0..ns {
                for a in 0..nw {
                    let mut v = h[j * ns + self.w_at[a]];
                    for b in 0..a {
                        v -= l[b * nw + a] * y[j * nw + b];
                    }
                    y[j * nw + a] = v / l[a * nw + a];
                }
            }
            if i == 0 {
                break;
            }
            // P = H − YᵀY + Q_i + barrier: H is symmetric, so the lower triangle, mirrored
            for c in 0..ns {
                let yc = &y[c * nw..(c + 1) * nw];
                for r in c..ns {
                    let yy: f64 = y[r * nw..(r + 1) * nw].iter().zip(yc).map(|(a, b)| a * b).sum();
                    let v = h[c * ns + r] - yy;
                    p[c * ns + r] = v;
                    p[r * ns + c] = v;
                }
            }
            self.add_stage_hessian(i, &mut p, bounds, slacks, cone);
        }
        self.p = p;
        self.pf = pf;
        self.h = h;
        ok
    }

    /// `Newton::solve` (the backward pass of the gradient and the forward pass of the step) at
    /// stage sizes (NS, NW), as [`Self::factor_sized`].
    #[inline(always)]
    pub(super) fn solve_sized<const NS: usize, const NW: usize>(
        &mut self,
        bounds: &StageBounds,
        slacks: &[Slack],
        cone: Option<&SocSlack>,
    ) {
        let (n, ns, nw) = (self.n, size::<NS>(self.ns), size::<NW>(self.nw));
        let mut pv = std::mem::take(&mut self.v1);
        let mut qv = std::mem::take(&mut self.v2);
        let mut ftp = std::mem::take(&mut self.v3);
        for i in (0..=n).rev() {
            if i > 0 {
                self.stage_gradient(i, &self.x[i * ns..(i + 1) * ns], &mut qv);
                let (list, range) = bounds.stage(i - 1, n);
                for (bd, s) in list.iter().zip(&slacks[range]) {
                    qv[bd.j] += s.gradient(bd);
                }
                if let Some(c) = cone.filter(|c| c.stage + 1 == i) {
                    for (q, g) in qv.iter_mut().zip(&c.gradient) {
                        *q += g;
                    }
                }
            }
            if i == n {
                pv.copy_from_slice(&qv);
                continue;
            }
            self.f.apply_t(&pv, &mut ftp);
            let l = &self.l[i * nw * nw..(i + 1) * nw * nw];
            let t = &mut self.t[i * nw..(i + 1) * nw];
            // r_w = 2R w_i + (Fᵀp)[W], then t = L⁻¹ r_w
            for a in 0..nw {
                let mut v: f64 = (0..nw).map(|b| self.r2[b * nw + a] * self.w[i * nw + b]).sum();
                v += ftp[self.w_at[a]];
                for b in 0..a {
                    v -= l[b * nw + a] * t[b];
                }
                t[a] = v / l[a * nw + a];
            }
            if i > 0 {
                let y = &self.y[i * nw * ns..(i + 1) * nw * ns];
                for r in 0..ns {
                    let yt: f64 = (0..nw).map(|a| y[r * nw + a] * t[a]).sum();
                    pv[r] = qv[r] + ftp[r] - yt;
                }
            }
        }
        // forward pass: Δw = −L⁻ᵀ (Y Δx + t), Δx_{i+1} = F(Δx_i + E Δw_i)
        self.dx[..ns].fill(0.0);
        for i in 0..n {
            let l = &self.l[i * nw * nw..(i + 1) * nw * nw];
            let y = &self.y[i * nw * ns..(i + 1) * nw * ns];
            let dw = &mut self.dw[i * nw..(i + 1) * nw];
            {
                let dx = &self.dx[i * ns..(i + 1) * ns];
                for a in 0..nw {
                    dw[a] = (0..ns).map(|j| y[j * nw + a] * dx[j]).sum::<f64>() + self.t[i * nw + a];
                }
            }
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
            let (head, tail) = self.dx.split_at_mut((i + 1) * ns);
            self.f.step(&head[i * ns..], &self.dw[i * nw..(i + 1) * nw], &mut tail[..ns]);
        }
        self.v1 = pv;
        self.v2 = qv;
        self.v3 = ftp;
    }
}
