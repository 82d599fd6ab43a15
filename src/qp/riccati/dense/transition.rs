//! The dense structure's products with the transition F = [A 0 B 0; 0 1 0 1; 0 0 I 0; 0 0 0 1]
//! of x_{i+1} = F (x_i + E w_i). F is sparse whatever the plant (only its ξ rows hold A and B,
//! the rest are 1s). Every product is a combination of whole contiguous columns: p F of p's
//! columns through F's nonzeros, F x of A's and B's columns, and Fᵀ v of F's ξ rows (kept as
//! columns), the 1s as additions. Each entry sums its terms in the order of F's rows or columns,
//! so the results are those of the products over F's nonzeros to the bit.

use crate::model::Matrix;

/// F by columns: column c is `entries[start[c]..start[c + 1]]`, each (row, value); its blocks A
/// (n×n) and B (n×n_u), column-major; and its ξ rows.
#[derive(Debug, Clone, Default)]
pub(super) struct Transition {
    entries: Vec<(usize, f64)>,
    start: Vec<usize>,
    nx: usize,
    a: Vec<f64>,
    b: Vec<f64>,
    /// F's ξ rows `[A[k, :], 0, B[k, :], 0]`, each as a contiguous n_s column (the columns of Fᵀ
    /// that hold A and B).
    rows: Vec<f64>,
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
            rows: Vec::with_capacity(ns * ns),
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
        self.rows.clear();
        for k in 0..nx {
            self.rows.extend((0..nx).map(|c| a[(k, c)]));
            self.rows.push(0.0);
            self.rows.extend((0..nu).map(|j| b[(k, j)]));
            self.rows.push(0.0);
        }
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

    /// `out = Fᵀ v`: (Aᵀ v_ξ, v_θ, Bᵀ v_ξ + v_u, v_θ + v_v), Aᵀ v_ξ and Bᵀ v_ξ as the combination
    /// of F's ξ rows by v_ξ (each entry sums over k in ascending order, as the dot product of A's or
    /// B's column does); `NS`, `NX` as in [`Self::congruence`].
    #[inline(always)]
    pub fn apply_t<const NS: usize, const NX: usize>(&self, v: &[f64], out: &mut [f64]) {
        debug_assert!(NX == 0 || NX == self.nx);
        let (ns, nx) = (super::sized::size::<NS>(v.len()), super::sized::size::<NX>(self.nx));
        let (ith, iv) = (nx, ns - 1);
        let terms = self.rows.chunks_exact(ns).zip(&v[..nx]).map(|(row, v)| (*v, row));
        super::sized::combine::<NS>(out, None, terms.take(nx));
        out[ith] = v[ith];
        for (o, vu) in out[nx + 1..iv].iter_mut().zip(&v[nx + 1..iv]) {
            *o += vu;
        }
        out[iv] = v[ith] + v[iv];
    }

    /// `h = Fᵀ p F` (n_s×n_s column-major, p symmetric), column by column: column r of `p F` is a
    /// combination of p's columns (through F's nonzeros), and column r of h is Fᵀ times it, a
    /// combination of F's ξ rows (`rows`) plus the 1s of its other rows. Entry (c, r) then sums
    /// F[k, c] (pF)[k, r] over k in ascending order, as the dot product of F's column c does (the
    /// zeros it adds leave the sum's bits alone), and the upper triangle is mirrored, so h is exactly
    /// symmetric. `scratch` holds one column. `NS` and `NX` are n_s and n when fixed at compile time
    /// (0: at run time; [`super::sized`]).
    #[inline(always)]
    pub fn congruence<const NS: usize, const NX: usize>(
        &self,
        ns: usize,
        p: &[f64],
        scratch: &mut [f64],
        h: &mut [f64],
    ) {
        let ns = super::sized::size::<NS>(ns);
        let nx = super::sized::size::<NX>(self.nx);
        let (ith, iv) = (nx, ns - 1);
        let pf = &mut scratch[..ns];
        for (r, hc) in h.chunks_exact_mut(ns).enumerate() {
            let terms = self.column(r).iter().map(|&(k, v)| (v, &p[k * ns..(k + 1) * ns]));
            super::sized::combine::<NS>(pf, None, terms);
            let terms = self.rows.chunks_exact(ns).zip(&pf[..nx]).map(|(row, v)| (*v, row));
            super::sized::combine::<NS>(hc, None, terms.take(nx));
            hc[ith] += pf[ith];
            hc[iv] += pf[ith];
            for j in nx + 1..iv {
                hc[j] += pf[j];
            }
            hc[iv] += pf[iv];
        }
        for c in 0..ns {
            for r in c + 1..ns {
                h[c * ns + r] = h[r * ns + c];
            }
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
        t.apply_t::<0, 0>(&x, &mut out);
        assert_eq!(out.as_slice(), (dense.transpose() * nalgebra::DVector::from_row_slice(&x)).as_slice());
        let p = Matrix::from_fn(5, 5, |r, c| 1.0 / (1.0 + r as f64 + c as f64));
        let (mut scratch, mut h) = ([0.0; 50], [0.0; 25]);
        t.congruence::<0, 0>(5, p.as_slice(), &mut scratch, &mut h);
        let want = dense.transpose() * &p * &dense;
        for (got, w) in h.iter().zip(want.as_slice()) {
            // rounding of different summation orders of O(1) terms
            assert!((got - w).abs() <= 1e-14, "{got} vs {w}");
        }
    }
}
