//! Choosing the stability parameters (spec/s3b-stability.md, "Choosing the parameters"): the
//! (α, α̃) window's ends against values derived by hand, a suggestion whose closed loop keeps
//! (19) at every block end, and an empty window reported with what closes it.

use mpcc::contraction::ContractionSettings;
use mpcc::controller::{Controller, ControllerSettings};
use mpcc::cost::Weights;
use mpcc::model::{LinearEquilibrium, LinearModel, Matrix, Model, Vector};
use mpcc::path::{Arc, Line};
use mpcc::qp::BackendKind;
use mpcc::simulation::{rest_at_start, ClosedLoop, Plant, RunOptions};
use mpcc::stability::assumption3::{run_certificate, start_check};
use mpcc::stability::design::{design, windows_of, with_alpha};

/// A double integrator per axis at 1 ms, ξ = [x, y, ẋ, ẏ], u in units of 10 m/s²
/// (configs/own_model.toml's plant): ξ_d = [x_d, y_d, 0, 0], so ‖∇²ξ_d‖ = ‖p''‖.
fn double_integrator() -> Model {
    let ts = 1e-3;
    let a =
        Matrix::from_row_slice(4, 4, &[1.0, 0.0, ts, 0.0, 0.0, 1.0, 0.0, ts, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    let b = Matrix::from_row_slice(4, 2, &[0.0, 0.0, 0.0, 0.0, 10.0, 0.0, 0.0, 10.0]);
    let lm = LinearModel::new(a, b, [0, 1], ts).unwrap();
    Model::new(lm.clone(), LinearEquilibrium::at_rest(&lm)).unwrap()
}

/// P = diag(4, 4, 1e-4, 1e-4) (σmax = 4), p = 10, N = 20, v_max = 0.2.
fn settings() -> ControllerSettings {
    let r = Matrix::from_diagonal(&Vector::from_vec(vec![5.0, 5.0, 2000.0]));
    let mut s = ControllerSettings::new(20, Weights::new(100.0, 1000.0, 1.0, &r), 1.0, 0.2);
    s.backend = BackendKind::Riccati;
    s.contraction = Some(ContractionSettings::diagonal(&[4.0, 4.0, 1e-4, 1e-4], 10.0, 0.5, 5.0));
    s
}

#[test]
fn on_a_line_theorem_1_bounds_nothing_and_the_start_bounds_alpha_tilde() {
    // G = 0, so λ1 = λ2 = 0: condition 1 is α < 1, condition 2 α̃ > 0. V_0 = p L = 10 · 30 and the
    // necessary drop D = p min(N v_max, L) = 10 · 4 = 40; window A's top is the exact start's
    // drop V_0 − V_min (checked against the start SOCP called on its own), B needs
    // α ≥ V_min / V_0.
    let line = Line::new([0.0, 0.0], [30.0, 0.0]).unwrap();
    let (model, s) = (double_integrator(), settings());
    let r = design(&model, &line, &s).unwrap();
    assert_eq!((r.g, r.lambda1, r.lambda2), (0.0, 0.0, 0.0));
    assert!((r.v_start - 300.0).abs() < 1e-9 && (r.drop_available - 40.0).abs() < 1e-9, "{r:?}");
    let v_min = start_check(&model, &line, &s).unwrap().least_v;
    assert_eq!(r.least_v, Some(v_min));
    let a = &r.windows[0];
    assert_eq!((a.part.as_str(), a.alpha, a.alpha_tilde), ("A", (0.0, 1.0), (0.0, (300.0 - v_min).min(40.0))));
    let b = &r.windows[1];
    assert_eq!(b.part, "B");
    assert!((b.alpha.0 - v_min / 300.0).abs() < 1e-12 && b.alpha.1 == 1.0, "{b:?}");
    // λ2 = 0: α̃ half the top, α the middle
    let sug = r.suggestion.as_ref().unwrap();
    assert_eq!((sug.alpha, sug.alpha_tilde), (0.5, 0.5 * a.alpha_tilde.1));
    assert_eq!(r.suggestion_audit_pass, Some(true));
}

#[test]
fn on_an_arc_the_window_s_ends_are_lemma_1_s_bounds_and_the_start_s_drop() {
    // ‖p''‖ = 1/R on an arc of radius R, so G = ½ sup ‖∇²ξ_d‖ = 1/(2R) (Assumption 4's convention,
    // spec/s3b-stability.md); with σmax{P} = 4, N v_max = 4 mm and p = 10:
    // λ1 = √4 G · 4 / 10 and λ2 = √4 G · 4², window A's α < 1 − λ1 and α̃ > λ2
    let radius = 8.0;
    let arc = Arc::new([0.0, 0.0], radius, 0.0, 3.0).unwrap();
    let (model, s) = (double_integrator(), settings());
    let r = design(&model, &arc, &s).unwrap();
    let g = 1.0 / (2.0 * radius);
    assert!((r.g - g).abs() <= 1e-12 * g, "G = {} against 1/(2R) = {g}", r.g);
    let (l1, l2) = (2.0 * g * 4.0 / 10.0, 2.0 * g * 16.0);
    assert!((r.lambda1 - l1).abs() < 1e-12 && (r.lambda2 - l2).abs() < 1e-12, "{} {}", r.lambda1, r.lambda2);
    let a = &r.windows[0];
    assert_eq!(a.alpha, (0.0, 1.0 - r.lambda1));
    assert_eq!(a.alpha_tilde.0, r.lambda2);
    let v_min = start_check(&model, &arc, &s).unwrap().least_v;
    let v0 = 10.0 * 3.0 * radius;
    assert!((a.alpha_tilde.1 - (v0 - v_min).min(40.0)).abs() < 1e-9, "{a:?}");
    // the configured (0.5, 5) lies in it, and the suggestion is the middle / the geometric mean
    assert!(r.configured.2, "{:?}", r.configured);
    let sug = r.suggestion.as_ref().unwrap();
    assert!((sug.alpha - 0.5 * (1.0 - r.lambda1)).abs() < 1e-15);
    assert!((sug.alpha_tilde - (a.alpha_tilde.0 * a.alpha_tilde.1).sqrt()).abs() < 1e-12);
    assert!((sug.alpha_tilde_ratios.0 - sug.alpha_tilde_ratios.1).abs() < 1e-9, "equal margins");
}

#[test]
fn the_suggestion_s_closed_loop_keeps_19_at_every_block_end() {
    let arc = Arc::new([0.0, 0.0], 8.0, 0.0, 3.0).unwrap();
    let (model, s) = (double_integrator(), settings());
    let base = s.contraction.clone().unwrap();
    let mut certify = |c: &ContractionSettings| {
        let run_settings = with_alpha(&s, c.alpha, c.alpha_tilde);
        let controller = Controller::new(&arc, model.clone(), run_settings)?;
        let (xi, theta) = rest_at_start(&arc, &model);
        let run = ClosedLoop::new(controller, Plant::nominal(&model), RunOptions::default(), xi, theta)?.run();
        Ok::<_, mpcc::SetupError>(run_certificate(&run, &model, &arc, c, s.horizon))
    };
    let mut audit = |c: &ContractionSettings| {
        Ok(mpcc::stability::audit_controller(&model, &arc, &with_alpha(&s, c.alpha, c.alpha_tilde))?.pass)
    };
    let r = design(&model, &arc, &s).unwrap().with_closed_loop(6, &mut certify, &mut audit, &base).unwrap();
    let c = r.closed_loop.as_ref().unwrap();
    let sug = r.suggestion.as_ref().unwrap();
    assert!(c.suggestion_run.pass && c.suggestion_run.violated.is_empty(), "{:?}", c.suggestion_run);
    assert!(c.suggestion_run.blocks.len() >= 3, "the run reaches several block ends");
    assert_eq!(r.suggestion_audit_pass, Some(true));
    // the suggestion sits inside the closed loop's feasible range as well
    let largest = c.largest_alpha_tilde.unwrap();
    assert!(sug.alpha_tilde < largest && sug.alpha_tilde > r.lambda2, "{sug:?} {largest}");
    // and the bisection's runs are consistent: every α̃ at or below a passing one passed
    for (t, pass) in &c.runs {
        if *t <= largest {
            assert!(pass, "{:?}", c.runs);
        }
    }
}

#[test]
fn an_empty_window_is_reported_with_what_closes_it() {
    // P = 1e5 I on the arc: λ1 = √1e5 / 16 · 0.4 ≈ 7.9 > 1, condition 1 admits no α
    let arc = Arc::new([0.0, 0.0], 8.0, 0.0, 3.0).unwrap();
    let mut s = settings();
    s.contraction = Some(ContractionSettings::diagonal(&[1e5; 4], 10.0, 0.5, 5.0));
    let r = design(&double_integrator(), &arc, &s).unwrap();
    assert!(r.windows.is_empty() && r.suggestion.is_none());
    assert!(r.closed_by.as_deref().unwrap().contains("condition 1 admits no α: λ1 = 7.9"), "{:?}", r.closed_by);
    // by hand: λ1 = 0.5, λ2 = 500, V_0 = 10 000, D = 1000 and the start's drop 400 (V_min =
    // 9600): A needs α̃ in (500, 400], B needs α ≥ 0.96 with α < 0.5; both closed, both named
    let (w, why) = windows_of(0.5, 500.0, 10_000.0, 1000.0, Some(9600.0));
    let why = why.unwrap();
    assert!(w.is_empty());
    assert!(why.contains("α̃ > λ2 = 500 but the first block can drop V by at most 400"), "{why}");
    assert!(why.contains("needs α >= 0.96 but condition 1 needs α < 1 − λ1 = 0.5"), "{why}");
    // and with the drop of the necessary condition only, A opens: (100, 1000] below α < 0.8
    let (w, why) = windows_of(0.2, 100.0, 10_000.0, 1000.0, None);
    assert!(why.is_none() && w.len() == 1);
    assert_eq!((w[0].alpha, w[0].alpha_tilde), ((0.0, 0.8), (100.0, 1000.0)));
}

#[test]
fn the_scale_scan_grows_lemma_1_s_bounds_with_the_root_of_the_scale() {
    let arc = Arc::new([0.0, 0.0], 8.0, 0.0, 3.0).unwrap();
    let r = design(&double_integrator(), &arc, &settings()).unwrap().with_scale_scan(&[0.25, 1.0, 4.0, 1e6]);
    let at = |i: usize| &r.scale_scan[i];
    assert!((at(0).lambda2 - 0.5 * r.lambda2).abs() < 1e-12 && (at(2).lambda2 - 2.0 * r.lambda2).abs() < 1e-12);
    assert!((at(0).lambda1 - 0.5 * r.lambda1).abs() < 1e-12 && (at(2).lambda1 - 2.0 * r.lambda1).abs() < 1e-12);
    assert_eq!(at(1).alpha_tilde, Some((r.lambda2, r.drop_available)));
    assert_eq!(at(3).alpha_tilde, None, "λ1 = 1000 · {} > 1 at s = 1e6", r.lambda1);
}

/// A window part holds its ends as documented: α from its lower end (inclusive for B, exclusive
/// for A) to 1 − λ1 (exclusive), α̃ above λ2 (exclusive) up to its upper end (inclusive).
#[test]
fn a_window_part_holds_its_ends_as_documented() {
    use mpcc::stability::design::Window;
    let a = Window { part: "A".into(), alpha: (0.0, 0.6), alpha_tilde: (2.0, 5.0) };
    let b = Window { part: "B".into(), alpha: (0.3, 0.6), alpha_tilde: (7.0, f64::INFINITY) };
    // inside, and each end of A
    assert!(a.contains(0.3, 3.0));
    assert!(!a.contains(0.0, 3.0) && a.contains(1e-12, 3.0), "α's lower end is exclusive in A");
    assert!(!a.contains(0.6, 3.0) && a.contains(0.6 - 1e-12, 3.0), "α's upper end is exclusive");
    assert!(!a.contains(0.3, 2.0) && a.contains(0.3, 2.0 + 1e-12), "α̃'s lower end is exclusive");
    assert!(a.contains(0.3, 5.0) && !a.contains(0.3, 5.0 + 1e-12), "α̃'s upper end is inclusive");
    // B: α's lower end is inclusive; α̃ without an upper end
    assert!(b.contains(0.3, 8.0) && !b.contains(0.3 - 1e-12, 8.0));
    assert!(!b.contains(0.6, 8.0) && !b.contains(0.45, 7.0) && b.contains(0.45, 1e300));
    // each condition alone excludes a point the other three admit
    for (alpha, alpha_tilde) in [(-0.1, 3.0), (0.7, 3.0), (0.3, 1.0), (0.3, 6.0)] {
        assert!(!a.contains(alpha, alpha_tilde), "({alpha}, {alpha_tilde})");
    }
}

/// A report with window A = (0, 0.8) × (`lo`, 32] and its suggestion (α = 0.4, α̃ from `suggest`'s
/// rule), for the scripted searches below.
fn scripted_report(lo: f64) -> mpcc::stability::design::DesignReport {
    let arc = Arc::new([0.0, 0.0], 8.0, 0.0, 3.0).unwrap();
    let mut r = design(&double_integrator(), &arc, &settings()).unwrap();
    r.windows = vec![mpcc::stability::design::Window { part: "A".into(), alpha: (0.0, 0.8), alpha_tilde: (lo, 32.0) }];
    let s = r.suggestion.as_mut().unwrap();
    (s.alpha, s.alpha_tilde, s.part) = (0.4, if lo > 0.0 { (lo * 32.0).sqrt() } else { 16.0 }, "A".into());
    r.suggestion_audit_pass = None;
    r
}

/// A run certificate that passes or fails, as a scripted closed loop reports it.
fn certificate(pass: bool) -> mpcc::stability::RunCertificate {
    mpcc::stability::RunCertificate {
        blocks: vec![],
        violated: vec![],
        infeasible_blocks: vec![],
        infeasible_steps: 0,
        failed_steps: 0,
        min_margin: 0.0,
        run_status: "Completed".into(),
        pass,
    }
}

/// The closed-loop search with scripted runs (every number by hand): a geometric bisection of
/// window A's α̃ from its top, the suggestion moved to the geometric mean of λ2 and the largest
/// passing α̃, audited once there, and its own run last.
#[test]
fn the_closed_loop_search_bisects_window_a_geometrically_and_moves_the_suggestion_inside() {
    let base = settings().contraction.unwrap();
    let search = |r: mpcc::stability::design::DesignReport, threshold: f64, iterations: usize| {
        let mut asked = Vec::new();
        let mut audited = Vec::new();
        let out = r
            .with_closed_loop(
                iterations,
                &mut |c: &ContractionSettings| {
                    asked.push((c.alpha, c.alpha_tilde, c.p));
                    Ok::<_, ()>(certificate(c.alpha_tilde <= threshold))
                },
                &mut |c: &ContractionSettings| {
                    audited.push((c.alpha, c.alpha_tilde));
                    Ok(true)
                },
                &base,
            )
            .unwrap();
        (out, asked, audited)
    };
    // (2, 32], pass up to 20, 3 iterations: 32 fails; √(2·32) = 8 passes; √(8·32) = 16 passes;
    // √(16·32) = 22.6 fails. Largest 16; the suggestion moves to √(2·16), not 16/2
    let (r, asked, audited) = search(scripted_report(2.0), 20.0, 3);
    let c = r.closed_loop.as_ref().unwrap();
    let (mid3, moved) = (512f64.sqrt(), 32f64.sqrt());
    assert_eq!(c.runs, [(32.0, false), (8.0, true), (16.0, true), (mid3, false)]);
    assert_eq!(c.largest_alpha_tilde, Some(16.0));
    let s = r.suggestion.as_ref().unwrap();
    assert_eq!((s.alpha, s.alpha_tilde, s.alpha_tilde_ratios), (0.4, moved, (moved / 2.0, 16.0 / moved)));
    assert!(s.rule.contains("geometric mean of λ2 and the largest α̃"), "{}", s.rule);
    assert_eq!((audited.as_slice(), r.suggestion_audit_pass), (&[(0.4, moved)][..], Some(true)));
    // every run at the suggestion's α and the base's p; the suggestion's own run last
    let tildes: Vec<f64> = asked.iter().map(|a| a.1).collect();
    assert_eq!(tildes, [32.0, 8.0, 16.0, mid3, moved]);
    assert!(asked.iter().all(|a| a.0 == 0.4 && a.2 == base.p));
    assert!(c.suggestion_run.pass);

    // the top passes: no bisection, the suggestion stays (√(2·32) = 8) and is not audited again
    let (r, asked, audited) = search(scripted_report(2.0), 100.0, 3);
    let c = r.closed_loop.as_ref().unwrap();
    assert_eq!((c.runs.as_slice(), c.largest_alpha_tilde), (&[(32.0, true)][..], Some(32.0)));
    assert_eq!(r.suggestion.as_ref().unwrap().alpha_tilde, 8.0);
    assert!(audited.is_empty() && r.suggestion_audit_pass.is_none());
    assert_eq!(asked.iter().map(|a| a.1).collect::<Vec<_>>(), [32.0, 8.0]);

    // λ2 = 0: the bisection halves (16, then 8); the suggestion moves to half the largest, 4
    let (r, _, _) = search(scripted_report(0.0), 10.0, 2);
    let c = r.closed_loop.as_ref().unwrap();
    assert_eq!(c.runs, [(32.0, false), (16.0, false), (8.0, true)]);
    let s = r.suggestion.as_ref().unwrap();
    assert_eq!((s.alpha_tilde, s.alpha_tilde_ratios), (4.0, (f64::INFINITY, 2.0)));

    // nothing passes: no largest, the suggestion stays where it was, its run fails
    let (r, asked, _) = search(scripted_report(2.0), 1.0, 2);
    let c = r.closed_loop.as_ref().unwrap();
    assert_eq!(c.largest_alpha_tilde, None);
    assert_eq!(r.suggestion.as_ref().unwrap().alpha_tilde, 8.0);
    assert_eq!(asked.len(), 4);
    assert!(!c.suggestion_run.pass);

    // window B alone: its suggestion's run, no search
    let mut only_b = scripted_report(2.0);
    only_b.windows[0].part = "B".into();
    let (r, asked, _) = search(only_b, 10.0, 3);
    let c = r.closed_loop.as_ref().unwrap();
    assert!(c.runs.is_empty() && c.largest_alpha_tilde.is_none());
    assert_eq!(asked.len(), 1);

    // no suggestion: nothing runs
    let mut none = scripted_report(2.0);
    none.suggestion = None;
    let (r, asked, _) = search(none, 10.0, 3);
    assert!(r.closed_loop.is_none() && asked.is_empty());

    // a run's error is the search's
    let e = scripted_report(2.0).with_closed_loop(3, &mut |_| Err("no run"), &mut |_| Ok(true), &base);
    assert_eq!(e.unwrap_err(), "no run");
}

/// `suggest`'s three rules and its margins, by hand from the window's ends, and the start's drop.
#[test]
fn the_suggestion_s_rule_follows_the_window_s_ends() {
    let arc = Arc::new([0.0, 0.0], 8.0, 0.0, 3.0).unwrap();
    let (model, s) = (double_integrator(), settings());
    let r = design(&model, &arc, &s).unwrap();
    let (a, sug) = (&r.windows[0], r.suggestion.as_ref().unwrap());
    let (lo, hi) = a.alpha_tilde;
    let mid = 0.5 * (1.0 - r.lambda1);
    assert_eq!(sug.alpha_margins, (sug.alpha - 0.0, (1.0 - r.lambda1) - sug.alpha));
    assert!((sug.alpha_margins.0 - mid).abs() < 1e-15 && (sug.alpha_margins.1 - mid).abs() < 1e-15);
    assert_eq!(sug.alpha_tilde_ratios, (sug.alpha_tilde / lo, hi / sug.alpha_tilde));
    assert!(sug.rule.contains("geometric mean of its ends"), "{}", sug.rule);
    // the start's drop: V_0 − V_min where the start check solved, capped by D
    assert_eq!(r.start_drop(), (r.v_start - r.least_v.unwrap()).min(r.drop_available));
    assert_eq!(r.start_drop(), hi.min(r.v_start));
    // λ2 = 0 on a line: half the top, the ratio to 0 infinite
    let line = Line::new([0.0, 0.0], [30.0, 0.0]).unwrap();
    let r = design(&model, &line, &s).unwrap();
    let sug = r.suggestion.as_ref().unwrap();
    assert_eq!(sug.alpha_tilde_ratios, (f64::INFINITY, 2.0));
    assert!(sug.rule.contains("half its upper end"), "{}", sug.rule);
    // window B alone (A closed: the drop 280 is below λ2 = 500): α from 1 − 280/300, α̃ from λ2 up
    let (w, _) = windows_of(0.2, 500.0, 300.0, 290.0, Some(20.0));
    assert_eq!(w.len(), 1);
    assert_eq!(
        (w[0].part.as_str(), w[0].alpha, w[0].alpha_tilde),
        ("B", (1.0 - 280.0 / 300.0, 0.8), (500.0, f64::INFINITY))
    );
}

/// Window B alone from `design`: a 0.8 mm arc of radius 0.5 mm, shorter than N v_max = 4 mm. By
/// hand: G = 1/(2R) = 1, λ1 = 2 · 1 · 4 / 10 = 0.8 and λ2 = 2 · 1 · 4² = 32, above V_0 = p L = 8, so
/// window A (α̃ in (32, drop ≤ 8]) is closed; B opens when the start's drop exceeds λ1 V_0 = 6.4.
/// Its suggestion is α the middle of [1 − drop/V_0, 0.2) and α̃ twice its lower end, λ2.
#[test]
fn a_window_b_alone_suggests_twice_its_lower_end() {
    let arc = Arc::new([0.0, 0.0], 0.5, 0.0, 1.6).unwrap();
    let r = design(&double_integrator(), &arc, &settings()).unwrap();
    assert!((r.lambda1 - 0.8).abs() < 1e-9 && (r.lambda2 - 32.0).abs() < 1e-9, "{} {}", r.lambda1, r.lambda2);
    assert_eq!(r.windows.len(), 1, "{:?} {:?}", r.windows, r.closed_by);
    let b = &r.windows[0];
    assert_eq!((b.part.as_str(), b.alpha_tilde), ("B", (r.lambda2, f64::INFINITY)));
    let sug = r.suggestion.as_ref().unwrap();
    assert_eq!(sug.alpha, 0.5 * (b.alpha.0 + b.alpha.1));
    assert_eq!((sug.alpha_tilde, sug.alpha_tilde_ratios), (2.0 * r.lambda2, (2.0, f64::INFINITY)));
    assert!(sug.rule.contains("twice its lower end"), "{}", sug.rule);
    assert_eq!(sug.alpha_margins, (sug.alpha - b.alpha.0, b.alpha.1 - sug.alpha));
    assert!(b.alpha.0 > 0.0 && sug.alpha_margins.0 < sug.alpha, "{b:?}");
}

/// `windows_of` at its boundaries: A's top equal to λ2 closes A, B's α from equal to 1 − λ1
/// closes B, and B's α̃ starts just below V_0 (a start exactly on B_α̃'s edge is inside it).
#[test]
fn the_window_s_parts_close_at_their_boundaries() {
    // drop 280 = λ2: A is empty; B: α from 1 − 280/300
    let (w, _) = windows_of(0.2, 280.0, 300.0, 290.0, Some(20.0));
    assert_eq!(w.iter().map(|w| w.part.as_str()).collect::<Vec<_>>(), ["B"]);
    // 1 − drop/V_0 = 1 − 100/400 = 0.75 = 1 − λ1: B is empty; A: α̃ in (10, 100]
    let (w, _) = windows_of(0.25, 10.0, 400.0, 100.0, None);
    assert_eq!(w.iter().map(|w| (w.part.as_str(), w.alpha_tilde)).collect::<Vec<_>>(), [("A", (10.0, 100.0))]);
    // λ2 below V_0: B's α̃ from V_0 (1 − 1e-12)
    let (w, _) = windows_of(0.2, 10.0, 300.0, 290.0, Some(20.0));
    assert_eq!(w[1].alpha_tilde.0, 300.0 * (1.0 - 1e-12));
}
