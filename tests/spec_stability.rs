//! Spec tests for §III-B: (15)-(32), Assumptions 1-4, Lemma 1, Theorem 1, Remarks 1-5
//! (spec/s3b-stability.md).

use approx::assert_relative_eq;
use mpcc::closed_loop::*;
use mpcc::contraction::*;
use mpcc::path::*;
use mpcc::plant::{Discretisation, PlantParams, State};
use mpcc::reference::*;
use mpcc::stability::*;
use proptest::prelude::*;

#[test]
fn xi_d_lies_on_the_equilibrium_manifold_assumption_1() {
    let plant = PlantParams::table_ii();
    let path = reference_path();
    let model = plant.discrete(Discretisation::Zoh);
    for th in [path.theta_start(), -80.0, -3.0, 0.0] {
        let xd = xi_d(&plant, &path, th);
        // ξ_d(θ) is an equilibrium of (1) with u = 0 for every θ, in particular θ = 0.
        assert!((model.step(&xd, &nalgebra::Vector2::zeros()) - xd).norm() < 1e-10);
        assert_relative_eq!(xd[2], xd[0] / plant.tau, max_relative = 1e-15);
        assert_eq!([xd[3], xd[4], xd[6], xd[7]], [0.0; 4]);
    }
    // ∇ξ_d matches central differences of ξ_d.
    let (th, h) = (-50.0, 1e-6);
    let fd = (xi_d(&plant, &path, th + h) - xi_d(&plant, &path, th - h)) / (2.0 * h);
    assert!((fd - grad_xi_d(&plant, &path, th)).norm() < 1e-7);
}

#[test]
fn block_index_17_follows_table_i() {
    let n = 50;
    assert_eq!(block_index(0, n), (0, 0));
    assert_eq!(block_index(1, n), (0, 1));
    assert_eq!(block_index(n - 1, n), (0, n - 1));
    assert_eq!(block_index(n, n), (1, 0));
    assert_eq!(block_index(n + 1, n), (1, 1));
    for k in 0..500 {
        let (l, m) = block_index(k, n);
        assert_eq!(l * n + m, k);
        assert!(m < n);
    }
}

#[test]
fn v_norm_18_is_a_norm_while_the_printed_quadratic_form_is_not() {
    // errata E5: with √(ξᵀPξ) the triangle inequality (26) holds; with ξᵀPξ it fails.
    let c = ContractionSettings::paper();
    let a = State::from_element(100.0);
    let b = State::from_element(100.0);
    let lhs = c.v_norm(&(a + b), 0.0);
    assert!(lhs <= c.v_norm(&a, 0.0) + c.v_norm(&b, 0.0) + 1e-12);
    let lhs_p = c.v_norm_as_printed(&(a + b), 0.0);
    assert!(
        lhs_p > c.v_norm_as_printed(&a, 0.0) + c.v_norm_as_printed(&b, 0.0),
        "printed form obeys the triangle inequality?"
    );
    // and the √ form is what Lemma 1's √σmax bound needs: ‖ξ, 0‖_V ≤ √σmax ‖ξ‖.
    assert!(c.v_norm(&a, 0.0) <= c.sigma_max().sqrt() * a.norm() + 1e-15);
    assert_relative_eq!(c.v_norm(&State::zeros(), -2.0), 200.0);
}

#[test]
fn contraction_bound_19_has_two_regimes() {
    let c = ContractionSettings::paper();
    assert_relative_eq!(c.bound(4.0), 0.997 * 4.0); // inside B_α̃: exponential
    assert_relative_eq!(c.bound(100.0), 100.0 - 4.138); // outside: linear
    assert_relative_eq!(c.bound(4.138), 0.997 * 4.138);
}

#[test]
fn g_of_assumption_4_is_exact_for_lines_and_arcs() {
    let plant = PlantParams::table_ii();
    let line = Line::new([0.0, 0.0], [10.0, 3.0]).unwrap();
    assert_eq!(g_assumption4(&plant, &line, 16), 0.0);
    // arc of radius r: ‖½∇²ξ_d‖ = (1/2r) √(1 + 1/τ²) (x_d'' and ψ_d'' = x_d''/τ components).
    let r = 2.5;
    let arc = Arc::new([0.0, 0.0], r, 0.3, 2.0).unwrap();
    let exact = 0.5 / r * (1.0 + 1.0 / plant.tau.powi(2)).sqrt();
    assert_relative_eq!(g_assumption4(&plant, &arc, 16), exact, max_relative = 1e-12);
    // the spline estimate converges: 4× finer sampling changes it by < 0.1 %.
    let path = reference_path();
    let (g16, g64) = (g_assumption4(&plant, &path, 16), g_assumption4(&plant, &path, 64));
    assert!(g64 >= g16 && (g64 - g16) / g64 < 1e-3, "{g16} vs {g64}");
}

#[test]
fn theorem_1_holds_for_the_paper_parameters_on_the_reference_contour() {
    let plant = PlantParams::table_ii();
    let c = ContractionSettings::paper();
    let g = g_assumption4(&plant, &reference_path(), 16);
    let t = theorem1(g, 50, REFERENCE_V_MAX, &c);
    assert!(t.stable && t.condition1.pass && t.condition2.pass && t.remark3.pass, "{t:?}");
    // λ1 = √σ G N v / p and λ2 = √σ G N² v², recomputed by hand.
    let s = 1e-5f64.sqrt();
    assert_relative_eq!(t.lemma1.lambda1, s * g * 50.0 * 0.22 / 100.0, max_relative = 1e-14);
    assert_relative_eq!(t.lemma1.lambda2, s * g * 2500.0 * 0.22 * 0.22, max_relative = 1e-14);
    assert_relative_eq!(t.condition1.margin, 1.0 - 0.997 - t.lemma1.lambda1, max_relative = 1e-12);
    // What α = 0.997, α̃ = 4.138 imply (spec/s3b-stability.md): G v_max < 1.897, G v_max² < 0.5234.
    let (gv, gv2) = implied_path_limits(50, &c);
    assert_relative_eq!(gv, 0.003 * 100.0 / (s * 50.0), max_relative = 1e-12);
    assert_relative_eq!(gv2, 4.138 / (s * 2500.0), max_relative = 1e-12);
    assert!((gv - 1.897).abs() < 1e-3 && (gv2 - 0.5234).abs() < 1e-4);
}

#[test]
fn each_condition_of_theorem_1_can_fail() {
    let g = 1.0;
    let base = ContractionSettings::paper();
    // condition 1 / (32): α + λ1 ≥ 1 — but the printed "α − λ1 < 1" still passes (errata E4).
    let c1 = ContractionSettings { alpha: 0.9999, ..base };
    let t = theorem1(g, 50, 0.22, &c1);
    assert!(!t.condition1.pass && t.condition1_as_printed.pass && !t.stable);
    assert!(t.condition1.margin < 0.0);
    // condition 2 / (28): α̃ ≤ λ2
    let c2 = ContractionSettings { alpha_tilde: 0.1, ..base };
    let t = theorem1(g, 50, 0.22, &c2);
    assert!(!t.condition2.pass && t.condition1.pass && !t.stable);
    assert_relative_eq!(t.alpha_tilde_min, t.lemma1.lambda2);
    // Remark 3: p too small makes λ1 ≥ 1, and no α ∈ (0, 1) can satisfy (32).
    let c3 = ContractionSettings { p: 1e-3, ..base };
    let t = theorem1(g, 50, 0.22, &c3);
    assert!(!t.remark3.pass && !t.condition1.pass && t.alpha_max <= 0.0);
    // Remark 5: p above p_min_for_alpha restores condition 1 for α = 0.997.
    let c4 = ContractionSettings { p: t.p_min_for_alpha * 1.01, ..c3 };
    assert!(theorem1(g, 50, 0.22, &c4).condition1.pass);
    let c5 = ContractionSettings { p: t.p_min_for_alpha * 0.99, ..c3 };
    assert!(!theorem1(g, 50, 0.22, &c5).condition1.pass);
}

#[test]
fn contraction_settings_are_validated() {
    let base = ContractionSettings::paper();
    for (c, field) in [
        (ContractionSettings { alpha: 1.0, ..base }, "contraction.alpha"),
        (ContractionSettings { alpha: 0.0, ..base }, "contraction.alpha"),
        (ContractionSettings { alpha_tilde: 0.0, ..base }, "contraction.alpha_tilde"),
        (ContractionSettings { p: -1.0, ..base }, "contraction.p"),
        (
            ContractionSettings { p_diag: [1e-5, 1e-5, -1.0, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5], ..base },
            "contraction.p_diag[2]",
        ),
    ] {
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains(field), "{e}");
    }
}

/// Runs a closed loop by hand and checks Lemma 1 (22) at every block end.
fn check_lemma1(
    path: &dyn Path,
    q_c: f64,
    q_theta: f64,
    v_max: f64,
    horizon: usize,
    offset: [f64; 2],
    steps: usize,
) -> Result<usize, String> {
    let plant = PlantParams::table_ii();
    let mut s = ControllerSettings::paper(q_c, q_theta, v_max);
    s.horizon = horizon;
    let c = ContractionSettings::paper();
    s.contraction = Some(c);
    let model = plant.discrete(Discretisation::Zoh);
    let g = g_assumption4(&plant, path, 32);
    let l1 = lemma1(g, horizon, v_max, &c);
    let mut ctrl = Controller::new(path, plant, Discretisation::Zoh, s).map_err(|e| e.to_string())?;
    let p0 = path.point(path.theta_start()).pos;
    let mut xi = plant.equilibrium(p0.x + offset[0], p0.y + offset[1]);
    let mut th = path.theta_start();
    ctrl.initialise(&xi, th);
    let mut pending: Option<(mpcc::qp::SocConstraint, f64)> = None;
    let mut checked = 0;
    for k in 0..steps {
        if k % horizon == 0 {
            if let Some((soc, v_ln)) = pending.take() {
                // the actual linearisation error of (21) at θ_{(l+1)N}, in the V-norm with θ = 0
                let lin = soc.xi_d + soc.grad_xi_d * (th - soc.theta_hat);
                let err = c.v_norm(&(xi_d(&plant, path, th) - lin), 0.0);
                let bound = l1.bound(v_ln);
                if err > bound * (1.0 + 1e-9) + 1e-15 {
                    return Err(format!("block ending at {k}: error {err:e} > bound {bound:e}"));
                }
                checked += 1;
            }
        }
        let out = ctrl.step(&xi, th);
        if k % horizon == 0 {
            pending = out.constraint.map(|soc| (soc, out.v_norm_block.unwrap_or(0.0)));
        }
        xi = model.step(&xi, &out.u);
        th += out.v;
        if th >= -1e-3 {
            break;
        }
    }
    Ok(checked)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, .. ProptestConfig::default() })]

    #[test]
    fn lemma_1_bounds_the_linearisation_error_on_random_runs(
        bend in -6.0f64..6.0, q_c in 1.0f64..1000.0, q_theta in 0.1f64..10.0, v_max in 0.05f64..0.3,
        ox in -0.5f64..0.5, oy in -0.5f64..0.5,
    ) {
        let w = [[0.0, 0.0], [8.0, bend], [14.0, -bend], [22.0, 0.5 * bend]];
        let path = QuinticSpline::through(&w, SplineOptions::default()).unwrap();
        let checked = check_lemma1(&path, q_c, q_theta, v_max, 20, [ox, oy], 400).map_err(TestCaseError::fail)?;
        prop_assert!(checked >= 1);
    }
}

#[test]
fn the_qcqp_20_is_solved_when_the_qp_violates_the_contraction() {
    // α̃ = 900 demands 9 mm of progress per block: more than the QP plans while accelerating
    // from rest, so the QCQP must act; each QCQP solution satisfies the linearised (20).
    let path = reference_path();
    let sim = SimulationSettings::nominal(Discretisation::Zoh);
    let mut s = settings_for(&TABLE_III[0], &ReproduceOptions::default());
    s.contraction = Some(ContractionSettings { alpha_tilde: 900.0, ..ContractionSettings::paper() });
    let mut ctrl = Controller::new(&path, sim.model, Discretisation::Zoh, s).unwrap();
    let model = sim.plant.discrete(Discretisation::Zoh);
    let p0 = path.point(path.theta_start()).pos;
    let mut xi = sim.model.equilibrium(p0.x, p0.y);
    let mut th = path.theta_start();
    ctrl.initialise(&xi, th);
    let mut qcqp = 0;
    for _ in 0..150 {
        let out = ctrl.step(&xi, th);
        if out.contraction == ContractionOutcome::QcqpSolved {
            qcqp += 1;
            let soc = out.constraint.unwrap();
            let sol = ctrl.last_solution().unwrap();
            let i = soc.stage - 1;
            // 1e-6 relative: the interior-point tolerance on a cone of this scale.
            assert!(
                soc.lhs(&sol.xi[i], sol.theta[i]) <= soc.rhs * (1.0 + 1e-6),
                "{} > {}",
                soc.lhs(&sol.xi[i], sol.theta[i]),
                soc.rhs
            );
        }
        xi = model.step(&xi, &out.u);
        th += out.v;
    }
    assert!(qcqp > 0, "the QCQP was never needed");
    eprintln!("QCQP solved on {qcqp} of 150 steps");
}

#[test]
fn remark_4_without_linearisation_error_any_alpha_in_0_1_works() {
    // G = 0 (a straight line): λ1 = λ2 = 0, so Theorem 1 reduces to α ∈ (0, 1), α̃ > 0.
    for (alpha, alpha_tilde) in [(0.5, 1e-6), (0.999_999, 1e-3), (1e-6, 100.0)] {
        let c = ContractionSettings { alpha, alpha_tilde, ..ContractionSettings::paper() };
        let t = theorem1(0.0, 50, 10.0, &c);
        assert!(t.stable, "α = {alpha}, α̃ = {alpha_tilde}");
        assert_eq!(t.lemma1.lambda1, 0.0);
    }
}
