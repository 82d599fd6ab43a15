//! The dense structure's recursion for a plant whose two axes are decoupled: A and B split,
//! under a permutation of ξ, into one block per input (x and y of a two-axis stage, each with its
//! own states). In the block order `[ξ_0.., u_0 | ξ_1.., u_1 | θ, v]` F is block diagonal,
//! `F = diag(F_0, F_1, [1 1; 0 1])` with `F_a = [A_a B_a; 0 1]`, and H = FᵀPF needs only the
//! blocks of F: a column of axis a's block is a combination of a's columns of P, on the rows of the
//! blocks from a's on, and Fᵀ of it is each block's own F_bᵀ. P and H are kept on their lower
//! block triangle and diagonal blocks (all the congruence reads), plus the full columns W that Y
//! reads; Yᵀ is stored in the block order, in which the solve ([`solve`]) carries the costate and
//! the step. The XY structure does the same for the XY table's own (33); this is any plant with
//! that split.

// The kernels index flat column-major arrays on purpose (the indices are the maths).
#![allow(clippy::needless_range_loop)]

use super::super::cone::SocSlack;
use super::super::newton::{Slack, StageBounds};
use super::sized::{input_factor, size};
use super::DenseStages;
use crate::model::Matrix;

mod solve;

/// The block order of a plant with decoupled axes, F's blocks in it, and the factorisation's
/// scratch (sized at load: a step allocates nothing).
#[derive(Debug, Clone, Default)]
pub(super) struct Axes {
    /// Whether the loaded plant splits so (else the dense structure's own recursion runs).
    pub active: bool,
    /// Block position p holds natural component `perm[p]` of `[ξ, θ, u, v]`; `inv` the inverse.
    perm: Vec<usize>,
    inv: Vec<usize>,
    /// The two axis blocks' sizes (their states and input).
    pub sizes: [usize; 2],
    /// F_a column-major (`f[a]`, sizes[a]² each) and its transpose, column-major (F_a's rows).
    f: [Vec<f64>; 2],
    ft: [Vec<f64>; 2],
    /// Union-find over ξ ∪ u for the split.
    parent: Vec<usize>,
    p: Vec<f64>,
    h: Vec<f64>,
    x: Vec<f64>,
}

impl Axes {
    /// Room for a stage of width n_s.
    pub fn with_capacity(ns: usize) -> Self {
        Axes {
            perm: Vec::with_capacity(ns),
            inv: vec![0; ns],
            f: [Vec::with_capacity(ns * ns), Vec::with_capacity(ns * ns)],
            ft: [Vec::with_capacity(ns * ns), Vec::with_capacity(ns * ns)],
            parent: Vec::with_capacity(ns),
            p: vec![0.0; ns * ns],
            h: vec![0.0; ns * ns],
            x: vec![0.0; ns],
            ..Axes::default()
        }
    }

    /// Finds the split of the model (A, B) into one block per input, if it has two inputs and
    /// A and B couple no state of one block with the other's.
    pub fn load(&mut self, a: &Matrix, b: &Matrix) {
        let (nx, nu) = (a.nrows(), b.ncols());
        self.active = false;
        if nu != 2 {
            return;
        }
        // nodes 0..nx are ξ, nx + j is u_j; an entry of A or B joins its row and column
        self.parent.clear();
        self.parent.extend(0..nx + nu);
        fn root(parent: &mut [usize], mut i: usize) -> usize {
            while parent[i] != i {
                parent[i] = parent[parent[i]];
                i = parent[i];
            }
            i
        }
        let join = |parent: &mut [usize], i: usize, j: usize| {
            let (ri, rj) = (root(parent, i), root(parent, j));
            parent[ri.max(rj)] = ri.min(rj);
        };
        for c in 0..nx {
            for r in 0..nx {
                if a[(r, c)] != 0.0 {
                    join(&mut self.parent, r, c);
                }
            }
        }
        for j in 0..nu {
            for r in 0..nx {
                if b[(r, j)] != 0.0 {
                    join(&mut self.parent, r, nx + j);
                }
            }
        }
        let (r0, r1) = (root(&mut self.parent, nx), root(&mut self.parent, nx + 1));
        if r0 == r1 {
            return;
        }
        // every state in one of the two inputs' blocks, and each block at least one state
        self.perm.clear();
        let ns = nx + nu + 2;
        for (blk, r) in [r0, r1].into_iter().enumerate() {
            let before = self.perm.len();
            for s in 0..nx {
                if root(&mut self.parent, s) == r {
                    self.perm.push(s);
                }
            }
            if self.perm.len() == before {
                return;
            }
            self.perm.push(nx + 1 + blk); // u_blk
            self.sizes[blk] = self.perm.len() - before;
        }
        if self.perm.len() != nx + nu {
            return;
        }
        self.perm.push(nx);
        self.perm.push(ns - 1);
        for (p, &j) in self.perm.iter().enumerate() {
            self.inv[j] = p;
        }
        let mut o = 0;
        for blk in 0..2 {
            let na = self.sizes[blk];
            let (f, ft) = (&mut self.f[blk], &mut self.ft[blk]);
            f.clear();
            f.resize(na * na, 0.0);
            ft.clear();
            ft.resize(na * na, 0.0);
            for c in 0..na {
                for r in 0..na {
                    let (nr, nc) = (self.perm[o + r], self.perm[o + c]);
                    // F in the natural order: ξ rows [A 0 B 0], u rows the identity
                    let v = if nr < nx {
                        if nc < nx {
                            a[(nr, nc)]
                        } else {
                            b[(nr, nc - nx - 1)]
                        }
                    } else if nr == nc {
                        1.0
                    } else {
                        0.0
                    };
                    f[c * na + r] = v;
                    ft[r * na + c] = v;
                }
            }
            o += na;
        }
        self.active = true;
    }

    /// `out` (block order) = `natural` (the natural order's components).
    pub fn gather(&self, natural: &[f64], out: &mut [f64]) {
        for (o, &j) in out.iter_mut().zip(&self.perm) {
            *o = natural[j];
        }
    }
}

/// `out[..len] = start + Σ v m[..len]` over `terms` (start: 0 when None), the sum in locals (`CAP` ≥
/// len, fixed at compile time; 0: at run time) and stored once, as [`super::sized::combine`]. The kernels call it
/// with len a constant of the block sizes, which the compiler unrolls.
#[inline(always)]
fn combine_len<'a, const CAP: usize>(
    out: &mut [f64],
    len: usize,
    start: Option<&[f64]>,
    terms: impl Iterator<Item = (f64, &'a [f64])>,
) {
    if CAP == 0 {
        let out = &mut out[..len];
        match start {
            Some(s) => out.copy_from_slice(&s[..len]),
            None => out.fill(0.0),
        }
        for (v, m) in terms {
            for (o, m) in out.iter_mut().zip(m) {
                *o = m.mul_add(v, *o);
            }
        }
        return;
    }
    let mut acc = [0.0; CAP];
    if let Some(s) = start {
        acc[..len].copy_from_slice(&s[..len]);
    }
    for (v, m) in terms {
        let m = &m[..len];
        for i in 0..len {
            acc[i] = m[i].mul_add(v, acc[i]);
        }
    }
    out[..len].copy_from_slice(&acc[..len]);
}

impl DenseStages {
    /// The backward recursion of `Newton::factor` in the block order of [`Axes`], at stage width
    /// NS and axis blocks of NA (0: at run time).
    #[inline(always)]
    pub(super) fn factor_axes<const NS: usize, const NA: usize>(
        &mut self,
        bounds: &StageBounds,
        slacks: &[Slack],
        cone: Option<&SocSlack>,
    ) -> bool {
        // two inputs (the split needs them): n_w = 3
        let (n, ns, nw) = (self.n, size::<NS>(self.ns), 3);
        debug_assert_eq!(self.nw, nw);
        let mut ax = std::mem::take(&mut self.axes);
        let nb = [size::<NA>(ax.sizes[0]), size::<NA>(ax.sizes[1])];
        let (o1, th) = (nb[0], nb[0] + nb[1]);
        let iv = th + 1;
        let w = [nb[0] - 1, th - 1, iv];
        ax.p.fill(0.0);
        self.add_stage_hessian(n, &mut ax.p, |j| ax.inv[j], bounds, slacks, cone);
        let mut ok = true;
        for i in (0..n).rev() {
            {
                let Axes { p, h, x, f, ft, .. } = &mut ax;
                // columns of block 0 on every row, of block 1 on rows o1.., of (θ, v) on θ, v
                block_columns::<NS, NA, 0>(ns, nb, p, h, x, f, ft);
                block_columns::<NS, NA, 1>(ns, nb, p, h, x, f, ft);
                // F[:, θ] = e_θ, F[:, v] = e_θ + e_v
                let (ptt, pvt, pvv) = (p[th * ns + th], p[th * ns + iv], p[iv * ns + iv]);
                h[th * ns + th] = ptt;
                h[th * ns + iv] = ptt + pvt;
                let (xt, xv) = (ptt + pvt, pvt + pvv);
                h[iv * ns + iv] = xt + xv;
                // the diagonal blocks symmetric (upper from lower), and the upper rows of the
                // columns W that are not block 0's, which Y reads
                mirror_lower(h, ns, 0, o1);
                mirror_lower(h, ns, o1, th);
                mirror_lower(h, ns, th, ns);
                for r in 0..o1 {
                    h[w[1] * ns + r] = h[r * ns + w[1]];
                }
                for r in 0..th {
                    h[iv * ns + r] = h[r * ns + iv];
                }
            }
            let h = &ax.h[..ns * ns];
            let l = &mut self.l[i * nw * nw..(i + 1) * nw * nw];
            let yt = &mut self.y[i * nw * ns..(i + 1) * nw * ns];
            if !input_factor::<NS>(l, yt, &self.r2, h, &w, ns) {
                ok = false;
                break;
            }
            if i == 0 {
                break;
            }
            // P = H − YᵀY + Q_i + barrier on the rows each block's columns keep
            let p = &mut ax.p;
            downdate::<NS>(p, h, yt, ns, nw, 0, o1);
            downdate::<NS>(p, h, yt, ns, nw, o1, th);
            downdate::<NS>(p, h, yt, ns, nw, th, ns);
            let inv = &ax.inv;
            self.add_stage_hessian(i, p, |j| inv[j], bounds, slacks, cone);
        }
        self.axes = ax;
        ok
    }
}

/// Columns of axis block `BLK` of H = FᵀPF, on the rows of the blocks from `BLK`'s on: a column of
/// P F is a combination of the block's columns of P, and each block's rows of H are F_bᵀ times it.
#[inline(always)]
fn block_columns<const NS: usize, const NA: usize, const BLK: usize>(
    ns: usize,
    nb: [usize; 2],
    p: &[f64],
    h: &mut [f64],
    x: &mut [f64],
    f: &[Vec<f64>; 2],
    ft: &[Vec<f64>; 2],
) {
    let (o, na) = if BLK == 0 { (0, nb[0]) } else { (nb[0], nb[1]) };
    let (th, iv) = (nb[0] + nb[1], nb[0] + nb[1] + 1);
    // at their lengths (constants of the sizes), so that the indices below need no checks
    let (p, h, x) = (&p[..ns * ns], &mut h[..ns * ns], &mut x[..ns]);
    let (f, ft) = (&f[BLK][..na * na], [&ft[0][..nb[0] * nb[0]], &ft[1][..nb[1] * nb[1]]]);
    for c in 0..na {
        let col = &f[c * na..(c + 1) * na];
        let terms = col.iter().enumerate().map(|(k, v)| (*v, &p[(o + k) * ns + o..(o + k + 1) * ns]));
        combine_len::<NS>(&mut x[o..ns], ns - o, None, terms);
        let hc = &mut h[(o + c) * ns..(o + c + 1) * ns];
        if BLK == 0 {
            let terms = ft[0].chunks_exact(na).zip(&x[..na]).map(|(r, v)| (*v, r));
            combine_len::<NA>(hc, na, None, terms);
        }
        let (o1, n1) = (nb[0], nb[1]);
        let terms = ft[1].chunks_exact(n1).zip(&x[o1..o1 + n1]).map(|(r, v)| (*v, r));
        combine_len::<NA>(&mut hc[o1..o1 + n1], n1, None, terms);
        hc[th] = x[th];
        hc[iv] = x[th] + x[iv];
    }
}

/// The diagonal block `lo..hi` of the column-major `h` symmetric, its upper triangle from its lower.
#[inline(always)]
fn mirror_lower(h: &mut [f64], ns: usize, lo: usize, hi: usize) {
    let h = &mut h[..ns * ns];
    for c in lo..hi {
        for r in c + 1..hi {
            h[r * ns + c] = h[c * ns + r];
        }
    }
}

/// Columns `lo..hi` of P = H − YᵀY on rows `lo..` (the block's and those below it).
#[inline(always)]
fn downdate<const NS: usize>(p: &mut [f64], h: &[f64], yt: &[f64], ns: usize, nw: usize, lo: usize, hi: usize) {
    let (p, h, yt) = (&mut p[..ns * ns], &h[..ns * ns], &yt[..ns * nw]);
    for c in lo..hi {
        let terms = yt.chunks_exact(ns).take(nw).map(|ya| (-ya[c], &ya[lo..ns]));
        let hc = &h[c * ns + lo..(c + 1) * ns];
        combine_len::<NS>(&mut p[c * ns + lo..(c + 1) * ns], ns - lo, Some(hc), terms);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::xy_table::{Discretisation, PlantParams};

    fn split(a: &Matrix, b: &Matrix) -> Option<(Vec<usize>, [usize; 2])> {
        let mut ax = Axes::with_capacity(a.nrows() + b.ncols() + 2);
        ax.load(a, b);
        ax.active.then(|| (ax.perm.clone(), ax.sizes))
    }

    #[test]
    fn the_xy_tables_split_is_the_xy_structures_permutation_and_a_coupled_plant_has_none() {
        // (33): axis x is x, ψx, ψ̇x, φ̇x (0, 2, 3, 4) with u_x, axis y the rest; the XY structure's
        // `PERM` writes the same order by hand
        let m = PlantParams::table_ii().discrete(Discretisation::Zoh);
        let (a, b) = (m.a().clone(), m.b().clone());
        assert_eq!(split(&a, &b), Some((vec![0, 2, 3, 4, 9, 1, 5, 6, 7, 10, 8, 11], [5, 5])));
        // a double integrator per axis, ξ = [x, y, ẋ, ẏ] (configs/own_model.toml)
        let di = Matrix::from_row_slice(
            4,
            4,
            &[1.0, 0.0, 1e-3, 0.0, 0.0, 1.0, 0.0, 1e-3, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        );
        let b2 = Matrix::from_row_slice(4, 2, &[0.0, 0.0, 0.0, 0.0, 10.0, 0.0, 0.0, 10.0]);
        assert_eq!(split(&di, &b2), Some((vec![0, 2, 5, 1, 3, 6, 4, 7], [3, 3])));
        // one coupling entry (ẋ from ẏ) joins the axes: no split
        let mut coupled = di.clone();
        coupled[(2, 3)] = 5e-4;
        assert_eq!(split(&coupled, &b2), None);
        // an input driving both axes, or a single input: no split
        let mut shared = b2.clone();
        shared[(3, 0)] = 1.0;
        assert_eq!(split(&di, &shared), None);
        assert_eq!(split(&di, &b2.columns(0, 1).into_owned()), None);
        // a state that neither input reaches belongs to no axis: no split
        let mut free = Matrix::identity(5, 5);
        free.view_mut((0, 0), (4, 4)).copy_from(&di);
        let b5 = b2.clone().insert_row(4, 0.0);
        assert_eq!(split(&free, &b5), None);
    }
}
