//! The fixed-size kernels of the XY structure: the permutation of the stage state, F's blocks and
//! the products with them, the 3×3 Cholesky factor, and the downdate of the Riccati recursion.

// The kernels index fixed-size arrays with constant bounds on purpose: LLVM unrolls and
// vectorises them (spec/performance.md).
#![allow(clippy::needless_range_loop)]

use crate::model::xy_table::{NU, NX};
use crate::model::LinearModel;
use nalgebra::SMatrix;

/// Stage state dimension: ξ (8), θ, u_{i−1} (2), v_{i−1}.
pub(super) const NS: usize = NX + 1 + NU + 1;
/// Stage input dimension: Δu (2), Δv.
pub(super) const NW: usize = NU + 1;
/// One axis block of the permuted state: position, ψ, ψ̇, φ̇, u.
pub(super) const NA: usize = 5;
/// Indices of θ, u and v in the natural stage order `[ξ, θ, u, v]`.
pub(super) const ITH: usize = NX;
pub(super) const IU: usize = NX + 1;
pub(super) const IV: usize = NX + 1 + NU;

/// Position p of the permuted stage state holds component `PERM[p]` of `[ξ, θ, u, v]`:
/// axis x (x, ψx, ψ̇x, φ̇x, ux), axis y (y, ψy, ψ̇y, φ̇y, uy), then (θ, v). In this order F is
/// block diagonal with blocks of 5, 5 and 2, and every product with F is three small dense ones.
pub(super) const PERM: [usize; NS] = [0, 2, 3, 4, IU, 1, 5, 6, 7, IU + 1, ITH, IV];
/// The inverse of [`PERM`]: component j of `[ξ, θ, u, v]` is at position `INV[j]`.
pub(super) const INV: [usize; NS] = [0, 5, 1, 2, 3, 6, 7, 8, 10, 4, 9, 11];
/// Offsets of the two axis blocks.
pub(super) const AXES: [usize; 2] = [0, NA];
/// Positions of θ and v.
pub(super) const PTH: usize = 2 * NA;
pub(super) const PV: usize = 2 * NA + 1;
/// Positions of u_x, u_y, v: the input enters as G = F[:, W] (w increments u and v).
pub(super) const W: [usize; NW] = [NA - 1, 2 * NA - 1, PV];
/// Positions of x, y, θ, the variables of the stage cost (13).
pub(super) const C3: [usize; 3] = [0, NA, PTH];

/// A permuted stage vector.
pub(super) type V = [f64; NS];
/// A 12×12 matrix, column-major: `m[c][r]`.
pub(super) type M = [[f64; NS]; NS];
pub(super) type V3 = [f64; NW];
pub(super) type M3 = [[f64; 3]; 3];

/// Four adjacent entries of a stage vector: the unit the kernels' loops are written in, so that
/// each product is four isomorphic lanes (one 256-bit multiply-add) whatever LLVM's cost model
/// makes of the code around it (spec/performance.md, "Kernels (XY)").
pub(super) type L4 = [f64; 4];

/// Entries i..i+4.
#[inline(always)]
pub(super) fn ld(v: &V, i: usize) -> L4 {
    [v[i], v[i + 1], v[i + 2], v[i + 3]]
}

#[inline(always)]
pub(super) fn st(v: &mut V, i: usize, l: L4) {
    v[i..i + 4].copy_from_slice(&l);
}

/// a·b lane by lane, b broadcast.
#[inline(always)]
pub(super) fn mul4(a: L4, b: f64) -> L4 {
    [a[0] * b, a[1] * b, a[2] * b, a[3] * b]
}

/// a·b + c lane by lane, b broadcast.
#[inline(always)]
pub(super) fn fma4(a: L4, b: f64, c: L4) -> L4 {
    [fma(a[0], b, c[0]), fma(a[1], b, c[1]), fma(a[2], b, c[2]), fma(a[3], b, c[3])]
}

/// The first lane group that covers rows `r0..NS` (rows below r0 are computed too, and unused).
#[inline(always)]
pub(super) const fn first_group(r0: usize) -> usize {
    r0 / 4 * 4
}

/// F of the permuted stage, `F = diag(F_x, F_y, [1 1; 0 1])` with `F_a = [A_a B_a; 0 1]`.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Dynamics {
    /// The 4×4 blocks A_a of the two axes, column-major: `a[axis][c][r]`.
    a: [[[f64; 4]; 4]; 2],
    /// The same, row-major (`at[axis][r][c]`): the columns of A_aᵀ, so that the products with Fᵀ
    /// are whole four-lane multiply-adds as those with F are.
    at: [[[f64; 4]; 4]; 2],
    /// The input columns B_a.
    b: [[f64; 4]; 2],
}

impl Dynamics {
    /// The blocks of the model's F, or None unless the model is the XY table's shape (8 states in
    /// the order of (33), 2 inputs, x and y in rows 0 and 1) with decoupled axes: then the block
    /// products would be wrong and the backend uses its dense structure.
    pub(super) fn from_model(model: &LinearModel) -> Option<Self> {
        if model.nx() != NX || model.nu() != NU || model.position() != [0, 1] {
            return None;
        }
        let (a, b) = (model.a(), model.b());
        // F in the natural order [ξ, θ, u, v]: x_{i+1} = F (x_i + E w_i)
        let mut full = SMatrix::<f64, NS, NS>::zeros();
        full.fixed_view_mut::<NX, NX>(0, 0).copy_from(a);
        full.fixed_view_mut::<NX, NU>(0, IU).copy_from(b);
        full[(ITH, ITH)] = 1.0;
        full[(ITH, IV)] = 1.0;
        for j in 0..NU {
            full[(IU + j, IU + j)] = 1.0;
        }
        full[(IV, IV)] = 1.0;
        let block = |p: usize| p.min(PTH) / NA;
        let mut d = Dynamics::default();
        for pc in 0..NS {
            for pr in 0..NS {
                let v = full[(PERM[pr], PERM[pc])];
                let (ax, r, c) = (block(pr), pr % NA, pc % NA);
                if ax != block(pc) {
                    if v != 0.0 {
                        return None;
                    }
                } else if pr < PTH && r < 4 {
                    if c < 4 {
                        d.a[ax][c][r] = v;
                        d.at[ax][r][c] = v;
                    } else {
                        d.b[ax][r] = v;
                    }
                }
            }
        }
        Some(d)
    }

    /// F x.
    #[inline(always)]
    pub(super) fn apply(&self, x: &V) -> V {
        let mut out = [0.0; NS];
        for (ax, &o) in AXES.iter().enumerate() {
            let mut l = mul4(self.b[ax], x[o + 4]);
            for c in 0..4 {
                l = fma4(self.a[ax][c], x[o + c], l);
            }
            st(&mut out, o, l);
            out[o + 4] = x[o + 4];
        }
        out[PTH] = x[PTH] + x[PV];
        out[PV] = x[PV];
        out
    }

    /// F (x + E w): the step of the stage dynamics.
    #[inline(always)]
    pub(super) fn step(&self, x: &V, w: &V3) -> V {
        let mut xe = *x;
        for r in 0..NW {
            xe[W[r]] += w[r];
        }
        self.apply(&xe)
    }

    /// `out[axis] = F_aᵀ v[axis]` for one axis block: A_aᵀ's part as a combination of its columns
    /// (each lane sums over r in the order of a dot product of A_a's column, so the result is the
    /// same to the bit), B_aᵀ's as a dot product.
    #[inline(always)]
    pub(super) fn axis_t(&self, ax: usize, v: &V, out: &mut V) {
        let o = AXES[ax];
        let mut l = mul4(self.at[ax][0], v[o]);
        for r in 1..4 {
            l = fma4(self.at[ax][r], v[o + r], l);
        }
        st(out, o, l);
        let mut acc = v[o + 4];
        for r in 0..4 {
            acc = fma(self.b[ax][r], v[o + r], acc);
        }
        out[o + 4] = acc;
    }

    /// `out[(θ, v)] = [1 0; 1 1] v[(θ, v)]`.
    #[inline(always)]
    pub(super) fn theta_t(v: &V, out: &mut V) {
        out[PTH] = v[PTH];
        out[PV] = v[PTH] + v[PV];
    }

    /// Fᵀ v; its entries at W are Gᵀ v.
    #[inline(always)]
    pub(super) fn apply_t(&self, v: &V) -> V {
        let mut out = [0.0; NS];
        self.axis_t(0, v, &mut out);
        self.axis_t(1, v, &mut out);
        Self::theta_t(v, &mut out);
        out
    }

    /// Column c of axis `ax` of P F, rows `R0..` (and the rows of its first lane group below).
    #[inline(always)]
    pub(super) fn pf_column<const R0: usize>(&self, p: &M, ax: usize, c: usize) -> V {
        let o = AXES[ax];
        let mut x = [0.0; NS];
        let f = if c < 4 {
            &self.a[ax][c]
        } else {
            x[first_group(R0)..].copy_from_slice(&p[o + 4][first_group(R0)..]);
            &self.b[ax]
        };
        for g in (first_group(R0)..NS).step_by(4) {
            let mut l = ld(&x, g);
            for k in 0..4 {
                l = fma4(ld(&p[o + k], g), f[k], l);
            }
            st(&mut x, g, l);
        }
        x
    }

    /// The lower block triangle and the diagonal blocks of H = Fᵀ P F from those of P (the
    /// upper blocks of P are never read), plus columns W of H in full; the diagonal blocks
    /// symmetrised.
    #[inline(always)]
    pub(super) fn congruence(&self, p: &M, h: &mut M) {
        // columns of axis x: every row
        for c in 0..NA {
            let x = self.pf_column::<0>(p, 0, c);
            h[c] = self.apply_t(&x);
        }
        // columns of axis y: rows of axis y and (θ, v). The loop is kept a loop (its bound hidden
        // from the optimiser): unrolled, LLVM hoisted 25 broadcasts of A_y, B_y and spilled them,
        // and computed the columns in scalar multiply-adds from the stack (−2.2 % of all
        // instructions rolled; axis x's loop rolled too costs +5.8 %: spec/performance.md, "Kernels (XY)")
        for c in 0..std::hint::black_box(NA) {
            let x = self.pf_column::<NA>(p, 1, c);
            self.axis_t(1, &x, &mut h[NA + c]);
            Self::theta_t(&x, &mut h[NA + c]);
        }
        // columns θ and v: rows (θ, v); F[:, θ] = e_θ, F[:, v] = e_θ + e_v
        let x = p[PTH];
        Self::theta_t(&x, &mut h[PTH]);
        let mut x = p[PTH];
        for r in PTH..NS {
            x[r] += p[PV][r];
        }
        Self::theta_t(&x, &mut h[PV]);
        // the upper rows of columns u_y and v, which Y = L⁻¹H[W, :] reads
        for i in 0..NA {
            h[W[1]][i] = h[i][W[1]];
        }
        for i in 0..PTH {
            h[PV][i] = h[i][PV];
        }
        for (lo, hi) in [(0, NA), (NA, PTH), (PTH, NS)] {
            for c in lo..hi {
                for r in lo..c {
                    let m = 0.5 * (h[c][r] + h[r][c]);
                    h[c][r] = m;
                    h[r][c] = m;
                }
            }
        }
    }
}

/// The Cholesky factor of a 3×3 positive definite matrix, with reciprocal pivots.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Chol3 {
    pub l10: f64,
    pub l20: f64,
    pub l21: f64,
    pub inv: V3,
}

impl Chol3 {
    /// None unless every pivot is positive and finite.
    #[inline(always)]
    pub(super) fn new(m: &M3) -> Option<Self> {
        let ok = |d: f64| (d > 0.0 && d.is_finite()).then(|| 1.0 / d.sqrt());
        let i0 = ok(m[0][0])?;
        let (l10, l20) = (m[1][0] * i0, m[2][0] * i0);
        let i1 = ok(m[1][1] - l10 * l10)?;
        let l21 = (m[2][1] - l20 * l10) * i1;
        let i2 = ok(m[2][2] - l20 * l20 - l21 * l21)?;
        Some(Chol3 { l10, l20, l21, inv: [i0, i1, i2] })
    }

    /// L⁻¹ b.
    #[inline(always)]
    pub(super) fn solve_lower(&self, b: &V3) -> V3 {
        let t0 = b[0] * self.inv[0];
        let t1 = fma(-self.l10, t0, b[1]) * self.inv[1];
        let t2 = fma(-self.l21, t1, fma(-self.l20, t0, b[2])) * self.inv[2];
        [t0, t1, t2]
    }

    /// L⁻ᵀ t.
    #[inline(always)]
    pub(super) fn solve_upper(&self, t: &V3) -> V3 {
        let x2 = t[2] * self.inv[2];
        let x1 = fma(-self.l21, x2, t[1]) * self.inv[1];
        let x0 = fma(-self.l20, x2, fma(-self.l10, x1, t[0])) * self.inv[0];
        [x0, x1, x2]
    }
}

/// What the factorisation keeps of stage i: with `M_i = R + GᵀP_{i+1}G = LLᵀ` and
/// `Y = L⁻¹ GᵀP_{i+1}F`, the feedback is `K = −L⁻ᵀY` and `P_i = Q_i + FᵀP_{i+1}F − YᵀY`.
#[derive(Debug, Clone, Copy)]
pub(super) struct StageFactor {
    pub y: [V; NW],
    pub l: Chol3,
}

impl Default for StageFactor {
    fn default() -> Self {
        StageFactor { y: [[0.0; NS]; NW], l: Chol3::default() }
    }
}

/// Rows `R0..` of column c of `H − YᵀY` (and the rows of its first lane group below).
#[inline(always)]
pub(super) fn downdate<const R0: usize>(pc: &mut V, hc: &V, y: &[V; NW], c: usize) {
    let (a, b, d) = (y[0][c], y[1][c], y[2][c]);
    for g in (first_group(R0)..NS).step_by(4) {
        let l = fma4(ld(&y[2], g), -d, fma4(ld(&y[1], g), -b, fma4(ld(&y[0], g), -a, ld(hc, g))));
        st(pc, g, l);
    }
}

#[inline(always)]
pub(super) fn dot(a: &V, b: &V) -> f64 {
    let mut s = 0.0;
    for r in 0..NS {
        s = fma(a[r], b[r], s);
    }
    s
}

#[inline(always)]
pub(super) fn mul3(m: &M3, v: &V3) -> V3 {
    std::array::from_fn(|r| fma(m[r][2], v[2], fma(m[r][1], v[1], m[r][0] * v[0])))
}

/// a·b + c with one rounding. Every build computes the same number: a vector FMA in the AVX2
/// build, the hardware instruction on targets that always have one (aarch64), the correctly
/// rounded library call in x86-64's baseline build (slow, but only for CPUs without FMA and for
/// the test that the builds agree to the bit).
#[inline(always)]
pub(super) fn fma(a: f64, b: f64, c: f64) -> f64 {
    a.mul_add(b, c)
}
