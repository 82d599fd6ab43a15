//! The library as a control engineer owns it (spec/README.md, "The library's API"): a controller
//! that owns its path, on a plant that is not (33), with per-input bounds, the plant's own sample
//! time, and a backend of one's own that the step log names.

use mpcc::contraction::ContractionSettings;
use mpcc::controller::{
    ContractionOutcome, Controller, ControllerSettings, InputBounds, NonFinite, StepBudget, MAX_BUDGET_MS,
};
use mpcc::cost::Weights;
use mpcc::error::SetupError;
use mpcc::limits::MAX_SOLVER_ITER;
use mpcc::model::{LinearEquilibrium, LinearModel, Matrix, Model, Vector};
use mpcc::path::{Arc as ArcPath, Path};
use mpcc::plan::Plan;
use mpcc::qp::{BackendKind, MpcProblem, QpBackend, QpSolution, RiccatiBackend};
use mpcc::simulation::{rest_at_start, ClosedLoop, Plant, RunOptions};
use std::sync::Arc;

/// Three states per axis, ξ = [x, ẋ, i_x, y, ẏ, i_y] (configs/slot_three_state_axes.toml's plant)
/// at sample period `ts`: the same continuous stage, so a slower sample moves further per step.
fn three_state_axes(ts: f64) -> Model {
    let mut a = Matrix::zeros(6, 6);
    let mut b = Matrix::zeros(6, 2);
    let scale = ts / 1e-3;
    for (axis, o) in [0, 3].into_iter().enumerate() {
        a[(o, o)] = 1.0;
        a[(o, o + 1)] = ts;
        a[(o + 1, o + 1)] = 1.0 - 1e-3 * scale;
        a[(o + 1, o + 2)] = 10.0 * scale;
        a[(o + 2, o + 2)] = 0.5;
        b[(o + 2, axis)] = 0.5;
    }
    let lm = LinearModel::new(a, b, [0, 3], ts).unwrap();
    Model::new(lm.clone(), LinearEquilibrium::at_rest(&lm)).unwrap()
}

/// Settings sized for this plant from the general constructors, not from the XY table's preset.
fn settings(backend: BackendKind, bounds: InputBounds) -> ControllerSettings {
    let r = Matrix::from_diagonal(&Vector::from_vec(vec![5.0, 5.0, 2000.0]));
    let mut s = ControllerSettings::new(20, Weights::new(100.0, 1000.0, 1.0, &r), bounds, 0.1);
    s.backend = backend;
    s
}

/// A contour that is not the reference one: three quarters of a circle of 6 mm.
fn contour() -> ArcPath {
    ArcPath::new([0.0, 0.0], 6.0, 0.0, 4.7).unwrap()
}

/// x's amplifier delivers less than y's, and less forwards than backwards. Under |u| ≤ 1 the
/// contour asks x for [-0.68, 0.17] and y for [-0.17, 1.0] (measured), so both of x's bounds bind.
fn asymmetric() -> InputBounds {
    InputBounds::PerInput { lower: vec![-0.15, -1.0], upper: vec![0.1, 1.0] }
}

/// What a service would hold: one axis pair's controller, owning its contour.
struct Stage {
    controller: Controller<'static>,
}

#[test]
fn an_owned_controller_lives_in_a_struct_and_moves_to_another_thread() {
    let path: Arc<dyn Path> = Arc::new(contour());
    let model = three_state_axes(2e-3);
    let stage = Stage {
        controller: Controller::new(path.clone(), model.clone(), settings(BackendKind::Riccati, asymmetric())).unwrap(),
    };
    let (xi, theta) = rest_at_start(path.as_ref(), &model);
    let handle = std::thread::spawn(move || {
        let mut stage = stage;
        stage.controller.initialise(&xi, theta).unwrap();
        let usable = stage.controller.step(&xi, theta).unwrap().status.is_usable();
        (stage.controller.k(), usable, format!("{:?}", stage.controller))
    });
    let (k, usable, debug) = handle.join().unwrap();
    assert_eq!(k, 1);
    assert!(usable);
    assert!(debug.contains("Controller") && debug.contains("riccati"), "{debug}");
    // the controller shared the path; dropping it released its handle
    assert_eq!(Arc::strong_count(&path), 1);
}

#[test]
fn per_input_bounds_hold_bind_and_agree_between_the_backends() {
    let path = contour();
    let model = three_state_axes(1e-3);
    let runs: Vec<_> = [BackendKind::Riccati, BackendKind::Clarabel]
        .into_iter()
        .map(|backend| {
            let c = Controller::new(&path, model.clone(), settings(backend, asymmetric())).unwrap();
            let (xi, theta) = rest_at_start(&path, &model);
            let options = RunOptions { max_steps: Some(150), ..RunOptions::default() };
            ClosedLoop::new(c, Plant::nominal(&model), options, xi, theta).unwrap().run()
        })
        .collect();
    for run in &runs {
        let steps = &run.log[..run.log.len() - 1];
        // every applied input in its own bounds (the step projects onto 𝒰 exactly)
        assert!(steps.iter().all(|r| (-0.15..=0.1).contains(&r.u[0]) && (-1.0..=1.0).contains(&r.u[1])));
        // and the bounds bind (within the solvers' 1e-9 tolerances, 1e-6 A): x's upper and
        // lower limits both, while y goes beyond x's limits
        let at = |j: usize, b: f64| steps.iter().filter(|r| (r.u[j] - b).abs() < 1e-6).count();
        assert!(at(0, 0.1) > 0 && at(0, -0.15) > 0, "x at +0.1: {}, at -0.15: {}", at(0, 0.1), at(0, -0.15));
        assert!(steps.iter().any(|r| r.u[1] > 0.15), "y exceeds x's limit somewhere");
    }
    // the same QPs, so the same inputs: both backends solve to 1e-9 relative KKT residuals, and
    // 1e-6 A is the agreement tests/spec_riccati.rs asks of them on the XY table
    let worst = runs[0]
        .log
        .iter()
        .zip(&runs[1].log)
        .map(|(a, b)| a.u.iter().zip(&b.u).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    assert!(worst < 1e-6, "the backends differ by {worst:e} A");
}

#[test]
fn times_come_from_the_models_sample_period() {
    let path = contour();
    for ts in [1e-3, 4e-3] {
        let model = three_state_axes(ts);
        let c = Controller::new(&path, model.clone(), settings(BackendKind::Riccati, 1.0.into())).unwrap();
        let (xi, theta) = rest_at_start(&path, &model);
        let run = ClosedLoop::new(c, Plant::nominal(&model), RunOptions::default(), xi, theta).unwrap().run();
        for r in &run.log {
            assert_eq!(r.t, r.k as f64 * ts);
        }
        // the traversal time is the final row's k T_s (spec/golden-format.md)
        let last = run.log.last().unwrap();
        assert_eq!(run.summary.traversal_time, Some(last.k as f64 * ts));
    }
    // a plant sampled at another rate than the controller's model is refused, naming both
    let model = three_state_axes(1e-3);
    let c = Controller::new(&path, model.clone(), settings(BackendKind::Riccati, 1.0.into())).unwrap();
    let (xi, theta) = rest_at_start(&path, &model);
    let e = ClosedLoop::new(c, Plant::nominal(&three_state_axes(2e-3)), RunOptions::default(), xi, theta).unwrap_err();
    assert!(
        e.to_string().contains("`plant.ts` = 2e-3: must be the controller model's sample period T_s = 1e-3 s"),
        "{e}"
    );
}

#[test]
fn a_plant_or_start_of_the_wrong_size_is_a_dimension_error_naming_both_sizes() {
    let path = contour();
    let model = three_state_axes(1e-3);
    let xy = mpcc::PlantParams::table_ii().model(mpcc::Discretisation::Zoh);
    let (xi, theta) = rest_at_start(&path, &model);
    let make = || Controller::new(&path, model.clone(), settings(BackendKind::Riccati, 1.0.into())).unwrap();
    let e = ClosedLoop::new(make(), Plant::nominal(&xy), RunOptions::default(), xi.clone(), theta).unwrap_err();
    assert!(matches!(e, SetupError::Dimension { what: "the plant", .. }), "{e:?}");
    assert!(
        e.to_string().contains("8 states and 2 inputs: must have the controller model's 6 states and 2 inputs"),
        "{e}"
    );
    let e =
        ClosedLoop::new(make(), Plant::nominal(&model), RunOptions::default(), Vector::zeros(4), theta).unwrap_err();
    assert!(e.to_string().contains("ξ_0 has 4 entries: must have 6 entries"), "{e}");
    // B of the wrong height says what n is
    let e = LinearModel::new(Matrix::identity(6, 6), Matrix::zeros(5, 2), [0, 3], 1e-3).unwrap_err();
    assert!(e.to_string().contains("B is 5×2: must be n = 6 rows"), "{e}");
}

#[test]
fn per_input_bounds_are_validated_naming_the_input() {
    let model = three_state_axes(1e-3);
    let path = contour();
    for (bounds, want) in [
        (
            InputBounds::PerInput { lower: vec![-1.0], upper: vec![1.0] },
            "`controller.u_max` = 1 lower and 1 upper bounds: must be 2 of each",
        ),
        (InputBounds::PerInput { lower: vec![-1.0, 0.1], upper: vec![1.0, 1.0] }, "`controller.u_max[1]` = [0.1, 1]"),
        (
            InputBounds::PerInput { lower: vec![-1.0, -1.0], upper: vec![1.0, f64::INFINITY] },
            "`controller.u_max[1]` = [-1, inf]",
        ),
        (InputBounds::PerInput { lower: vec![0.0, -1.0], upper: vec![0.0, 1.0] }, "`controller.u_max[0]` = [0, 0]"),
        (InputBounds::Symmetric(-1.0), "`controller.u_max` = -1"),
        // the two lists' lengths are checked each
        (
            InputBounds::PerInput { lower: vec![-1.0, -1.0], upper: vec![1.0] },
            "`controller.u_max` = 2 lower and 1 upper bounds: must be 2 of each",
        ),
        // finite but beyond ±MAX_INPUT (1e9), either end
        (InputBounds::PerInput { lower: vec![-2e9, -1.0], upper: vec![1.0, 1.0] }, "`controller.u_max[0]` = [-2e9, 1]"),
        (InputBounds::PerInput { lower: vec![-1.0, -1.0], upper: vec![1.0, 2e9] }, "`controller.u_max[1]` = [-1, 2e9]"),
    ] {
        let e = Controller::new(&path, model.clone(), settings(BackendKind::Riccati, bounds)).unwrap_err().to_string();
        assert!(e.contains(want), "{e}");
    }
}

/// A backend of one's own: here Riccati's solve under another name, counting its calls.
struct Counting {
    inner: RiccatiBackend,
    solves: usize,
}

impl QpBackend for Counting {
    fn name(&self) -> &'static str {
        "counting"
    }

    fn solve(&mut self, problem: &MpcProblem) -> QpSolution {
        let mut out = QpSolution::empty();
        self.solve_into(problem, &mut out);
        out
    }

    fn solve_into(&mut self, problem: &MpcProblem, out: &mut QpSolution) {
        self.solves += 1;
        self.inner.solve_into(problem, out);
        out.solver = self.name();
    }

    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }

    fn as_any_mut(&mut self) -> Option<&mut dyn std::any::Any> {
        Some(self)
    }
}

#[test]
fn a_backend_of_ones_own_is_named_in_the_step_log_and_reachable_with_its_counters() {
    let path = contour();
    let model = three_state_axes(1e-3);
    let own = Counting { inner: RiccatiBackend::new(Default::default()), solves: 0 };
    let c = Controller::new(&path, model.clone(), settings(BackendKind::Riccati, asymmetric()))
        .unwrap()
        .with_backend(Box::new(own));
    let (xi, theta) = rest_at_start(&path, &model);
    let options = RunOptions { max_steps: Some(30), ..RunOptions::default() };
    let mut run = ClosedLoop::new(c, Plant::nominal(&model), options, xi, theta).unwrap();
    while run.advance().is_some() {}
    let ctrl = run.controller();
    assert_eq!(ctrl.backend().name(), "counting");
    let solves = ctrl.backend_as::<Counting>().expect("the backend offers itself").solves;
    assert!(solves >= 30, "{solves} solves in 30 steps (Procedure 1 solves too)");
    assert!(ctrl.backend_as::<RiccatiBackend>().is_none());
    let result = run.finish();
    let steps = &result.log[..result.log.len() - 1];
    assert!(steps.iter().all(|r| r.qp_solver == Some("counting")), "{:?}", steps[0].qp_solver);
    // and mutably: what is changed through it is the backend the controller runs
    let own = Counting { inner: RiccatiBackend::new(Default::default()), solves: 0 };
    let mut c = Controller::new(&path, model.clone(), settings(BackendKind::Riccati, asymmetric()))
        .unwrap()
        .with_backend(Box::new(own));
    c.backend_as_mut::<Counting>().expect("the backend offers itself").solves = 7;
    assert_eq!(c.backend_as::<Counting>().map(|b| b.solves), Some(7));
    assert!(c.backend_as_mut::<RiccatiBackend>().is_none());
    // the built-in backend's own counters are reachable the same way
    let mut c = Controller::new(&path, model, settings(BackendKind::Riccati, 1.0.into())).unwrap();
    assert_eq!(c.backend_as::<RiccatiBackend>().map(|b| b.qcqp_fallbacks()), Some(0));
    assert_eq!(c.backend_as_mut::<RiccatiBackend>().map(|b| b.qcqp_fallbacks()), Some(0));
}

#[test]
fn input_bounds_give_the_largest_magnitude_of_each_input() {
    assert_eq!([0, 1].map(|j| InputBounds::Symmetric(0.7).magnitude(j)), [0.7, 0.7]);
    let per = InputBounds::PerInput { lower: vec![-2.0, -0.5], upper: vec![1.0, 3.0] };
    assert_eq!([0, 1].map(|j| per.magnitude(j)), [2.0, 3.0]);
}

#[test]
fn a_plan_of_the_wrong_size_is_an_error_naming_it() {
    let path = contour();
    let model = three_state_axes(1e-3);
    let c = Controller::new(&path, model.clone(), settings(BackendKind::Riccati, 1.0.into())).unwrap();
    let (xi, theta) = rest_at_start(&path, &model);
    let n = c.settings().horizon;
    let mut short_v = Plan::zeros(n, 2);
    short_v.v.pop();
    let mut short_u = Plan::zeros(n, 2);
    short_u.u.pop();
    let mut narrow = Plan::zeros(n, 2);
    narrow.u[3] = Vector::zeros(1);
    for (plan, want) in [
        (&short_v, format!("`plan` = {n} inputs and {} speeds: must be {n} of each", n - 1)),
        (&short_u, format!("`plan` = {} inputs and {n} speeds: must be {n} of each", n - 1)),
        (&narrow, "`plan.u[3]` = 1 entries: must be 2 (n_u)".to_string()),
    ] {
        let e = c.problem(&xi, theta, plan).unwrap_err().to_string();
        assert!(e.contains(&want), "{e}");
        let e = c.true_cost(&xi, theta, plan).unwrap_err().to_string();
        assert!(e.contains(&want), "{e}");
    }
    assert!(c.problem(&xi, theta, &Plan::zeros(n, 2)).is_ok());
}

#[test]
fn a_step_budget_is_validated_at_its_limits_and_its_deadline_is_its_time_after_the_start() {
    let ok = |b: StepBudget| b.validate().is_ok();
    assert!(ok(StepBudget::iterations(1)) && ok(StepBudget::iterations(MAX_SOLVER_ITER)));
    for b in [StepBudget::iterations(0), StepBudget::iterations(MAX_SOLVER_ITER + 1)] {
        let e = b.validate().unwrap_err().to_string();
        assert!(e.contains("`controller.step_budget.iterations`"), "{e}");
    }
    assert!(ok(StepBudget::time_ms(MAX_BUDGET_MS)) && !ok(StepBudget::time_ms(0.0)));
    let t0 = std::time::Instant::now();
    let b = StepBudget::time_ms(2.5).starting_at(t0);
    assert_eq!((b.iterations, b.deadline), (u32::MAX, Some(t0 + std::time::Duration::from_micros(2500))));
    let b = StepBudget::iterations(4).starting_at(t0);
    assert_eq!((b.iterations, b.deadline), (4, None));
}

#[test]
fn outcomes_are_named_and_read_back_by_their_names() {
    for o in ContractionOutcome::ALL {
        assert_eq!(ContractionOutcome::from_name(o.name()), Some(o));
        assert_eq!(o.to_string(), o.name());
    }
    assert_eq!(
        ContractionOutcome::ALL.map(|o| o.name()).join(","),
        "off,qp_failed,satisfied_by_qp,qcqp_solved,qcqp_failed,infeasible,over_budget"
    );
    assert_eq!(ContractionOutcome::from_name("solved"), None);
    let places = [NonFinite::MeasuredState, NonFinite::Linearisation, NonFinite::QpSolution, NonFinite::PlantState];
    assert_eq!(
        places.map(|p| p.to_string()),
        ["measured state", "linearisation (11)-(12)", "QP solution", "plant state after applying u_k"]
    );
}

#[test]
fn settings_for_any_plant_come_from_constructors_and_the_paper_s_are_a_preset() {
    // the XY table's preset is the general constructor at §IV's values
    let r = Matrix::from_diagonal(&Vector::from_vec(vec![5.0, 5.0, 2000.0]));
    assert_eq!(
        ControllerSettings::paper(10.0, 10.0, 0.2),
        ControllerSettings::new(50, Weights::new(10.0, 1e3, 10.0, &r), 1.0, 0.2)
    );
    assert_eq!(ContractionSettings::paper(), ContractionSettings::diagonal(&[1e-5; 8], 100.0, 0.997, 4.138));
    // on the 6-state plant the preset's 8-state P is refused, a P of its own size runs
    let path = contour();
    let model = three_state_axes(1e-3);
    let mut s = settings(BackendKind::Riccati, asymmetric());
    s.contraction = Some(ContractionSettings::paper());
    let e = Controller::new(&path, model.clone(), s.clone()).unwrap_err().to_string();
    assert!(e.contains("`contraction.p_diag` = 8 entries: must be 6 entries"), "{e}");
    let p = Matrix::from_fn(6, 6, |i, j| {
        if i == j {
            9.0
        } else if i.abs_diff(j) == 1 {
            1.0
        } else {
            0.0
        }
    });
    s.contraction = Some(ContractionSettings::full(&p, 100.0, 0.5, 450.0));
    let mut c = Controller::new(&path, model.clone(), s).unwrap();
    let (xi, theta) = rest_at_start(&path, &model);
    c.initialise(&xi, theta).unwrap();
    assert!(c.step(&xi, theta).unwrap().status.is_usable());
    assert!(c.last_constraint().is_some(), "the constraint (20) is in force");
}

/// The three-state stage on the nominal plant, at rest at the start of `path`.
fn from_rest<'a>(path: &'a ArcPath, model: &Model, s: ControllerSettings, options: RunOptions) -> ClosedLoop<'a> {
    let (xi, theta) = rest_at_start(path, model);
    let c = Controller::new(path, model.clone(), s).unwrap();
    ClosedLoop::new(c, Plant::nominal(model), options, xi, theta).unwrap()
}

#[test]
fn a_closed_loop_stepped_one_step_at_a_time_is_the_run_whole() {
    let path = contour();
    let model = three_state_axes(1e-3);
    let options = RunOptions { max_steps: Some(40), ..RunOptions::default() };
    let loop_with = |s: ControllerSettings| from_rest(&path, &model, s, options.clone());
    let s = settings(BackendKind::Riccati, 1.0.into());
    let whole = loop_with(s.clone()).run();
    let mut run = loop_with(s.clone());
    assert_eq!(run.procedure1(), &whole.procedure1);
    let mut k = 0;
    // bounded, so that a `has_next_step` that never turns false fails rather than hangs
    for _ in 0..100 {
        if !run.has_next_step() {
            break;
        }
        assert_eq!(run.k(), k);
        let (x, th) = run.state();
        assert_eq!((x.as_slice(), th), (&whole.log[k].xi[..], whole.log[k].theta), "k = {k}");
        run.advance();
        k += 1;
    }
    // the cap ends it, with θ still short of the end
    assert_eq!((k, run.k()), (40, 40));
    assert!(whole.log[40].theta < -options.end_tolerance);
    let debug = format!("{run:?}");
    assert!(debug.starts_with("ClosedLoop { k: 40,"), "{debug}");
    // a run that ends on failures has no next step either, short of the cap and of the end
    let mut failing = s.clone();
    failing.solver.max_iter = 1;
    let mut run = loop_with(failing);
    for _ in 0..100 {
        if !run.has_next_step() {
            break;
        }
        run.advance();
    }
    assert!(matches!(run.status(), Some(mpcc::simulation::RunStatus::SolverFailures { .. })), "{:?}", run.status());
    assert!(run.k() < 40 && run.state().1 < -options.end_tolerance && !run.has_next_step());
    assert_eq!(run.max_steps(), 40);

    // a run that reaches the end: no next step once θ ≥ −δ, before the final row is recorded
    let short = ArcPath::new([0.0, 0.0], 6.0, 0.0, 0.5).unwrap();
    let open = || from_rest(&short, &model, s.clone(), RunOptions::default());
    let whole = open().run();
    assert_eq!(whole.status, mpcc::simulation::RunStatus::Completed);
    let mut run = open();
    assert_eq!(run.max_steps(), mpcc::limits::default_max_steps(short.length(), s.v_max));
    let mut steps = 0;
    for _ in 0..1000 {
        if !run.has_next_step() {
            break;
        }
        run.advance();
        steps += 1;
    }
    assert_eq!(steps, whole.summary.steps);
    assert!(run.state().1 >= -RunOptions::default().end_tolerance && run.status().is_none());

    // the progress a bar shows: the share of the path traversed after step k, (θ_{k+1} − θ_0)/|θ_0|,
    // and 1 at the final row (θ stops δ short of 0)
    let mut progress = Vec::new();
    let observed = open().run_observed(&mut |step| progress.push((step.k, step.progress)));
    assert_eq!(observed.log.len(), whole.log.len());
    let (last, steps) = progress.split_last().unwrap();
    assert_eq!(*last, (whole.summary.steps, 1.0));
    let length = short.length();
    for &(k, p) in steps {
        let expected = ((whole.log[k + 1].theta + length) / length).clamp(0.0, 1.0);
        assert!((p - expected).abs() < 1e-12 && p < 1.0, "k = {k}: {p} vs {expected}");
    }
    // each step's event carries that step's record
    let mut records = Vec::new();
    open().run_observed(&mut |step| records.push((step.k, step.record.map(|r| r.k))));
    assert!(records.iter().all(|&(k, r)| r == Some(k)), "{records:?}");

    // `finish` mid-run: the rows so far and Interrupted at the next k, no step added
    let mut run = open();
    for _ in 0..5 {
        run.advance();
    }
    let partial = run.finish();
    assert_eq!((partial.log.len(), &partial.status), (5, &mpcc::simulation::RunStatus::Interrupted { k: 5 }));
    // `finish` once θ ≥ −δ, before the final row: it records that row and the run completed
    let mut run = open();
    while run.has_next_step() {
        run.advance();
    }
    let done = run.finish();
    assert_eq!((done.log.len(), &done.status), (whole.log.len(), &mpcc::simulation::RunStatus::Completed));
}

/// The run's status and QCQP counts as the command line prints them (spec/golden-format.md), and
/// the metrics that count solvers and divide by the traversal time, on rows set by hand.
#[test]
fn a_run_s_status_counts_and_metrics_read_as_documented() {
    use mpcc::simulation::{summarise, RunStatus};
    for (status, text) in [
        (RunStatus::Completed, "Completed"),
        (RunStatus::MaxSteps, "MaxSteps"),
        (RunStatus::SolverFailures { k: 12 }, "SolverFailures at step 12"),
        (RunStatus::Interrupted { k: 3 }, "Interrupted at step 3"),
        (
            RunStatus::NonFinite { location: NonFinite::PlantState, k: 7 },
            "NonFinite (plant state after applying u_k) at step 7",
        ),
    ] {
        assert_eq!(status.to_string(), text);
    }
    let path = ArcPath::new([0.0, 0.0], 6.0, 0.0, 0.5).unwrap();
    let model = three_state_axes(1e-3);
    let mut run = from_rest(&path, &model, settings(BackendKind::Riccati, 1.0.into()), RunOptions::default()).run();
    // three QCQPs and two QPs that Clarabel solved, and one QCQP by another solver
    for (i, r) in run.log.iter_mut().enumerate() {
        r.qcqp_solver = match i {
            1 | 4 | 9 => Some("clarabel"),
            2 => Some("riccati"),
            _ => None,
        };
        r.qp_solver = if i == 3 || i == 5 { Some("clarabel") } else { Some("riccati") };
    }
    let s = summarise(&path, &run.log, 1e-3, &run.status, 1.0);
    assert_eq!((s.qcqp_by_clarabel, s.qp_by_clarabel), (3, 2));
    let counted = mpcc::simulation::Summary { qcqp_solves: 4, qcqp_failures: 1, qcqp_infeasible: 2, ..s.clone() };
    assert_eq!(counted.qcqp_counts(), "QCQP (20) solved 4, failed 1, infeasible 2");
    // the mean speed is the length over the traversal time, and none for a run of no time
    let t = s.traversal_time.unwrap();
    assert_eq!(s.mean_path_speed, Some(path.length() / t));
    let at_once = summarise(&path, &run.log[..1], 1e-3, &RunStatus::Completed, 1.0);
    assert_eq!((at_once.traversal_time, at_once.mean_path_speed), (Some(0.0), None));
    // the median of the controlled steps' times is the upper one of an even count, the max the
    // largest; the final row's time is not a step's
    let steps = s.steps;
    assert!(steps % 3 != 0, "3 i mod {steps} + 1 must be a permutation of 1..={steps}");
    for (i, r) in run.log.iter_mut().enumerate() {
        r.solve_time = if i < steps { ((i * 3) % steps + 1) as f64 } else { 1e9 };
    }
    let s = summarise(&path, &run.log, 1e-3, &run.status, 1.0);
    assert_eq!((s.median_solve_time, s.max_solve_time), ((steps / 2 + 1) as f64, steps as f64));
    // a θ that lags θ_r by exactly the threshold is not lost, one by more is, at its k
    let (r5, r6) = (run.log[5].theta_r, run.log[6].theta_r);
    run.log[5].theta = r5 + 1.0;
    assert_eq!(summarise(&path, &run.log, 1e-3, &run.status, 1.0).path_lost_at, None);
    run.log[6].theta = r6 + 1.5;
    assert_eq!(summarise(&path, &run.log, 1e-3, &run.status, 1.0).path_lost_at, Some(6));
}

/// A `[rows, cols, i, j, v]` triplet object of the export-qp JSON as a dense matrix (entries summed).
#[cfg(feature = "tools")]
fn dense_of(t: &serde_json::Value) -> (usize, usize, Vec<Vec<f64>>) {
    let (rows, cols) = (t["rows"].as_u64().unwrap() as usize, t["cols"].as_u64().unwrap() as usize);
    let mut m = vec![vec![0.0; cols]; rows];
    let column = |k: &str| t[k].as_array().unwrap().clone();
    let (i, j, v) = (column("i"), column("j"), column("v"));
    assert!(i.len() == j.len() && j.len() == v.len());
    for ((i, j), v) in i.iter().zip(&j).zip(&v) {
        m[i.as_u64().unwrap() as usize][j.as_u64().unwrap() as usize] += v.as_f64().unwrap();
    }
    (rows, cols, m)
}

#[test]
#[cfg(feature = "tools")]
fn the_export_qp_document_holds_a_problem_its_solution_solves() {
    // the JSON of spec/config.md read back without the library: P (upper triangle), q, A, b and the
    // cones rebuilt from it, and Clarabel's x checked against them (s = b − Ax in the cones, the
    // objective ½xᵀPx + qᵀx + constant), on the 6-state plant, x's input bounds asymmetric
    let (path, model) = (contour(), three_state_axes(1e-3));
    let run = from_rest(&path, &model, settings(BackendKind::Riccati, asymmetric()), RunOptions::default());
    let export = mpcc::export::qp_at_step(run, 3).unwrap();
    let json = mpcc::export::to_json(&export, "an arc");
    assert_eq!((json["step"].as_u64(), json["config"].as_str()), (Some(3), Some("an arc")));
    let numbers = |v: &serde_json::Value| v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect::<Vec<_>>();
    let (q, b, x) = (numbers(&json["q"]), numbers(&json["b"]), numbers(&json["solution"]["x"]));
    let n = q.len();
    assert_eq!(n, 20 * 10, "N stages of [u (2), v, ξ (6), θ]");
    let (pr, pc, p) = dense_of(&json["P"]);
    let (ar, ac, a) = dense_of(&json["A"]);
    assert_eq!((pr, pc, ac, ar, x.len()), (n, n, n, b.len(), n));
    assert!((0..n).all(|r| (0..r).all(|c| p[r][c] == 0.0)), "P is its upper triangle");
    let cones: Vec<(String, usize)> = json["cones"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            let (kind, size) = c.as_object().unwrap().iter().next().unwrap();
            (kind.clone(), size.as_u64().unwrap() as usize)
        })
        .collect();
    assert_eq!(cones.iter().map(|c| c.1).sum::<usize>(), ar, "the cones cover A's rows");
    // s = b − Ax in the cones, to Clarabel's feasibility tolerance (1e-8) on rows of size ≤ ~200
    let s: Vec<f64> = (0..ar).map(|r| b[r] - (0..n).map(|c| a[r][c] * x[c]).sum::<f64>()).collect();
    let mut row = 0;
    for (kind, size) in &cones {
        let block = &s[row..row + size];
        match kind.as_str() {
            "zero" => assert!(block.iter().all(|v| v.abs() <= 1e-6), "dynamics rows: {block:?}"),
            "nonneg" => assert!(block.iter().all(|v| *v >= -1e-6), "bounds"),
            "soc" => assert!(block[0] >= block[1..].iter().map(|v| v * v).sum::<f64>().sqrt() - 1e-6),
            other => panic!("an unknown cone {other}"),
        }
        row += size;
    }
    assert!(cones.iter().any(|c| c.0 == "zero" && c.1 > 0) && cones.iter().any(|c| c.0 == "nonneg" && c.1 > 0));
    // the objective, P's upper triangle counted once on the diagonal and twice off it
    let mut quad = 0.0;
    for r in 0..n {
        for c in r..n {
            quad += if r == c { 0.5 * p[r][c] * x[r] * x[c] } else { p[r][c] * x[r] * x[c] };
        }
    }
    let objective = quad + q.iter().zip(&x).map(|(q, x)| q * x).sum::<f64>() + json["constant"].as_f64().unwrap();
    let reported = json["solution"]["objective"].as_f64().unwrap();
    // the two sums differ by rounding of terms up to ~1e4
    assert!((objective - reported).abs() <= 1e-9 * (1.0 + reported.abs()), "{objective} vs {reported}");
    assert_eq!(json["solution"]["status"].as_str(), Some(export.solution.status.to_string().as_str()));
    assert_eq!(numbers(&json["solution"]["z"]).len(), ar);
}

#[test]
fn a_plan_of_no_steps_is_empty_and_one_of_some_is_not() {
    assert!(Plan::default().is_empty() && Plan::zeros(0, 2).is_empty());
    let p = Plan::zeros(3, 2);
    assert!(!p.is_empty());
    assert_eq!((p.len(), p.u.len(), p.u[0].len()), (3, 3, 2));
}

#[test]
fn a_plan_copied_into_another_of_other_sizes_becomes_equal_to_it() {
    // copy_from reuses the target's buffers where it can; whatever the sizes, it ends equal
    let mut source = Plan::zeros(4, 3);
    for (i, u) in source.u.iter_mut().enumerate() {
        u.iter_mut().enumerate().for_each(|(j, x)| *x = (10 * i + j) as f64);
    }
    source.v.iter_mut().enumerate().for_each(|(i, v)| *v = 0.01 * i as f64);
    for (n, nu) in [(4, 3), (4, 2), (2, 3), (6, 1), (0, 2)] {
        let mut target = Plan::zeros(n, nu);
        target.copy_from(&source);
        assert_eq!(target, source, "from ({n}, {nu})");
    }
}

#[test]
fn calibration_bisects_v_max_to_table_iii_s_traversal_time() {
    // `mpcc calibrate`'s bisection. The traversal times are whole numbers of 1 ms samples of the
    // (10, 10) run without (20), read from separate runs of it with the Riccati backend (the
    // calibration's Clarabel runs give the same times, which these cases check): ZOH 0.846, 0.800,
    // 0.759, 0.724, 0.695 s at v_max = 0.2, 0.2125, 0.225, 0.2375, 0.25 mm/sample; Euler 0.847,
    // 0.801, 0.761, 0.726, 0.696 s. A time is exact to the rounding of k · T_s.
    let (zoh, euler) = (mpcc::Discretisation::Zoh, mpcc::Discretisation::Euler);
    let near = |t: f64, expected: f64| (t - expected).abs() <= 1e-12;
    // two steps on [0.2, 0.25] toward 0.724 s: the first midpoint, 0.225 (0.759 s, not closer
    // than the upper end's 0.695 s), is slower than the target, so the bracket becomes
    // [0.225, 0.25], whose midpoint 0.2375 meets it
    let (v, t) = mpcc::reference::calibrate_v_max(0.724, 0.2, 0.25, 2, zoh).unwrap();
    assert!(v == 0.2375 && near(t, 0.724), "{v} {t}");
    // on [0.225, 0.25] the lower end meets the target and the midpoint (0.724 s) does not replace it
    let (v, t) = mpcc::reference::calibrate_v_max(0.759, 0.225, 0.25, 1, zoh).unwrap();
    assert!(v == 0.225 && near(t, 0.759), "{v} {t}");
    // Euler's model on [0.2, 0.225]: the upper end meets Euler's 0.761 s, the midpoint (0.801 s)
    // does not; ZOH's runs would give 0.759 s there
    let (v, t) = mpcc::reference::calibrate_v_max(0.761, 0.2, 0.225, 1, euler).unwrap();
    assert!(v == 0.225 && near(t, 0.761), "{v} {t}");
}

#[test]
fn calibration_refuses_a_bad_bracket_naming_the_option() {
    let zoh = mpcc::Discretisation::Zoh;
    let field_of =
        |lo: f64, hi: f64, iterations: usize| match mpcc::reference::calibrate_v_max(0.759, lo, hi, iterations, zoh) {
            Err(mpcc::error::SetupError::Settings(e)) => e.field,
            other => panic!("[{lo}, {hi}], {iterations} steps: {other:?}"),
        };
    // refused before any run: an empty or unbounded bracket, a non-positive end, a step count
    // outside 1..=60
    assert_eq!(field_of(0.2, 0.2, 1), "--hi");
    assert_eq!(field_of(0.2, f64::INFINITY, 1), "--hi");
    assert_eq!(field_of(0.2, f64::NAN, 1), "--hi");
    assert_eq!(field_of(0.0, 0.25, 1), "--lo");
    assert_eq!(field_of(0.2, 0.25, 0), "--iterations");
    assert_eq!(field_of(0.2, 0.25, 61), "--iterations");
    // both ends faster than 0.759 s (0.609 s and 0.530 s at 0.3 and 0.4 mm/sample): the target is
    // outside the bracket
    assert_eq!(field_of(0.3, 0.4, 1), "--lo, --hi");
}
