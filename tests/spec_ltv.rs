//! Spec tests for (7)-(14), the trajectory approximation and Procedure 1 (spec/s3a-ltv.md).

use approx::assert_relative_eq;
use mpcc::controller::{Controller, ControllerSettings};
use mpcc::cost::{cost_7, Weights};
use mpcc::ltv::{linearise_at, linearise_at_as_printed, rollout};
use mpcc::model::xy_table::Discretisation;
use mpcc::model::Vector;
use mpcc::path::Path;
use mpcc::qp::condensed::{condense, solve_condensed};
use mpcc::qp::kkt::kkt_residuals;
use mpcc::qp::{MpcProblem, Plan, StageLayout};
use mpcc::reference::{reference_path, settings_for, ReproduceOptions, TABLE_III};
use mpcc::simulation::SimulationSettings;
use mpcc::warm_start::shift;

/// A controller on the reference contour at rest at its start, and that state.
fn start(row: usize) -> (mpcc::path::QuinticSpline, SimulationSettings, ControllerSettings) {
    let opts = ReproduceOptions { contraction: false, ..ReproduceOptions::default() };
    (reference_path(), SimulationSettings::nominal(Discretisation::Zoh), settings_for(&TABLE_III[row], &opts))
}

/// A plan that is feasible but not optimal: constant currents and speed.
fn some_plan(n: usize) -> Plan {
    Plan {
        u: (0..n).map(|i| Vector::from_vec(vec![0.3 * (i as f64 * 0.2).sin(), -0.2 + 0.01 * i as f64])).collect(),
        v: (0..n).map(|i| 0.05 + 0.002 * i as f64).collect(),
    }
}

/// The staged QP variables of a plan rolled out from the problem's initial state.
fn staged_x(p: &MpcProblem, plan: &Plan) -> Vec<f64> {
    let (xs, ts) = rollout(&p.model, &p.xi0, p.theta0, plan);
    StageLayout::of(p).pack(plan, &xs, &ts)
}

fn condensed_x(plan: &Plan) -> Vec<f64> {
    plan.u.iter().zip(&plan.v).flat_map(|(u, v)| [u[0], u[1], *v]).collect()
}

#[test]
fn linearisation_11_12_is_exact_at_the_linearisation_point_and_first_order_near_it() {
    // on the wide arc of the reference contour (centre (52, 30), radius 10), near (62, 30)
    let path = reference_path();
    let (x, y, th) = (61.6, 30.3, -47.7);
    let st = linearise_at(&path, x, y, th);
    let e = mpcc::contour::contour_errors(&path, x, y, th);
    let at = st.errors(x, y, th);
    assert_relative_eq!(at[0], e.ec, epsilon = 1e-12);
    assert_relative_eq!(at[1], e.el, epsilon = 1e-12);
    // A step h away the error of the linear model is O(h²).
    for h in [1e-2, 1e-3] {
        let e2 = mpcc::contour::contour_errors(&path, x + h, y - h, th + h);
        let lin = st.errors(x + h, y - h, th + h);
        assert!((lin[0] - e2.ec).abs() < 10.0 * h * h && (lin[1] - e2.el).abs() < 10.0 * h * h);
    }
    // errata E2: the printed form ε̂(ŵ) + ∇ε̂(ŵ)·w is off by ∇ε̂(ŵ)·ŵ, tens of mm here.
    let printed = linearise_at_as_printed(&path, x, y, th).errors(x, y, th);
    assert!((printed[0] - e.ec).abs() > 1.0, "printed (11) at ŵ: {} vs {}", printed[0], e.ec);
}

#[test]
fn cost_13_equals_cost_7_at_the_linearisation_point() {
    // J^a of (13) built about the rollout of a plan, evaluated at that same plan, is J of (7).
    let (path, sim, s) = start(0);
    let ctrl = Controller::new(&path, sim.controller_model(), s.clone()).unwrap();
    let p0 = path.point(path.theta_start() + 3.0).pos;
    let xi0 = sim.model.equilibrium(p0.x + 0.05, p0.y - 0.02);
    let th0 = path.theta_start() + 3.0;
    let plan = some_plan(s.horizon);
    let prob = ctrl.problem(&xi0, th0, &plan).unwrap();
    let qp = prob.to_sparse();
    let ja = qp.objective(&staged_x(&prob, &plan));
    let (xs, ts) = rollout(ctrl.model().dynamics(), &xi0, th0, &plan);
    let j = cost_7(&path, &s.weights, [0, 1], &xs, &ts, &plan, &Vector::zeros(2), 0.0);
    // 1e-9 relative: the same sums in a different order.
    assert_relative_eq!(ja, j, max_relative = 1e-9);
}

/// The condensed QP's constraint rows against the staged QP's, at the same (non-optimal) plan:
/// s = b − A x must agree row by row on every bound of (10), a state box with finite and infinite
/// ends, and the cone (20), which both builds list in the same order after the staged QP's
/// dynamics rows. Both are exact algebra on the same data, so they differ by rounding only:
/// measured 1.1e-11 at most (θ rows ~ 1e2 mm), and 1e-10 is 9× that.
#[test]
fn staged_and_condensed_qps_have_the_same_constraint_values() {
    let path = reference_path();
    let sim = SimulationSettings::nominal(Discretisation::Zoh);
    let backend = mpcc::qp::BackendKind::Riccati;
    let opts = ReproduceOptions { contraction: true, backend, ..ReproduceOptions::default() };
    let mut s = settings_for(&TABLE_III[0], &opts);
    let (mut lo, mut hi) = (vec![-50.0; 8], vec![60.0; 8]);
    (lo[3], hi[5]) = (f64::NEG_INFINITY, f64::INFINITY);
    s.state_box = Some((lo, hi));
    // 60 steps in, so that the states, and the free response f of the condensed rows, are not 0
    let (xi, th) = mpcc::simulation::rest_at_start(&path, &sim.controller_model());
    let mut run = mpcc::simulation::closed_loop(&path, &sim, &s, xi, th).unwrap();
    for _ in 0..60 {
        run.advance();
    }
    let ((xi, th), ctrl) = (run.state(), run.controller());
    let mut prob = ctrl.problem(xi, th, ctrl.warm_start()).unwrap();
    prob.contraction = ctrl.contraction_constraint(xi, th);
    assert!(prob.contraction.is_some() && prob.limits.state_box.is_some());
    assert!(xi.iter().filter(|v| v.abs() > 1e-3).count() >= 4, "{xi}");
    let plan = some_plan(s.horizon);
    let slack = |qp: &mpcc::qp::SparseQp, x: &[f64]| -> Vec<f64> {
        qp.b.iter().zip(qp.a.mul(x)).map(|(b, ax)| b - ax).collect()
    };
    let staged = prob.to_sparse();
    let condensed = condense(&prob);
    let (a, b) = (slack(&staged, &staged_x(&prob, &plan)), slack(&condensed, &condensed_x(&plan)));
    let zero = match staged.cones[0] {
        mpcc::qp::Cone::Zero(k) => k,
        _ => panic!("the staged QP starts with its dynamics rows"),
    };
    assert_eq!(a.len() - zero, b.len());
    assert_eq!(&staged.cones[1..], &condensed.cones[..]);
    for (r, (sa, sb)) in a[zero..].iter().zip(&b).enumerate() {
        assert!((sa - sb).abs() <= 1e-10, "row {r}: staged {sa}, condensed {sb}");
    }
    // the plan is non-trivial for these rows: some bounds and the cone's components are nonzero
    assert!(b.iter().filter(|v| v.abs() > 1e-3).count() > b.len() / 2);
}

#[test]
fn staged_and_condensed_qps_are_the_same_function() {
    // The two constructions evaluated at the same (non-optimal) plan agree, with and without
    // Δu history, at several points along the path.
    let (path, mut sim, s) = start(1);
    sim.max_steps = Some(120);
    let (xi, th) = mpcc::simulation::rest_at_start(&path, &sim.controller_model());
    let mut run = mpcc::simulation::closed_loop(&path, &sim, &s, xi, th).unwrap();
    let mut checked = 0;
    while run.has_next_step() {
        if run.k() % 40 == 0 {
            let ((xi, th), ctrl) = (run.state(), run.controller());
            let plan = some_plan(s.horizon);
            let prob = ctrl.problem(xi, th, ctrl.warm_start()).unwrap();
            let a = prob.to_sparse().objective(&staged_x(&prob, &plan));
            let b = condense(&prob).objective(&condensed_x(&plan));
            // 1e-10 relative: exact algebra in both, rounding only.
            assert_relative_eq!(a, b, max_relative = 1e-10);
            checked += 1;
        }
        run.advance();
    }
    assert_eq!(checked, 3);
}

#[test]
fn the_qp_shifted_to_the_hold_rollout_is_the_same_problem() {
    // Clarabel solves (14) for the step from the hold rollout (spec/s3a-ltv.md): the shifted data
    // must give the same objective and the same constraint values at every point, and the hold
    // rollout itself must satisfy the dynamics rows.
    let (path, sim, s) = start(1);
    let mut ctrl = Controller::new(&path, sim.controller_model(), s.clone()).unwrap();
    let (xi, th) = mpcc::simulation::rest_at_start(&path, &sim.controller_model());
    ctrl.initialise(&xi, th).unwrap();
    let prob = ctrl.problem(&xi, th, ctrl.warm_start()).unwrap();
    let qp = prob.to_sparse();
    let x_hat = prob.hold_rollout();
    assert!(kkt_residuals(&qp, &x_hat, &vec![0.0; qp.b.len()]).primal < 1e-12);
    let shifted = qp.shifted(&x_hat);
    let x = staged_x(&prob, &some_plan(s.horizon));
    let delta: Vec<f64> = x.iter().zip(&x_hat).map(|(a, b)| a - b).collect();
    // 1e-9 relative: the terms are ~1e8 in absolute coordinates, rounding only
    assert_relative_eq!(shifted.objective(&delta), qp.objective(&x), max_relative = 1e-9);
    let (ax, ad) = (qp.a.mul(&x), shifted.a.mul(&delta));
    for r in 0..qp.b.len() {
        assert_relative_eq!(shifted.b[r] - ad[r], qp.b[r] - ax[r], epsilon = 1e-9, max_relative = 1e-9);
    }
}

/// Spec map: (4): the dynamics rows of the QP encode (1) and the path dynamics (4).
#[test]
fn dynamics_rows_encode_1_and_4() {
    // A rolled-out plan satisfies every equality row; a perturbed state violates them.
    let (path, sim, s) = start(0);
    let ctrl = Controller::new(&path, sim.controller_model(), s.clone()).unwrap();
    let xi0 = sim.model.equilibrium(0.0, 0.0);
    let plan = some_plan(s.horizon);
    let prob = ctrl.problem(&xi0, path.theta_start(), &plan).unwrap();
    let qp = prob.to_sparse();
    let mut x = staged_x(&prob, &plan);
    let r = kkt_residuals(&qp, &x, &vec![0.0; qp.b.len()]);
    assert!(r.primal < 1e-12, "rollout violates (10): {}", r.primal);
    x[StageLayout::of(&prob).xi(10, 3)] += 1.0;
    assert!(kkt_residuals(&qp, &x, &vec![0.0; qp.b.len()]).primal > 1e-6);
    // and v out of [0, v_max] violates the bounds
    let mut x = staged_x(&prob, &plan);
    x[StageLayout::of(&prob).v(3)] = s.v_max * 1.5;
    assert!(kkt_residuals(&qp, &x, &vec![0.0; qp.b.len()]).primal > 1e-3);
}

#[test]
fn shift_drops_the_first_input_and_appends_zero() {
    let p = some_plan(5);
    let s = shift(&p, &Vector::zeros(2), 0.0);
    assert_eq!(s.len(), 5);
    assert_eq!(&s.u[..4], &p.u[1..]);
    assert_eq!(&s.v[..4], &p.v[1..]);
    assert_eq!(s.u[4], Vector::zeros(2));
    assert_eq!(s.v[4], 0.0);
}

/// Spec map: (9): Procedure 1 iterates the linearisation about its own plan to a fixed point.
#[test]
fn procedure_1_converges_and_its_fixed_point_reproduces_itself() {
    // The reference contour starts with a 29 mm straight, longer than a horizon (50 × 0.225 mm),
    // where (5)-(6) are linear in (x, y, θ) and the first linearisation is already exact; a
    // start on an arc of radius 10 mm shows the iteration at work on a curved path.
    let arc = mpcc::path::Arc::new([0.0, 10.0], 10.0, -std::f64::consts::FRAC_PI_2, std::f64::consts::PI).unwrap();
    let cases: [(Box<dyn Path>, usize, bool); 3] =
        [(Box::new(reference_path()), 0, true), (Box::new(reference_path()), 1, true), (Box::new(arc), 0, false)];
    for (path, row, straight) in cases {
        let (_, sim, s) = start(row);
        let path: &dyn Path = path.as_ref();
        let mut ctrl = Controller::new(path, sim.controller_model(), s.clone()).unwrap();
        let p0 = path.point(path.theta_start()).pos;
        let xi0 = sim.model.equilibrium(p0.x, p0.y);
        let th0 = path.theta_start();
        let report = ctrl.initialise(&xi0, th0).unwrap();
        assert!(report.converged, "row {row}: {:?}", report.iterations);
        let it = &report.iterations;
        assert!(it.len() >= 2 && it.len() <= 10, "row {row}: {} iterations", it.len());
        // A contraction once in the basin: from the second step on, each shrinks by 5× or more
        // (measured 13× on the arc; the first step from the zero plan only by 1.2×).
        for w in it.windows(2).skip(1) {
            assert!(w[1].du < 0.2 * w[0].du || w[1].du <= s.procedure1.eps_u, "row {row}: {:?}", it);
        }
        // J^a converges to J of (7) as the linearisation point converges.
        let last = it[it.len() - 1];
        assert_relative_eq!(last.cost_ltv, last.cost_true, max_relative = 1e-8);
        let gap = |i: &mpcc::warm_start::Procedure1Iteration| (i.cost_ltv - i.cost_true).abs();
        if straight {
            // exact up to the spline's 1.5 µm deviation from its line (spec/table3.md)
            assert!(gap(&it[0]) <= 1e-9 * it[0].cost_true.abs(), "row {row}: {:?}", it[0]);
        } else {
            // the first linearisation (about the zero plan) is visibly inexact on the arc
            assert!(gap(&it[0]) > 100.0 * gap(&last) && gap(&it[0]) > 1e-3, "row {row}: {:?} vs {last:?}", it[0]);
        }
        // The fixed point: linearising about it and solving returns it.
        let plan = ctrl.warm_start().clone();
        let prob = ctrl.problem(&xi0, th0, &plan).unwrap();
        let mut b = mpcc::qp::ClarabelBackend::new(s.solver);
        let again = mpcc::qp::QpBackend::solve(&mut b, &prob);
        let (du, dv) = again.plan.distance(&plan);
        assert!(du <= 10.0 * s.procedure1.eps_u && dv <= 10.0 * s.procedure1.eps_v, "row {row}: moved {du} {dv}");
    }
}

/// Spec map: (14): its solutions satisfy the KKT conditions of the QP on every step of a closed loop.
#[test]
fn kkt_residuals_and_condensed_agreement_on_a_closed_loop_run() {
    // Every step of both Table III runs — spec/s3a-ltv.md "KKT scaling" defines the relative
    // residuals; 1e-6 is the issue's acceptance bound.
    for row in 0..2 {
        kkt_and_condensed(row);
    }
}

fn kkt_and_condensed(row: usize) {
    let (path, sim, s) = start(row);
    let (xi, th) = mpcc::simulation::rest_at_start(&path, &sim.controller_model());
    let mut run = mpcc::simulation::closed_loop(&path, &sim, &s, xi, th).unwrap();
    let mut du0 = Vec::new();
    let mut worst_kkt: f64 = 0.0;
    let mut k = 0;
    while run.has_next_step() {
        k += 1;
        let prob = {
            let ((xi, th), ctrl) = (run.state(), run.controller());
            ctrl.problem(xi, th, ctrl.warm_start()).unwrap()
        };
        let step = run.advance().unwrap();
        let sol = step.controller.last_solution().expect("QP solved");
        let r = kkt_residuals(&prob.to_sparse(), &sol.x, &sol.z);
        worst_kkt = worst_kkt.max(r.max());
        assert!(r.max() <= 1e-6, "step {k}: {r:?}");
        if k % 15 == 0 {
            let c = solve_condensed(&prob, &s.solver);
            assert!(c.status.is_usable());
            let rel = (c.objective - sol.objective).abs() / sol.objective.abs();
            // Objective agreement: 1e-6 relative, the issue's bound for the two formulations.
            assert!(rel <= 1e-6, "step {k}: objectives {} vs {}", sol.objective, c.objective);
            du0.push((&c.plan.u[0] - &sol.plan.u[0]).norm());
        }
    }
    du0.sort_by(f64::total_cmp);
    let median = du0[du0.len() / 2];
    let max = du0[du0.len() - 1];
    // First-input agreement (spec/s3a-ltv.md, "Two formulations"): the issue's 1e-5 A.
    eprintln!("first-input agreement: median {median:e}, max {max:e}, worst KKT {worst_kkt:e}, {k} steps");
    assert!(max <= 1e-5, "median {median:e}, max {max:e}, worst KKT {worst_kkt:e}");
}

#[test]
fn weights_are_validated() {
    let mut w = Weights::paper(10.0, 10.0);
    assert!(w.validate(2).is_ok());
    w.q_c = 0.0;
    assert!(w.validate(2).unwrap_err().to_string().contains("weights.q_c"));
    let mut w = Weights::paper(10.0, 10.0);
    w.r[2][2] = -1.0;
    let e = w.validate(2).unwrap_err().to_string();
    assert!(e.contains("weights.r") && e.contains("positive definite"), "{e}");
    let mut w = Weights::paper(10.0, 10.0);
    w.r[0][1] = 1.0;
    assert!(w.validate(2).unwrap_err().to_string().contains("symmetric"));
    let mut w = Weights::paper(10.0, 10.0);
    w.q_theta = f64::INFINITY;
    assert!(w.validate(2).unwrap_err().to_string().contains("weights.q_theta"));
}

#[test]
fn procedure_1_fixed_point_is_a_kkt_point_of_the_nonlinear_problem_9_10() {
    // At a fixed point p* of Procedure 1, J^a of (13) linearised about p* has the gradient of J of
    // (7) there (ε̂ᵃ matches ε̂ to first order), so the QP's multipliers must make p* stationary
    // for the nonlinear (9)-(10): ∇J(p*) + Aᵀz = 0 with A the (linear) constraints of (10) in the
    // inputs. ∇J is taken by central differences of (7) itself, independent of the QP data.
    let (path, sim, mut s) = start(0);
    s.procedure1.eps_u = 1e-9;
    s.procedure1.eps_v = 1e-10;
    let mut ctrl = Controller::new(&path, sim.controller_model(), s.clone()).unwrap();
    let p0 = path.point(path.theta_start()).pos;
    let (xi0, th0) = (sim.model.equilibrium(p0.x, p0.y), path.theta_start());
    assert!(ctrl.initialise(&xi0, th0).unwrap().converged);
    let plan = ctrl.warm_start().clone();
    let prob = ctrl.problem(&xi0, th0, &plan).unwrap();
    let cond = solve_condensed(&prob, &s.solver);
    let w = condensed_x(&plan);
    let j_of = |w: &[f64]| {
        let n = w.len() / 3;
        let p = Plan {
            u: (0..n).map(|i| Vector::from_vec(vec![w[3 * i], w[3 * i + 1]])).collect(),
            v: (0..n).map(|i| w[3 * i + 2]).collect(),
        };
        let (xs, ts) = rollout(&sim.model.discrete(Discretisation::Zoh), &xi0, th0, &p);
        cost_7(&path, &s.weights, [0, 1], &xs, &ts, &p, &Vector::zeros(2), 0.0)
    };
    let h = 1e-6;
    let grad: Vec<f64> = (0..w.len())
        .map(|i| {
            let (mut a, mut b) = (w.clone(), w.clone());
            a[i] += h;
            b[i] -= h;
            (j_of(&a) - j_of(&b)) / (2.0 * h)
        })
        .collect();
    let atz = cond.qp.a.mul_transpose(&cond.z);
    let scale = grad.iter().chain(&atz).fold(0.0f64, |m, v| m.max(v.abs()));
    let worst = grad.iter().zip(&atz).fold(0.0f64, |m, (g, a)| m.max((g + a).abs()));
    // 1e-6 of the gradient's size (2.8e2): measured 4.4e-5, i.e. 1.6e-7 of it, from the central
    // differences' rounding (eps J / h) and the fixed point's tolerance; a 6x margin.
    assert!(worst <= 1e-6 * scale, "stationarity residual {worst:e} of gradient scale {scale:e}");
    // dual feasibility and complementarity of the multipliers
    let s_ineq: Vec<f64> = cond.qp.b.iter().zip(cond.qp.a.mul(&w)).map(|(b, a)| b - a).collect();
    assert!(cond.z.iter().all(|z| *z >= -1e-9) && s_ineq.iter().all(|s| *s >= -1e-9));
    let gap: f64 = cond.z.iter().zip(&s_ineq).map(|(z, s)| (z * s).abs()).sum();
    assert!(gap <= 1e-6 * scale, "complementarity {gap:e}");
    // and the test can fail: a plan 1e-3 A away on one current is not stationary
    let mut off = w.clone();
    off[3 * 10] += 1e-3;
    let g10 = (j_of(&{
        let mut a = off.clone();
        a[3 * 10] += h;
        a
    }) - j_of(&{
        let mut b = off.clone();
        b[3 * 10] -= h;
        b
    })) / (2.0 * h);
    assert!((g10 + atz[3 * 10]).abs() > 1e3 * 1e-6 * scale, "{g10} vs {}", atz[3 * 10]);
    // At the fixed point the condensed QP's solution is p* itself, read from its layout
    // [u_i, v_i] per stage, to Procedure 1's own tolerances (its last change was below
    // eps_u = 1e-9 A and eps_v = 1e-10 mm); measured 7.6e-13 A and 1.5e-14 mm.
    let du = (0..plan.len()).map(|i| (&cond.plan.u[i] - &plan.u[i]).norm()).fold(0.0, f64::max);
    let dv = (0..plan.len()).map(|i| (cond.plan.v[i] - plan.v[i]).abs()).fold(0.0, f64::max);
    assert!(cond.plan.len() == plan.len() && du <= 1e-9 && dv <= 1e-10, "du {du:e}, dv {dv:e}");
}

/// Spec map: (8): R is validated: shape, size, symmetry and positive definiteness.
#[test]
fn weights_r_of_13_must_be_a_symmetric_positive_definite_n_u_plus_1_matrix() {
    let err = |r: Vec<Vec<f64>>| Weights { r, ..Weights::paper(10.0, 10.0) }.validate(2).err().map(|e| e.to_string());
    let diag = |d: [f64; 3]| (0..3).map(|i| (0..3).map(|j| if i == j { d[i] } else { 0.0 }).collect()).collect();
    assert_eq!(err(Weights::paper(10.0, 10.0).r), None);
    // every entry finite and at most MAX_WEIGHT = 1e12 (src/limits.rs), the diagonal included
    for big in [2e12, f64::INFINITY, f64::NAN] {
        let e = err(diag([5.0, big, 2000.0])).unwrap();
        assert!(e.contains("weights.r") && e.contains("at most 1e12"), "{e}");
    }
    assert_eq!(err(diag([5.0, 1e12, 2000.0])), None);
    // symmetric to 1e-12 of the largest entry: an asymmetry of 1e-10 on |R| = 2000 (5e-14 of it,
    // decimal rounding in a config) passes, one of 1e-8 (5e-12) does not
    let skew = |d: f64| vec![vec![5.0, 1.0 + d, 0.0], vec![1.0, 5.0, 0.0], vec![0.0, 0.0, 2000.0]];
    assert_eq!(err(skew(1e-10)), None);
    assert!(err(skew(1e-8)).unwrap().contains("symmetric"));
    // positive definite: the zero matrix is symmetric and is rejected for definiteness
    assert!(err(diag([0.0; 3])).unwrap().contains("positive definite"));
    assert!(err(diag([5.0, -5.0, 2000.0])).unwrap().contains("positive definite"));
    // (n_u + 1) × (n_u + 1)
    let e = err(vec![vec![1.0; 3]; 2]).unwrap();
    assert!(e.contains("3 rows of 3") && e.contains("[3, 3]"), "{e}");
}

#[test]
fn linearisations_11_12_use_the_rollout_at_k_plus_1_to_k_plus_n() {
    // errata E8: stage i of (13) is linearised about the rollout's state at k + i (i = 1..N), the
    // state after the warm start's i-th input, not about ξ̂*_{k+i−1}.
    let path = reference_path();
    let plant = mpcc::model::xy_table::PlantParams::table_ii();
    let model = plant.discrete(Discretisation::Zoh);
    let plan = mpcc::qp::Plan { u: vec![Vector::from_vec(vec![0.5, -0.3]); 20], v: vec![0.2; 20] };
    let p0 = path.point(path.theta_start()).pos;
    let (xi0, th0) = (plant.equilibrium(p0.x, p0.y), path.theta_start());
    let stages = mpcc::ltv::linearise(&path, &model, &xi0, th0, &plan);
    let (xs, ts) = mpcc::ltv::rollout(&model, &xi0, th0, &plan);
    assert_eq!((stages.len(), xs.len(), ts.len()), (20, 20, 20));
    // the rollout is (1) stepped by hand: ξ_{k+1} = A ξ_k + B u_k, θ_{k+1} = θ_k + v_k; 1e-12 mm:
    // the same products summed in another order
    let (mut x, mut th) = (xi0.clone(), th0);
    for i in 0..20 {
        x = model.a() * &x + model.b() * &plan.u[i];
        th += plan.v[i];
        assert!((&x - &xs[i]).norm() <= 1e-12 * (1.0 + x.norm()) && (th - ts[i]).abs() <= 1e-12, "stage {i}");
    }
    for i in 0..20 {
        assert_eq!(stages[i], mpcc::ltv::linearise_at(&path, xs[i][0], xs[i][1], ts[i]));
    }
    let shifted = mpcc::ltv::linearise_at(&path, xs[4][0], xs[4][1], ts[4]);
    assert_ne!(stages[5], shifted);
}

/// J of (7)/(9) of a plan, rolled out through (10) from the problem's initial state.
fn true_cost(path: &dyn Path, p: &MpcProblem, plan: &Plan) -> f64 {
    let (xs, ts) = rollout(&p.model, &p.xi0, p.theta0, plan);
    cost_7(path, &p.weights, p.model.position(), &xs, &ts, plan, &p.u_prev, p.v_prev)
}

/// The largest first-order decrease of J that a feasible coordinate move offers, per unit move:
/// max over every input u_i^c, v_i of the directional derivative −∂J/∂(±w) in each direction that
/// keeps w inside 𝒰 or [0, v_max] and θ ≤ 0, by central differences (one-sided at a bound). Zero
/// at a stationary point of (9)-(10) where only input bounds are active.
fn largest_feasible_descent(path: &dyn Path, p: &MpcProblem, plan: &Plan, h: f64) -> f64 {
    let j0 = true_cost(path, p, plan);
    let mut worst = 0.0f64;
    let n = plan.v.len();
    for i in 0..n {
        for c in 0..=p.u_prev.len() {
            let get = |q: &Plan| if c < p.u_prev.len() { q.u[i][c] } else { q.v[i] };
            let (lo, hi) =
                if c < p.u_prev.len() { (p.limits.u_lower[c], p.limits.u_upper[c]) } else { (0.0, p.limits.v_max) };
            let moved = |d: f64| {
                let mut q = plan.clone();
                if c < p.u_prev.len() {
                    q.u[i][c] += d;
                } else {
                    q.v[i] += d;
                }
                q
            };
            let w = get(plan);
            let (up, down) = (w + h <= hi, w - h >= lo);
            let theta_end = p.theta0 + plan.v.iter().sum::<f64>();
            let up = up && (c < p.u_prev.len() || theta_end + h <= 0.0);
            let (jp, jm) = (true_cost(path, p, &moved(h)), true_cost(path, p, &moved(-h)));
            let slope = match (up, down) {
                (true, true) => (jp - jm) / (2.0 * h),
                (true, false) => (jp - j0) / h,
                (false, true) => (j0 - jm) / h,
                (false, false) => continue,
            };
            // a descent direction: increasing w lowers J (if it may increase), or decreasing does
            if up {
                worst = worst.max(-slope);
            }
            if down {
                worst = worst.max(slope);
            }
        }
    }
    worst
}

/// Spec map: (9): Procedure 1's fixed point is a stationary point of the nonlinear problem (9)-(10).
#[test]
fn procedure_1_fixed_point_is_a_stationary_point_of_the_nonlinear_problem_9_10() {
    // On an arc, where (5)-(6) are nonlinear: from the zero plan J decreases at up to `before` per
    // unit input; at the fixed point no feasible coordinate move decreases J to first order.
    let arc = mpcc::path::Arc::new([0.0, 10.0], 10.0, -std::f64::consts::FRAC_PI_2, std::f64::consts::PI).unwrap();
    let (_, sim, s) = start(0);
    let mut ctrl = Controller::new(&arc, sim.controller_model(), s.clone()).unwrap();
    let xi0 = sim.model.equilibrium(0.0, 0.0);
    let th0 = arc.theta_start();
    assert!(ctrl.initialise(&xi0, th0).unwrap().converged);
    let plan = ctrl.warm_start().clone();
    let prob = ctrl.problem(&xi0, th0, &plan).unwrap();
    let zero = Plan { u: vec![Vector::zeros(2); plan.v.len()], v: vec![0.0; plan.v.len()] };
    let h = 1e-6;
    let before = largest_feasible_descent(&arc, &prob, &zero, h);
    let after = largest_feasible_descent(&arc, &prob, &plan, h);
    let j = true_cost(&arc, &prob, &plan);
    eprintln!("largest feasible descent: zero plan {before:.3e}, fixed point {after:.3e}; J = {j}");
    assert!(before > 1.0, "the zero plan is not stationary: {before}");
    // the floor of a difference quotient is the rounding of J over h, ε|J|/h (3.1e-6 here; 7.3e-6
    // measured): 10x that
    assert!(after <= 10.0 * f64::EPSILON * j.abs() / h, "fixed point: {after:e} vs {before:e}");
}

/// Spec map: Procedure 1: its settings are validated, naming the field, the value and the range.
#[test]
fn procedure_1_settings_are_validated_at_their_limits() {
    use mpcc::warm_start::Procedure1Settings;
    let err = |p: Procedure1Settings| p.validate().err().map(|e| e.to_string());
    let base = Procedure1Settings::default();
    assert_eq!(err(base), None);
    // max_iter in [1, MAX_PROCEDURE1_ITER = 1000] (src/limits.rs): both ends in, both neighbours out
    for (n, ok) in [(0, false), (1, true), (1000, true), (1001, false)] {
        let e = err(Procedure1Settings { max_iter: n, ..base });
        assert_eq!(e.is_none(), ok, "max_iter = {n}: {e:?}");
        if let Some(e) = e {
            assert!(e.contains("procedure1.max_iter") && e.contains(&format!("{n}")) && e.contains("[1, 1000]"), "{e}");
        }
    }
    for bad in [0.0, -1e-5, f64::NAN] {
        assert!(err(Procedure1Settings { eps_u: bad, ..base }).unwrap().contains("procedure1.eps_u"));
        assert!(err(Procedure1Settings { eps_v: bad, ..base }).unwrap().contains("procedure1.eps_v"));
    }
}

/// Spec map: Procedure 1: step 5 stops only when both the inputs and the speeds have settled, and a
/// failed solve stops it with the last usable plan.
#[test]
fn procedure_1_step_5_needs_both_tolerances_and_stops_on_a_failed_solve() {
    use mpcc::qp::{QpSolution, QpStatus};
    use mpcc::warm_start::{procedure_1, Procedure1Settings};
    let settings = Procedure1Settings { eps_u: 1e-3, eps_v: 1e-3, max_iter: 20 };
    // a scripted solver: iterate j returns u = 1 (settled from j = 1 on) and v = 2^-j, which
    // moves by 2^-j: above ε_v = 1e-3 until j = 10
    let scripted = |fail_at: Option<usize>| {
        let mut j = 0usize;
        move |_: &Plan| {
            j += 1;
            let mut sol = QpSolution::empty();
            sol.plan = Plan { u: vec![Vector::from_vec(vec![1.0, 0.0])], v: vec![0.5f64.powi(j as i32)] };
            sol.objective = j as f64;
            sol.status = if Some(j) == fail_at { QpStatus::NumericalError } else { QpStatus::Solved };
            (sol, -(j as f64))
        }
    };
    let zero = Plan { u: vec![Vector::zeros(2)], v: vec![0.0] };
    let (plan, report) = procedure_1(zero.clone(), &settings, scripted(None));
    // iteration j moves v by 2^-j (j ≥ 2): the first j with 2^-j ≤ 1e-3 is 10
    assert!(report.converged);
    assert_eq!(report.iterations.len(), 10);
    assert_eq!(plan.v[0], 0.5f64.powi(10));
    assert!(report.iterations[1].du == 0.0 && report.iterations[1].dv > settings.eps_v);
    assert_eq!((report.iterations[9].cost_ltv, report.iterations[9].cost_true), (10.0, -10.0));
    // the cap: 5 iterations, not converged, the last plan kept
    let capped = Procedure1Settings { max_iter: 5, ..settings };
    let (plan, report) = procedure_1(zero.clone(), &capped, scripted(None));
    assert!(!report.converged && report.iterations.len() == 5 && plan.v[0] == 0.5f64.powi(5));
    // a failed solve at j = 3 stops with the plan of j = 2, and records the failure
    let (plan, report) = procedure_1(zero, &settings, scripted(Some(3)));
    assert!(!report.converged && report.iterations.len() == 3 && plan.v[0] == 0.25);
    assert_eq!(report.iterations[2].status, QpStatus::NumericalError);
}

/// Spec map: Control Algorithm 1: the warm start shifts the plan by one step and appends zeros.
#[test]
fn the_warm_start_shift_rotates_the_plan_and_appends_zero_inputs() {
    let mut plan = some_plan(5);
    let before = plan.clone();
    mpcc::warm_start::shift_zero_in_place(&mut plan);
    for i in 0..4 {
        assert_eq!((&plan.u[i], plan.v[i]), (&before.u[i + 1], before.v[i + 1]));
    }
    assert_eq!((&plan.u[4], plan.v[4]), (&Vector::zeros(2), 0.0));
    assert_eq!(plan, shift(&before, &Vector::zeros(2), 0.0));
    let mut empty = Plan::default();
    mpcc::warm_start::shift_zero_in_place(&mut empty);
    assert!(empty.is_empty());
}

/// `MpcProblem::variable_box`, which bounds every point of (10) for the Farkas certificate: u, v
/// and θ within their limits, and each ξ_{i+1} between the rollouts of (1) under the bang-bang
/// plans that push row r down and up, u_j = ∓u_max sign((A^{i−j} B)_{r, c}) (the extremes of
/// A^{i+1} ξ_k + Σ_j A^{i−j} B u_j over the input box), intersected with the state box. The
/// rollouts are `ltv::rollout`'s, an independent evaluation of (1); they differ from the box's
/// sums by rounding (ξ ≤ 1e3 here, so 1e-9 is ~1e4 ulps).
#[test]
fn the_variable_box_is_spanned_by_the_bang_bang_rollouts_within_the_state_box() {
    let path = reference_path();
    let sim = SimulationSettings::nominal(Discretisation::Zoh);
    let opts = ReproduceOptions { contraction: false, ..ReproduceOptions::default() };
    let mut s = settings_for(&TABLE_III[0], &opts);
    s.horizon = 8;
    let (mut lo, mut hi) = (vec![-1e3; 8], vec![1e3; 8]);
    // x at most 0.01 mm above its value now (below), one row unbounded either way
    (lo[2], hi[5]) = (f64::NEG_INFINITY, f64::INFINITY);
    let (xi, th) = mpcc::simulation::rest_at_start(&path, &sim.controller_model());
    let mut run = mpcc::simulation::closed_loop(&path, &sim, &s, xi, th).unwrap();
    for _ in 0..40 {
        run.advance();
    }
    let ((xi, th), ctrl) = (run.state(), run.controller());
    let mut prob = ctrl.problem(xi, th, ctrl.warm_start()).unwrap();
    hi[0] = xi[0] + 0.01;
    // not the paper's ±1 A, and not symmetric, so that a bound scaled by the limits is told from
    // one divided by them, and lower from upper
    prob.limits.u_lower = Vector::from_vec(vec![-0.7, -0.3]);
    prob.limits.u_upper = Vector::from_vec(vec![0.4, 0.9]);
    prob.limits.state_box = Some((Vector::from_vec(lo.clone()), Vector::from_vec(hi.clone())));
    let (n, nu, nx) = (prob.horizon(), prob.model.nu(), prob.model.nx());
    let lay = StageLayout::of(&prob);
    let bx = prob.variable_box();
    assert_eq!(bx.len(), lay.width() * n);
    let lim = &prob.limits;
    assert!(lim.v_max > 0.0 && lim.theta_s < 0.0);
    let (a, b) = (prob.model.a().clone(), prob.model.b().clone());
    let mut clipped = 0;
    for i in 0..n {
        for j in 0..nu {
            assert_eq!(bx[lay.u(i, j)], (lim.u_lower[j], lim.u_upper[j]));
        }
        assert_eq!(bx[lay.v(i)], (0.0, lim.v_max));
        assert_eq!(bx[lay.theta(i)], (lim.theta_s, 0.0));
        for r in 0..nx {
            let extreme = |sign: f64| {
                let u =
                    (0..n)
                        .map(|j| {
                            let ad_b = if j <= i { a.pow((i - j) as u32) * &b } else { b.clone() * 0.0 };
                            // each input at the bound that moves row r in the direction of `sign`
                            Vector::from_fn(nu, |c, _| {
                                if sign * ad_b[(r, c)] >= 0.0 {
                                    lim.u_upper[c]
                                } else {
                                    lim.u_lower[c]
                                }
                            })
                        })
                        .collect();
                let plan = Plan { u, v: vec![0.0; n] };
                rollout(&prob.model, &prob.xi0, prob.theta0, &plan).0[i][r]
            };
            let (want_lo, want_hi) = (extreme(-1.0).max(lo[r]), extreme(1.0).min(hi[r]));
            let (got_lo, got_hi) = bx[lay.xi(i, r)];
            let tol = |v: f64| 1e-9 * (1.0 + v.abs());
            assert!((got_lo - want_lo).abs() <= tol(want_lo), "stage {i} row {r}: lo {got_lo} vs {want_lo}");
            assert!((got_hi - want_hi).abs() <= tol(want_hi), "stage {i} row {r}: hi {got_hi} vs {want_hi}");
            if want_hi == hi[r] || want_lo == lo[r] {
                assert_eq!((r, want_hi), (0, hi[0]), "stage {i}: only x's upper end is clipped");
                clipped += 1;
            }
        }
    }
    // the stage moves on by more than 0.01 mm in one step, so x's upper end is the box's at
    // every stage, and no other end is (the other rows' boxes are ±1e3 or infinite)
    assert_eq!(clipped, n);
}
