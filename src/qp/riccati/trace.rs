//! What each factorisation of the XY structure changed since the one before it (feature `trace`,
//! for `examples/factor_trace`): the stages whose Hessian terms (Q_i, the bounds' z/s, the cone's
//! block) differ. A backward Riccati recursion must redo every stage below the highest changed one,
//! a forward one every stage above the lowest, so the ranges bound what a partial refactorisation
//! could save (spec/performance.md, "Tried and not kept"). Off by default: the comparison costs more than the
//! factorisation.

use std::cell::RefCell;

/// One event of a step, in the order they happened.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// A factorisation.
    Factor {
        /// The lowest and highest stage (1..=n) whose Hessian terms changed since the previous
        /// factorisation, None if none did.
        changed: Option<(usize, usize)>,
        /// The stages.
        n: usize,
        /// The cone's stage (1..=n) if the factorisation holds the QCQP (20).
        cone: Option<usize>,
    },
    /// A solve with the current factors.
    Solve,
}

#[derive(Default)]
struct Log {
    steps: Vec<Vec<Event>>,
    /// The Hessian terms of the last factorisation, per stage.
    last: Vec<Vec<f64>>,
}

thread_local!(static LOG: RefCell<Log> = RefCell::new(Log::default()));

/// Starts a step: the events from here on are its own.
pub fn step() {
    LOG.with(|l| l.borrow_mut().steps.push(Vec::new()));
}

/// The steps recorded on this thread since the last call (events before the first step are
/// dropped), and forgets them.
pub fn take() -> Vec<Vec<Event>> {
    LOG.with(|l| {
        let mut l = l.borrow_mut();
        l.last.clear();
        std::mem::take(&mut l.steps)
    })
}

pub(super) fn factor(terms: Vec<Vec<f64>>, cone: Option<usize>) {
    LOG.with(|l| {
        let mut l = l.borrow_mut();
        let changed: Vec<usize> = (0..terms.len()).filter(|&i| l.last.get(i) != Some(&terms[i])).collect();
        let event = Event::Factor {
            changed: changed.first().zip(changed.last()).map(|(lo, hi)| (lo + 1, hi + 1)),
            n: terms.len(),
            cone,
        };
        l.last = terms;
        if let Some(s) = l.steps.last_mut() {
            s.push(event);
        }
    });
}

pub(super) fn solve() {
    LOG.with(|l| {
        if let Some(s) = l.borrow_mut().steps.last_mut() {
            s.push(Event::Solve);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_factorisation_reports_the_stages_whose_terms_changed() {
        take();
        step();
        factor(vec![vec![1.0], vec![2.0], vec![3.0]], None);
        solve();
        factor(vec![vec![1.0], vec![2.5], vec![3.0]], Some(3));
        factor(vec![vec![1.0], vec![2.5], vec![3.0]], None);
        let steps = take();
        assert_eq!(
            steps,
            vec![vec![
                Event::Factor { changed: Some((1, 3)), n: 3, cone: None },
                Event::Solve,
                Event::Factor { changed: Some((2, 2)), n: 3, cone: Some(3) },
                Event::Factor { changed: None, n: 3, cone: None },
            ]]
        );
    }
}
