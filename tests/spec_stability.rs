//! Spec tests for §III-B: (15)-(32), Assumptions 1-4, Lemma 1, Theorem 1, Remarks 1-5
//! (spec/s3b-stability.md).

use approx::assert_relative_eq;
use mpcc::contraction::*;
use mpcc::controller::*;
use mpcc::model::xy_table::{Discretisation, PlantParams};
use mpcc::model::Vector;
use mpcc::path::*;
use mpcc::reference::*;
use mpcc::simulation::*;
use mpcc::stability::*;
use proptest::prelude::*;

#[test]
fn xi_d_lies_on_the_equilibrium_manifold_assumption_1() {
    let plant = PlantParams::table_ii();
    let path = reference_path();
    let model = plant.model(Discretisation::Zoh);
    for th in [path.theta_start(), -80.0, -3.0, 0.0] {
        let xd = xi_d(&model, &path, th);
        // ξ_d(θ) is an equilibrium of (1) with u = 0 for every θ, in particular θ = 0.
        assert!((model.dynamics().step(&xd, &Vector::zeros(2)).unwrap() - &xd).norm() < 1e-10);
        assert_relative_eq!(xd[2], xd[0] / plant.tau, max_relative = 1e-15);
        assert_eq!([xd[3], xd[4], xd[6], xd[7]], [0.0; 4]);
    }
    assert!(model.equilibrium_residual(&path) < 1e-10);
    // ∇ξ_d matches central differences of ξ_d.
    let (th, h) = (-50.0, 1e-6);
    let fd = (xi_d(&model, &path, th + h) - xi_d(&model, &path, th - h)) / (2.0 * h);
    assert!((fd - grad_xi_d(&model, &path, th)).norm() < 1e-7);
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
    let a = Vector::from_element(8, 100.0);
    let b = Vector::from_element(8, 100.0);
    let lhs = c.v_norm(&(&a + &b), 0.0);
    assert!(lhs <= c.v_norm(&a, 0.0) + c.v_norm(&b, 0.0) + 1e-12);
    let lhs_p = c.v_norm_as_printed(&(&a + &b), 0.0);
    assert!(
        lhs_p > c.v_norm_as_printed(&a, 0.0) + c.v_norm_as_printed(&b, 0.0),
        "printed form obeys the triangle inequality?"
    );
    // and the √ form is what Lemma 1's √σmax bound needs: ‖ξ, 0‖_V ≤ √σmax ‖ξ‖.
    assert!(c.v_norm(&a, 0.0) <= c.sigma_max().sqrt() * a.norm() + 1e-15);
    assert_relative_eq!(c.v_norm(&Vector::zeros(8), -2.0), 200.0);
    // both forms by hand, P = 1e-5 I, p = 100: ξ̃ = 100·1 gives ξ̃ᵀPξ̃ = 8e4·1e-5 = 0.8
    assert_relative_eq!(c.v_norm_as_printed(&a, -2.0), 0.8 + 200.0, max_relative = 1e-15);
    assert_relative_eq!(c.v_norm(&a, -2.0), 0.8f64.sqrt() + 200.0, max_relative = 1e-15);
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
    assert_eq!(g_assumption4(&plant.model(Discretisation::Zoh), &line), 0.0);
    // arc of radius r: ‖½∇²ξ_d‖ = (1/2r) √(1 + 1/τ²) (x_d'' and ψ_d'' = x_d''/τ components).
    let r = 2.5;
    let arc = Arc::new([0.0, 0.0], r, 0.3, 2.0).unwrap();
    let exact = 0.5 / r * (1.0 + 1.0 / plant.tau.powi(2)).sqrt();
    // 1e-14: the same few operations in another order.
    assert_relative_eq!(g_assumption4(&plant.model(Discretisation::Zoh), &arc), exact, max_relative = 1e-14);
    // G bounds ½‖∇²ξ_d‖, which on an arc is that constant at every θ (and 0 on a line); 1e-12:
    // the second derivative of the arc-length parameterisation, evaluated through sin/cos
    let model = plant.model(Discretisation::Zoh);
    for f in [0.0, 0.3, 0.77, 1.0] {
        let th = arc.theta_start() * (1.0 - f);
        assert_eq!(hess_xi_d(&model, &arc, th).len(), 8);
        assert_relative_eq!(0.5 * hess_xi_d(&model, &arc, th).norm(), exact, max_relative = 1e-12);
        assert_eq!(hess_xi_d(&model, &line, line.theta_start() * (1.0 - f)).norm(), 0.0);
    }
}

/// max over [0, 1] of |c(t)|² for a vector cubic c given by its values at t = 0, 1/3, 2/3, 1, by an
/// independent route: Lagrange interpolation, then the real roots of the derivative of |c|² from
/// the eigenvalues of its companion matrix.
fn max_norm2_of_cubic(samples: &[nalgebra::Vector2<f64>; 4]) -> f64 {
    // power-basis coefficients of each component from the 4 samples (Vandermonde solve)
    let ts: [f64; 4] = [0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0];
    let v = nalgebra::Matrix4::from_fn(|i, j| ts[i].powi(j as i32));
    let inv = v.try_inverse().unwrap();
    let cx = inv * nalgebra::Vector4::from_fn(|i, _| samples[i].x);
    let cy = inv * nalgebra::Vector4::from_fn(|i, _| samples[i].y);
    let mut g = [0.0; 7];
    for i in 0..4 {
        for j in 0..4 {
            g[i + j] += cx[i] * cx[j] + cy[i] * cy[j];
        }
    }
    let eval = |t: f64| g.iter().rev().fold(0.0, |acc, c| acc * t + c);
    let d: Vec<f64> = (1..7).map(|k| k as f64 * g[k]).collect(); // g' (degree 5)
    let mut best = eval(0.0).max(eval(1.0));
    let lead = d[5];
    if lead.abs() > 1e-300 {
        let comp = nalgebra::DMatrix::from_fn(5, 5, |i, j| {
            if i == 0 {
                -d[4 - j] / lead
            } else if j + 1 == i {
                1.0
            } else {
                0.0
            }
        });
        for z in comp.complex_eigenvalues().iter() {
            if z.im.abs() < 1e-7 && (0.0..=1.0).contains(&z.re) {
                best = best.max(eval(z.re));
            }
        }
    }
    best
}

#[test]
fn g_of_assumption_4_is_a_tight_upper_bound_on_splines_by_an_independent_computation() {
    let plant = PlantParams::table_ii();
    let eta = (1.0 + 1.0 / plant.tau.powi(2)).sqrt();
    for w in [
        reference_waypoints(),
        vec![[0.0, 0.0], [8.0, 5.0], [14.0, -5.0], [22.0, 2.5]],
        vec![[0.0, 0.0], [1.0, 3.0], [-2.0, 1.0], [0.5, -1.0]],
    ] {
        let path = QuinticSpline::through(&w, SplineOptions::default()).unwrap();
        let bps = path.breakpoints();
        let mut exact: f64 = 0.0;
        for k in bps.windows(2) {
            // ∇²p is one cubic between knots; sample it strictly inside the piece
            let at = |f: f64| path.point(k[0] + (k[1] - k[0]) * (1e-9 + f * (1.0 - 2e-9))).d2;
            exact = exact.max(max_norm2_of_cubic(&[at(0.0), at(1.0 / 3.0), at(2.0 / 3.0), at(1.0)]));
        }
        let exact = 0.5 * eta * exact.sqrt();
        let g = g_assumption4(&plant.model(Discretisation::Zoh), &path);
        // Upper bound, and tight: the certified bound is within 1e-9 relative of the maximum (the
        // bound's tolerance is 1e-10 of the coefficients' size; the independent route's root and
        // interpolation errors are ~1e-10).
        assert!(g >= exact * (1.0 - 1e-10), "G = {g} below the maximum {exact}");
        assert!(g <= exact * (1.0 + 1e-8), "G = {g} loose against {exact}");
    }
}

#[test]
fn g_is_infinite_for_a_path_without_a_bound_and_a_cusp_is_rejected() {
    // A path type that does not bound its second derivative: G = ∞ and Theorem 1 fails.
    #[derive(Debug)]
    struct Unknown;
    impl Path for Unknown {
        fn theta_start(&self) -> f64 {
            -1.0
        }
        fn point(&self, theta: f64) -> PathPoint {
            let z = nalgebra::Vector2::zeros();
            PathPoint::new(theta, z, nalgebra::Vector2::new(1.0, 0.0), z, 0.0)
        }
    }
    let plant = PlantParams::table_ii();
    assert_eq!(g_assumption4(&plant.model(Discretisation::Zoh), &Unknown), f64::INFINITY);
    let t = theorem1(f64::INFINITY, 50, 0.22, &ContractionSettings::paper());
    assert!(!t.stable && !t.condition1.pass && !t.condition2.pass);
    let a = audit(&plant.model(Discretisation::Zoh), &Unknown, 50, 0.22, &ContractionSettings::paper()).unwrap();
    assert!(!a.pass && !a.assumption4.pass);
    // The cusp of the issue: the spline through it has no arc-length parameterisation.
    let e = QuinticSpline::through(&[[0.0, 0.0], [10.0, 0.0], [0.0, 0.0]], SplineOptions::default()).unwrap_err();
    assert!(e.to_string().contains("path.waypoints[0..=1]") && e.to_string().contains("cusp"), "{e}");
}

#[test]
fn theorem_1_holds_for_the_paper_parameters_on_the_reference_contour() {
    let plant = PlantParams::table_ii();
    let c = ContractionSettings::paper();
    let g = g_assumption4(&plant.model(Discretisation::Zoh), &reference_path());
    let t = theorem1(g, 50, REFERENCE_V_MAX, &c);
    assert!(t.stable && t.condition1.pass && t.condition2.pass && t.remark3.pass, "{t:?}");
    // λ1 = √σ G N v / p and λ2 = √σ G N² v², recomputed by hand.
    let s = 1e-5f64.sqrt();
    assert_relative_eq!(t.lemma1.lambda1, s * g * 50.0 * REFERENCE_V_MAX / 100.0, max_relative = 1e-14);
    assert_relative_eq!(t.lemma1.lambda2, s * g * 2500.0 * REFERENCE_V_MAX.powi(2), max_relative = 1e-14);
    assert_relative_eq!(t.condition1.margin, 1.0 - 0.997 - t.lemma1.lambda1, max_relative = 1e-12);
    // What α = 0.997, α̃ = 4.138 imply (spec/s3b-stability.md): G v_max < 1.897, G v_max² < 0.5234.
    let (gv, gv2) = implied_path_limits(50, &c);
    assert_relative_eq!(gv, 0.003 * 100.0 / (s * 50.0), max_relative = 1e-12);
    assert_relative_eq!(gv2, 4.138 / (s * 2500.0), max_relative = 1e-12);
    assert!((gv - 1.897).abs() < 1e-3 && (gv2 - 0.5234).abs() < 1e-4);
}

/// Spec map: Remark 3 and Remark 5: each condition of Theorem 1 can fail on its own.
#[test]
fn each_condition_of_theorem_1_can_fail() {
    let g = 1.0;
    let base = ContractionSettings::paper();
    // condition 1 / (32): α + λ1 ≥ 1 — but the printed "α − λ1 < 1" still passes (errata E4).
    let c1 = ContractionSettings { alpha: 0.9999, ..base.clone() };
    let t = theorem1(g, 50, 0.22, &c1);
    assert!(!t.condition1.pass && t.condition1_as_printed.pass && !t.stable);
    assert!(t.condition1.margin < 0.0);
    // condition 2 / (28): α̃ ≤ λ2
    let c2 = ContractionSettings { alpha_tilde: 0.1, ..base.clone() };
    let t = theorem1(g, 50, 0.22, &c2);
    assert!(!t.condition2.pass && t.condition1.pass && !t.stable);
    assert_relative_eq!(t.alpha_tilde_min, t.lemma1.lambda2);
    // Remark 3: p too small makes λ1 ≥ 1, and no α ∈ (0, 1) can satisfy (32).
    let c3 = ContractionSettings { p: 1e-3, ..base.clone() };
    let t = theorem1(g, 50, 0.22, &c3);
    assert!(!t.remark3.pass && !t.condition1.pass && t.alpha_max <= 0.0);
    // Remark 5: p above p_min_for_alpha restores condition 1 for α = 0.997.
    let c4 = ContractionSettings { p: t.p_min_for_alpha * 1.01, ..c3.clone() };
    assert!(theorem1(g, 50, 0.22, &c4).condition1.pass);
    let c5 = ContractionSettings { p: t.p_min_for_alpha * 0.99, ..c3.clone() };
    assert!(!theorem1(g, 50, 0.22, &c5).condition1.pass);
}

/// Spec map: Theorem 1: its conditions are strict inequalities, checked at their boundaries.
#[test]
fn theorem_1_conditions_are_strict_and_lemma_1_is_exact_on_dyadic_numbers() {
    // P = I, G = 2, N = 3, v_max = 0.5, p = 6: √σ G N v = 3, so λ1 = 3/6 = 0.5 and
    // λ2 = 2·9·0.25 = 4.5, every operation exact in binary floating point (hand-derived).
    let c = |alpha: f64, alpha_tilde: f64, p: f64| ContractionSettings {
        p_diag: Some(vec![1.0; 8]),
        p,
        alpha,
        alpha_tilde,
        ..ContractionSettings::paper()
    };
    let l = lemma1(2.0, 3, 0.5, &c(0.25, 5.0, 6.0));
    assert_eq!((l.g, l.lambda1, l.lambda2), (2.0, 0.5, 4.5));
    // (22): min{λ1 V, λ2} on either side of V = λ2/λ1 = 9
    assert_eq!((l.bound(2.0), l.bound(8.0), l.bound(9.0), l.bound(100.0)), (1.0, 4.0, 4.5, 4.5));
    // (24), (25): N v min{N v, |θ|} = 1.5 min{1.5, |θ|}, times √σ G = 2 for (25)
    assert_eq!((theta_deviation_bound_24(3, 0.5, -1.0), theta_deviation_bound_24(3, 0.5, -4.0)), (1.5, 2.25));
    assert_eq!(l.bound_25(&c(0.25, 5.0, 6.0), 3, 0.5, -1.0), 3.0);
    // condition 1 / (32) at equality α + λ1 = 1 fails; a hair inside passes
    let t = theorem1(2.0, 3, 0.5, &c(0.5, 5.0, 6.0));
    assert_eq!((t.condition1.value, t.condition1.margin, t.condition1.pass, t.stable), (1.0, 0.0, false, false));
    assert_eq!((t.alpha_max, t.alpha_tilde_min), (0.5, 4.5));
    // p_min for α = 0.5 is exactly the p = 6 that puts condition 1 on its boundary: 3 / (1 − α)
    assert_eq!(t.p_min_for_alpha, 6.0);
    assert_eq!(theorem1(2.0, 3, 0.5, &c(0.75, 5.0, 6.0)).p_min_for_alpha, 12.0);
    let inside = theorem1(2.0, 3, 0.5, &c(0.5 - 2f64.powi(-30), 5.0, 6.0));
    assert!(inside.condition1.pass && inside.stable && inside.condition1.margin > 0.0);
    // condition 2 / (28) at equality α̃ = λ2 fails; a hair above passes
    let t = theorem1(2.0, 3, 0.5, &c(0.25, 4.5, 6.0));
    assert_eq!((t.condition2.margin, t.condition2.pass, t.stable), (0.0, false, false));
    assert!(theorem1(2.0, 3, 0.5, &c(0.25, 4.5 + 2f64.powi(-30), 6.0)).condition2.pass);
    // Remark 3 at equality λ1 = 1 (p = 3) fails
    let t = theorem1(2.0, 3, 0.5, &c(0.25, 5.0, 3.0));
    assert_eq!((t.remark3.value, t.remark3.pass, t.alpha_max), (1.0, false, 0.0));
    // α = 0 satisfies both inequalities yet is outside Theorem 1's α ∈ (0, 1)
    let t = theorem1(2.0, 3, 0.5, &c(0.0, 5.0, 6.0));
    assert!(t.condition1.pass && t.condition2.pass && !t.stable);
    // and an unbounded G (Assumption 4 fails) is never stable
    assert!(!theorem1(f64::INFINITY, 3, 0.5, &c(0.25, 5.0, 6.0)).stable);
}

#[test]
fn contraction_settings_are_validated() {
    let base = ContractionSettings::paper();
    for (c, field) in [
        (ContractionSettings { alpha: 1.0, ..base.clone() }, "contraction.alpha"),
        (ContractionSettings { alpha: 0.0, ..base.clone() }, "contraction.alpha"),
        (ContractionSettings { alpha_tilde: 0.0, ..base.clone() }, "contraction.alpha_tilde"),
        (ContractionSettings { p: -1.0, ..base.clone() }, "contraction.p"),
        (
            ContractionSettings { p_diag: Some(vec![1e-5, 1e-5, -1.0, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5]), ..base.clone() },
            "contraction.p_diag[2]",
        ),
    ] {
        let e = c.validate(8).unwrap_err().to_string();
        assert!(e.contains(field), "{e}");
    }
}

/// Runs a closed loop and checks Lemma 1 (22) at every block end.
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
    let model = plant.model(Discretisation::Zoh);
    let mut s = ControllerSettings::paper(q_c, q_theta, v_max);
    s.horizon = horizon;
    let c = ContractionSettings::paper();
    s.contraction = Some(c.clone());
    let g = g_assumption4(&model, path);
    let l1 = lemma1(g, horizon, v_max, &c);
    let ctrl = Controller::new(path, model.clone(), s).map_err(|e| e.to_string())?;
    let p0 = path.point(path.theta_start()).pos;
    let xi = plant.equilibrium(p0.x + offset[0], p0.y + offset[1]);
    let options = RunOptions { max_steps: Some(steps), ..RunOptions::default() };
    let run =
        ClosedLoop::new(ctrl, Plant::nominal(&model), options, xi, path.theta_start()).map_err(|e| e.to_string())?;
    let blocks = run.run().blocks;
    let mut checked = 0;
    for w in blocks.windows(2) {
        // the actual linearisation error of (21) at θ_{(l+1)N}, in the V-norm with θ = 0
        let err = linearisation_error_21(&c, &model, path, w[0].theta_hat_end, w[1].theta);
        let bound = l1.bound(w[0].v_norm);
        if err > bound * (1.0 + 1e-9) + 1e-15 {
            return Err(format!("block ending at {}: error {err:e} > bound {bound:e}", w[1].k));
        }
        checked += 1;
    }
    Ok(checked)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, .. ProptestConfig::default() })]

    /// Spec map: Lemma 1, (21) and (23): the bound holds for the linearisation error on random runs.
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
    let mut sim = SimulationSettings::nominal(Discretisation::Zoh);
    sim.max_steps = Some(150);
    let mut s = settings_for(&TABLE_III[0], &ReproduceOptions::default());
    s.contraction = Some(ContractionSettings { alpha_tilde: 900.0, ..ContractionSettings::paper() });
    let (xi, th) = rest_at_start(&path, &sim.controller_model());
    let mut run = closed_loop(&path, &sim, &s, xi, th).unwrap();
    let mut qcqp = 0;
    while let Some(step) = run.advance() {
        if step.output.is_some_and(|o| o.contraction == ContractionOutcome::QcqpSolved) {
            qcqp += 1;
            let soc = step.controller.last_constraint().unwrap();
            let sol = step.controller.last_solution().unwrap();
            let i = soc.stage - 1;
            // 1e-9 relative: the QCQP is accepted at KKT residuals ≤ 1e-9 (ACCEPT_KKT), whose
            // primal part bounds the cone's violation relative to the data's scale.
            assert!(
                soc.lhs(&sol.xi[i], sol.theta[i]) <= soc.rhs * (1.0 + 1e-9),
                "{} > {}",
                soc.lhs(&sol.xi[i], sol.theta[i]),
                soc.rhs
            );
        }
    }
    assert!(qcqp > 0, "the QCQP was never needed");
    eprintln!("QCQP solved on {qcqp} of 150 steps");
}

/// Spec map: Remark 4: with no linearisation error, any α in (0, 1) gives the contraction (19).
#[test]
fn remark_4_without_linearisation_error_any_alpha_in_0_1_works() {
    // G = 0 (a straight line): λ1 = λ2 = 0, so Theorem 1 reduces to α ∈ (0, 1), α̃ > 0 ...
    let plant = PlantParams::table_ii();
    let model = plant.model(Discretisation::Zoh);
    let line = Line::new([1.0, -2.0], [17.0, 10.0]).unwrap();
    let arc = Arc::new([1.0, -2.0], 8.0, 0.2, 2.2).unwrap();
    assert_eq!(g_assumption4(&model, &line), 0.0);
    for (alpha, alpha_tilde) in [(0.5, 1e-6), (0.999_999, 1e-3), (1e-6, 10.0)] {
        let c = ContractionSettings { alpha, alpha_tilde, ..ContractionSettings::paper() };
        assert!(theorem1(0.0, 50, 10.0, &c).stable, "α = {alpha}, α̃ = {alpha_tilde}");
        assert!(!theorem1(g_assumption4(&model, &arc), 50, 10.0, &c).stable, "an arc needs more");
    }
    // ... because (21) is then exact, so the constraint (20) the QCQP enforces is (19) itself: its
    // left side at any (ξ, θ) is ‖ξ − ξ_d(θ), θ‖_V, whatever θ̂. On an arc it is not.
    let c = ContractionSettings { p_diag: Some(vec![1.0; 8]), ..ContractionSettings::paper() };
    let xi = plant.equilibrium(4.0, 3.0) + Vector::from_fn(8, |i, _| 0.1 * i as f64);
    for (path, straight) in [(&line as &dyn Path, true), (&arc, false)] {
        let ts = path.theta_start();
        let soc = c.linearise(&model, path, 50, 0, 0.6 * ts, 1.0);
        assert_eq!(soc.stage, 50);
        // at k = lN + m the constraint binds the prediction of time (l+1)N: stage N − m
        assert_eq!(c.linearise(&model, path, 50, 7, 0.6 * ts, 1.0).stage, 43);
        for theta in [ts, 0.3 * ts, 0.0] {
            let exact = c.v_norm(&xi_tilde(&model, path, &xi, theta), theta);
            let gap = (soc.lhs(&xi, theta) - exact).abs();
            if straight {
                // 1e-12 of V: ξ_d is linear in θ, and the two sides differ by rounding only
                assert!(gap <= 1e-12 * exact, "line, θ = {theta}: {gap:e}");
            } else if theta != 0.6 * ts {
                // the arc's error of (21), 0.1-4 mm here, far above rounding
                assert!(gap > 1e-3, "arc, θ = {theta}: {gap:e}");
            }
        }
    }
}

/// `Qᵀ D Q`, 8×8: Q the product of the Givens rotations of states (i, i+1) by `angle(i)` (so it
/// mixes every pair of states), D = diag(`eigenvalue(i)`).
fn rotated_spd(angle: impl Fn(usize) -> f64, eigenvalue: impl Fn(usize) -> f64) -> mpcc::model::Matrix {
    let mut q = nalgebra::SMatrix::<f64, 8, 8>::identity();
    for i in 0..7 {
        let (s, c) = angle(i).sin_cos();
        let mut g = nalgebra::SMatrix::<f64, 8, 8>::identity();
        g[(i, i)] = c;
        g[(i + 1, i + 1)] = c;
        g[(i, i + 1)] = -s;
        g[(i + 1, i)] = s;
        q = g * q;
    }
    let d = nalgebra::SMatrix::<f64, 8, 8>::from_diagonal(&nalgebra::SVector::<f64, 8>::from_fn(|i, _| eigenvalue(i)));
    mpcc::model::Matrix::from_column_slice(8, 8, (q.transpose() * d * q).as_slice())
}

#[test]
fn p_of_18_may_be_any_symmetric_positive_definite_matrix() {
    // P = Qᵀ D Q with a rotation Q mixing every pair of states and D = diag(1..8)·1e-3.
    let p = rotated_spd(|i| 0.3 * (i + 1) as f64, |i| 1e-3 * (i + 1) as f64);
    let c = ContractionSettings::paper().with_p_matrix(&p);
    c.validate(8).unwrap();
    // σmax is the largest eigenvalue (8e-3), not the largest entry or diagonal element
    assert_relative_eq!(c.sigma_max(), 8e-3, max_relative = 1e-12);
    assert!(p.diagonal().max() < 7.9e-3);
    // P = LᵀL, and the V-norm (18) is √(ξ̃ᵀPξ̃) + p|θ| (errata E5)
    let l = c.chol_upper();
    assert_relative_eq!(l.transpose() * l, p, max_relative = 1e-12, epsilon = 1e-15);
    let xi = Vector::from_fn(8, |i, _| (i as f64 - 3.5) * 7.0);
    assert_relative_eq!(c.v_norm(&xi, -2.0), xi.dot(&(&p * &xi)).sqrt() + 200.0, max_relative = 1e-13);
    // the diagonal shorthand and the full form agree
    let diag = ContractionSettings { p_diag: Some(vec![2e-3; 8]), ..ContractionSettings::paper() };
    let full = ContractionSettings::paper().with_p_matrix(&(mpcc::model::Matrix::identity(8, 8) * 2e-3));
    assert_relative_eq!(diag.v_norm(&xi, -1.0), full.v_norm(&xi, -1.0), max_relative = 1e-14);
    assert_eq!(diag.sigma_max(), full.sigma_max());
    // rejected: asymmetric, indefinite, both forms, neither
    let mut asym = p.clone();
    asym[(0, 5)] += 1e-6;
    let e = ContractionSettings::paper().with_p_matrix(&asym).validate(8).unwrap_err().to_string();
    assert!(e.contains("contraction.p_matrix[5][0]") && e.contains("symmetric"), "{e}");
    let mut indef = p.clone();
    indef[(3, 3)] = -1e-3;
    let e = ContractionSettings::paper().with_p_matrix(&indef).validate(8).unwrap_err().to_string();
    assert!(e.contains("contraction.p_matrix") && e.contains("positive definite"), "{e}");
    // definite at the rounding's edge: [[1, 1], [1, 1 + 2⁻⁵²]] (smallest eigenvalue 1.1e-16) is
    // accepted; with 2⁻⁵³ the corner rounds to 1, P is singular, and the refusal names its
    // smallest eigenvalue, 0
    let edge = |e: f64| mpcc::model::Matrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0 + e]);
    let at = |e: f64| ContractionSettings::paper().with_p_matrix(&edge(e)).validate(2);
    at(2f64.powi(-52)).unwrap();
    let e = at(2f64.powi(-53)).unwrap_err().to_string();
    assert!(e.contains("contraction.p_matrix") && e.contains("smallest eigenvalue 0e0"), "{e}");
    let both = ContractionSettings { p_matrix: c.p_matrix.clone(), ..ContractionSettings::paper() };
    assert!(both.validate(8).unwrap_err().to_string().contains("exactly one"));
    let neither = ContractionSettings { p_diag: None, ..ContractionSettings::paper() };
    assert!(neither.validate(8).unwrap_err().to_string().contains("exactly one"));
    let short = ContractionSettings { p_diag: Some(vec![1.0; 7]), ..ContractionSettings::paper() };
    assert!(short.validate(8).unwrap_err().to_string().contains("8 entries"));
    // P in full must be n × n: a missing row and a short row are both refused, naming the shape
    let mut rows: Vec<Vec<f64>> = (0..8).map(|i| (0..8).map(|j| if i == j { 1e-3 } else { 0.0 }).collect()).collect();
    let square = ContractionSettings { p_diag: None, p_matrix: Some(rows.clone()), ..ContractionSettings::paper() };
    assert!(square.validate(8).is_ok());
    rows[3].pop();
    let ragged = ContractionSettings { p_matrix: Some(rows.clone()), ..square.clone() };
    let e = ragged.validate(8).unwrap_err().to_string();
    assert!(e.contains("contraction.p_matrix") && e.contains("8 rows of 8"), "{e}");
    rows.remove(3);
    let e = ContractionSettings { p_matrix: Some(rows), ..square.clone() }.validate(8).unwrap_err().to_string();
    assert!(e.contains("8 rows of 8"), "{e}");
    // symmetric to 1e-12 of P's largest entry: 1e-16 off on |P| = 1e-3 (1e-13 of it) passes,
    // 1e-14 (1e-11) does not; the zero matrix is symmetric and refused as not positive definite
    let skew = |d: f64| {
        let mut m = square.p_matrix.clone().unwrap();
        m[5][2] = d;
        ContractionSettings { p_matrix: Some(m), ..square.clone() }.validate(8).err().map(|e| e.to_string())
    };
    assert_eq!(skew(1e-16), None);
    assert!(skew(1e-14).unwrap().contains("contraction.p_matrix[5][2]"));
    let zero = ContractionSettings { p_matrix: Some(vec![vec![0.0; 8]; 8]), ..square.clone() };
    assert!(zero.validate(8).unwrap_err().to_string().contains("positive definite"));
    // with_p_diag replaces either form by the diagonal one
    let back = square.with_p_diag(&[2e-3; 8]);
    assert_eq!((back.p_diag, back.p_matrix), (Some(vec![2e-3; 8]), None));
    let again = ContractionSettings::paper().with_p_diag(&[3e-3; 8]);
    assert_eq!((again.p_diag.as_deref(), again.p_matrix.is_none()), (Some(&[3e-3; 8][..]), true));
}

/// The half circle of issue 11 (Euler model and plant), where (20) binds with P = 9 I.
fn half_circle_settings(alpha_tilde: f64) -> (Arc, SimulationSettings, ControllerSettings) {
    let path = Arc::new([0.0, 50.0], 50.0, -std::f64::consts::FRAC_PI_2, std::f64::consts::PI).unwrap();
    let sim = SimulationSettings::nominal(Discretisation::Euler);
    let mut s = ControllerSettings::paper(10.0, 10.0, 0.5);
    s.contraction =
        Some(ContractionSettings { p_diag: Some(vec![9.0; 8]), alpha_tilde, ..ContractionSettings::paper() });
    (path, sim, s)
}

/// Clarabel, except that the problems `fail_qp` / `fail_qcqp` select are reported as failed.
struct Failing {
    inner: mpcc::qp::ClarabelBackend,
    fail_qp: bool,
    fail_qcqp: bool,
}

impl mpcc::qp::QpBackend for Failing {
    fn name(&self) -> &'static str {
        "failing"
    }
    fn solve(&mut self, p: &mpcc::qp::MpcProblem) -> mpcc::qp::QpSolution {
        let mut s = self.inner.solve(p);
        if (p.contraction.is_some() && self.fail_qcqp) || (p.contraction.is_none() && self.fail_qp) {
            s.status = mpcc::qp::QpStatus::NumericalError;
        }
        s
    }
}

#[test]
fn step_4_reports_a_failed_qp_a_failed_qcqp_and_an_infeasible_qcqp_and_applies_the_fallbacks() {
    use mpcc::qp::{ClarabelBackend, QpBackend, QpStatus};
    let (path, sim, s) = half_circle_settings(4.138);
    let (xi, th) = rest_at_start(&path, &sim.controller_model());
    let failing = |fail_qp, fail_qcqp| {
        let inner = ClarabelBackend::new(s.solver);
        let c = Controller::new(&path, sim.controller_model(), s.clone()).unwrap();
        c.with_backend(Box::new(Failing { inner, fail_qp, fail_qcqp }))
    };
    // The QP fails: (20) cannot be checked, the fallback plan is applied (bug 2: this was logged
    // as satisfied by the QP).
    let mut c = failing(true, false);
    c.initialise(&xi, th).unwrap();
    let out = c.step(&xi, th).unwrap();
    assert_eq!((out.contraction, out.fallback), (ContractionOutcome::QpFailed, true));
    // The QCQP fails on its first (binding) step: the QP's solution is applied, and the outcome says so.
    let mut c = failing(false, true);
    c.initialise(&xi, th).unwrap();
    let problem = c.problem(&xi, th, c.warm_start()).unwrap();
    let qp = ClarabelBackend::new(s.solver).solve(&problem);
    let out = c.step(&xi, th).unwrap();
    assert_eq!((out.contraction, out.fallback), (ContractionOutcome::QcqpFailed, false));
    assert_eq!(out.u, qp.plan.u[0]);
    // A QCQP that is truly infeasible: α̃ = 15 000 asks V to fall from p|θs| = 15 708 to 708 within
    // one block, i.e. 150 mm of progress where N v_max = 25 mm is possible. Clarabel's certificate
    // passes the independent Farkas check, and the QP's solution is applied.
    let (path, sim, s) = half_circle_settings(15_000.0);
    let mut c = Controller::new(&path, sim.controller_model(), s.clone()).unwrap();
    c.initialise(&xi, th).unwrap();
    let mut problem = c.problem(&xi, th, c.warm_start()).unwrap();
    let qp = ClarabelBackend::new(s.solver).solve(&problem);
    problem.contraction = c.contraction_constraint(&xi, th);
    let qcqp = ClarabelBackend::new(s.solver).solve(&problem);
    assert_eq!(qcqp.status, QpStatus::Infeasible);
    let out = c.step(&xi, th).unwrap();
    assert_eq!((out.contraction, out.fallback), (ContractionOutcome::Infeasible, false));
    assert_eq!(out.u, qp.plan.u[0]);
    // and the run counts every such step
    let mut short = sim.clone();
    short.max_steps = Some(60);
    let r = simulate(&path, &short, &s).unwrap();
    assert!(r.summary.qcqp_infeasible >= 1 && r.summary.qcqp_failures == 0, "{}", r.summary.qcqp_counts());
    assert_eq!(
        r.summary.qcqp_infeasible,
        r.log.iter().filter(|l| l.contraction == ContractionOutcome::Infeasible).count()
    );
}

#[test]
fn a_farkas_certificate_is_checked_independently_of_the_solver() {
    use mpcc::qp::kkt::farkas_certificate;
    let (path, sim, s) = half_circle_settings(15_000.0);
    let (xi, th) = rest_at_start(&path, &sim.controller_model());
    let mut c = Controller::new(&path, sim.controller_model(), s.clone()).unwrap();
    c.initialise(&xi, th).unwrap();
    let mut problem = c.problem(&xi, th, c.warm_start()).unwrap();
    problem.contraction = c.contraction_constraint(&xi, th);
    let qp = problem.to_sparse();
    let hold = problem.hold_rollout();
    let shifted = qp.shifted(&hold);
    let bounds: Vec<(f64, f64)> = problem.variable_box().iter().zip(&hold).map(|(&(l, h), x)| (l - x, h - x)).collect();
    let r = mpcc::qp::clarabel_backend::solve_conic(&shifted, &s.solver);
    assert_eq!(r.status, mpcc::qp::QpStatus::Infeasible);
    let cert = farkas_certificate(&shifted, &r.z, &bounds).expect("Clarabel's certificate");
    assert!(cert.margin > 0.5, "{cert:?}");
    // not a certificate: the cone's multipliers removed, or the dynamics' ones halved
    let n_soc = 9;
    let mut z = r.z.clone();
    let m = z.len();
    z[m - n_soc..].iter_mut().for_each(|v| *v = 0.0);
    assert!(farkas_certificate(&shifted, &z, &bounds).is_none());
    let mut z = r.z.clone();
    z[..(8 + 1) * 50].iter_mut().for_each(|v| *v *= 0.5);
    assert!(farkas_certificate(&shifted, &z, &bounds).is_none());
    // and the box matters: over a box 1e6 times larger the same z proves nothing
    let wide: Vec<(f64, f64)> = bounds.iter().map(|&(l, h)| (l * 1e6 - 1e6, h * 1e6 + 1e6)).collect();
    assert!(farkas_certificate(&shifted, &r.z, &wide).is_none());
}

#[test]
fn linearisation_21_is_about_the_warm_start_end_and_constant_over_a_block() {
    let (path, mut sim, s) = half_circle_settings(4.138);
    let c = s.contraction.clone().unwrap();
    let n = s.horizon;
    sim.max_steps = Some(n + 3);
    let model = sim.controller_model();
    let (xi0, th0) = rest_at_start(&path, &model);
    let mut run = closed_loop(&path, &sim, &s, xi0, th0).unwrap();
    let mut first: Option<mpcc::qp::SocConstraint> = None;
    while run.has_next_step() {
        let k = run.k();
        let (_, m) = block_index(k, n);
        let (xi, th) = (run.state().0.clone(), run.state().1);
        let warm = run.controller().warm_start().clone();
        // what step() will impose, asked before it runs (bug 3: at k = lN this was the last block's)
        let announced = run.controller().contraction_constraint(&xi, th).unwrap();
        let step = run.advance().unwrap();
        let soc = step.controller.last_constraint().unwrap().clone();
        assert_eq!(announced, soc, "k = {k}");
        assert_eq!(soc.stage, n - m, "k = {k}: binds stage N − m");
        if m == 0 {
            // (21) about θ̂*_{(l+1)N,lN} = θ_{lN} + Σ_{i<N} v̂_i: the last state of the rollout of the
            // N warm-start inputs, i.e. time lN + N (errata E8), not θ̂*_{lN+N−1}
            let (_, thetas) = mpcc::ltv::rollout(model.dynamics(), &xi, th, &warm);
            // 1e-15: the same sum in another order
            assert_relative_eq!(soc.theta_hat, thetas[n - 1], max_relative = 1e-15);
            assert_relative_eq!(soc.theta_hat, th + warm.v.iter().sum::<f64>(), max_relative = 1e-15);
            if k == 0 {
                // after Procedure 1 the last warm-start speed is not zero: the readings differ
                assert!((soc.theta_hat - thetas[n - 2]).abs() > 1e-6, "{} vs {}", soc.theta_hat, thetas[n - 2]);
            }
            assert_eq!(soc.xi_d, xi_d(&model, &path, soc.theta_hat));
            assert_eq!(soc.grad_xi_d, grad_xi_d(&model, &path, soc.theta_hat));
            assert_eq!(soc.rhs, c.bound(c.v_norm(&xi_tilde(&model, &path, &xi, th), th)));
            first = Some(soc);
        } else {
            // constant over the block: only the binding stage moves
            let f = first.clone().unwrap();
            assert_eq!(
                (soc.theta_hat, soc.rhs, &soc.xi_d, &soc.grad_xi_d),
                (f.theta_hat, f.rhs, &f.xi_d, &f.grad_xi_d)
            );
        }
    }
    assert!(first.is_some_and(|f| f.stage == n), "the second block was reached");
}

#[test]
fn lemma_1_is_nearly_attained_when_the_plan_predicted_no_progress_on_an_arc() {
    // θ̂ = θ_{lN} (v̂ = 0) and θ_{(l+1)N} = θ_{lN} + N v_max on an arc of radius r: the error of
    // (21) is √σ √(1 + 1/τ²) r |e^{iΔ/r} − 1 − iΔ/r| with Δ = N v_max, which tends to
    // √σ G Δ² = λ2 as Δ/r → 0 (relative gap ≈ Δ²/(12 r²)). So the bound is nearly attained and a G
    // half as large would be violated.
    let plant = PlantParams::table_ii();
    for (r, n, v, sigma) in [(50.0, 50, 0.1, 9.0), (200.0, 20, 0.5, 1e-5), (20.0, 10, 0.05, 1.0)] {
        let arc = Arc::new([3.0, -1.0], r, 0.7, 2.5).unwrap();
        let c = ContractionSettings { p_diag: Some(vec![sigma; 8]), ..ContractionSettings::paper() };
        let model = plant.model(Discretisation::Zoh);
        let g = g_assumption4(&plant.model(Discretisation::Zoh), &arc);
        let l1 = lemma1(g, n, v, &c);
        let dtheta = n as f64 * v;
        let theta_ln = arc.theta_start() + 1.0;
        let err = linearisation_error_21(&c, &model, &arc, theta_ln, theta_ln + dtheta);
        // ‖ξ̃_{lN}, θ_{lN}‖_V ≥ p|θ_{lN}| puts (22) in its λ2 branch here
        let v_ln = c.p * theta_ln.abs();
        let bound = l1.bound(v_ln);
        assert_eq!(bound, l1.lambda2);
        let b25 = l1.bound_25(&c, n, v, theta_ln);
        assert!(err <= b25 && b25 <= bound * (1.0 + 1e-15), "{err} {b25} {bound}");
        let ratio = err / bound;
        let x = dtheta / r;
        assert!(ratio >= 1.0 - x * x / 6.0 && ratio <= 1.0, "r = {r}: error/bound = {ratio}");
        let half = lemma1(0.5 * g, n, v, &c);
        assert!(err > half.bound(v_ln), "a G half as large would not bound it");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, .. ProptestConfig::default() })]

    #[test]
    fn lemma_1_24_25_bound_every_linearisation_error_in_a_block(
        bend in -6.0f64..6.0, frac in 0.0f64..1.0, a in 0.0f64..1.0, b in 0.0f64..1.0,
        n in 5usize..60, v in 0.01f64..0.5, sigma in 1e-6f64..10.0, p in 1.0f64..1e3,
    ) {
        // any θ̂, θ the block can produce: both in [θ_{lN}, min(θ_{lN} + N v_max, 0)]
        let w = [[0.0, 0.0], [8.0, bend], [14.0, -bend], [22.0, 0.5 * bend]];
        let path = QuinticSpline::through(&w, SplineOptions::default()).unwrap();
        let plant = PlantParams::table_ii();
        let c = ContractionSettings { p_diag: Some(vec![sigma; 8]), p, ..ContractionSettings::paper() };
        let model = plant.model(Discretisation::Zoh);
        let theta_ln = path.theta_start() * (1.0 - frac);
        let end = (theta_ln + n as f64 * v).min(0.0);
        let (theta_hat, theta) = (theta_ln + a * (end - theta_ln), theta_ln + b * (end - theta_ln));
        prop_assert!((theta - theta_hat).powi(2) <= theta_deviation_bound_24(n, v, theta_ln) * (1.0 + 1e-12));
        let l1 = lemma1(g_assumption4(&plant.model(Discretisation::Zoh), &path), n, v, &c);
        let err = linearisation_error_21(&c, &model, &path, theta_hat, theta);
        let b25 = l1.bound_25(&c, n, v, theta_ln);
        prop_assert!(err <= b25 * (1.0 + 1e-12) + 1e-15, "{err} > (25) {b25}");
        // and (22) with any ξ̃_{lN}: V ≥ p|θ_{lN}|
        prop_assert!(b25 <= l1.bound(c.p * theta_ln.abs()) * (1.0 + 1e-12) + 1e-15);
    }
}

/// Spec map: (20): where no QCQP is feasible, the step applies the QP.
#[test]
fn no_feasible_qcqp_falls_back_to_the_qp_on_binding_settings() {
    // Every QCQP that is not solved must be proven infeasible (a checked Farkas certificate); a
    // solver failure on any of these runs would be a dropped feasible constraint.
    let line = Line::new([0.0, 0.0], [87.758, 47.943]).unwrap(); // 100 mm at 0.5 rad
    let circle: Vec<[f64; 2]> = (0..=12)
        .map(|i| (i as f64 * std::f64::consts::PI / 6.0).sin_cos())
        .map(|(s, c)| [10.0 * c, 10.0 * s])
        .collect();
    let circle = QuinticSpline::through(&circle, SplineOptions::default()).unwrap();
    let reference = reference_path();
    // a full P: eigenvalues 1..9 in a basis that mixes every pair of states
    let full_p = rotated_spd(|i| 0.4 + 0.2 * i as f64, |i| 1.0 + i as f64 * 8.0 / 7.0);
    let (half, half_sim, half_s) = half_circle_settings(4.138);
    let with = |q_c: f64, q_theta: f64, v: f64, c: ContractionSettings| {
        let mut s = ControllerSettings::paper(q_c, q_theta, v);
        s.contraction = Some(c);
        s
    };
    let binding = ContractionSettings {
        p_diag: Some(vec![9.0; 8]),
        alpha: 0.5,
        alpha_tilde: 450.0,
        ..ContractionSettings::paper()
    };
    let mut line_sim = half_sim.clone();
    line_sim.max_steps = Some(150);
    let zoh = SimulationSettings::nominal(Discretisation::Zoh);
    let cases: Vec<(&str, &dyn Path, SimulationSettings, ControllerSettings)> = vec![
        ("half circle, Euler, P = 9 I", &half, half_sim.clone(), half_s.clone()),
        ("line at 0.5 rad, Euler, P = 9 I, 150 steps", &line, line_sim, half_s.clone()),
        (
            "circle spline, (1000, 0.1), P = 4 I",
            &circle,
            zoh.clone(),
            with(
                1000.0,
                0.1,
                0.2,
                ContractionSettings { p_diag: Some(vec![4.0; 8]), alpha: 0.5, alpha_tilde: 200.0, ..binding.clone() },
            ),
        ),
        (
            "reference, (1000, 0.1), full P",
            &reference,
            zoh.clone(),
            with(1000.0, 0.1, 0.22, binding.with_p_matrix(&full_p)),
        ),
    ];
    let results: Vec<_> = std::thread::scope(|sc| {
        let h: Vec<_> = cases.iter().map(|(_, p, sim, s)| sc.spawn(move || simulate(*p, sim, s).unwrap())).collect();
        h.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for ((name, ..), r) in cases.iter().zip(&results) {
        let s = &r.summary;
        eprintln!("{name}: {:?}, {}, max error {:.4} mm", r.status, s.qcqp_counts(), s.max_contour_error);
        assert_eq!(s.qcqp_failures, 0, "{name}: {}", s.qcqp_counts());
        assert!(s.qcqp_solves >= 20, "{name}: does not bind: {}", s.qcqp_counts());
    }
    // the half circle: with (20) enforced on every step the error is 0.671 mm (0.813 mm
    // when 11 feasible QCQPs fell back to the QP)
    assert_eq!(results[0].status, RunStatus::Completed);
    assert!(results[0].summary.max_contour_error < 0.70, "{:?}", results[0].summary);
    // the line loses Assumption 3 at block 2 (the Euler model's unstable coupling mode), proven
    assert!(results[1].summary.qcqp_infeasible > 0);
}

/// Spec map: Assumption 1: the audit's equilibrium check at its threshold 1e-9 (1 + ‖ξ_d(0)‖),
/// and a failed Assumption 1 fails the audit even where Theorem 1 holds.
#[test]
fn the_audit_checks_assumption_1_at_its_threshold() {
    use mpcc::model::{LinearEquilibrium, LinearModel, Matrix, Model};
    // two integrators x_{k+1} = (1 + a) x_k + u, y_{k+1} = y_k + u on a line ending at (10, 0):
    // ‖A ξ_d(0) − ξ_d(0)‖ = 10 a, against 1e-9 (1 + 10) = 1.1e-8
    let line = Line::new([-5.0, 0.0], [10.0, 0.0]).unwrap();
    let c = ContractionSettings { p_diag: Some(vec![1e-5; 2]), ..ContractionSettings::paper() };
    let audit_with = |a: f64| {
        let lm = LinearModel::new(
            Matrix::from_diagonal(&Vector::from_vec(vec![1.0 + a, 1.0])),
            Matrix::identity(2, 2),
            [0, 1],
            1e-3,
        )
        .unwrap();
        let model = Model::new(lm.clone(), LinearEquilibrium::at_rest(&lm)).unwrap();
        audit(&model, &line, 50, 0.2, &c).unwrap()
    };
    for (a, pass) in [(0.0, true), (1.05e-9, true), (1.15e-9, false), (-1.15e-9, false), (1e-3, false)] {
        let r = audit_with(a);
        // residual 10 a, up to the rounding of (1 + a) · 10 (2e-15)
        assert!((r.assumption1.equilibrium_residual - 10.0 * a.abs()).abs() <= 4e-15, "{a}: {r:?}");
        assert_eq!(r.assumption1.pass, pass, "a = {a}: {:?}", r.assumption1);
        // G = 0 on a line: Theorem 1 holds either way, the verdict follows Assumption 1
        assert!(r.theorem1.stable && r.assumption4.pass);
        assert_eq!(r.pass, pass, "a = {a}");
    }
}
