//! The Riccati backend's safeguards and fallbacks under injected faults
//! (`qp::riccati::faults`: a failed pivot, a NaN dual residual or a NaN iterate on chosen time
//! steps), through the whole controller on the 6-state slot (configs/slot_three_state_axes.toml).
//! A module of its own, above `qp`, `config`, `controller` and `simulation`, so that the test's
//! imports add no edge into `qp`.

use crate::config::RunConfig;
use crate::controller::{ContractionOutcome, Controller, StepBudget};
use crate::model::{Model, Vector};
use crate::path::Path;
use crate::qp::riccati::faults::{Fault, Faults, RunRecord};
use crate::qp::{ClarabelBackend, MpcProblem, QpBackend, QpStatus, RiccatiBackend, SocConstraint};
use crate::simulation::{rest_at_start, ClosedLoop, Plant, RunOptions, StepRecord};

/// The slot's configuration, path, model and start at rest.
fn slot() -> (RunConfig, Box<dyn Path>, Model, Vector, f64) {
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/slot_three_state_axes.toml");
    let cfg = RunConfig::read(&file).unwrap();
    let path = cfg.path.build().unwrap();
    let model = cfg.controller_model().unwrap();
    let (xi, th) = rest_at_start(path.as_ref(), &model);
    (cfg, path, model, xi, th)
}

/// The slot's first `steps` steps under `budget`, with `faults`: what they logged, and what
/// `read` takes from the backend at the end.
fn slot_run_reading<T>(
    faults: Option<Faults>,
    budget: Option<StepBudget>,
    steps: usize,
    read: impl FnOnce(&RiccatiBackend) -> T,
) -> (Vec<StepRecord>, T) {
    let (mut cfg, path, model, xi, th) = slot();
    cfg.controller.step_budget = budget;
    let mut backend = RiccatiBackend::new(cfg.controller.solver);
    if let Some(f) = faults {
        backend = backend.with_faults(f);
    }
    let c = Controller::new(path.as_ref(), model.clone(), cfg.controller.clone()).unwrap();
    let options = RunOptions { max_steps: Some(steps), ..RunOptions::default() };
    let mut run = ClosedLoop::new(c.with_backend(Box::new(backend)), Plant::nominal(&model), options, xi, th).unwrap();
    while run.has_next_step() {
        run.advance();
    }
    let read = read(run.controller().backend_as::<RiccatiBackend>().unwrap());
    (run.finish().log, read)
}

/// What 150 steps with `faults` logged, and the backend's (QP, QCQP) fallbacks and the strikes.
fn slot_run(faults: Option<Faults>, budget: Option<StepBudget>) -> (Vec<StepRecord>, [u64; 3]) {
    slot_run_reading(faults, budget, 150, |b| [b.qp_fallbacks(), b.qcqp_fallbacks(), u64::from(b.faults_struck())])
}

/// The first step (k) whose QCQP the backend solved itself, and the first that solved no
/// QCQP (the QP satisfied (20)), in the run without faults.
fn steps_of_interest() -> (usize, usize) {
    let (log, counts) = slot_run(None, None);
    assert_eq!(counts, [0, 0, 0]);
    let solved = |r: &&StepRecord| r.contraction == ContractionOutcome::QcqpSolved;
    let qcqp = log.iter().filter(solved).find(|r| r.qcqp_solver == Some(RiccatiBackend::NAME)).unwrap().k;
    let qp = log.iter().find(|r| r.contraction == ContractionOutcome::SatisfiedByQp).unwrap().k;
    (qcqp, qp)
}

/// The slot's configuration, its first QP (at rest, after Procedure 1), and that QP with (20)'s
/// bound 2 above the reach bound (feasible: tests/spec_riccati_qcqp.rs).
fn first_qp_and_qcqp() -> (RunConfig, MpcProblem, MpcProblem) {
    let (cfg, path, model, xi, th) = slot();
    let mut c = Controller::new(path.as_ref(), model, cfg.controller.clone()).unwrap();
    c.initialise(&xi, th).unwrap();
    let qp = c.problem(&xi, th, c.warm_start()).unwrap();
    let soc = c.contraction_constraint(&xi, th).unwrap();
    let least = soc.p * (-qp.theta0 - soc.stage as f64 * qp.limits.v_max);
    let qcqp = MpcProblem { contraction: Some(SocConstraint { rhs: least + 2.0, ..soc }), ..qp.clone() };
    (cfg, qp, qcqp)
}

fn faults(fault: Fault, k: usize) -> Option<Faults> {
    // the backend's time step of controller step k (Procedure 1 shares the first)
    Some(Faults::new(fault, vec![k as u64 + 1]))
}

#[test]
fn a_failed_pivot_hands_the_step_to_clarabel_and_the_run_goes_on() {
    let (k_qcqp, k_qp) = steps_of_interest();
    // a QP step: the polish's factorisation and the iterations' fail, the QP goes to Clarabel
    let (log, [qp, qcqp, struck]) = slot_run(faults(Fault::Pivot, k_qp), None);
    let r = &log[k_qp];
    assert!(struck >= 1 && (qp, qcqp) == (1, 0), "{qp} {qcqp} {struck}");
    assert_eq!((r.qp_solver, r.contraction), (Some(ClarabelBackend::NAME), ContractionOutcome::SatisfiedByQp));
    assert!(r.status.is_usable() && log[k_qp + 1].qp_solver == Some(RiccatiBackend::NAME));
    // a QCQP step: the QP, then the QCQP's polish (its factorisation's exit), both starts
    let (log, [qp, qcqp, _]) = slot_run(faults(Fault::Pivot, k_qcqp), None);
    let r = &log[k_qcqp];
    assert_eq!((qp, qcqp), (1, 1));
    assert_eq!((r.qcqp_solver, r.contraction), (Some(ClarabelBackend::NAME), ContractionOutcome::QcqpSolved));
    assert!(r.status.is_usable());
}

#[test]
fn a_non_finite_dual_residual_or_iterate_is_a_numerical_error_not_a_solution() {
    let (k_qcqp, _) = steps_of_interest();
    for fault in [Fault::DualResidual, Fault::Iterate] {
        let (log, [qp, qcqp, struck]) = slot_run(faults(fault, k_qcqp), None);
        let r = &log[k_qcqp];
        assert!(struck >= 1 && (qp, qcqp) == (1, 1), "{fault:?}: {qp} {qcqp} {struck}");
        assert_eq!((r.qp_solver, r.qcqp_solver), (Some(ClarabelBackend::NAME), Some(ClarabelBackend::NAME)));
        assert!(r.u.iter().all(|u| u.is_finite()) && r.status.is_usable(), "{fault:?}: {r:?}");
    }
}

#[test]
fn under_a_step_budget_a_failed_pivot_is_reported_and_nothing_goes_to_clarabel() {
    let (k_qcqp, _) = steps_of_interest();
    let budget = Some(StepBudget { iterations: Some(100), time_ms: None });
    let (log, [qp, qcqp, struck]) = slot_run(faults(Fault::Pivot, k_qcqp), budget);
    let r = &log[k_qcqp];
    assert!(struck >= 1 && (qp, qcqp) == (0, 0), "{qp} {qcqp} {struck}");
    // the QP failed: the step applies its fallback plan, and the QCQP is not tried
    assert_eq!((r.status, r.contraction), (QpStatus::NumericalError, ContractionOutcome::QpFailed));
    assert_eq!(r.qcqp_solver, None);
    assert!(log[k_qcqp + 1].status.is_usable());
}

#[test]
fn a_fallback_reports_clarabels_iterations_plus_each_failed_factorisation() {
    // the slot's first QP, and its first QCQP with (20)'s bound 2 above the reach bound (feasible:
    // tests/spec_riccati_qcqp.rs), every factorisation of its time step failing: the backend
    // spends one iteration on the failed factorisation (the first iteration's), then hands the
    // problem to Clarabel
    let (cfg, qp, qcqp) = first_qp_and_qcqp();
    for (problem, with_cone) in [(qp, false), (qcqp, true)] {
        let clarabel = ClarabelBackend::new(cfg.controller.solver).solve(&problem);
        let mut backend = RiccatiBackend::new(cfg.controller.solver).with_faults(Faults::new(Fault::Pivot, vec![1]));
        let out = backend.solve(&problem);
        let struck = backend.faults_struck();
        assert_eq!((out.solver, out.status), (ClarabelBackend::NAME, clarabel.status), "{with_cone}");
        assert!(struck >= 1, "{with_cone}");
        assert_eq!(out.iterations, clarabel.iterations + struck, "{with_cone}");
    }
}

#[test]
fn a_qcqp_whose_polish_and_starts_fail_reports_each_failed_factorisation_beside_clarabels() {
    // The slot's first QP, then on the same time step its QCQP with (20)'s bound 2 above the
    // reach bound, every factorisation that holds the cone failing: the QP is solved, the QCQP's
    // polish (from the QP's iterate) fails at its first factorisation, then its start, and the
    // QCQP goes to Clarabel with one iteration counted for each failure.
    let (cfg, qp, qcqp) = first_qp_and_qcqp();
    let clarabel = ClarabelBackend::new(cfg.controller.solver).solve(&qcqp);
    let mut backend = RiccatiBackend::new(cfg.controller.solver).with_faults(Faults::new(Fault::ConePivot, vec![1]));
    let first = backend.solve(&qp);
    assert_eq!((first.status, first.solver, backend.faults_struck()), (QpStatus::Solved, RiccatiBackend::NAME, 0));
    let out = backend.solve(&qcqp);
    let struck = backend.faults_struck();
    assert_eq!((out.solver, out.status, backend.qcqp_fallbacks()), (ClarabelBackend::NAME, clarabel.status, 1));
    assert_eq!(out.iterations, clarabel.iterations + struck);
}

/// The slot's first `steps` steps under `budget`, with `faults` (every run of the iterations
/// counted), and the backend's count of late polishes.
fn counted_slot_run(faults: Faults, budget: Option<StepBudget>, steps: usize) -> (Vec<StepRecord>, Faults, u64) {
    let read = |b: &RiccatiBackend| (b.faults().unwrap().clone(), b.qcqp_polished_late());
    let (log, (faults, late)) = slot_run_reading(Some(faults), budget, steps, read);
    (log, faults, late)
}

/// The runs that are a QCQP's second start: a step's second run of the iterations on (20).
fn second_starts(runs: &[RunRecord]) -> impl Iterator<Item = &RunRecord> {
    runs.iter()
        .enumerate()
        .filter(move |(i, r)| {
            let iterations_on_20 = |q: &&RunRecord| q.step == r.step && q.qcqp && !q.hold;
            r.qcqp && !r.hold && runs[..*i].iter().filter(iterations_on_20).count() == 1
        })
        .map(|(_, r)| r)
}

/// A run's accounting: it reports the Newton steps it took (one more where it stops on the
/// point it evaluated, a certificate or a non-finite value, before its step), within its cap,
/// and the iterations stop at the cap only once it is spent.
fn assert_accounted(r: &RunRecord) {
    let evaluated = !r.hold && matches!(r.status, QpStatus::Infeasible | QpStatus::NumericalError);
    assert_eq!(r.reported, r.taken + u32::from(evaluated), "{r:?}");
    assert!(r.reported <= r.max_iter, "{r:?}");
    if !r.hold && r.status == QpStatus::MaxIterations {
        assert_eq!(r.reported, r.max_iter, "{r:?}");
    }
}

#[test]
fn every_run_reports_the_newton_steps_it_took_and_a_step_keeps_its_budget() {
    // budgets from below the QP's warm solve (6: 674 runs capped) to above the QCQP's longest
    // polish (24), and none; under 45 and 50 the polish near a QCQP's iterations' end fails
    // close to the first start's cap (45: 2 rounds left; 50: 4-7 iterations into a cap of 18-19),
    // and under 13 a QCQP's second start solves by it
    let (mut capped, mut late, mut second_starts_polished) = (0, 0, 0);
    for budget in [None, Some(6), Some(10), Some(13), Some(14), Some(24), Some(45), Some(50)] {
        let (_, Faults { runs, .. }, polished_late) =
            counted_slot_run(Faults::counting(), budget.map(StepBudget::iterations), 2000);
        runs.iter().for_each(assert_accounted);
        // the backend's count of late polishes is the runs', a QCQP's second start's included
        assert_eq!(polished_late, runs.iter().filter(|r| r.cone_polished).count() as u64, "{budget:?}");
        second_starts_polished += second_starts(&runs).filter(|r| r.cone_polished).count();
        capped += runs.iter().filter(|r| !r.hold && r.status == QpStatus::MaxIterations).count();
        late += runs.iter().filter(|r| !r.hold && r.kept_factors > 0).count();
        let Some(b) = budget else { continue };
        // a step's solves together (the first time step's are Procedure 1's, not budgeted)
        let mut per_step = std::collections::BTreeMap::new();
        for r in runs.iter().filter(|r| r.step > 1) {
            *per_step.entry(r.step).or_insert(0) += r.taken;
        }
        let over: Vec<_> = per_step.iter().filter(|(_, &taken)| taken > b).collect();
        assert!(over.is_empty(), "budget {b}: steps over it {over:?}");
    }
    // what the test exercises: runs stopped by their cap, and late polishes
    assert!(capped > 100 && late > 100, "{capped} capped, {late} late polishes");
    assert!(second_starts_polished > 0, "no second start polished late");
}

#[test]
fn a_deadline_that_passes_during_the_late_polish_of_a_qcqp_ends_it_over_budget_and_counted() {
    // the first QCQP whose polish near the iterations' end factors twice or more (it needs a
    // round after the first)
    let (_, counted, _) = counted_slot_run(Faults::counting(), None, 2000);
    let late = counted.runs.iter().find(|r| !r.hold && r.kept_factors >= 2).expect("a late polish of 2 rounds");
    // the step's budget, 200 ms, is ~400 times the slot's longest step in the test profile; the
    // stall, 300 ms, takes the first factorisation of that polish past it
    let (ms, stall) = (200.0, std::time::Duration::from_millis(300));
    let faults = Faults::new(Fault::Stall(stall), vec![late.step]);
    let (log, stalled, _) = counted_slot_run(faults, Some(StepBudget::time_ms(ms)), late.step as usize);
    assert_eq!(stalled.struck, 1, "the stall did not strike: {late:?}");
    // no factorisation after the deadline: the polish's next round, the iterations and the
    // QCQP's second start all stop before theirs
    assert_eq!(stalled.after_stall, 0);
    let here: Vec<_> = stalled.runs.iter().filter(|r| r.step == late.step).collect();
    here.iter().for_each(|r| assert_accounted(r));
    let hit = here.iter().find(|r| r.kept_factors > 0).unwrap();
    assert_eq!((hit.status, hit.kept_factors), (QpStatus::OverBudget, 1), "{hit:?}");
    // the steps before it ran as without a budget
    let before: Vec<_> = counted.runs.iter().filter(|r| r.step < late.step).collect();
    assert_eq!(before, stalled.runs.iter().filter(|r| r.step < late.step).collect::<Vec<_>>());
    let k = late.step as usize - 1;
    assert_eq!((log[k].k, log[k].contraction), (k, ContractionOutcome::OverBudget), "{:?}", log[k]);
}
