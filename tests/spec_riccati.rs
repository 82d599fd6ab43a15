//! The structure-exploiting backend agrees with the reference formulations (spec/performance.md).

use mpcc::controller::{Controller, ControllerSettings};
use mpcc::golden::{compare, default_tolerance, Trajectory};
use mpcc::model::xy_table::Discretisation;
use mpcc::path::Path;
use mpcc::qp::condensed::solve_condensed;
use mpcc::qp::kkt::kkt_residuals;
use mpcc::qp::{BackendKind, ClarabelBackend, QpBackend, RiccatiBackend};
use mpcc::reference::*;
use mpcc::simulation::{closed_loop, rest_at_start, SimulationSettings};

/// The reference contour, the nominal ZOH simulation, and the Table III settings of `row` with
/// the Riccati backend and without the contraction constraint.
fn riccati_setup(row: &TableIIIRow) -> (mpcc::path::QuinticSpline, SimulationSettings, ControllerSettings) {
    let opts = ReproduceOptions { contraction: false, backend: BackendKind::Riccati, ..ReproduceOptions::default() };
    (reference_path(), SimulationSettings::nominal(Discretisation::Zoh), settings_for(row, &opts))
}

/// Solves `prob` with both backends and checks the Riccati solution: KKT of the staged QP from
/// its data (spec/s3a-ltv.md scaling), and against the reference backend (Clarabel on the staged
/// QP) the 1e-5 A on the first input and 2e-8 on J^a, relative to max(|J^a|, 1). Relative
/// to 1 near the path's end: Clarabel's gap tolerance is relative to its own objective, which does
/// not fall with J^a, so its J^a is good to an absolute ~1e-9 there (measured: 4.4e-10 absolute,
/// 2.0e-8 relative, at k = 804 of (1000, 0.1), where J^a = 0.022; at most 1.1e-9 relative where
/// J^a ≥ 1). u₀ differed by up to 6.5e-7 A.
fn riccati_matches_clarabel(
    prob: &mpcc::qp::MpcProblem,
    riccati: &mut RiccatiBackend,
    clarabel: &mut ClarabelBackend,
    k: usize,
) -> mpcc::qp::QpSolution {
    let r = riccati.solve(prob);
    assert!(r.status.is_usable(), "k {k}: {}", r.status);
    let kkt = kkt_residuals(&prob.to_sparse(), &r.x, &r.z);
    assert!(kkt.max() <= 1e-9, "k {k}: {kkt:?}");
    let a = clarabel.solve(prob);
    assert_eq!(a.status, mpcc::qp::QpStatus::Solved, "k {k}");
    let du = (&a.plan.u[0] - &r.plan.u[0]).norm();
    assert!(du <= 1e-5, "k {k}: |u0 clarabel - riccati| = {du:.2e} A");
    let dj = (a.objective - r.objective).abs() / r.objective.abs().max(1.0);
    assert!(dj <= 2e-8, "k {k}: J^a {} vs {} ({dj:.1e} relative to max(|J^a|, 1))", a.objective, r.objective);
    r
}

#[test]
fn riccati_agrees_with_the_reference_qps_on_every_step_of_both_runs() {
    for row in &TABLE_III {
        let (path, sim, s) = riccati_setup(row);
        let (xi, th) = rest_at_start(&path, &sim.controller_model());
        let mut run = closed_loop(&path, &sim, &s, xi, th).unwrap();
        let mut clarabel = ClarabelBackend::new(s.solver);
        let mut riccati = RiccatiBackend::new(s.solver).with_full_duals();
        let mut k = 0;
        while run.has_next_step() {
            let prob = {
                let ((xi, th), c) = (run.state(), run.controller());
                c.problem(xi, th, c.warm_start()).unwrap()
            };
            assert_eq!(RiccatiBackend::structure_for(&prob), "xy");
            let r = riccati_matches_clarabel(&prob, &mut riccati, &mut clarabel, k);
            // And against the condensed QP (every 10th step; it costs more than the rest).
            if k % 10 == 0 {
                let cs = solve_condensed(&prob, &s.solver);
                let du = (&cs.plan.u[0] - &r.plan.u[0]).norm();
                assert!(du <= 1e-5, "k {k}: {du}");
                assert!((cs.objective - r.objective).abs() <= 1e-6 * r.objective.abs(), "k {k}");
            }
            run.advance();
            k += 1;
        }
        assert!(k > 700);
        // The active-set polish (spec/performance.md, "The active-set polish") gives these solutions at
        // the warm start, before any iteration, so the agreement above is its: measured 758 of
        // 759 (the other at its second try) and 805 of 805 (804 before item 32); 750 and 789 when
        // the first try waited for μ ≤ 1e-3 and did not creep.
        let [first, second] = riccati.polished().map(|n| n as usize);
        eprintln!("({}, {}): {first} + {second} of {k} QPs polished", row.q_c, row.q_theta);
        // A corrected guess that is still clearly wrong is corrected again from its first solve
        // (item 32): measured 13 and 74 rounds that skipped their second solve; the band is ±⅓
        // for rounding-level changes elsewhere. Testing the first rounds as well, the guesses of
        // the warm start, gave 127 and 155 (cargo-mutants: `round == 0` → `!=`).
        let skipped = riccati.skipped_solves();
        let measured = if row.q_c == 10.0 { 13 } else { 74 };
        assert!(
            4 * skipped >= 3 * measured && 3 * skipped <= 4 * measured,
            "{skipped} rounds skipped their second solve (measured {measured})"
        );
        assert!(first + 2 >= k, "{first} of {k} QPs polished at the warm start");
    }
}

/// Spec map: (14), solved by the Riccati backend, reproduces the golden closed loops.
#[test]
fn riccati_closed_loops_match_the_golden_baselines() {
    for row in &TABLE_III {
        let opts = ReproduceOptions { backend: BackendKind::Riccati, ..ReproduceOptions::default() };
        let run = run_row(row, &opts).unwrap();
        let ours = Trajectory::from_log(&run.log, golden_header(row, &opts), mpcc::golden::StateColumns::XyTable);
        let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(format!("golden/table3_qc{}_qt{}.csv", row.q_c, row.q_theta));
        let gold = Trajectory::read(&file).unwrap();
        let c = compare(&gold, &ours, default_tolerance);
        assert!(c.matches(0), "{:?}", c.columns.iter().filter(|d| d.first_divergence.is_some()).collect::<Vec<_>>());
        assert_eq!(run.summary.solver_failures, 0);
        // The worst step in factorisations (iterations and the polish's rounds), which sets the
        // real-time tail: measured 9 / 8 (spec/performance.md, "The active-set polish"); 18 / 14 before, when the
        // polish neither crept nor refined.
        let worst = run.log[..run.summary.steps].iter().map(|r| r.iterations).max().unwrap();
        let bound = if row.q_c == 10.0 { 9 } else { 8 };
        assert!(worst <= bound, "({}, {}): a step of {worst} factorisations", row.q_c, row.q_theta);
    }
}

#[test]
fn the_warm_start_and_the_split_step_keep_the_iteration_counts_of_both_runs() {
    // Iterations per step over both Table III runs, the active-set polish's factorisations
    // counted as iterations (spec/performance.md, "Warm start", "Steps", "The active-set polish"):
    // measured mean 1.618, p99 6, max 18. Without the polish: 3.887, 9 and 14; with one
    // correction of the guess in each of its tries instead of 4 and 2: 1.884, 10 and 15. Before
    // the polish, without the predictor's fraction to the boundary: 4.065 and 13; without the
    // separate primal and dual steps as well: 4.199 and 17; without the larger-of-two
    // multipliers of the warm start as well: 4.602 and 16. The bounds leave ~0.1 in the mean
    // and 2 in the maximum for rounding-level changes (the maximum is one corner step's).
    let opts = ReproduceOptions { contraction: false, backend: BackendKind::Riccati, ..ReproduceOptions::default() };
    let mut its = Vec::new();
    for row in &TABLE_III {
        let run = run_row(row, &opts).unwrap();
        its.extend(run.log[..run.summary.steps].iter().map(|r| r.iterations));
    }
    let mean = its.iter().map(|&i| f64::from(i)).sum::<f64>() / its.len() as f64;
    its.sort_unstable();
    let (p99, max) = (its[its.len() * 99 / 100], its[its.len() - 1]);
    eprintln!("{} steps: mean {mean:.3} iterations, p99 {p99}, max {max}", its.len());
    assert!(mean <= 1.7, "mean {mean:.3} iterations per step");
    assert!(p99 <= 7, "p99 {p99} iterations per step");
    assert!(max <= 20, "max {max} iterations per step");
}

#[test]
fn the_horizon_sweep_keeps_every_qp_in_the_riccati_iterations() {
    // The bench's horizon sweep, (10, 10) at N = 100: without the floor on the centring target
    // (spec/performance.md, "Steps") two steps (k = 665 and 671) ended in a
    // failed pivot, with z/s at 1e22-1e26 while the dual residual sat at 1.6× its tolerance,
    // and went to Clarabel.
    let path = reference_path();
    let sim = SimulationSettings::nominal(Discretisation::Zoh);
    let opts = ReproduceOptions { contraction: false, backend: BackendKind::Riccati, ..ReproduceOptions::default() };
    let s = ControllerSettings { horizon: 100, ..settings_for(&TABLE_III[0], &opts) };
    let run = mpcc::simulation::simulate(&path, &sim, &s).unwrap();
    let handed: Vec<usize> = run.log[..run.summary.steps]
        .iter()
        .filter(|r| r.qp_solver == Some(mpcc::ClarabelBackend::NAME))
        .map(|r| r.k)
        .collect();
    assert!(handed.is_empty(), "QPs handed to Clarabel at k = {handed:?}");
    assert_eq!(run.summary.solver_failures, 0);
}

#[test]
fn riccati_iteration_cap_is_an_outcome() {
    let path = reference_path();
    let sim = SimulationSettings::nominal(Discretisation::Zoh);
    let mut s =
        settings_for(&TABLE_III[0], &ReproduceOptions { backend: BackendKind::Riccati, ..ReproduceOptions::default() });
    s.solver.max_iter = 2;
    let c = Controller::new(&path, sim.controller_model(), s.clone()).unwrap();
    let p0 = path.point(path.theta_start()).pos;
    let xi = sim.model.equilibrium(p0.x, p0.y);
    let prob = c.problem(&xi, path.theta_start(), &mpcc::qp::Plan::zeros(50, 2)).unwrap();
    let r = RiccatiBackend::new(s.solver).solve(&prob);
    // two iterations cannot reach 1e-10: an outcome, not a panic
    assert_eq!(r.status, mpcc::qp::QpStatus::MaxIterations);
    assert_eq!(r.iterations, 2);
}

#[test]
fn the_vector_builds_of_the_riccati_iterations_give_bit_identical_solutions() {
    // Same operations in the same order, with each fused multiply-add rounded once in both (a
    // vector FMA in the AVX2 build, the correctly rounded library call in the baseline), so the
    // AVX2 build must agree to the last bit with the baseline one; on a CPU without AVX2 and FMA
    // both runs are the baseline.
    let (path, mut sim, s) = riccati_setup(&TABLE_III[1]);
    sim.max_steps = Some(300);
    let (xi, th) = rest_at_start(&path, &sim.controller_model());
    let mut run = closed_loop(&path, &sim, &s, xi, th).unwrap();
    let mut fast = RiccatiBackend::new(s.solver);
    let mut base = RiccatiBackend::new(s.solver).with_baseline_simd();
    // the general structure too, where the axes' split fuses its sums (dense/axes/)
    let mut fast_general = RiccatiBackend::new(s.solver).with_general_structure();
    let mut base_general = RiccatiBackend::new(s.solver).with_general_structure().with_baseline_simd();
    eprintln!("riccati build on this CPU: {}", fast.simd());
    while run.has_next_step() {
        let prob = {
            let ((xi, th), c) = (run.state(), run.controller());
            c.problem(xi, th, c.warm_start()).unwrap()
        };
        let (a, b) = (fast.solve(&prob), base.solve(&prob));
        assert_eq!((a.plan, a.iterations, a.status), (b.plan, b.iterations, b.status), "k {}", run.k());
        let (a, b) = (fast_general.solve(&prob), base_general.solve(&prob));
        assert_eq!((a.plan, a.iterations, a.status), (b.plan, b.iterations, b.status), "k {}", run.k());
        run.advance();
    }
}

#[test]
fn theta_s_stays_a_bound_of_the_iterations_where_the_others_do_not_imply_it() {
    // θ advances by v ≥ 0 (4), so θ_i ≥ θ_0 on every stage: from θ_0 ≥ θs (every problem the
    // controller makes) the backend iterates without θ ≥ θs, reporting its multiplier as 0
    // (spec/performance.md, "Layout"), and the KKT check of the full QP holds. From θ_0 below θs
    // (a problem built by hand) the bound is not implied: it is active at stage 1, and a backend
    // that left it out would cross it.
    for row in &TABLE_III {
        let (path, sim, s) = riccati_setup(row);
        let c = Controller::new(&path, sim.controller_model(), s.clone()).unwrap();
        let (xi, th) = rest_at_start(&path, &sim.controller_model());
        let prob = c.problem(&xi, th, c.warm_start()).unwrap();
        let mut clarabel = ClarabelBackend::new(s.solver);
        riccati_matches_clarabel(&prob, &mut RiccatiBackend::new(s.solver).with_full_duals(), &mut clarabel, 0);
        let theta_s = prob.limits.theta_s;
        let mut below = prob.clone();
        below.theta0 = theta_s - 0.5 * prob.limits.v_max;
        let r =
            riccati_matches_clarabel(&below, &mut RiccatiBackend::new(s.solver).with_full_duals(), &mut clarabel, 0);
        // a primal tolerance relative to 1 + |θs| (1.7e-7 mm here; both measured at 0)
        let primal = 1e-9 * (1.0 + theta_s.abs());
        // active: Clarabel's θ_1 on θs
        let cl = clarabel.solve(&below);
        let gap = cl.theta[0] - theta_s;
        assert!(gap <= primal, "θ_1 − θs = {gap:.2e} mm: the bound is not active");
        // and the Riccati backend's plan on the right side of it
        let worst = r.theta.iter().map(|t| theta_s - t).fold(f64::NEG_INFINITY, f64::max);
        assert!(worst <= primal, "θ below θs by {worst:.2e} mm");
    }
}

/// The first QP (14) of Table III's (10, 10) run (the reproduction's options, Riccati backend),
/// from rest at the path's start, and the run's settings.
fn first_table_iii_qp() -> (mpcc::qp::MpcProblem, ControllerSettings) {
    let path = reference_path();
    let sim = SimulationSettings::nominal(Discretisation::Zoh);
    let s =
        settings_for(&TABLE_III[0], &ReproduceOptions { backend: BackendKind::Riccati, ..ReproduceOptions::default() });
    let mut c = Controller::new(&path, sim.controller_model(), s.clone()).unwrap();
    let (xi, th) = rest_at_start(&path, &sim.controller_model());
    c.initialise(&xi, th).unwrap();
    (c.problem(&xi, th, c.warm_start()).unwrap(), s)
}

#[test]
fn a_model_that_couples_the_axes_is_solved_by_the_dense_structure() {
    // The XY kernels assume F block diagonal per axis (as every model built from (33) is); a
    // coupled A goes to the dense Riccati structure, which must reach the same optimum as Clarabel.
    let (prob, s) = first_table_iii_qp();
    let mut a = prob.model.a().clone();
    a[(0, 1)] = 1e-3;
    let coupled = mpcc::model::LinearModel::new(a, prob.model.b().clone(), [0, 1], prob.model.ts()).unwrap();
    let mut cprob = prob.clone();
    cprob.model = coupled;
    assert_eq!(RiccatiBackend::structure_for(&cprob), "dense");
    assert_eq!(RiccatiBackend::structure_for(&prob), "xy");
    let mut clarabel = ClarabelBackend::new(s.solver);
    for p in [&cprob, &prob] {
        let r = riccati_matches_clarabel(p, &mut RiccatiBackend::new(s.solver).with_full_duals(), &mut clarabel, 0);
        let cl = clarabel.solve(p);
        // 1e-6 A, issue 13's bound for the general path (measured on every step of a closed loop
        // in tests/spec_model.rs)
        assert!((&r.plan.u[0] - &cl.plan.u[0]).norm() < 1e-6);
    }
}

#[test]
fn only_the_xy_tables_shape_takes_the_xy_structure() {
    // The XY kernels are built for (33)'s shape: 8 states, x and y in rows 0 and 1, 2 inputs.
    // A model that shares only some of that goes to the dense structure: a double integrator per
    // axis (4 states, x and y in rows 0 and 1, 2 inputs: configs/own_model.toml), the table with a
    // third input, and the table with x and y swapped.
    let prob = first_table_iii_qp().0;
    let (a, b, ts) = (prob.model.a().clone(), prob.model.b().clone(), prob.model.ts());
    let with_model = |model: mpcc::model::LinearModel| {
        let mut p = prob.clone();
        p.model = model;
        RiccatiBackend::structure_for(&p)
    };
    let dt = 1e-3;
    let double_integrator = mpcc::model::Matrix::from_row_slice(
        4,
        4,
        &[1.0, 0.0, dt, 0.0, 0.0, 1.0, 0.0, dt, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0],
    );
    let b4 = mpcc::model::Matrix::from_row_slice(4, 2, &[0.0, 0.0, 0.0, 0.0, 10.0, 0.0, 0.0, 10.0]);
    let b3 = b.clone().insert_column(2, 0.0);
    let model = |a, b, position| mpcc::model::LinearModel::new(a, b, position, ts).unwrap();
    assert_eq!(with_model(model(a.clone(), b.clone(), [0, 1])), "xy");
    assert_eq!(with_model(model(double_integrator, b4, [0, 1])), "dense");
    assert_eq!(with_model(model(a.clone(), b3, [0, 1])), "dense");
    assert_eq!(with_model(model(a, b, [1, 0])), "dense");
}

#[test]
fn the_general_structure_solves_the_xy_table_as_the_xy_structure_does() {
    // The same problems through both structures: the same Riccati recursion in other storage, so
    // the same plans to rounding and the same iteration counts on (almost) every step.
    let (path, mut sim, s) = riccati_setup(&TABLE_III[0]);
    sim.max_steps = Some(300);
    let (xi, th) = rest_at_start(&path, &sim.controller_model());
    let mut run = closed_loop(&path, &sim, &s, xi, th).unwrap();
    let mut xy = RiccatiBackend::new(s.solver);
    let mut general = RiccatiBackend::new(s.solver).with_general_structure();
    // the general structure's kernels built for n_s = 12 against those that take it at run time
    let mut run_time = RiccatiBackend::new(s.solver).with_general_structure().with_run_time_sizes();
    // the axes split into F's blocks (dense/axes/) against the whole stage's recursion
    let mut whole = RiccatiBackend::new(s.solver).with_general_structure().without_axis_split();
    let (mut worst, mut worst_whole, mut same_iterations, mut steps) = (0.0f64, 0.0f64, 0, 0);
    while run.has_next_step() {
        let prob = {
            let ((xi, th), c) = (run.state(), run.controller());
            c.problem(xi, th, c.warm_start()).unwrap()
        };
        let (a, b, c) = (xy.solve(&prob), general.solve(&prob), run_time.solve(&prob));
        let d = whole.solve(&prob);
        assert!(a.status.is_usable() && b.status.is_usable(), "k {}: {} {}", run.k(), a.status, b.status);
        assert!(d.status.is_usable(), "k {}: {}", run.k(), d.status);
        worst_whole = worst_whole.max((&d.plan.u[0] - &b.plan.u[0]).norm());
        // bit for bit: the same operations in the same order, only the loop bounds are constants
        assert!(b.x.iter().zip(&c.x).all(|(p, q)| p.to_bits() == q.to_bits()), "k {}", run.k());
        assert_eq!((b.iterations, b.status), (c.iterations, c.status));
        worst = worst.max((&a.plan.u[0] - &b.plan.u[0]).norm());
        same_iterations += usize::from(a.iterations == b.iterations);
        steps += 1;
        run.advance();
    }
    eprintln!(
        "xy vs general: max |Δu_0| {worst:.2e} A, equal iterations on {same_iterations} of {steps} steps; \
         split vs whole stages: max |Δu_0| {worst_whole:.2e} A"
    );
    // 1e-6 A: the bound both structures keep against Clarabel (above)
    assert!(worst <= 1e-6, "{worst:.2e} A");
    assert!(worst_whole <= 1e-6, "{worst_whole:.2e} A");
    assert!(same_iterations * 10 >= steps * 9, "{same_iterations} of {steps}");
}

#[test]
fn riccati_agrees_with_clarabel_when_a_state_box_is_active() {
    // The Table III runs never touch 𝒳; here the motor speeds ψ̇x, ψ̇y are held to ±200 rad/s
    // (full path speed needs ~276 rad/s), so the state bounds are active on straight runs.
    let (path, mut sim, mut s) = riccati_setup(&TABLE_III[0]);
    let (mut lo, mut hi) = (vec![f64::NEG_INFINITY; 8], vec![f64::INFINITY; 8]);
    for j in [3, 6] {
        lo[j] = -200.0;
        hi[j] = 200.0;
    }
    s.state_box = Some((lo, hi));
    sim.max_steps = Some(250);
    let (xi, th) = rest_at_start(&path, &sim.controller_model());
    let mut run = closed_loop(&path, &sim, &s, xi, th).unwrap();
    let mut clarabel = ClarabelBackend::new(s.solver);
    let mut riccati = RiccatiBackend::new(s.solver).with_full_duals();
    let mut active = 0;
    while run.has_next_step() {
        let k = run.k();
        let prob = {
            let ((xi, th), c) = (run.state(), run.controller());
            c.problem(xi, th, c.warm_start()).unwrap()
        };
        let r = riccati_matches_clarabel(&prob, &mut riccati, &mut clarabel, k);
        // a bound counts as active within 1e-6 rad/s of its limit
        active += r.xi.iter().filter(|x| x[3].abs() > 200.0 - 1e-6 || x[6].abs() > 200.0 - 1e-6).count();
        run.advance();
        let xi = run.state().0;
        assert!(xi[3].abs() <= 200.0 + 1e-3 && xi[6].abs() <= 200.0 + 1e-3, "k {k}: {xi}");
    }
    assert!(active > 100, "the box was active at only {active} predicted stages");
}

#[test]
fn riccati_warm_starts_from_procedure_1_and_survives_an_iteration_cap() {
    // Procedure 1 runs on the controller's own backend and re-solves the same time step, which
    // the backend does not shift: the first closed-loop step starts warm (3 / 5 iterations on the
    // two settings against a cold start's 10 / 9; 14 / 11 before θ ≥ θs, implied, left the
    // iterations: spec/performance.md, "Layout").
    for row in &TABLE_III {
        let (path, sim, s) = riccati_setup(row);
        let mut c = Controller::new(&path, sim.controller_model(), s.clone()).unwrap();
        let (xi, th) = rest_at_start(&path, &sim.controller_model());
        let report = c.initialise(&xi, th).unwrap();
        assert!(report.converged);
        let out = c.step(&xi, th).unwrap();
        // the same first step from a cold start (no Procedure 1: zero plan, default iterate)
        let mut cold = Controller::new(&path, sim.controller_model(), s.clone()).unwrap();
        let cold = cold.step(&xi, th).unwrap();
        eprintln!("first step: warm {} / cold {} iterations", out.iterations, cold.iterations);
        assert!(
            out.status.is_usable() && cold.status.is_usable() && out.iterations + 4 <= cold.iterations,
            "first step: {} in {} iterations, cold {}",
            out.status,
            out.iterations,
            cold.iterations
        );
    }
    // A real-time cap below the hardest steps' 9 / 8 iterations: the capped steps are QP
    // failures with the documented fallback, and the next step starts from the capped iterate, so
    // both runs still complete with the uncapped accuracy (measured: 1 / 6 capped steps; a cap of
    // 6 ends the (1000, 0.1) run at a chain of capped steps, as it did before item 31).
    for row in &TABLE_III {
        let opts = ReproduceOptions { backend: BackendKind::Riccati, ..ReproduceOptions::default() };
        let mut s = settings_for(row, &opts);
        s.solver.max_iter = 7;
        let path = reference_path();
        let sim = SimulationSettings::nominal(Discretisation::Zoh);
        let run = mpcc::simulation::simulate(&path, &sim, &s).unwrap();
        let sum = &run.summary;
        assert!(sum.traversal_time.is_some(), "({}, {}): {:?}", row.q_c, row.q_theta, run.status);
        // the cap holds the polish's factorisations too (no QCQP here: the runs never bind (20))
        let most = run.log.iter().map(|r| r.iterations).max();
        assert_eq!(most, Some(7), "({}, {}): the cap is every solve's, polish included", row.q_c, row.q_theta);
        // and at caps of 2 and 3, where what is left of the cap bounds the polish's corrections
        // (the runs end at 10 capped steps in a row: k = 9-111, measured; a polish given the
        // cap plus the iterations spent instead of the cap less them reached 4 at a cap of 2)
        for cap in [2, 3] {
            s.solver.max_iter = cap;
            let run = mpcc::simulation::simulate(&path, &sim, &s).unwrap();
            let most = run.log.iter().map(|r| r.iterations).max();
            assert_eq!(most, Some(cap), "({}, {}) at {cap}", row.q_c, row.q_theta);
        }
        // the cap bites (on steps near, not exactly at, the uncapped run's hard steps: the capped
        // iterates move the later warm starts) and stays the exception the fallback is for, by
        // requirement at most 1 step in 20
        let uncapped = mpcc::reference::run_row(row, &opts).unwrap();
        let f = sum.solver_failures;
        assert!(f > 0 && 20 * f <= run.log.len(), "{f} capped steps of {}", run.log.len());
        // within 1 % of the uncapped run: the fallback steps apply the previous plan, which is
        // close to optimal
        let reference = uncapped.summary.max_contour_error;
        assert!((sum.max_contour_error - reference).abs() <= 0.01 * reference + 1e-4, "{}", sum.max_contour_error);
    }
}
