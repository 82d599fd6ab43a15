//! A budget per step (`ControllerSettings::step_budget`): the Riccati backend keeps it and hands
//! nothing to Clarabel under it, Clarabel keeps it too, and a step that runs out reports it and
//! applies the documented result (the QP's last iterate, the QP's solution for the QCQP).

use mpcc::controller::{ContractionOutcome, StepBudget};
use mpcc::qp::{BackendKind, ClarabelBackend, QpBackend, QpStatus, RiccatiBackend, SolveBudget};
use mpcc::reference::*;
use mpcc::simulation::{closed_loop, rest_at_start, RunStatus, SimulationSettings};
use mpcc::Discretisation;
use std::time::{Duration, Instant};

fn table_iii(budget: Option<StepBudget>) -> mpcc::simulation::RunResult {
    table_iii_on(BackendKind::Riccati, budget, None)
}

/// Table III's (10, 10) run (with (20)) on `backend` under `budget`, to `max_steps`.
fn table_iii_on(
    backend: BackendKind,
    budget: Option<StepBudget>,
    max_steps: Option<usize>,
) -> mpcc::simulation::RunResult {
    let opts = ReproduceOptions { backend, ..ReproduceOptions::default() };
    let path = reference_path();
    let mut sim = SimulationSettings::nominal(Discretisation::Zoh);
    sim.max_steps = max_steps.or(sim.max_steps);
    let mut s = settings_for(&TABLE_III[0], &opts);
    s.step_budget = budget;
    let (xi, th) = rest_at_start(&path, &sim.controller_model());
    closed_loop(&path, &sim, &s, xi, th).unwrap().run()
}

/// The settings of Table III's (10, 10) run on `backend`, without (20), and its first QP from rest.
fn first_qp(backend: BackendKind) -> (mpcc::ControllerSettings, mpcc::qp::MpcProblem) {
    let opts = ReproduceOptions { backend, contraction: false, ..ReproduceOptions::default() };
    let path = reference_path();
    let sim = SimulationSettings::nominal(Discretisation::Zoh);
    let s = settings_for(&TABLE_III[0], &opts);
    let c = mpcc::Controller::new(&path, sim.controller_model(), s.clone()).unwrap();
    let (xi, th) = rest_at_start(&path, &sim.controller_model());
    let prob = c.problem(&xi, th, c.warm_start()).unwrap();
    (s, prob)
}

#[test]
fn table_iii_completes_within_a_budget_of_three_factorisations_a_step() {
    let free = table_iii(None);
    let budget = 3;
    let run = table_iii(Some(StepBudget::iterations(budget)));
    assert_eq!(run.status, RunStatus::Completed);
    let log = &run.log[..run.summary.steps];
    // the cap is the budget's: no step spends more
    assert!(log.iter().all(|r| r.iterations <= budget), "{:?}", log.iter().map(|r| r.iterations).max());
    let over = log.iter().filter(|r| r.status == QpStatus::OverBudget).count();
    assert!(over > 0, "a budget of {budget} never ran out: the test does not exercise it");
    // its last iterate applied, not the fallback plan
    assert!(log.iter().filter(|r| r.status == QpStatus::OverBudget).all(|r| !r.fallback));
    assert!(log.iter().all(|r| r.qp_solver == Some(RiccatiBackend::NAME) || r.k == 0 && r.qp_solver.is_none()));
    let (e_free, e) = (free.summary.max_contour_error, run.summary.max_contour_error);
    let (t_free, t) = (free.summary.traversal_time.unwrap(), run.summary.traversal_time.unwrap());
    eprintln!(
        "budget {budget}: {over} of {} steps over it; max ε^c {e:.4} mm (unbudgeted {e_free:.4}), T {t:.3} s ({t_free:.3})",
        log.len()
    );
    // an over-budget step applies the previous plan shifted, itself optimal a step earlier: the
    // run stays within a few per cent of the unbudgeted one (measured in spec/performance.md)
    assert!(e <= 1.1 * e_free && (t - t_free).abs() <= 0.02 * t_free, "{e} vs {e_free}, {t} vs {t_free}");
    // the figures spec/performance.md quotes ("A budget per step"), to their printed digits
    assert_eq!((format!("{e:.4}"), over), ("0.8078".to_string(), 61), "update spec/performance.md");
}

#[test]
fn a_passed_deadline_stops_the_backend_before_its_first_factorisation_and_a_far_one_changes_nothing() {
    let (s, prob) = first_qp(BackendKind::Riccati);
    let free = RiccatiBackend::new(s.solver).solve(&prob);
    assert_eq!(free.status, QpStatus::Solved);
    let mut late = RiccatiBackend::new(s.solver);
    assert!(late.set_budget(Some(SolveBudget { iterations: 100, deadline: Some(Instant::now()) })));
    let r = late.solve(&prob);
    assert_eq!((r.status, r.iterations, r.solver), (QpStatus::OverBudget, 0, RiccatiBackend::NAME));
    let mut early = RiccatiBackend::new(s.solver);
    early.set_budget(Some(SolveBudget { iterations: 100, deadline: Some(Instant::now() + Duration::from_secs(3600)) }));
    let r = early.solve(&prob);
    assert_eq!((r.status, r.iterations, &r.plan), (free.status, free.iterations, &free.plan));
    // an iteration budget below what the cold start needs: stopped at it, reported as over budget
    let mut short = RiccatiBackend::new(s.solver);
    short.set_budget(Some(SolveBudget { iterations: 2, deadline: None }));
    let r = short.solve(&prob);
    assert!(free.iterations > 2, "{}", free.iterations);
    assert_eq!((r.status, r.iterations), (QpStatus::OverBudget, 2));
}

#[test]
fn clarabel_keeps_a_budget_too_and_reports_its_last_iterate_as_over_budget() {
    // The first QP of Table III's (10, 10) run (a cold start: Clarabel takes 10-20 iterations).
    let (s, prob) = first_qp(BackendKind::Clarabel);
    let solve = |budget| {
        let mut b = ClarabelBackend::new(s.solver);
        assert!(b.set_budget(budget), "Clarabel keeps a budget");
        b.solve(&prob)
    };
    let free = solve(None);
    assert_eq!(free.status, QpStatus::Solved);
    assert!(free.iterations > 4, "{}", free.iterations);
    // a budget that does not bind changes nothing, to the bit
    let far = Some(SolveBudget { iterations: 1000, deadline: Some(Instant::now() + Duration::from_secs(3600)) });
    let r = solve(far);
    assert_eq!((r.status, r.iterations, &r.x), (free.status, free.iterations, &free.x));
    // fewer iterations than it needs: stopped at exactly the cap, its last iterate (finite)
    // reported over budget
    let r = solve(Some(SolveBudget { iterations: 4, deadline: None }));
    assert_eq!((r.status, r.iterations, r.solver), (QpStatus::OverBudget, 4, ClarabelBackend::NAME));
    assert!(r.plan.u.iter().flatten().all(|u| u.is_finite()));
    // a deadline already passed: no solve at all
    let r = solve(Some(SolveBudget { iterations: 100, deadline: Some(Instant::now()) }));
    assert_eq!((r.status, r.iterations), (QpStatus::OverBudget, 0));
}

#[test]
fn table_iii_on_clarabel_keeps_a_budget_of_twelve_iterations_a_step() {
    // The first 300 steps of Table III's (10, 10) run (with (20)) on Clarabel, whose cold QPs take
    // 14-20 iterations a step (measured), so that a budget of 12 stops about half of them.
    let run = |budget| table_iii_on(BackendKind::Clarabel, budget, Some(300));
    let free = run(None);
    let budget = 12;
    let r = run(Some(StepBudget::iterations(budget)));
    let log = &r.log[..r.summary.steps];
    assert!(log.iter().all(|r| r.iterations <= budget), "{:?}", log.iter().map(|r| r.iterations).max());
    let over = log.iter().filter(|r| r.status == QpStatus::OverBudget).count();
    assert!(over > 0 && over < log.len(), "{over} of {} over budget: the test exercises both", log.len());
    // each applies Clarabel's last iterate (projected onto the input set), not the fallback plan
    assert!(log
        .iter()
        .filter(|r| r.status == QpStatus::OverBudget)
        .all(|r| !r.fallback && r.qp_solver == Some("clarabel")));
    // 12 iterations of a cold start are near its optimum: the contouring error moves by 1e-5 of
    // itself (0.80797 against 0.80798 mm, measured); 1e-3 of it is room, and a budget of 8, which
    // stops every step, moves it by more (0.4 %): the tolerance tells the two apart
    let (e, e_free) = (r.summary.max_contour_error, free.summary.max_contour_error);
    assert!((e - e_free).abs() <= 1e-3 * e_free, "{e} against {e_free}");
    let r8 = run(Some(StepBudget::iterations(8)));
    let log8 = &r8.log[..r8.summary.steps];
    assert!(log8.iter().skip(1).all(|r| r.status == QpStatus::OverBudget && r.iterations <= 8));
    let e8 = r8.summary.max_contour_error;
    assert!((e8 - e_free).abs() > 1e-3 * e_free, "{e8} against {e_free}");
    // the figures spec/performance.md quotes ("A budget per step"), to their printed digits
    let printed = [e_free, e, e8].map(|v| format!("{v:.5}"));
    assert_eq!(
        (printed, over),
        (["0.80798", "0.80797", "0.81150"].map(String::from), 151),
        "update spec/performance.md"
    );
}

#[test]
fn the_slot_on_clarabel_keeps_a_budget_of_twelve_iterations_a_step() {
    // configs/slot_three_state_axes.toml (6 states, not (33), a closed contour) on Clarabel: its
    // QPs take ~16 iterations, so a budget of 12 stops most of them, and the QCQP (20) of such a
    // step is left no room (its outcome `over_budget`); the loop goes on, no step over 12.
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/slot_three_state_axes.toml");
    let mut cfg = mpcc::config::RunConfig::read(&file).unwrap();
    cfg.controller.backend = BackendKind::Clarabel;
    cfg.controller.step_budget = Some(StepBudget::iterations(12));
    cfg.simulation.max_steps = Some(300);
    let path = cfg.path.build().unwrap();
    let run = cfg.closed_loop(path.as_ref()).unwrap().run();
    let log = &run.log[..run.summary.steps];
    assert_eq!(log.len(), 300, "{:?}", run.status);
    assert!(log.iter().all(|r| r.iterations <= 12), "{:?}", log.iter().map(|r| r.iterations).max());
    let over = log.iter().filter(|r| r.status == QpStatus::OverBudget).count();
    let left_no_room = log.iter().filter(|r| r.contraction == ContractionOutcome::OverBudget).count();
    assert!(over > 0 && over < log.len(), "{over} of {}", log.len());
    assert!(log.iter().filter(|r| r.status == QpStatus::OverBudget).all(|r| !r.fallback));
    // the figures spec/performance.md quotes ("A budget per step")
    assert_eq!((over, left_no_room), (290, 300), "update spec/performance.md");
}

#[test]
fn a_qcqp_that_the_budget_leaves_no_room_for_applies_the_qps_solution_and_says_so() {
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/contraction_binding.toml");
    let text = std::fs::read_to_string(file).unwrap();
    // the binding run's QCQPs take 1-9 polish rounds after their QP: with 4 a step, some run out
    let mut value: toml::Value = toml::from_str(&text).unwrap();
    let controller = value["controller"].as_table_mut().unwrap();
    controller.insert("backend".into(), toml::Value::String("riccati".into()));
    let mut budget = toml::Table::new();
    budget.insert("iterations".into(), toml::Value::Integer(4));
    controller.insert("step_budget".into(), toml::Value::Table(budget));
    let cfg = mpcc::config::RunConfig::from_toml(&toml::to_string(&value).unwrap(), "binding.toml").unwrap();
    assert_eq!(cfg.controller.step_budget, Some(StepBudget::iterations(4)));
    let path = cfg.path.build().unwrap();
    let run = cfg.closed_loop(path.as_ref()).unwrap().run();
    let log = &run.log[..run.summary.steps];
    assert!(log.iter().all(|r| r.iterations <= 4));
    let over: Vec<_> = log.iter().filter(|r| r.contraction == ContractionOutcome::OverBudget).collect();
    assert!(!over.is_empty(), "no QCQP ran out of a budget of 4");
    // the QP's solution (or, where the QP itself ran out, its last iterate) applied, not the
    // fallback plan; nothing went to Clarabel
    assert!(over.iter().all(|r| !r.fallback && (r.status.is_usable() || r.status == QpStatus::OverBudget)));
    assert!(over.iter().any(|r| r.status.is_usable()), "no QCQP left without room by a solved QP");
    assert!(log.iter().all(|r| r.qcqp_solver.map_or(true, |s| s == RiccatiBackend::NAME)));
    eprintln!(
        "{} QCQP steps over budget ({} after a solved QP), {} solved; run {:?}",
        over.len(),
        over.iter().filter(|r| r.status.is_usable()).count(),
        log.iter().filter(|r| r.contraction == ContractionOutcome::QcqpSolved).count(),
        run.status
    );
}

#[test]
fn a_step_budget_is_checked_naming_its_field() {
    let mut s = mpcc::ControllerSettings::paper(10.0, 10.0, 0.2);
    for (budget, field) in [
        (StepBudget { iterations: None, time_ms: None }, "controller.step_budget"),
        (StepBudget::iterations(0), "controller.step_budget.iterations"),
        (StepBudget::time_ms(-1.0), "controller.step_budget.time_ms"),
        (StepBudget::time_ms(f64::NAN), "controller.step_budget.time_ms"),
        (StepBudget::time_ms(1e6), "controller.step_budget.time_ms"),
    ] {
        s.step_budget = Some(budget);
        let e = s.validate(8, 2).unwrap_err().to_string();
        assert!(e.contains(field), "{budget:?}: {e}");
    }
    s.step_budget = Some(StepBudget { iterations: Some(5), time_ms: Some(0.5) });
    assert!(s.validate(8, 2).is_ok());
}
