//! Certified upper bounds of polynomials on [0, 1] (for G of Assumption 4).
//!
//! A polynomial of degree d on [0, 1] lies in the convex hull of its Bernstein coefficients, so
//! their maximum bounds it from above, and the end coefficients are its values at 0 and 1. Halving
//! the interval (de Casteljau) gives the coefficients of each half, whose hulls shrink onto the
//! graph; branch and bound on the halves closes the gap between the upper bound and the largest
//! value seen to a relative tolerance. The result is then raised by a margin for the rounding of
//! the coefficients, so that it is an upper bound in floating point too.

/// Binomial coefficient C(n, k) as f64 (n ≤ 20 here).
fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |c, i| c * (n - i) as f64 / (i + 1) as f64)
}

/// Bernstein coefficients of `Σ a_j t^j` on [0, 1].
fn bernstein(a: &[f64]) -> Vec<f64> {
    let d = a.len() - 1;
    (0..=d).map(|i| (0..=i).map(|j| binomial(i, j) / binomial(d, j) * a[j]).sum()).collect()
}

/// The Bernstein coefficients of the two halves of an interval (de Casteljau at ½).
fn halve(b: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut work = b.to_vec();
    let d = b.len() - 1;
    let mut left = Vec::with_capacity(d + 1);
    let mut right = vec![0.0; d + 1];
    left.push(work[0]);
    right[d] = work[d];
    for r in 1..=d {
        for i in 0..=d - r {
            work[i] = 0.5 * (work[i] + work[i + 1]);
        }
        left.push(work[0]);
        right[d - r] = work[d - r];
    }
    (left, right)
}

fn max_of(v: &[f64]) -> f64 {
    v.iter().fold(f64::NEG_INFINITY, |m, x| m.max(*x))
}

/// A certified upper bound of `max over t ∈ [0, 1] of Σ a_j t^j`, within `rel` (relative to the
/// bound's size) of the true maximum; ∞ if a coefficient is not finite.
pub fn max_on_unit_interval(a: &[f64], rel: f64) -> f64 {
    if a.is_empty() {
        return f64::NEG_INFINITY;
    }
    if !a.iter().all(|v| v.is_finite()) {
        return f64::INFINITY;
    }
    let root = bernstein(a);
    let size: f64 = root.iter().map(|v| v.abs()).sum::<f64>() + a.iter().map(|v| v.abs()).sum::<f64>();
    // values actually attained (end points of every interval looked at): a lower bound
    let mut seen = root[0].max(root[root.len() - 1]);
    let mut open = vec![root];
    let mut upper = f64::NEG_INFINITY;
    // 2^40 pieces is far below any interval's rounding: the loop ends long before
    for _ in 0..40 {
        let mut next = Vec::new();
        for b in std::mem::take(&mut open) {
            let top = max_of(&b);
            if top <= seen + rel * size {
                upper = upper.max(top);
                continue;
            }
            let (l, r) = halve(&b);
            seen = seen.max(l[l.len() - 1]);
            next.push(l);
            next.push(r);
        }
        if next.is_empty() {
            break;
        }
        open = next;
    }
    for b in &open {
        upper = upper.max(max_of(b));
    }
    // rounding of the conversion and of the halvings: a few ulps of the coefficients' size
    upper.max(seen) + 256.0 * f64::EPSILON * size
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_are_tight_and_above_the_maximum() {
        // 1 − 4(t − ½)² = 4t − 4t²: maximum 1 at t = ½, where no Bernstein end coefficient is
        let b = max_on_unit_interval(&[0.0, 4.0, -4.0], 1e-12);
        assert!((1.0..1.0 + 1e-10).contains(&b), "{b}");
        // t³ − t on [0, 1] peaks at the end point 0
        let b = max_on_unit_interval(&[0.0, -1.0, 0.0, 1.0], 1e-12);
        assert!((0.0..1e-10).contains(&b), "{b}");
        assert_eq!(max_on_unit_interval(&[1.0, f64::NAN], 1e-9), f64::INFINITY);
    }
}
