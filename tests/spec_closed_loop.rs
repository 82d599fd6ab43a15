//! Control Algorithm 1 in closed loop, Table III and the golden baselines (spec/table3.md,
//! spec/golden-format.md). Re-bless the baselines with `MPCC_BLESS=1 cargo test --release
//! --test spec_closed_loop` (CSV) and `INSTA_UPDATE=always` (snapshots).

use mpcc::closed_loop::*;
use mpcc::golden::{compare, default_tolerance, Trajectory};
use mpcc::path::Path;
use mpcc::plant::{Discretisation, Input};
use mpcc::reference::*;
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

fn golden_name(row: &TableIIIRow) -> String {
    format!("table3_qc{}_qt{}.csv", row.q_c, row.q_theta)
}

#[test]
fn step_applies_the_first_element_and_shifts_the_plan() {
    let path = reference_path();
    let sim = SimulationSettings::nominal(Discretisation::Zoh);
    let s = settings_for(&TABLE_III[0], &ReproduceOptions::default());
    let mut c = Controller::new(&path, sim.model, Discretisation::Zoh, s.clone()).unwrap();
    let p0 = path.point(path.theta_start()).pos;
    let xi = sim.model.equilibrium(p0.x, p0.y);
    c.initialise(&xi, path.theta_start());
    assert_eq!(c.k(), 0);
    let out = c.step(&xi, path.theta_start());
    let sol = c.last_solution().cloned().unwrap();
    // step 5: the first elements are applied
    assert_eq!(out.u, sol.plan.u[0]);
    assert_eq!(out.v, sol.plan.v[0]);
    assert!(out.v > 0.0 && out.v <= s.v_max && out.u.amax() <= 1.0);
    // step 6: the warm start is the shifted solution with a zero appended
    assert_eq!(&c.warm_start().u[..49], &sol.plan.u[1..]);
    assert_eq!(c.warm_start().u[49], Input::zeros());
    // step 7: k advances; block (17): k = 1 is l = 0, m = 1, so the constraint binds stage N − 1
    assert_eq!(c.k(), 1);
    assert_eq!(c.contraction_constraint(&xi, path.theta_start()).unwrap().stage, 49);
    assert_eq!(out.contraction, ContractionOutcome::SatisfiedByQp);
    assert!(!out.fallback);
}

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
        assert_eq!(s.qcqp_failures, 0);
    }
    // The true error (3) and its approximation (5) agree when θ tracks θ_r.
    assert!((a.max_contour_error - a.max_contour_error_hat).abs() < 0.01 * a.max_contour_error);
}

#[test]
fn contraction_19_holds_at_every_block_start() {
    // ‖ξ̃, θ‖_V sampled at k = lN obeys (19) up to Lemma 1's linearisation bound (22).
    let c = mpcc::contraction::ContractionSettings::paper();
    let g = mpcc::stability::g_assumption4(&mpcc::plant::PlantParams::table_ii(), &reference_path());
    let l1 = mpcc::stability::lemma1(g, 50, REFERENCE_V_MAX, &c);
    for run in runs() {
        let v = &run.block_norms;
        assert!(v.len() >= 10);
        for w in v.windows(2) {
            let bound = c.bound(w[0]) + l1.bound(w[0]);
            assert!(w[1] <= bound + 1e-9, "V went from {} to {} > {bound}", w[0], w[1]);
        }
    }
}

#[test]
fn golden_trajectories_match() {
    for (row, run) in TABLE_III.iter().zip(runs()) {
        let opts = ReproduceOptions::default();
        let ours = Trajectory::from_log(&run.log, golden_header(row, &opts));
        let file = golden_dir().join(golden_name(row));
        if std::env::var("MPCC_BLESS").is_ok() {
            std::fs::write(&file, ours.to_csv()).unwrap();
        }
        let gold = Trajectory::read(&file).unwrap_or_else(|e| panic!("{e}; bless with MPCC_BLESS=1"));
        // Round trip of the format is lossless.
        assert_eq!(Trajectory::from_csv(&ours.to_csv(), "mem").unwrap().rows, ours.rows);
        // Per-column tolerances of spec/golden-format.md; same row count.
        let c = compare(&gold, &ours, default_tolerance);
        assert!(
            c.matches(0),
            "{}: {:?}",
            file.display(),
            c.columns.iter().filter(|d| d.first_divergence.is_some()).collect::<Vec<_>>()
        );
    }
}

#[test]
fn golden_summaries_and_decimated_contours_snapshot() {
    for (row, run) in TABLE_III.iter().zip(runs()) {
        let s = &run.summary;
        // Rounded so that solver-level noise does not churn the snapshot; golden CSVs carry full precision.
        let summary = format!(
            "q_c = {}, q_theta = {}\ntraversal_time_s = {:.3}\nmax_contour_error_mm = {:.4}\nmax_contour_error_hat_mm = {:.4}\nmean_path_speed_mm_per_s = {:.1}\nsteps = {}\nsolver_failures = {}\nqcqp_solves = {}\nprocedure1_iterations = {}\n",
            row.q_c, row.q_theta, s.traversal_time.unwrap_or(f64::NAN), s.max_contour_error, s.max_contour_error_hat,
            s.mean_path_speed.unwrap_or(0.0), s.steps, s.solver_failures, s.qcqp_solves, run.procedure1.iterations.len()
        );
        let contour: String = run
            .log
            .iter()
            .step_by(25)
            .map(|r| format!("{:4} {:9.3} {:9.3} {:8.3}\n", r.k, r.xi[0], r.xi[1], r.ec_true))
            .collect();
        insta::with_settings!({ snapshot_path => "../golden/snapshots", prepend_module_to_snapshot => false }, {
            insta::assert_snapshot!(format!("summary_qc{}_qt{}", row.q_c, row.q_theta), summary);
            insta::assert_snapshot!(format!("contour_qc{}_qt{}", row.q_c, row.q_theta), contour);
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
