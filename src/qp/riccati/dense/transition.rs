//! The dense structure's products with the transition F = [A 0 B 0; 0 1 0 1; 0 0 I 0; 0 0 0 1]
//! of x_{i+1} = F (x_i + E w_i). F is sparse whatever the plant (only its ξ rows hold A and B,
//! the rest are 1s): the congruence FᵀPF goes through its nonzeros, each an axpy of a whole
//! column; the products with a vector through its blocks, A and B as dense columns (axpys for
//! F x, dots for Fᵀ v) and the 1s as additions, in the order of F's columns and rows, so the
//! results are those of the products over the nonzeros.

use crate::model::Matrix;

/// F by columns: column c is `entries[start[c]..start[c + 1]]`, each (row, value); and its
/// blocks A (n×n) and B (n×n_u), column-major.
#[derive(Debug, Clone, Default)]
pub(super) struct Transition {
    entries: Vec<(usize, f64)>,
    start: Vec<usize>,
    nx: usize,
    a: Vec<f64>,
    b: Vec<f64>,
}

impl Transition {
    /// Room for any F of stage width n_s (a load then allocates nothing).
    pub fn with_capacity(ns: usize) -> Self {
        Transition {
            entries: Vec::with_capacity(ns * ns),
            start: Vec::with_capacity(ns + 1),
            nx: 0,
            a: Vec::with_capacity(ns * ns),
            b: Vec::with_capacity(ns * ns),
        }
    }

    /// F of the model (A, B): stage state [ξ (n), θ, u (n_u), v].
    pub fn load(&mut self, a: &Matrix, b: &Matrix) {
        let (nx, nu) = (a.nrows(), b.ncols());
        let ns = nx + nu + 2;
        self.entries.clear();
        self.start.clear();
        for c in 0..ns {
            self.start.push(self.entries.len());
            let column = (0..nx).filter_map(|r| {
                let v = if c < nx {
                    a[(r, c)]
                } else if (nx + 1..nx + 1 + nu).contains(&c) {
                    b[(r, c - nx - 1)]
                } else {
                    0.0
                };
                (v != 0.0).then_some((r, v))
            });
            self.entries.extend(column);
            if c == nx || c == ns - 1 {
                self.entries.push((nx, 1.0)); // θ_{i+1} = θ_i + v_i
            }
            if c > nx {
                self.entries.push((c, 1.0)); // u and v carried
            }
        }
        self.start.push(self.entries.len());
        self.nx = nx;
        self.a.clear();
        self.a.extend(a.iter());
        self.b.clear();
        self.b.extend(b.iter());
    }

    /// Column c: its nonzeros (row, value).
    #[inline(always)]
    fn column(&self, c: usize) -> &[(usize, f64)] {
        &self.entries[self.start[c]..self.start[c + 1]]
    }

    /// `out = F (x + E w)`, E placing w at the stage state's last positions (those of [u, v]):
    /// ξ' = A ξ + B (u + Δu), θ' = θ + (v + Δv), u' = u + Δu, v' = v + Δv.
    /// `NX` is n when fixed at compile time (0: at run time; [`super::sized`]).
    #[inline(always)]
    pub fn step<const NX: usize>(&self, x: &[f64], w: &[f64], out: &mut [f64]) {
        debug_assert!(NX == 0 || NX == self.nx);
        let nx = super::sized::size::<NX>(self.nx);
        let (ith, iv) = (nx, x.len() - 1);
        let (xi, rest) = out.split_at_mut(nx);
        let u = &x[nx + 1..iv];
        let from_a = self.a.chunks_exact(nx).zip(x).filter(|(_, x)| **x != 0.0).map(|(a, x)| (*x, a));
        let from_b = self.b.chunks_exact(nx).zip(u).zip(w).map(|((b, u), du)| (u + du, b)).filter(|(u, _)| *u != 0.0);
        super::sized::combine::<NX>(xi, None, from_a.chain(from_b));
        let v = x[iv] + w[w.len() - 1];
        rest[0] = x[ith] + v;
        for ((o, u), du) in rest[1..].iter_mut().zip(u).zip(w) {
            *o = u + du;
        }
        rest[rest.len() - 1] = v;
    }

    /// `out = Fᵀ v`: (Aᵀ v_ξ, v_θ, Bᵀ v_ξ + v_u, v_θ + v_v); `NX` as in [`Self::step`].
    #[inline(always)]
    pub fn apply_t<const NX: usize>(&self, v: &[f64], out: &mut [f64]) {
        debug_assert!(NX == 0 || NX == self.nx);
        let nx = super::sized::size::<NX>(self.nx);
        let (ith, iv) = (nx, v.len() - 1);
        let vx = &v[..nx];
        let dot = |col: &[f64]| -> f64 { col.iter().zip(vx).map(|(a, v)| a * v).sum() };
        for (o, a) in out.iter_mut().zip(self.a.chunks_exact(nx)) {
            *o = dot(a);
        }
        out[ith] = v[ith];
        for ((o, b), vu) in out[nx + 1..iv].iter_mut().zip(self.b.chunks_exact(nx)).zip(&v[nx + 1..iv]) {
            *o = dot(b) + vu;
        }
        out[iv] = v[ith] + v[iv];
    }

    /// `h = Fᵀ p F` (n_s×n_s column-major, p symmetric) by two sparse products of contiguous
    /// columns: `pf = p F` (column c of pf is a combination of p's columns), its transpose
    /// `g = Fᵀ p`, and `h = g F` (column c of h a combination of g's columns). Every product is an
    /// axpy of a whole column, which the fixed sizes unroll and vectorise, where the dot products
    /// of a sparse column with a dense one gathered their operands one at a time. The lower
    /// triangle is mirrored, so h is exactly symmetric. `scratch` holds 2 n_s² (pf and g).
    /// `NS` is n_s when fixed at compile time (0: `ns` at run time; [`super::sized`]).
    #[inline(always)]
    pub fn congruence<const NS: usize>(&self, ns: usize, p: &[f64], scratch: &mut [f64], h: &mut [f64]) {
        let ns = super::sized::size::<NS>(ns);
        let (pf, g) = scratch.split_at_mut(ns * ns);
        self.times::<NS>(ns, p, pf);
        for c in 0..ns {
            for r in 0..ns {
                g[r * ns + c] = pf[c * ns + r];
            }
        }
        self.times::<NS>(ns, g, h);
        for c in 0..ns {
            for r in c + 1..ns {
                h[r * ns + c] = h[c * ns + r];
            }
        }
    }

    /// `out = m F` (n_s×n_s column-major): column c of out is Σ F[k, c] m[:, k].
    #[inline(always)]
    fn times<const NS: usize>(&self, ns: usize, m: &[f64], out: &mut [f64]) {
        for (c, col) in out.chunks_exact_mut(ns).enumerate() {
            let terms = self.column(c).iter().map(|&(k, v)| (v, &m[k * ns..(k + 1) * ns]));
            super::sized::combine::<NS>(col, None, terms);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sparse_products_are_those_of_the_dense_f() {
        // a 2-state, 1-input model with a zero in A: F is 5×5
        let a = Matrix::from_row_slice(2, 2, &[1.0, 0.5, 0.0, 0.9]);
        let b = Matrix::from_row_slice(2, 1, &[0.25, 2.0]);
        let mut t = Transition::with_capacity(5);
        t.load(&a, &b);
        #[rustfmt::skip]
        let dense = Matrix::from_row_slice(5, 5, &[
            1.0, 0.5, 0.0, 0.25, 0.0,
            0.0, 0.9, 0.0, 2.0, 0.0,
            0.0, 0.0, 1.0, 0.0, 1.0,
            0.0, 0.0, 0.0, 1.0, 0.0,
            0.0, 0.0, 0.0, 0.0, 1.0,
        ]);
        assert_eq!(t.entries.len(), 9, "the zero of A is not stored");
        let x = [1.0, -2.0, 3.0, 0.5, -1.5];
        let w = [0.75, 0.125];
        let mut out = [0.0; 5];
        t.step::<0>(&x, &w, &mut out);
        let xe = nalgebra::DVector::from_row_slice(&[1.0, -2.0, 3.0, 1.25, -1.375]);
        // exact: every product and sum here is a short dyadic rational
        assert_eq!(out.as_slice(), (&dense * &xe).as_slice());
        t.apply_t::<0>(&x, &mut out);
        assert_eq!(out.as_slice(), (dense.transpose() * nalgebra::DVector::from_row_slice(&x)).as_slice());
        let p = Matrix::from_fn(5, 5, |r, c| 1.0 / (1.0 + r as f64 + c as f64));
        let (mut scratch, mut h) = ([0.0; 50], [0.0; 25]);
        t.congruence::<0>(5, p.as_slice(), &mut scratch, &mut h);
        let want = dense.transpose() * &p * &dense;
        for (got, w) in h.iter().zip(want.as_slice()) {
            // rounding of different summation orders of O(1) terms
            assert!((got - w).abs() <= 1e-14, "{got} vs {w}");
        }
    }
}
