//! The dense structure's stage factorisation.

/// In-place Cholesky factor (lower triangle) of the symmetric `m` (column-major k×k); false unless
/// every pivot is positive and finite.
#[inline(always)]
pub(super) fn cholesky(m: &mut [f64], k: usize) -> bool {
    for j in 0..k {
        let mut d = m[j * k + j];
        for p in 0..j {
            d -= m[p * k + j] * m[p * k + j];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        m[j * k + j] = d;
        for i in j + 1..k {
            let mut v = m[j * k + i];
            for p in 0..j {
                v -= m[p * k + i] * m[p * k + j];
            }
            m[j * k + i] = v / d;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_factor_reproduces_the_matrix_and_a_non_positive_pivot_is_refused() {
        // M = L Lᵀ with L = [[2, 0, 0], [1, 3, 0], [−1, 0.5, 1]] (column-major lower triangle)
        let l = [[2.0, 0.0, 0.0], [1.0, 3.0, 0.0], [-1.0, 0.5, 1.0]];
        let mut m = [0.0; 9];
        for c in 0..3 {
            for r in 0..3 {
                m[c * 3 + r] = (0..3).map(|k| l[r][k] * l[c][k]).sum();
            }
        }
        assert!(cholesky(&mut m, 3));
        for c in 0..3 {
            for r in c..3 {
                // exact: every entry is a small dyadic rational
                assert_eq!(m[c * 3 + r], l[r][c], "L[{r}][{c}]");
            }
        }
        // indefinite: the second pivot is 1 − 4 < 0
        let mut indefinite = [1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky(&mut indefinite, 2));
        let mut nan = [f64::NAN];
        assert!(!cholesky(&mut nan, 1));
    }
}
