//! The slacks carried across a change of the bounds' layout. The bound θ ≥ θs is kept on every
//! stage only while θ_0 < θs ([`super::newton::theta_start_implied`]), so a run that starts just
//! before the path's start changes its layout once, where θ passes θs. That step started cold:
//! 14 iterations on the binding run started 1e-12 mm early, against at most 3 on every other
//! QP before a QCQP.

use super::newton::{Slack, StageBounds};

/// `from`, the slacks of `old`, re-laid for `new` (the same N): each bound takes the slack of the
/// bound with its row in `old` (rows are numbered the same whether or not θ ≥ θs is kept), and a
/// new bound the multiplier 0, which the warm start's floors raise to s z = `MU_WARM`.
pub(super) fn relay(old: &StageBounds, new: &StageBounds, n: usize, from: &[Slack], to: &mut [Slack]) {
    for i in 0..n {
        let (old_list, old_range) = old.stage(i, n);
        let (new_list, new_range) = new.stage(i, n);
        for (bd, t) in new_list.iter().zip(&mut to[new_range]) {
            *t = match old_list.iter().position(|o| o.row == bd.row) {
                Some(p) => from[old_range.start + p],
                None => Slack::default(),
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::newton::Bound;
    use super::*;

    fn layout(rows: &[usize], last: &[usize]) -> StageBounds {
        let bound = |&row: &usize| Bound { j: row, sigma: 1.0, b: 0.0, row };
        StageBounds { each: rows.iter().map(bound).collect(), last: last.iter().map(bound).collect(), rows: 8 }
    }

    #[test]
    fn each_bound_keeps_its_slack_and_a_new_one_starts_at_zero() {
        // rows 0-5 on every stage, then θ ≥ θs (row 6) added, θ ≤ 0 (row 7) on the last
        let (old, new) = (
            layout(&[0, 1, 2, 3, 4, 5], &[0, 1, 2, 3, 4, 5, 7]),
            layout(&[0, 1, 2, 3, 4, 5, 6], &[0, 1, 2, 3, 4, 5, 6, 7]),
        );
        let n = 3;
        let from: Vec<Slack> = (0..old.count(n))
            .map(|k| Slack { s: k as f64 + 1.0, z: 10.0 * (k as f64 + 1.0), ..Slack::default() })
            .collect();
        let mut to = vec![Slack { z: -1.0, ..Slack::default() }; new.count(n)];
        relay(&old, &new, n, &from, &mut to);
        let sz: Vec<(f64, f64)> = to.iter().map(|t| (t.s, t.z)).collect();
        let mut want = Vec::new();
        for i in 0..n {
            for r in 0..6 {
                let k = (i * 6 + r) as f64 + 1.0;
                want.push((k, 10.0 * k));
            }
            want.push((0.0, 0.0));
        }
        // the last stage's θ ≤ 0 keeps its own slack, the 7th of that stage in the old layout
        want.push((19.0, 190.0));
        assert_eq!(sz, want);
        // and back: the added bound's slack is dropped
        let mut back = vec![Slack::default(); old.count(n)];
        relay(&new, &old, n, &to, &mut back);
        assert!(back.iter().zip(&from).all(|(a, b)| (a.s, a.z) == (b.s, b.z)));
    }
}
