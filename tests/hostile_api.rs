//! The library never panics on input of the right type (spec/robustness.md, "The library's
//! inputs"): vectors of the wrong size, values outside the path, non-finite measurements, on a
//! plant that is not (33) and contours that are not the reference one.

use mpcc::contraction::ContractionSettings;
use mpcc::controller::{Controller, ControllerSettings, NonFinite};
use mpcc::model::{LinearEquilibrium, LinearModel, Matrix, Model, Vector};
use mpcc::path::{Arc, Line, Path};
use mpcc::qp::{BackendKind, QpStatus};
use proptest::prelude::*;

/// Three states per axis, ξ = [x, ẋ, i_x, y, ẏ, i_y] (configs/slot_three_state_axes.toml's plant).
fn three_state_axes() -> Model {
    let mut a = Matrix::zeros(6, 6);
    let mut b = Matrix::zeros(6, 2);
    for (axis, o) in [0, 3].into_iter().enumerate() {
        a[(o, o)] = 1.0;
        a[(o, o + 1)] = 1e-3;
        a[(o + 1, o + 1)] = 0.999;
        a[(o + 1, o + 2)] = 10.0;
        a[(o + 2, o + 2)] = 0.5;
        b[(o + 2, axis)] = 0.5;
    }
    let lm = LinearModel::new(a, b, [0, 3], 1e-3).unwrap();
    Model::new(lm.clone(), LinearEquilibrium::at_rest(&lm)).unwrap()
}

fn settings(backend: BackendKind) -> ControllerSettings {
    let mut s = ControllerSettings::paper(10.0, 10.0, 0.1);
    s.horizon = 10;
    s.backend = backend;
    s
}

#[test]
fn a_measurement_of_the_wrong_size_or_off_the_path_is_an_error_naming_it() {
    let path = Arc::new([0.0, 0.0], 8.0, 0.0, 3.0).unwrap();
    let model = three_state_axes();
    for backend in [BackendKind::Riccati, BackendKind::Clarabel] {
        let mut c = Controller::new(&path, model.clone(), settings(backend)).unwrap();
        let xi = model.at_rest(&path, path.theta_start());
        // the reproduction: a 4-vector on a 6-state controller died in nalgebra's assert
        let e = c.step(&Vector::zeros(4), path.theta_start()).unwrap_err().to_string();
        assert!(e.contains("`xi` = 4 entries") && e.contains("6 entries"), "{e}");
        let e = c.initialise(&Vector::zeros(7), path.theta_start()).unwrap_err().to_string();
        assert!(e.contains("`xi` = 7 entries"), "{e}");
        // θ 50 mm before the path's start, and past its end
        for theta in [path.theta_start() - 50.0, 1.0] {
            let e = c.step(&xi, theta).unwrap_err().to_string();
            assert!(e.contains("`theta`") && e.contains("[θs, 0]"), "{e}");
        }
        // Procedure 1 needs a finite start
        let mut nan = xi.clone();
        nan[2] = f64::NAN;
        let e = c.initialise(&nan, path.theta_start()).unwrap_err().to_string();
        assert!(e.contains("`xi[2]` = NaN"), "{e}");
        // the problem (14) and the cost (7) check ξ, θ and the plan's sizes the same way
        let plan = c.warm_start().clone();
        let e = c.problem(&Vector::zeros(4), path.theta_start(), &plan).unwrap_err().to_string();
        assert!(e.contains("`xi` = 4 entries"), "{e}");
        let short = mpcc::qp::Plan::zeros(3, 2);
        let e = c.true_cost(&xi, path.theta_start(), &short).unwrap_err().to_string();
        assert!(e.contains("`plan` = 3 inputs and 3 speeds") && e.contains("10 of each"), "{e}");
        let wide = mpcc::qp::Plan::zeros(10, 3);
        let e = c.problem(&xi, path.theta_start(), &wide).unwrap_err().to_string();
        assert!(e.contains("`plan.u[0]` = 3 entries"), "{e}");
        assert!(c.true_cost(&xi, path.theta_start(), &plan).unwrap().is_finite());
        // nothing was stepped by the refused calls
        assert_eq!(c.k(), 0);
        assert!(c.step(&xi, path.theta_start()).unwrap().status.is_usable());
    }
}

#[test]
fn a_non_finite_measurement_is_an_outcome_without_a_solve() {
    let path = Line::new([0.0, 0.0], [30.0, 10.0]).unwrap();
    let model = three_state_axes();
    let mut s = settings(BackendKind::Riccati);
    s.contraction = Some(ContractionSettings { p_diag: Some(vec![1.0; 6]), ..ContractionSettings::paper() });
    let mut c = Controller::new(&path, model.clone(), s).unwrap();
    let xi = model.at_rest(&path, path.theta_start());
    c.initialise(&xi, path.theta_start()).unwrap();
    let first = c.step(&xi, path.theta_start()).unwrap().clone();
    assert!(first.status.is_usable());
    for (bad, theta) in [(f64::NAN, -20.0), (f64::INFINITY, -20.0), (0.0, f64::NAN)] {
        let mut m = xi.clone();
        m[4] = bad;
        let out = c.step(&m, theta).unwrap();
        // before, the NaN reached the solver, which the Riccati backend handed to Clarabel, whose
        // InvalidData became NumericalError
        assert_eq!(out.status, QpStatus::InvalidData);
        assert_eq!(out.non_finite, Some(NonFinite::MeasuredState));
        assert!(out.fallback && out.iterations == 0 && out.block.is_none(), "{out:?}");
        // the fallback plan is applied: finite inputs within the bounds
        assert!(out.u.iter().all(|u| u.is_finite() && u.abs() <= 1.0) && out.v.is_finite());
    }
    assert_eq!(c.consecutive_failures(), 3);
    // and a finite measurement afterwards is solved again
    assert!(c.step(&xi, path.theta_start() + 0.1).unwrap().status.is_usable());
    assert_eq!(c.consecutive_failures(), 0);
}

#[test]
fn the_model_step_checks_its_sizes() {
    let model = three_state_axes();
    let m = model.dynamics();
    let e = m.step(&Vector::zeros(4), &Vector::zeros(2)).unwrap_err().to_string();
    assert!(e.contains("`xi` = 4 entries") && e.contains("6 entries"), "{e}");
    let e = m.step(&Vector::zeros(6), &Vector::zeros(3)).unwrap_err().to_string();
    assert!(e.contains("`u` = 3 entries") && e.contains("2 entries"), "{e}");
    // the allocation-free form cannot return an error: wrong sizes give NaN, not a panic
    let mut out = Vector::zeros(6);
    m.step_into(&Vector::zeros(5), &Vector::zeros(2), &mut out);
    assert!(out.iter().all(|v| v.is_nan()));
    let x = m.step(&Vector::zeros(6), &Vector::from_vec(vec![1.0, 0.0])).unwrap();
    assert_eq!((x[2], x[5]), (0.5, 0.0));
}

/// What a call may end in: a value or an error naming a field; never a panic.
fn entries(n: usize) -> impl Strategy<Value = Vec<f64>> {
    let value = prop_oneof![
        4 => -10.0..10.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(-1e300),
    ];
    proptest::collection::vec(value, n)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn step_and_audit_end_in_a_value_or_a_named_error(
        xi_len in 0usize..9,
        xi in entries(8),
        u_len in 0usize..4,
        u in entries(3),
        theta in prop_oneof![-40.0..5.0f64, Just(f64::NAN), Just(f64::NEG_INFINITY)],
        horizon in 0usize..12,
        v_max in prop_oneof![-1.0..2.0f64, Just(f64::NAN), Just(1e9)],
        p_len in 4usize..9,
        alpha in -0.5..1.5f64,
    ) {
        let path = Line::new([0.0, 0.0], [30.0, 10.0]).unwrap();
        let model = three_state_axes();
        let xi = Vector::from_iterator(xi_len, xi.into_iter().cycle().take(xi_len));
        let u = Vector::from_iterator(u_len, u.into_iter().cycle().take(u_len));
        match model.dynamics().step(&xi, &u) {
            Ok(x) => prop_assert!(xi_len == 6 && u_len == 2 && x.len() == 6),
            Err(e) => prop_assert!(e.to_string().contains("entries"), "{e}"),
        }
        let mut c = Controller::new(&path, model.clone(), settings(BackendKind::Riccati)).unwrap();
        // a non-finite θ is an outcome (InvalidData), a finite one outside [θs, 0] an error
        let in_range = !theta.is_finite() || (theta >= path.theta_start() - 1e-6 && theta <= 1e-6);
        match c.step(&xi, theta) {
            Ok(out) => {
                prop_assert!(xi_len == 6 && in_range);
                let finite = xi.iter().all(|v| v.is_finite()) && theta.is_finite();
                prop_assert_eq!(out.status == QpStatus::InvalidData, !finite, "{:?}", out);
                prop_assert!(out.u.iter().all(|u| u.is_finite()));
            }
            Err(e) => prop_assert!(xi_len != 6 || !in_range, "{e}"),
        }
        let c = ContractionSettings { p_diag: Some(vec![1.0; p_len]), alpha, ..ContractionSettings::paper() };
        let valid = horizon >= 1 && v_max > 0.0 && v_max <= path.length() && p_len == 6 && alpha > 0.0 && alpha < 1.0;
        match mpcc::audit(&model, &path, horizon, v_max, &c) {
            Ok(r) => prop_assert!(valid && r.assumption4.g == 0.0, "{r:?}"),
            Err(e) => prop_assert!(!valid, "{e}"),
        }
    }
}

#[test]
fn the_model_sizes_are_those_of_the_limits() {
    use mpcc::limits::{MAX_INPUTS, MAX_STATES};
    let at = |n: usize, nu: usize| LinearModel::new(Matrix::identity(n, n), Matrix::zeros(n, nu), [0, 1], 1e-3);
    assert!(at(MAX_STATES, 2).is_ok() && at(4, MAX_INPUTS).is_ok());
    // n = 201 ran silently for 30 s; n_u = 51 ran
    let e = at(MAX_STATES + 1, 2).unwrap_err().to_string();
    assert!(e.contains("`model.a` = 201 states") && e.contains("at most 200"), "{e}");
    let e = at(4, MAX_INPUTS + 1).unwrap_err().to_string();
    assert!(e.contains("`model.b` = 51 inputs") && e.contains("at most 50"), "{e}");
    // at the largest sizes the horizon is bounded by the work of a step: N (n + n_u + 1)³ ≤ 2.5e8
    // (one step did not finish in 60 s at n = 200, n_u = 50, N = 1000)
    let mut s = ControllerSettings::paper(10.0, 10.0, 0.1);
    s.weights.r = (0..=50).map(|i| (0..=50).map(|j| if i == j { 5.0 } else { 0.0 }).collect()).collect();
    s.horizon = 1000;
    let e = s.validate(200, 50).unwrap_err().to_string();
    assert!(
        e.contains("`controller.horizon` = 1e3") && e.contains("at most 15 for a model of 200 states and 50 inputs"),
        "{e}"
    );
    // at its boundary: 15 · 251³ = 2.37e8 is in, 16 · 251³ = 2.53e8 out (16 · 250³ would be 2.5e8)
    s.horizon = 15;
    assert!(s.validate(200, 50).is_ok());
    s.horizon = 16;
    let e = s.validate(200, 50).unwrap_err().to_string();
    assert!(e.contains("`controller.horizon` = 16") && e.contains("at most 15"), "{e}");
    // and exactly on it: 16 · 250³ = 2.5e8 (199 states, 50 inputs) is in
    assert!(s.validate(199, 50).is_ok());
    // the XY table is far inside: N = 1000 at 8 states and 2 inputs is 1.3e6
    assert!(ControllerSettings { horizon: 1000, ..ControllerSettings::paper(10.0, 10.0, 0.1) }.validate(8, 2).is_ok());
}

#[test]
fn a_state_box_with_a_nan_at_either_end_and_counts_beyond_their_limits_are_refused() {
    use mpcc::limits::{MAX_SOLVER_ITER, MAX_STEPS};
    let base = ControllerSettings::paper(10.0, 10.0, 0.1);
    let inf = f64::INFINITY;
    for (lo, hi) in [(f64::NAN, 1.0), (-1.0, f64::NAN), (2.0, 1.0)] {
        let mut l = vec![-inf; 8];
        let mut h = vec![inf; 8];
        (l[3], h[3]) = (lo, hi);
        let s = ControllerSettings { state_box: Some((l, h)), ..base.clone() };
        let e = s.validate(8, 2).unwrap_err().to_string();
        assert!(e.contains("`controller.state_box[3]`") && e.contains("lower <= upper, not NaN"), "[{lo}, {hi}]: {e}");
    }
    let mut s = base.clone();
    for (max_iter, ok) in [(1, true), (MAX_SOLVER_ITER, true), (0, false), (MAX_SOLVER_ITER + 1, false)] {
        s.solver.max_iter = max_iter;
        assert_eq!(s.validate(8, 2).is_ok(), ok, "solver.max_iter = {max_iter}");
    }
    let with = |n: usize| ControllerSettings { max_consecutive_failures: n, ..base.clone() }.validate(8, 2);
    assert!(with(1).is_ok() && with(MAX_STEPS).is_ok());
    for n in [0, MAX_STEPS + 1] {
        let e = with(n).unwrap_err().to_string();
        assert!(e.contains("`controller.max_consecutive_failures`"), "{n}: {e}");
    }
}

#[test]
fn v_max_is_validated_against_the_paths_length_at_both_limits() {
    use mpcc::limits::{required_steps, MAX_STEPS};
    let with = |v_max: f64| ControllerSettings::paper(10.0, 10.0, v_max);
    // at most the length: a step may reach the end, not pass it
    assert!(with(8.0).validate_for_path(8.0).is_ok());
    let e = with(8.5).validate_for_path(8.0).unwrap_err().to_string();
    assert!(e.contains("`controller.v_max` = 8.5") && e.contains("at most the path length 8 mm"), "{e}");
    // at least length / MAX_STEPS: a speed that needs exactly MAX_STEPS steps is in, slower is out
    let length = 1e3;
    let slowest = length / MAX_STEPS as f64;
    assert_eq!(required_steps(length, slowest), MAX_STEPS);
    assert!(with(slowest).validate_for_path(length).is_ok());
    let e = with(slowest * (1.0 - 1e-9)).validate_for_path(length).unwrap_err().to_string();
    assert!(e.contains("`controller.v_max`") && e.contains("more than the limit of 10000000"), "{e}");
}

/// A run's step cap: 1 to MAX_STEPS, both ends included, 0 and one past refused naming the field.
#[test]
fn a_run_s_step_cap_is_one_to_max_steps() {
    use mpcc::limits::MAX_STEPS;
    use mpcc::simulation::RunOptions;
    let with = |n: usize| RunOptions { max_steps: Some(n), ..RunOptions::default() }.validate();
    assert!(with(1).is_ok() && with(MAX_STEPS).is_ok() && RunOptions::default().validate().is_ok());
    for n in [0, MAX_STEPS + 1] {
        let e = with(n).unwrap_err();
        assert_eq!((e.field.as_str(), e.value.as_str()), ("simulation.max_steps", n.to_string().as_str()));
        assert_eq!(e.allowed, format!("in [1, {MAX_STEPS}]"));
    }
}
