//! Control Algorithm 1 in closed loop, Table III and the golden baselines (spec/table3.md,
//! spec/golden-format.md). Re-bless the baselines with `MPCC_BLESS=1 cargo test --release
//! --test spec_closed_loop` (CSV) and `INSTA_UPDATE=always` (snapshots).

use mpcc::config::RunConfig;
use mpcc::contraction::linearisation_error_21;
use mpcc::controller::*;
use mpcc::golden::{compare, default_tolerance, StateColumns, Trajectory};
use mpcc::model::xy_table::Discretisation;
use mpcc::model::Vector;
use mpcc::path::Path;
use mpcc::qp::ClarabelBackend;
use mpcc::reference::*;
use mpcc::simulation::*;
use std::path::PathBuf;
use std::sync::OnceLock;

/// Both Table III runs with §IV's contraction constraint, computed once for all tests here.
fn runs() -> &'static Vec<RunResult> {
    static RUNS: OnceLock<Vec<RunResult>> = OnceLock::new();
    RUNS.get_or_init(|| {
        std::thread::scope(|s| {
            let h: Vec<_> = TABLE_III
                .iter()
                .map(|row| s.spawn(move || run_row(row, &ReproduceOptions::default()).unwrap()))
                .collect();
            h.into_iter().map(|h| h.join().unwrap()).collect()
        })
    })
}

fn golden_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("golden")
}

/// Spec map: (4): the step applies the first v and advances θ by it.
#[test]
fn step_applies_the_first_element_and_shifts_the_plan() {
    let path = reference_path();
    let sim = SimulationSettings::nominal(Discretisation::Zoh);
    let s = settings_for(&TABLE_III[0], &ReproduceOptions::default());
    let mut c = Controller::new(&path, sim.controller_model(), s.clone()).unwrap();
    let p0 = path.point(path.theta_start()).pos;
    let xi = sim.model.equilibrium(p0.x, p0.y);
    c.initialise(&xi, path.theta_start()).unwrap();
    assert_eq!(c.k(), 0);
    let out = c.step(&xi, path.theta_start()).unwrap().clone();
    let sol = c.last_solution().cloned().unwrap();
    // step 5: the first elements are applied
    assert_eq!(out.u, sol.plan.u[0]);
    assert_eq!(out.v, sol.plan.v[0]);
    assert!(out.v > 0.0 && out.v <= s.v_max && out.u.amax() <= 1.0);
    // step 6: the warm start is the shifted solution with a zero appended
    assert_eq!(&c.warm_start().u[..49], &sol.plan.u[1..]);
    assert_eq!(c.warm_start().u[49], Vector::zeros(2));
    // step 7: k advances; block (17): k = 1 is l = 0, m = 1, so the constraint binds stage N − 1
    assert_eq!(c.k(), 1);
    assert_eq!(c.contraction_constraint(&xi, path.theta_start()).unwrap().stage, 49);
    assert_eq!(out.contraction, ContractionOutcome::SatisfiedByQp);
    assert!(!out.fallback);
}

/// Spec map: Control Algorithm 1 and Table III: both closed loops reproduce the table.
#[test]
fn table_iii_is_reproduced_qualitatively_and_calibrated() {
    let r = runs();
    let (a, b) = (&r[0].summary, &r[1].summary);
    assert_eq!(r[0].status, RunStatus::Completed);
    assert_eq!(r[1].status, RunStatus::Completed);
    // Calibration (spec/table3.md): v_max chosen so that (10, 10) takes 0.759 s ± 10 %.
    let t0 = a.traversal_time.unwrap();
    assert!((t0 - 0.759).abs() <= 0.0759, "(10, 10) traversal {t0}");
    // Predictions: (1000, 0.1) is at least 10× more accurate and slower.
    assert!(a.max_contour_error >= 10.0 * b.max_contour_error, "{} vs {}", a.max_contour_error, b.max_contour_error);
    assert!(b.traversal_time.unwrap() > t0);
    // No QP failed, the path was never lost, and (like the paper) the QCQP was never needed.
    for s in [a, b] {
        assert_eq!(s.solver_failures, 0);
        assert_eq!(s.path_lost_at, None);
        assert_eq!((s.qcqp_failures, s.qcqp_infeasible), (0, 0));
    }
    // The true error (3) and its approximation (5) agree when θ tracks θ_r.
    assert!((a.max_contour_error - a.max_contour_error_hat).abs() < 0.01 * a.max_contour_error);
}

#[test]
fn the_table_iii_configurations_are_the_reference_settings() {
    // `mpcc simulate --config configs/table3_*.toml` must run what `reproduce` runs
    for (row, file) in TABLE_III.iter().zip(["table3_qc10_qt10.toml", "table3_qc1000_qt0.1.toml"]) {
        let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("configs").join(file);
        let cfg = RunConfig::read(&file).unwrap();
        assert_eq!(cfg.controller, settings_for(row, &ReproduceOptions::default()), "{}", file.display());
        assert!(matches!(cfg.path, mpcc::config::PathConfig::Reference));
    }
}

/// A shipped configuration and its nominal closed loop.
fn configured_run(file: &str) -> (RunConfig, RunResult) {
    let cfg = RunConfig::read(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(file)).unwrap();
    let path = cfg.path.build().unwrap();
    let run = cfg.closed_loop(path.as_ref()).unwrap().run();
    (cfg, run)
}

/// The binding reference run (configs/contraction_binding.toml), computed once.
fn binding_run() -> &'static (RunConfig, RunResult) {
    static RUN: OnceLock<(RunConfig, RunResult)> = OnceLock::new();
    RUN.get_or_init(|| configured_run(BINDING_CONFIG))
}

const BINDING_CONFIG: &str = "configs/contraction_binding.toml";

/// The run where Assumption 3 fails on some blocks (configs/slot_three_state_axes.toml: a plant
/// that is not (33), on a closed slot, on the Riccati backend), computed once.
fn slot_run() -> &'static (RunConfig, RunResult) {
    static RUN: OnceLock<(RunConfig, RunResult)> = OnceLock::new();
    RUN.get_or_init(|| configured_run(SLOT_CONFIG))
}

const SLOT_CONFIG: &str = "configs/slot_three_state_axes.toml";

/// max over the block ends of `V_{(l+1)N} − (bound of (19) + the linearisation error of (21))`,
/// relative to the bound: (26) with the constraint enforced at m = N − 1 says it is ≤ 0 up to the
/// QCQP's tolerance on a nominal loop (the prediction of ξ_{(l+1)N} one step ahead is exact).
fn worst_excess_19(cfg: &RunConfig, run: &RunResult) -> f64 {
    let c = cfg.controller.contraction.clone().unwrap();
    let path = cfg.path.build().unwrap();
    let model = cfg.controller_model().unwrap();
    let mut worst = f64::NEG_INFINITY;
    for w in run.blocks.windows(2) {
        let lin = linearisation_error_21(&c, &model, path.as_ref(), w[0].theta_hat_end, w[1].theta);
        worst = worst.max((w[1].v_norm - w[0].bound - lin) / w[0].bound);
    }
    worst
}

/// Spec map: Theorem 1: (19) holds at every block end where the constraint binds.
#[test]
fn contraction_19_holds_at_every_block_end_where_it_binds() {
    let (cfg, run) = binding_run();
    // (19) on the true closed loop at every block end, allowing only the linearisation error of
    // (21) and 1e-9 of the bound (the QCQP's acceptance tolerance; CONE_TOL for the QP's own
    // solutions)
    assert!(run.blocks.len() >= 15);
    let worst = worst_excess_19(cfg, run);
    assert!(worst <= 1e-9, "(19) violated by {worst:e} of the bound");
    assert_eq!(run.status, RunStatus::Completed);
    let s = &run.summary;
    assert_eq!((s.qcqp_failures, s.qcqp_infeasible, s.solver_failures), (0, 0, 0), "{}", s.qcqp_counts());
    // it binds: the QCQP is solved on at least 20 % of the first two blocks' steps
    let first =
        run.log[..2 * cfg.controller.horizon].iter().filter(|r| r.contraction == ContractionOutcome::QcqpSolved);
    assert!(first.count() >= 20, "{}", s.qcqp_counts());
    // and the same run without the constraint violates (19) by more than even Lemma 1's bound (25)
    // allows, so the test above can fail
    let mut plain = cfg.controller.clone();
    plain.contraction = None;
    plain.backend = mpcc::qp::BackendKind::Riccati;
    let path = cfg.path.build().unwrap();
    let free = simulate(path.as_ref(), &cfg.simulation().unwrap(), &plain).unwrap();
    let c = cfg.controller.contraction.clone().unwrap();
    let model = cfg.controller_model().unwrap();
    let g = mpcc::stability::g_assumption4(&model, path.as_ref());
    let l1 = mpcc::stability::lemma1(g, cfg.controller.horizon, cfg.controller.v_max, &c);
    let n = cfg.controller.horizon;
    let v_at = |r: &StepRecord| {
        let xi = Vector::from_column_slice(&r.xi);
        c.v_norm(&mpcc::contraction::xi_tilde(&model, path.as_ref(), &xi, r.theta), r.theta)
    };
    let (a, b) = (&free.log[0], &free.log[n]);
    let allowance = l1.bound_25(&c, n, cfg.controller.v_max, a.theta);
    let excess = v_at(b) - c.bound(v_at(a));
    assert!(excess > allowance, "without (20): V exceeds (19) by {excess}, Lemma 1 allows {allowance}");
    // the figures spec/s3b-stability.md quotes, to its one decimal
    eprintln!("without (20): excess {excess:.1}, (25) at l = 0 {allowance:.1}");
    assert!((excess - 769.6).abs() < 0.05 && (allowance - 349.9).abs() < 0.05, "{excess} {allowance}");
}

/// Assumption 3 on the binding run: the audit's three checks hold, and its certificate agrees
/// with the test above (the same block ends, the same margins).
#[test]
fn the_audit_certifies_assumption_3_on_the_binding_run() {
    let (cfg, run) = binding_run();
    let path = cfg.path.build().unwrap();
    let model = cfg.controller_model().unwrap();
    let report = mpcc::stability::audit_controller(&model, path.as_ref(), &cfg.controller).unwrap();
    let a3 = report.assumption3.clone();
    assert!(a3.necessary.pass && a3.at_start.as_ref().unwrap().pass, "{a3:?}");
    let report = report.with_run(run, &model, path.as_ref());
    let r = report.assumption3.along_run.as_ref().unwrap();
    assert!(r.pass && report.pass, "{}", report.verdict);
    assert_eq!((r.blocks.len(), r.infeasible_steps, r.failed_steps), (run.blocks.len() - 1, 0, 0));
    let worst = r.blocks.iter().map(|b| (b.v_end - b.bound - b.linearisation_error) / b.bound).fold(f64::MIN, f64::max);
    assert_eq!(worst, worst_excess_19(cfg, run));
    // the start check's least V at k = N is below what (19) demands there, and the run's V at
    // k = N is not below it (it is one of the points that (10) allows)
    let s = a3.at_start.as_ref().unwrap();
    assert!(s.least_v <= run.blocks[1].v_norm + 1e-6 * s.least_v, "{s:?} vs {:?}", run.blocks[1]);
}

/// Spec map: (30): the contraction holds at every block end of the Table III runs.
#[test]
fn contraction_19_holds_at_every_block_end_of_the_table_iii_runs() {
    // There the constraint never binds; (19) still holds at every block end up to (21)'s error.
    for (row, run) in TABLE_III.iter().zip(runs()) {
        let cfg = RunConfig {
            plant: None,
            discretisation: Discretisation::Zoh,
            model: None,
            simulation: Default::default(),
            path: mpcc::config::PathConfig::Reference,
            controller: settings_for(row, &ReproduceOptions::default()),
        };
        assert!(run.blocks.len() >= 15);
        let worst = worst_excess_19(&cfg, run);
        assert!(worst <= 1e-9, "({}, {}): (19) violated by {worst:e} of the bound", row.q_c, row.q_theta);
    }
}

/// A golden run: its file stem, its trajectory as written, the run, and its regression tolerance.
type GoldenRun = (String, Trajectory, &'static RunResult, fn(&str) -> f64);

/// The four golden runs: both Table III runs, the binding run and the slot.
fn golden_runs() -> Vec<GoldenRun> {
    let mut out: Vec<GoldenRun> = TABLE_III
        .iter()
        .zip(runs())
        .map(|(row, run)| {
            let t =
                Trajectory::from_log(&run.log, golden_header(row, &ReproduceOptions::default()), StateColumns::XyTable);
            (format!("table3_qc{}_qt{}", row.q_c, row.q_theta), t, run, regression_tolerance as fn(&str) -> f64)
        })
        .collect();
    let (cfg, run) = binding_run();
    out.push((
        "contraction_binding".into(),
        Trajectory::from_log(&run.log, cfg.golden_header(BINDING_CONFIG), StateColumns::XyTable),
        run,
        regression_tolerance,
    ));
    let (cfg, run) = slot_run();
    out.push((
        "slot_three_state_axes".into(),
        Trajectory::from_log(&run.log, cfg.golden_header(SLOT_CONFIG), StateColumns::Indexed),
        run,
        slot_regression_tolerance,
    ));
    out
}

/// The tolerance of mpcc's closed loops against their own golden files, per column: 10x the
/// largest drift that a 1e-15, 1e-13 or 1e-11 mm change of x_0 (rounding, as another compiler or
/// libm would make) caused over any of the three golden runs (spec/golden-format.md, "mpcc's own
/// regression"; `a_rounding_level_perturbation_stays_inside_the_regression_tolerance` re-measures
/// 1e-15 mm): positions, angles, θ and errors 5.1e-8 mm, angular velocities
/// 2.8e-5 rad/s, currents 6.6e-7 A, v 1.8e-8 mm/sample; k and t exactly.
fn regression_tolerance(column: &str) -> f64 {
    match column {
        "k" | "t" => 0.0,
        "dpsi_x" | "dphi_x" | "dpsi_y" | "dphi_y" => 3e-4,
        "u_x" | "u_y" => 7e-6,
        "v" => 2e-7,
        _ => 5e-7,
    }
}

/// The slot's tolerance against its golden file, per column: 10x the largest drift that a 1e-15,
/// 1e-13 or 1e-11 mm change of x_0 caused, rounded up (spec/golden-format.md, "mpcc's own
/// regression"; `examples/golden_drift`): positions, θ and errors 1.1e-9 mm, the velocities
/// `xi_1`, `xi_4` 1.3e-7 mm/s, the currents `xi_2`, `xi_5` 9.7e-9 A, the inputs 1.9e-8, v
/// 2.0e-10 mm/sample; k and t exactly.
fn slot_regression_tolerance(column: &str) -> f64 {
    match column {
        "k" | "t" => 0.0,
        "xi_1" | "xi_4" => 2e-6,
        "xi_2" | "xi_5" => 1e-7,
        "u_x" | "u_y" => 2e-7,
        "v" => 3e-9,
        _ => 2e-8,
    }
}

/// Spec map: Table III: a rounding-level change of the initial state moves the golden runs by
/// less than the regression tolerance.
#[test]
fn a_rounding_level_perturbation_stays_inside_the_regression_tolerance() {
    let (cfg, _) = binding_run();
    let path = cfg.path.build().unwrap();
    let mut worst: std::collections::BTreeMap<String, f64> = Default::default();
    let mut record = |gold: &Trajectory, log: &[StepRecord]| {
        let c = compare(gold, &Trajectory::from_log(log, gold.header.clone(), StateColumns::XyTable), |_| 0.0);
        for d in c.columns {
            let w = worst.entry(d.column.clone()).or_insert(0.0);
            *w = w.max(d.max_abs);
        }
    };
    for eps in [1e-15] {
        for (row, (stem, gold, _, _)) in TABLE_III.iter().zip(golden_runs()) {
            let s = settings_for(row, &ReproduceOptions::default());
            let sim = SimulationSettings::nominal(Discretisation::Zoh);
            let (mut xi, th) = rest_at_start(&reference_path(), &sim.controller_model());
            xi[0] += eps;
            let r = simulate_from(&reference_path(), &sim, &s, xi, th).unwrap();
            assert_eq!(r.log.len(), gold.rows.len(), "{stem}");
            record(&gold, &r.log);
        }
        let (mut xi, th) = rest_at_start(path.as_ref(), &cfg.controller_model().unwrap());
        xi[0] += eps;
        let r = simulate_from(path.as_ref(), &cfg.simulation().unwrap(), &cfg.controller, xi, th).unwrap();
        let gold = golden_runs().swap_remove(2).1;
        record(&gold, &r.log);
    }
    for (column, drift) in &worst {
        eprintln!("{column}: {drift:.2e} (tolerance {:.1e})", regression_tolerance(column));
        assert!(*drift <= regression_tolerance(column), "{column}: drift {drift:e}");
    }
    // the perturbation does move the runs: the tolerances are not checking bit-identity by accident
    assert!(worst["x"] > 0.0 && worst["u_x"] > 0.0);
}

/// Spec map: Assumption 3: a rounding-level change of the initial state moves the slot's run
/// (where Assumption 3 fails on some blocks) by less than its regression tolerance, with the
/// same outcome on every step.
#[test]
fn a_rounding_level_perturbation_stays_inside_the_slots_regression_tolerance() {
    let (cfg, _) = slot_run();
    let path = cfg.path.build().unwrap();
    let model = cfg.controller_model().unwrap();
    let (mut xi, th) = rest_at_start(path.as_ref(), &model);
    xi[0] += 1e-15;
    let options = RunOptions { max_steps: cfg.simulation.max_steps, ..RunOptions::default() };
    let c = Controller::new(path.as_ref(), model.clone(), cfg.controller.clone()).unwrap();
    let r = ClosedLoop::new(c, Plant::nominal(&model), options, xi, th).unwrap().run();
    // Before the QCQPs' polish near the iterations' end, k = 1040's second start ended at its
    // iteration cap on this start (and went to Clarabel when that end replaced the first start's
    // almost-solved point).
    let by_clarabel: Vec<usize> =
        r.log.iter().filter(|s| s.qcqp_solver == Some(ClarabelBackend::NAME)).map(|s| s.k).collect();
    assert!(by_clarabel.is_empty(), "QCQPs handed to Clarabel at k = {by_clarabel:?}");
    let gold = golden_runs().swap_remove(3).1;
    let ours = Trajectory::from_log(&r.log, gold.header.clone(), StateColumns::Indexed);
    let c = compare(&gold, &ours, slot_regression_tolerance);
    for d in &c.columns {
        eprintln!("{}: {:.2e} (tolerance {:.1e})", d.column, d.max_abs, slot_regression_tolerance(&d.column));
    }
    assert!(c.columns.iter().all(|d| d.first_divergence.is_none()), "{:?}", c.columns);
    assert_eq!((c.rows.0, c.gaps.0.len(), c.gaps.1.len()), (c.rows.1, 0, 0));
    // Every step keeps its outcome. Near the slot's end (k = 1040-1065) the QCQPs' iterations
    // stall at the cone's rounding floor; without the polish that ends them, which of them met the
    // full tolerance and which ended almost solved turned with the rounding (this perturbation
    // solved k = 1063, almost solved in the golden run).
    assert!(c.text.is_empty(), "{:?}", c.text);
    assert!(c.columns.iter().any(|d| d.column == "xi_2" && d.max_abs > 0.0), "the perturbation moved nothing");
}

/// Spec map: Table III: the closed loops match their golden trajectories.
#[test]
fn golden_trajectories_match() {
    for (stem, ours, _, regression_tolerance) in golden_runs() {
        let file = golden_dir().join(format!("{stem}.csv"));
        if std::env::var("MPCC_BLESS").is_ok() {
            std::fs::write(&file, ours.to_csv()).unwrap();
        }
        let gold = Trajectory::read(&file).unwrap_or_else(|e| panic!("{e}; bless with MPCC_BLESS=1"));
        // Round trip of the format is lossless.
        let back = Trajectory::from_csv(&ours.to_csv(), "mem").unwrap();
        // (bit for bit: the slot's rows leave the XY table's columns NaN)
        let bits =
            |t: &Trajectory| t.rows.iter().map(|r| r.iter().map(|v| v.to_bits()).collect()).collect::<Vec<Vec<_>>>();
        assert_eq!((bits(&back), &back.status, &back.contraction), (bits(&ours), &ours.status, &ours.contraction));
        // mpcc against its own baseline: 10x the drift of a rounding-level perturbation (below),
        // far inside the format's tolerances for other implementations (spec/golden-format.md,
        // which must pass too); same row count; the same outcomes.
        assert!(compare(&gold, &ours, default_tolerance).matches(0));
        let c = compare(&gold, &ours, regression_tolerance);
        assert!(
            c.matches(0),
            "{}: {:?}",
            file.display(),
            c.columns.iter().filter(|d| d.first_divergence.is_some()).collect::<Vec<_>>()
        );
        assert_eq!(gold.contraction, ours.contraction, "{}: contraction outcomes differ", file.display());
    }
}

/// Spec map: Table III: the summaries and decimated contours match their snapshots.
#[test]
fn golden_summaries_and_decimated_contours_snapshot() {
    for (stem, _, run, _) in golden_runs() {
        let s = &run.summary;
        // Rounded so that solver-level noise does not churn the snapshot; golden CSVs carry full precision.
        let summary = format!(
            "{stem}\ntraversal_time_s = {:.3}\nmax_contour_error_mm = {:.4}\nmax_contour_error_hat_mm = {:.4}\nmean_path_speed_mm_per_s = {:.1}\nsteps = {}\nsolver_failures = {}\nqcqp_solves = {}\nqcqp_failures = {}\nqcqp_infeasible = {}\nprocedure1_iterations = {}\n",
            s.traversal_time.unwrap_or(f64::NAN), s.max_contour_error, s.max_contour_error_hat,
            s.mean_path_speed.unwrap_or(0.0), s.steps, s.solver_failures, s.qcqp_solves, s.qcqp_failures,
            s.qcqp_infeasible, run.procedure1.iterations.len()
        );
        let contour: String = run
            .log
            .iter()
            .step_by(25)
            .map(|r| format!("{:4} {:9.3} {:9.3} {:8.3}\n", r.k, r.position[0], r.position[1], r.ec_true))
            .collect();
        let name = stem.trim_start_matches("table3_");
        insta::with_settings!({ snapshot_path => "../golden/snapshots", prepend_module_to_snapshot => false }, {
            insta::assert_snapshot!(format!("summary_{name}"), summary);
            insta::assert_snapshot!(format!("contour_{name}"), contour);
        });
    }
}

#[test]
fn the_ltv_approximation_reports_losing_the_path() {
    // Far outside the paper's regime (v_max = 1.5 mm/sample, q_c = 1, q_θ = 100) θ runs ahead of
    // θ_r on the reference contour; the run says so instead of looking like success.
    let path = reference_path();
    let sim = SimulationSettings::nominal(Discretisation::Zoh);
    let s = ControllerSettings::paper(1.0, 100.0, 1.5);
    let r = simulate(&path, &sim, &s).unwrap();
    assert!(r.summary.path_lost_at.is_some(), "{:?}", r.summary);
    assert!(r.summary.max_theta_mismatch > 1.0);
    assert!((r.summary.max_contour_error_hat - r.summary.max_contour_error).abs() > 1.0);
}

/// The Riccati backend, with the QP's predicted state at the constraint's stage moved to make
/// (20)'s lhs a chosen value, and the iterations of the last QP and QCQP recorded.
struct Nudge {
    inner: mpcc::qp::RiccatiBackend,
    target: std::sync::Arc<std::sync::Mutex<Option<(mpcc::qp::SocConstraint, f64)>>>,
    iterations: std::sync::Arc<std::sync::Mutex<(u32, u32)>>,
}

impl mpcc::qp::QpBackend for Nudge {
    fn name(&self) -> &'static str {
        "nudge"
    }
    fn solve(&mut self, p: &mpcc::qp::MpcProblem) -> mpcc::qp::QpSolution {
        let mut r = self.inner.solve(p);
        let mut its = self.iterations.lock().unwrap();
        if p.contraction.is_some() {
            its.1 = r.iterations;
            return r;
        }
        its.0 = r.iterations;
        if let Some((soc, target)) = self.target.lock().unwrap().take() {
            // lhs(ξ, θ) = ‖L(ξ − ξ_d − ∇ξ_d (θ − θ̂))‖ + p|θ|: θ = θ̂ and ξ off the line along e_0
            let i = soc.stage - 1;
            let theta = soc.theta_hat;
            let e0 = soc.chol_upper.column(0).norm();
            let t = target - soc.p * theta.abs();
            assert!(t >= 0.0);
            let mut xi = soc.xi_d.clone();
            xi[0] += t / e0;
            r.xi[i] = xi;
            r.theta[i] = theta;
            let got = soc.lhs(&r.xi[i], r.theta[i]);
            // rounding of a 1e4-sized sum: far below the 1e-9 · rhs that the test resolves
            assert!((got - target).abs() <= 1e-12 * target, "{got} vs {target}");
        }
        r
    }
}

#[test]
fn the_qps_prediction_is_held_to_20_within_cone_tol_and_a_qcqp_steps_iterations_add_up() {
    // Step 4: the QP's solution stands when its prediction meets the linearised (20) to within
    // CONE_TOL relative; beyond, the QCQP is solved and the step reports both solves' iterations.
    let (cfg, _) = binding_run();
    let path = cfg.path.build().unwrap();
    let model = cfg.controller_model().unwrap();
    let target = std::sync::Arc::new(std::sync::Mutex::new(None));
    let iterations = std::sync::Arc::new(std::sync::Mutex::new((0, 0)));
    let nudge = Nudge {
        inner: mpcc::qp::RiccatiBackend::new(cfg.controller.solver),
        target: target.clone(),
        iterations: iterations.clone(),
    };
    let (xi, th) = rest_at_start(path.as_ref(), &model);
    let mut c = Controller::new(path.as_ref(), model, cfg.controller.clone()).unwrap().with_backend(Box::new(nudge));
    c.initialise(&xi, th).unwrap();
    for (f, satisfied) in [(0.5, true), (2.0, false), (-0.5, true), (3.0, false)] {
        let soc = c.contraction_constraint(&xi, th).unwrap();
        let rhs = soc.rhs;
        *target.lock().unwrap() = Some((soc, rhs * (1.0 + f * CONE_TOL)));
        let out = c.step(&xi, th).unwrap().clone();
        let (qp, qcqp) = *iterations.lock().unwrap();
        if satisfied {
            assert_eq!(
                (out.contraction, out.iterations),
                (ContractionOutcome::SatisfiedByQp, qp),
                "lhs = rhs (1 + {f} tol)"
            );
        } else {
            assert_eq!(out.contraction, ContractionOutcome::QcqpSolved, "lhs = rhs (1 + {f} tol)");
            assert!(qp > 0 && qcqp > 0);
            assert_eq!(out.iterations, qp + qcqp);
        }
    }
}

/// The Riccati backend with one entry of its plan made NaN: u_0[0] or v_0.
struct Poison {
    inner: mpcc::qp::RiccatiBackend,
    in_v: bool,
}

impl mpcc::qp::QpBackend for Poison {
    fn name(&self) -> &'static str {
        "poison"
    }
    fn solve(&mut self, p: &mpcc::qp::MpcProblem) -> mpcc::qp::QpSolution {
        let mut r = self.inner.solve(p);
        if self.in_v {
            r.plan.v[0] = f64::NAN;
        } else {
            r.plan.u[0][0] = f64::NAN;
        }
        r
    }
}

#[test]
fn a_solution_with_a_non_finite_input_or_speed_alone_is_not_applied() {
    let path = reference_path();
    let sim = SimulationSettings::nominal(Discretisation::Zoh);
    let s = settings_for(
        &TABLE_III[0],
        &ReproduceOptions {
            backend: mpcc::qp::BackendKind::Riccati,
            contraction: false,
            ..ReproduceOptions::default()
        },
    );
    let (xi, th) = rest_at_start(&path, &sim.controller_model());
    for in_v in [false, true] {
        let poison = Poison { inner: mpcc::qp::RiccatiBackend::new(s.solver), in_v };
        let mut c = Controller::new(&path, sim.controller_model(), s.clone()).unwrap().with_backend(Box::new(poison));
        let out = c.step(&xi, th).unwrap();
        assert_eq!(out.non_finite, Some(NonFinite::QpSolution), "NaN in {}", if in_v { "v" } else { "u" });
        assert!(out.fallback && out.status == mpcc::qp::QpStatus::NumericalError);
        assert!(out.u.iter().all(|u| u.is_finite()) && out.v.is_finite());
    }
}
