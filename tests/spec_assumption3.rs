//! Assumption 3 in the audit (spec/s3b-stability.md, "Assumption 3"): the audit validates what it
//! is given, the necessary condition at the start, the exact check of (20) at the start against a
//! closed form, and the certificate of a closed-loop run, on plants that are not (33) and contours
//! that are not the reference one.

use mpcc::config::RunConfig;
use mpcc::contraction::ContractionSettings;
use mpcc::controller::{ContractionOutcome, ControllerSettings};
use mpcc::model::{LinearEquilibrium, LinearModel, Matrix, Model, Vector};
use mpcc::path::{Line, Path};
use mpcc::stability::{audit, audit_controller, necessary_at_start};
use std::path::PathBuf;

const SLOT: &str = "configs/slot_three_state_axes.toml";

fn slot() -> (RunConfig, Box<dyn Path>, Model) {
    let cfg = RunConfig::read(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(SLOT)).unwrap();
    let path = cfg.path.build().unwrap();
    let model = cfg.controller_model().unwrap();
    (cfg, path, model)
}

#[test]
fn the_audit_refuses_inputs_it_cannot_judge_and_names_the_field() {
    let (cfg, path, model) = slot();
    let c = cfg.controller.contraction.clone().unwrap();
    let (n, v) = (cfg.controller.horizon, cfg.controller.v_max);
    assert!(audit(&model, path.as_ref(), n, v, &c).is_ok());
    let err =
        |n: usize, v: f64, c: &ContractionSettings| audit(&model, path.as_ref(), n, v, c).unwrap_err().to_string();
    // the reproduction: §IV's 8-entry P on a 6-state model used to PASS
    let e = err(n, v, &ContractionSettings::paper());
    assert!(e.contains("contraction.p_diag") && e.contains("8 entries") && e.contains("6 entries"), "{e}");
    let e = err(0, v, &c);
    assert!(e.contains("controller.horizon") && e.contains("= 0"), "{e}");
    let e = err(n, -0.1, &c);
    assert!(e.contains("controller.v_max") && e.contains("-0.1"), "{e}");
    // more than the slot's 110.27 mm per sample
    let e = err(n, 200.0, &c);
    assert!(e.contains("controller.v_max") && e.contains("path length"), "{e}");
    let e = err(n, v, &ContractionSettings { alpha: 1.0, ..c.clone() });
    assert!(e.contains("alpha"), "{e}");
    let e = err(n, v, &ContractionSettings { p: f64::NAN, ..c.clone() });
    assert!(e.contains("contraction.p"), "{e}");
    let not_definite = Matrix::from_diagonal(&Vector::from_vec(vec![1.0, 1.0, 1.0, 1.0, 1.0, -1.0]));
    let e = err(n, v, &c.clone().with_p_matrix(&not_definite));
    assert!(e.contains("positive definite"), "{e}");
    // the controller's audit needs a contraction constraint
    let mut plain = cfg.controller.clone();
    plain.contraction = None;
    let e = audit_controller(&model, path.as_ref(), &plain).unwrap_err().to_string();
    assert!(e.contains("controller.contraction"), "{e}");
}

/// Spec map: Assumption 3, the necessary condition at the start.
#[test]
fn the_necessary_condition_compares_the_demanded_drop_with_p_n_v_max() {
    let (cfg, path, model) = slot();
    let c = cfg.controller.contraction.clone().unwrap();
    let r = audit(&model, path.as_ref(), cfg.controller.horizon, cfg.controller.v_max, &c).unwrap();
    // by hand: outside B_α̃ (19) demands α̃ = 450; p N v_max = 100 · 40 · 0.1 = 400
    let nc = &r.assumption3.necessary;
    assert_eq!((nc.drop_demanded, nc.drop_available), (450.0, 400.0));
    assert!(!nc.pass && nc.margin == -50.0);
    // Theorem 1 holds, so before Assumption 3 was checked this audit said PASS
    assert!(r.theorem1.stable && r.assumption1.pass && r.assumption4.pass);
    assert!(!r.pass && r.verdict.starts_with("FAIL") && r.verdict.contains("necessary condition at the start FAILS"));
    assert!(r.verdict.contains("not checked along a run"), "{}", r.verdict);
    // a path shorter than N v_max: progress is bounded by |θs|, p |θs| = 100 · 3 = 300 < 450
    let short = necessary_at_start(-3.0, 40, 0.1, &c);
    assert_eq!(short.drop_available, 300.0);
    // inside B_α̃ (p |θs| = 300 ≤ α̃ = 450) (19) demands (1 − α) V_0 = 150
    assert_eq!(short.drop_demanded, 150.0);
    assert!(short.pass);
}

/// Two integrators x⁺ = x + u_x, y⁺ = y + u_y along the x axis from (0, 0) to (50, 0), N = 10,
/// v_max = 0.5, |u| ≤ 0.2, P = diag(P_x, P_x), p = 10, from rest at θs = −50. Over one block the
/// stage can move at most N u_max = 2 mm and θ advance d ≤ N v_max = 5 mm; ξ_d is linear in θ, so
/// V = √P_x |d − x_N| + p (50 − d) exactly, minimised by hand:
/// - √P_x = 2 < p: d = 5, x_N = 2, V = 2 · 3 + 10 · 45 = 456;
/// - √P_x = 20 > p: d = x_N = 2, V = 10 · 48 = 480.
///
/// Spec map: Assumption 3, the exact check at the start.
#[test]
fn the_start_check_is_the_closed_form_on_two_integrators_along_a_line() {
    let line = Line::new([0.0, 0.0], [50.0, 0.0]).unwrap();
    let lm = LinearModel::new(Matrix::identity(2, 2), Matrix::identity(2, 2), [0, 1], 1e-3).unwrap();
    let model = Model::new(lm.clone(), LinearEquilibrium::at_rest(&lm)).unwrap();
    let settings = |p_x: f64, alpha_tilde: f64| {
        let mut s = ControllerSettings::paper(10.0, 10.0, 0.5);
        s.horizon = 10;
        s.u_max = 0.2.into();
        s.contraction =
            Some(ContractionSettings { p_diag: Some(vec![p_x; 2]), p_matrix: None, p: 10.0, alpha: 0.5, alpha_tilde });
        s
    };
    // 1e-6 relative: the SOCP is solved to Clarabel's 1e-9 feasibility and gap tolerances
    for (p_x, least) in [(4.0, 456.0), (400.0, 480.0)] {
        let r = audit_controller(&model, &line, &settings(p_x, 4.138)).unwrap();
        let s = r.assumption3.at_start.as_ref().unwrap();
        assert!((s.least_v - least).abs() <= 1e-6 * least, "P_x = {p_x}: {s:?}");
        // ξ_d is linear on a line: the linearised V is the true V
        assert!((s.least_v_true - s.least_v).abs() <= 1e-9 * least, "{s:?}");
        assert_eq!((s.v_start, s.demanded), (500.0, 500.0 - 4.138));
        assert!(s.pass && r.pass, "{}", r.verdict);
    }
    // α̃ = 50 = p N v_max: the necessary condition holds with margin 0, yet no input reaches the
    // demanded 450 (the stage lags the path by 3 mm): (20) is infeasible at k = 0, by 6
    let r = audit_controller(&model, &line, &settings(4.0, 50.0)).unwrap();
    assert!(r.assumption3.necessary.pass && r.assumption3.necessary.margin == 0.0);
    let s = r.assumption3.at_start.as_ref().unwrap();
    assert!((s.margin + 6.0).abs() <= 1e-6 * 456.0 && !s.pass, "{s:?}");
    assert!(!r.pass && r.verdict.contains("(20) at the start is INFEASIBLE"), "{}", r.verdict);
}

/// Spec map: Assumption 3 along a closed-loop run.
#[test]
fn on_the_slot_assumption_3_fails_at_the_start_and_the_run_certifies_where() {
    let (cfg, path, model) = slot();
    let report = audit_controller(&model, path.as_ref(), &cfg.controller).unwrap();
    let s = report.assumption3.at_start.clone().unwrap();
    assert!(!s.pass && s.margin < report.assumption3.necessary.margin, "the exact check is the stronger: {s:?}");
    let run = cfg.closed_loop(path.as_ref()).unwrap().run();
    let report = report.with_run(&run, &model, path.as_ref());
    let r = report.assumption3.along_run.as_ref().unwrap();
    // the start check and the controller agree: the QCQP at k = 0 is proven infeasible
    assert_eq!(run.log[0].contraction, ContractionOutcome::Infeasible);
    assert_eq!(r.infeasible_blocks.first(), Some(&0));
    // the certificate counts what the step log says, block by block
    let infeasible = run.log.iter().filter(|r| r.stepped && r.contraction == ContractionOutcome::Infeasible).count();
    assert_eq!(r.infeasible_steps, infeasible);
    assert_eq!(r.blocks.iter().map(|b| b.infeasible_steps).sum::<usize>(), infeasible);
    assert_eq!(r.blocks.len(), run.blocks.len() - 1);
    for b in &r.blocks {
        assert_eq!(b.margin, b.bound - b.v_end);
        assert_eq!(b.holds, !r.violated.contains(&b.l));
    }
    // (19) fails at some block end, each one a block whose QCQP was infeasible
    assert!(!r.violated.is_empty() && r.violated.iter().all(|l| r.infeasible_blocks.contains(l)), "{r:?}");
    assert!(!r.pass && !report.pass);
    assert!(report.verdict.contains(&format!("(19) FAILS at {} of {} block ends", r.violated.len(), r.blocks.len())));
}

/// The least V^a of (20) over the first block from rest, by an SOCP built here in the other form:
/// the states ξ_1 … ξ_N as variables tied by the dynamics (equalities), instead of condensed into
/// A^d B; expanded about `theta_hat`. Returns (V^a, θ_N, the solution).
fn stacked_least_v(model: &Model, path: &dyn Path, s: &ControllerSettings, theta_hat: f64) -> (f64, f64, Vec<f64>) {
    use mpcc::qp::clarabel_backend::solve_conic;
    use mpcc::qp::{Cone, QpStatus, SolverSettings, SparseQp, Triplets};
    let c = s.contraction.clone().unwrap();
    let (nx, nu, n) = (model.nx(), model.nu(), s.horizon);
    let (a, b) = (model.dynamics().a(), model.dynamics().b());
    let theta0 = path.theta_start();
    let xi0 = model.at_rest(path, theta0);
    let (xd, g) =
        (mpcc::contraction::xi_d(model, path, theta_hat), mpcc::contraction::grad_xi_d(model, path, theta_hat));
    let (iu, iv, ix, it) = (0, n * nu, n * nu + n, n * nu + n + n * nx);
    let nvar = it + 1;
    let mut at = Triplets::new(0, nvar);
    let mut rhs = Vec::new();
    let mut row = 0;
    // ξ_{i+1} − A ξ_i − B u_i = 0 (ξ_0 given)
    for i in 0..n {
        for r in 0..nx {
            at.push(row + r, ix + i * nx + r, 1.0);
            for q in 0..nx {
                if i > 0 && a[(r, q)] != 0.0 {
                    at.push(row + r, ix + (i - 1) * nx + q, -a[(r, q)]);
                }
            }
            for q in 0..nu {
                if b[(r, q)] != 0.0 {
                    at.push(row + r, iu + i * nu + q, -b[(r, q)]);
                }
            }
            rhs.push(if i == 0 { (a * &xi0)[r] } else { 0.0 });
        }
        row += nx;
    }
    let zero = row;
    // u_i ∈ [lower, upper], v_i ∈ [0, v_max], θ_0 + Σ_{j≤i} v_j ≤ 0, the box on ξ_{i+1}'s finite rows
    let (lower, upper) = (s.u_max.lower(nu), s.u_max.upper(nu));
    for i in 0..n {
        for q in 0..nu {
            at.push(row, iu + i * nu + q, 1.0);
            at.push(row + 1, iu + i * nu + q, -1.0);
            rhs.extend([upper[q], -lower[q]]);
            row += 2;
        }
        at.push(row, iv + i, 1.0);
        at.push(row + 1, iv + i, -1.0);
        rhs.extend([s.v_max, 0.0]);
        row += 2;
        for j in 0..=i {
            at.push(row, iv + j, 1.0);
        }
        rhs.push(-theta0);
        row += 1;
        if let Some((lo, hi)) = &s.state_box {
            for r in 0..nx {
                for (sign, bound) in [(1.0, hi[r]), (-1.0, lo[r])] {
                    if bound.is_finite() {
                        at.push(row, ix + i * nx + r, sign);
                        rhs.push(sign * bound);
                        row += 1;
                    }
                }
            }
        }
    }
    let nonneg = row - zero;
    // (t, L(ξ_N − ξ_d − g (θ_0 + Σ v − θ̂))) in the second-order cone
    let l = c.chol_upper();
    at.push(row, it, -1.0);
    rhs.push(0.0);
    let lg = &l * &g;
    let offset = &l * (&xd + &g * (theta0 - theta_hat));
    for r in 0..nx {
        for q in 0..nx {
            if l[(r, q)] != 0.0 {
                at.push(row + 1 + r, ix + (n - 1) * nx + q, -l[(r, q)]);
            }
        }
        for j in 0..n {
            at.push(row + 1 + r, iv + j, lg[r]);
        }
        rhs.push(-offset[r]);
    }
    at.rows = row + 1 + nx;
    let mut q = vec![0.0; nvar];
    q[iv..iv + n].fill(-c.p);
    q[it] = 1.0;
    let cones = vec![Cone::Zero(zero), Cone::Nonneg(nonneg), Cone::Soc(nx + 1)];
    let qp = SparseQp { p: Triplets::new(nvar, nvar), q, constant: 0.0, a: at, b: rhs, cones };
    let sol = solve_conic(&qp, &SolverSettings { max_iter: 200, tol: 1e-10, tol_gap_abs: 1e-10, tol_gap_rel: 1e-12 });
    assert_eq!(sol.status, QpStatus::Solved);
    let theta_n = theta0 + sol.x[iv..iv + n].iter().sum::<f64>();
    let xi_n = Vector::from_column_slice(&sol.x[ix + (n - 1) * nx..it]);
    (c.v_norm(&(&xi_n - &xd - &g * (theta_n - theta_hat)), theta_n), theta_n, sol.x)
}

/// The start check against [`stacked_least_v`] on a damped double integrator per axis with its
/// positions in rows 0 and 2, on arcs that start away from the origin, with asymmetric input
/// bounds and a box on a position and both velocities: on a 10 mm arc both of u_y's bounds, and with
/// a bound on y that one, bind at the minimiser, on a 0.2 mm arc (shorter than the stage travels in N steps) θ_N ≤ 0
/// does, so that every block of the condensed SOCP (free response, impulse responses, input
/// rows, box rows, θ rows, cone rows) decides the answer somewhere.
///
/// Spec map: Assumption 3, the exact check at the start, against an independent formulation.
#[test]
fn the_start_check_is_the_socp_of_the_stacked_dynamics_on_a_plant_with_a_binding_box() {
    use mpcc::controller::InputBounds;
    use mpcc::cost::Weights;
    use mpcc::path::Arc;
    use mpcc::qp::QpStatus;
    use mpcc::stability::start_check;

    let (nx, nu, n) = (4, 2, 8);
    let mut a = Matrix::zeros(nx, nx);
    let mut b = Matrix::zeros(nx, nu);
    for (axis, o) in [0, 2].into_iter().enumerate() {
        a[(o, o)] = 1.0;
        a[(o, o + 1)] = 1.0;
        a[(o + 1, o + 1)] = 0.9;
        b[(o + 1, axis)] = 0.1;
    }
    let lm = LinearModel::new(a, b, [0, 2], 1e-3).unwrap();
    let model = Model::new(lm.clone(), LinearEquilibrium::at_rest(&lm)).unwrap();
    let r = Matrix::from_diagonal(&Vector::from_vec(vec![5.0, 5.0, 2000.0]));
    let bounds = InputBounds::PerInput { lower: vec![-0.02, -0.9], upper: vec![1.0, 0.25] };
    let mut s = ControllerSettings::new(n, Weights::new(100.0, 1000.0, 1.0, &r), bounds, 0.3);
    let inf = f64::INFINITY;
    s.state_box = Some((vec![-inf, -0.2, -inf, -0.1], vec![inf, 0.15, inf, 0.12]));
    let c = ContractionSettings {
        p_diag: Some(vec![400.0, 100.0, 900.0, 200.0]),
        p_matrix: None,
        p: 3.0,
        alpha: 0.5,
        alpha_tilde: 2.0,
    };
    s.contraction = Some(c.clone());
    // 1e-6 relative (absolute below V = 1): both SOCPs are solved to 1e-9 or tighter in
    // feasibility and gap, absolute and relative
    let agrees = |path: &Arc, s: &ControllerSettings| {
        let check = start_check(&model, path, s).unwrap();
        assert_eq!(check.status, QpStatus::Solved, "{check:?}");
        assert!(check.linearisations < 20, "{check:?}");
        // a fixed point (ξ_d is not linear on an arc): the linearised V is the true V there
        assert!((check.least_v - check.least_v_true).abs() <= 1e-9 * check.least_v.max(1.0), "{check:?}");
        let (least, theta_n, x) = stacked_least_v(&model, path, s, check.theta_n);
        assert!(
            (check.least_v - least).abs() <= 1e-6 * least.max(1.0),
            "check {} vs the stacked SOCP's {least}",
            check.least_v
        );
        assert!((check.theta_n - theta_n).abs() <= 1e-5, "θ_N {} vs {theta_n}", check.theta_n);
        assert_eq!(check.margin, check.demanded - check.least_v);
        assert_eq!(check.pass, check.margin >= 0.0);
        (check, x)
    };
    let (ix, iu) = (n * nu + n, 0);
    let binds = |x: &[f64], i: usize, bound: f64| (x[i] - bound).abs() < 1e-6;
    let long = Arc::new([10.0, 20.0], 5.0, 0.0, 2.0).unwrap();
    let (check, x) = agrees(&long, &s);
    assert!(check.linearisations > 1, "ξ_d is not linear: {check:?}");
    // both of u_y's bounds bind, 0.25 and −0.9 (the stage accelerates, then brakes)
    assert!((0..n).any(|i| binds(&x, iu + i * nu + 1, 0.25)), "u_y's upper bound does not bind");
    assert!((0..n).any(|i| binds(&x, iu + i * nu + 1, -0.9)), "u_y's lower bound does not bind");
    // what (19) demands at the start, by hand: V_0 = p |θ_s| = 3 · 10 = 30, outside B_α̃ so V_0 − α̃
    assert_eq!((check.v_start, check.demanded), (30.0, 28.0));
    // y (row 2) at most 20.5 mm: it binds (its free response is the start's y = 20, not 0)
    let mut boxed = s.clone();
    boxed.state_box = Some((vec![-inf, -0.2, -inf, -0.1], vec![inf, 0.15, 20.5, 0.12]));
    let (_, x) = agrees(&long, &boxed);
    assert!((0..n).any(|i| binds(&x, ix + i * nx + 2, 20.5)), "y's bound does not bind");
    // 0.2 mm, less than the stage can travel in N steps: θ_N ≤ 0 binds
    let (check, _) = agrees(&Arc::new([10.0, 20.0], 5.0, 0.0, 0.04).unwrap(), &s);
    assert!(check.theta_n.abs() < 1e-6, "θ_N = {} does not reach the end", check.theta_n);

    // a box that no input meets (ẋ_1 = 0.1 u_x ≤ 0.1 against ẋ ≥ 0.5): the SOCP's status is the
    // outcome, the check fails, and it stops at its first linearisation
    s.state_box = Some((vec![-inf, 0.5, -inf, -0.1], vec![inf, 1.0, inf, 0.12]));
    let none = start_check(&model, &long, &s).unwrap();
    assert_eq!(none.status, QpStatus::Infeasible, "{none:?}");
    assert_eq!(none.linearisations, 1, "{none:?}");
    assert!(!none.pass);
}

/// The certificate's bookkeeping on a run whose blocks and outcomes are set by hand: (19) holds
/// within the cone's relative tolerance and fails beyond it, and the infeasible and failed QCQPs
/// are counted per block, stepped rows only. Two integrators on a line: ξ_d is linear in θ, so
/// the linearisation error of (21) is zero and the tolerance is |bound| · CONE_TOL alone.
///
/// Spec map: Assumption 3 along a closed-loop run, the certificate's arithmetic.
#[test]
fn the_certificate_counts_each_block_and_holds_19_to_the_cone_s_tolerance() {
    use mpcc::controller::CONE_TOL;
    use mpcc::simulation::{BlockRecord, ClosedLoop, Plant, RunOptions};
    use mpcc::stability::run_certificate;
    let line = Line::new([0.0, 0.0], [3.0, 0.0]).unwrap();
    let lm = LinearModel::new(Matrix::identity(2, 2), Matrix::identity(2, 2), [0, 1], 1e-3).unwrap();
    let model = Model::new(lm.clone(), LinearEquilibrium::at_rest(&lm)).unwrap();
    let mut s = ControllerSettings::paper(10.0, 10.0, 0.1);
    s.horizon = 5;
    s.u_max = 0.2.into();
    let c = ContractionSettings { p_diag: Some(vec![4.0; 2]), p_matrix: None, p: 10.0, alpha: 0.5, alpha_tilde: 1.0 };
    let controller = mpcc::controller::Controller::new(&line, model.clone(), s).unwrap();
    let (xi, theta) = mpcc::simulation::rest_at_start(&line, &model);
    let mut run = ClosedLoop::new(controller, Plant::nominal(&model), RunOptions::default(), xi, theta).unwrap().run();
    assert!(run.log.len() > 21, "{} rows", run.log.len());
    // four block ends with (V, rhs) set by hand; θ̂ = θ, so (21)'s error is zero on the line
    let block = |l: usize, v_norm: f64, bound: f64| BlockRecord {
        l,
        k: 5 * l,
        theta: -3.0 + l as f64,
        v_norm,
        bound,
        theta_hat_end: -2.0 + l as f64,
    };
    let (tol_8, tol_6) = (8.0 * CONE_TOL, 6.0 * CONE_TOL);
    run.blocks = vec![
        block(0, 10.0, 8.0),
        block(1, 8.0 + 0.5 * tol_8, 6.0),
        block(2, 6.0 + 2.0 * tol_6, 5.0),
        block(3, 1.0, 0.5),
    ];
    // block 1 (k = 5..9): one infeasible QCQP; block 2 (k = 10..14): two failed ones; the final
    // row (not stepped) is never counted
    for r in run.log.iter_mut() {
        r.contraction = match r.k {
            7 => ContractionOutcome::Infeasible,
            10 | 14 => ContractionOutcome::QcqpFailed,
            _ => ContractionOutcome::SatisfiedByQp,
        };
    }
    run.log.last_mut().unwrap().contraction = ContractionOutcome::QcqpFailed;
    let cert = run_certificate(&run, &model, &line, &c, 5);
    assert_eq!(cert.blocks.len(), 3);
    for b in &cert.blocks {
        assert!(b.linearisation_error.abs() < 1e-12, "{b:?}");
        assert_eq!(b.margin, b.bound - b.v_end);
    }
    // 8 + 0.5 tol ≤ 8 + tol holds; 6 + 2 tol > 6 + tol does not; 1 ≤ 5 holds
    assert_eq!(cert.blocks.iter().map(|b| b.holds).collect::<Vec<_>>(), [true, false, true]);
    assert_eq!(cert.violated, [1]);
    assert_eq!(
        cert.blocks.iter().map(|b| (b.infeasible_steps, b.failed_steps)).collect::<Vec<_>>(),
        [(0, 0), (1, 0), (0, 2)]
    );
    assert_eq!((cert.infeasible_blocks.as_slice(), cert.infeasible_steps, cert.failed_steps), (&[1][..], 1, 2));
    assert_eq!(cert.min_margin, 6.0 - (6.0 + 2.0 * tol_6));
    assert_eq!(cert.run_status, "Completed");
    assert!(!cert.pass);
    // the same blocks all within their bound, no QCQP infeasible: the failed ones alone fail it
    run.blocks[2].v_norm = 5.0;
    for r in run.log.iter_mut().filter(|r| r.k == 7) {
        r.contraction = ContractionOutcome::QcqpSolved;
    }
    let cert = run_certificate(&run, &model, &line, &c, 5);
    assert!(cert.violated.is_empty() && cert.infeasible_steps == 0 && cert.failed_steps == 2 && !cert.pass, "{cert:?}");
    assert_eq!(cert.blocks[2].failed_steps, 2);
}
