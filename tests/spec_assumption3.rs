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
