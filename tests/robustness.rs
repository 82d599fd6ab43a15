//! Bad input and solver failures are outcomes with clear reports, never panics
//! (spec/robustness.md).

use mpcc::controller::*;
use mpcc::model::xy_table::{Discretisation, PlantParams};
use mpcc::model::Vector;
use mpcc::path::{Line, Path};
use mpcc::qp::{BackendKind, QpStatus};
use mpcc::simulation::*;

fn line() -> Line {
    Line::new([0.0, 0.0], [20.0, 0.0]).unwrap()
}

fn settings(backend: BackendKind) -> ControllerSettings {
    let mut s = ControllerSettings::paper(10.0, 10.0, 0.2);
    s.horizon = 20;
    s.backend = backend;
    s
}

#[test]
fn an_iteration_cap_of_one_ends_the_run_with_solver_failures() {
    for backend in [BackendKind::Clarabel, BackendKind::Riccati] {
        let mut s = settings(backend);
        s.solver.max_iter = 1;
        let sim = SimulationSettings::nominal(Discretisation::Zoh);
        let r = simulate(&line(), &sim, &s).unwrap();
        let fails = s.max_consecutive_failures;
        let RunStatus::SolverFailures { k } = r.status else { panic!("{backend:?}: {:?}", r.status) };
        let failed = |row: &&StepRecord| row.fallback && row.status == QpStatus::MaxIterations;
        // the run ends at its first `fails` consecutive failures, and says so
        assert_eq!(k + 1, r.log.len(), "{backend:?}");
        assert!(r.log[r.log.len() - fails..].iter().all(|row| failed(&row)), "{backend:?}");
        assert!(r.log.windows(fails).take(r.log.len() - fails).all(|w| !w.iter().all(|row| failed(&row))));
        match backend {
            BackendKind::Clarabel => {
                assert_eq!(k, fails - 1);
                assert_eq!(r.summary.solver_failures, s.max_consecutive_failures);
            }
            // The warm start of a capped iterate lowers μ step by step until the active-set polish
            // is tried; a polish that passes every test solves the QP within the one iteration
            // allowed (one factorisation), so this run fails later, with solved steps between.
            _ => {
                let solved: Vec<_> = r.log.iter().filter(|row| !failed(row)).collect();
                assert!(
                    !solved.is_empty()
                        && solved.iter().all(|row| row.status == QpStatus::Solved && row.iterations == 1)
                );
                assert_eq!(r.summary.solver_failures as usize, r.log.len() - solved.len());
            }
        }
        // Procedure 1 stops at its first failed QP and says so.
        assert!(!r.procedure1.converged);
        assert_eq!(r.procedure1.iterations.len(), 1);
        // until a step is solved, the fallback applies the shifted previous plan: zeros here, so
        // the stage does not move
        let first = r.log.iter().position(|row| !failed(&row)).unwrap_or(r.log.len());
        assert!(r.log[..first].iter().all(|row| row.u == [0.0, 0.0] && row.v == 0.0));
    }
}

#[test]
fn an_infeasible_state_box_is_reported_as_infeasible() {
    // 𝒳 holds the start (x = 0) but demands x ≤ 1e-6 mm from then on, while the motor already
    // turns at 2000 rad/s towards +x: no input within 1 A stops the load in time. (A start
    // outside 𝒳 is refused before the run, tests/hostile.rs.)
    let mut s = settings(BackendKind::Clarabel);
    let mut hi = vec![f64::INFINITY; 8];
    hi[0] = 1e-6;
    s.state_box = Some((vec![f64::NEG_INFINITY; 8], hi));
    let sim = SimulationSettings::nominal(Discretisation::Zoh);
    let (mut xi0, theta0) = mpcc::simulation::rest_at_start(&line(), &sim.controller_model());
    xi0[3] = 2000.0;
    let r = simulate_from(&line(), &sim, &s, xi0, theta0).unwrap();
    assert!(matches!(r.status, RunStatus::SolverFailures { .. }), "{:?}", r.status);
    assert!(r.log.iter().all(|row| row.status == QpStatus::Infeasible), "{:?}", r.log[0].status);
}

#[test]
fn a_nan_in_the_start_state_is_refused_naming_the_entry() {
    // A NaN start is bad input: Procedure 1 cannot run from it (a NaN measured later is an
    // outcome of the step, tests/hostile_api.rs::a_non_finite_measurement_is_an_outcome_without_a_solve)
    for backend in [BackendKind::Clarabel, BackendKind::Riccati] {
        let s = settings(backend);
        let sim = SimulationSettings::nominal(Discretisation::Zoh);
        let mut xi = Vector::zeros(8);
        xi[3] = f64::NAN;
        let e = simulate_from(&line(), &sim, &s, xi, line().theta_start()).unwrap_err().to_string();
        assert!(e.contains("`xi[3]` = NaN"), "{backend:?}: {e}");
        let e = simulate_from(&line(), &sim, &s, Vector::zeros(8), f64::NAN).unwrap_err().to_string();
        assert!(e.contains("`theta` = NaN"), "{backend:?}: {e}");
    }
}

#[test]
fn a_nan_arising_in_the_plant_stops_the_run_there() {
    // Validation keeps NaN out of the settings, so make the plant state overflow mid-run with a
    // huge disturbance torque (finite, so it passes validation).
    let s = settings(BackendKind::Riccati);
    let mut sim = SimulationSettings::nominal(Discretisation::Zoh);
    sim.disturbance = Some(Disturbance { start: 5, torque: [f64::MAX, 0.0] });
    let r = simulate(&line(), &sim, &s).unwrap();
    // f64::MAX times the disturbance input overflows to ∞ in the plant update at k = 5, the first
    // step it acts on
    assert_eq!(r.status, RunStatus::NonFinite { location: NonFinite::PlantState, k: 5 });
    assert_eq!(r.log.len(), 6);
}

#[test]
fn every_settings_rule_names_its_field() {
    let base = settings(BackendKind::Clarabel);
    type Mutation = Box<dyn Fn(&mut ControllerSettings)>;
    let cases: Vec<(Mutation, &str)> = vec![
        (Box::new(|s| s.horizon = 0), "controller.horizon"),
        (Box::new(|s| s.u_max = 0.0.into()), "controller.u_max"),
        (Box::new(|s| s.v_max = -1.0), "controller.v_max"),
        (Box::new(|s| s.v_max = f64::NAN), "controller.v_max"),
        (Box::new(|s| s.weights.q_l = 0.0), "weights.q_l"),
        (Box::new(|s| s.solver.tol = 0.0), "controller.solver.tol"),
        (Box::new(|s| s.solver.max_iter = 0), "controller.solver.max_iter"),
        (Box::new(|s| s.max_consecutive_failures = 0), "controller.max_consecutive_failures"),
        (Box::new(|s| s.procedure1.eps_u = 0.0), "procedure1.eps_u"),
        (Box::new(|s| s.procedure1.max_iter = 0), "procedure1.max_iter"),
        (Box::new(|s| s.state_box = Some((vec![1.0; 8], vec![0.0; 8]))), "controller.state_box[0]"),
        (Box::new(|s| s.state_box = Some((vec![0.0; 7], vec![1.0; 8]))), "controller.state_box"),
        // an impossible infinite bound used to be dropped by the QP's builders: no box at all
        (
            Box::new(|s| {
                let mut lo = vec![f64::NEG_INFINITY; 8];
                lo[1] = f64::INFINITY;
                s.state_box = Some((lo, vec![f64::INFINITY; 8]));
            }),
            "controller.state_box[1] lower bound",
        ),
        (
            Box::new(|s| s.state_box = Some((vec![f64::NEG_INFINITY; 8], vec![f64::NEG_INFINITY; 8]))),
            "controller.state_box[0] upper bound",
        ),
        (Box::new(|s| s.weights.r = vec![vec![1.0]]), "weights.r"),
    ];
    for (f, field) in cases {
        let mut s = base.clone();
        f(&mut s);
        let e = s.validate(8, 2).unwrap_err().to_string();
        assert!(e.contains(field), "expected `{field}` in `{e}`");
        // and the driver refuses it instead of panicking
        assert!(simulate(&line(), &SimulationSettings::nominal(Discretisation::Zoh), &s).is_err());
    }
    let mut sim = SimulationSettings::nominal(Discretisation::Zoh);
    sim.end_tolerance = 0.0;
    assert!(sim.validate().unwrap_err().to_string().contains("simulation.end_tolerance"));
    let mut sim = SimulationSettings::nominal(Discretisation::Zoh);
    sim.max_steps = Some(0);
    assert!(sim.validate().unwrap_err().to_string().contains("simulation.max_steps"));
    let mut sim = SimulationSettings::nominal(Discretisation::Zoh);
    sim.plant = PlantParams { k: -1.0, ..PlantParams::table_ii() };
    assert!(sim.validate().unwrap_err().to_string().contains("plant.k"));
}

#[test]
fn model_mismatch_keeps_the_loop_bounded() {
    // ±20 % inertia on the simulated plant, controller on the nominal model: the run finishes.
    for scale in [0.8, 1.2] {
        let s = settings(BackendKind::Riccati);
        let mut sim = SimulationSettings::nominal(Discretisation::Zoh);
        sim.plant.j_l *= scale;
        sim.plant.j_m *= scale;
        let r = simulate(&line(), &sim, &s).unwrap();
        assert_eq!(r.status, RunStatus::Completed, "scale {scale}");
        assert!(r.summary.max_contour_error < 0.05, "scale {scale}: {}", r.summary.max_contour_error);
    }
}

#[test]
fn mismatch_and_disturbance_cases_stay_bounded() {
    // The cases of spec/robustness.md on the reference contour, both Table III settings, as
    // `mpcc robustness` runs them: the document's table is this markdown, row for row.
    use mpcc::reference::*;
    let rows = mpcc::study::robustness();
    let cases = robustness_cases();
    assert_eq!(
        rows.iter().map(|r| r.case.as_str()).collect::<Vec<_>>(),
        cases.iter().map(|c| c.0.as_str()).collect::<Vec<_>>()
    );
    for (row, (name, sim)) in rows.iter().zip(&cases) {
        assert_eq!(row.runs.len(), TABLE_III.len(), "{name}");
        for (r, setting) in row.runs.iter().zip(&TABLE_III) {
            // bounded: within 1.5 mm of the path everywhere (nominal (10, 10): 0.81 mm)
            assert!(
                r.summary.max_contour_error < 1.5,
                "{name}, q_c = {}: {}",
                setting.q_c,
                r.summary.max_contour_error
            );
            assert_eq!(r.summary.solver_failures, 0, "{name}");
            if sim.disturbance.is_some() {
                // no integral action: θ stalls short of the end by the steady lag (spec/robustness.md)
                assert_eq!(r.status, RunStatus::MaxSteps, "{name}");
                let last = r.log.last().unwrap().theta;
                assert!(last > -0.05 && last < -sim.end_tolerance, "{name}: θ = {last}");
            } else {
                assert_eq!(r.status, RunStatus::Completed, "{name}, q_c = {}", setting.q_c);
            }
        }
    }
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/spec/robustness.md")).unwrap();
    let table = mpcc::study::robustness_markdown(&rows);
    let header = table.lines().next().unwrap();
    let documented: Vec<&str> = doc.lines().skip_while(|l| *l != header).take_while(|l| l.starts_with('|')).collect();
    assert_eq!(
        documented,
        table.lines().collect::<Vec<_>>(),
        "spec/robustness.md's table is not what `mpcc robustness` prints"
    );
}

mod random {
    use super::*;
    use mpcc::config::RunConfig;
    use mpcc::path::{QuinticSpline, SplineOptions};
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 12, .. ProptestConfig::default() })]

        #[test]
        fn every_random_run_completes_or_reports_a_status(
            pts in proptest::collection::vec((-15.0f64..15.0, -15.0f64..15.0), 3..6),
            q_c in 0.1f64..2000.0, q_theta in 0.01f64..50.0, v_max in 0.02f64..1.0,
            horizon in 5usize..30, riccati in any::<bool>(), contraction in any::<bool>(),
        ) {
            // a random walk through the sampled offsets, so consecutive waypoints differ
            let mut w = vec![[0.0, 0.0]];
            for (dx, dy) in &pts {
                let last = w[w.len() - 1];
                w.push([last[0] + 5.0 + dx.abs(), last[1] + dy]);
            }
            let path = QuinticSpline::through(&w, SplineOptions::default()).unwrap();
            let mut s = ControllerSettings::paper(q_c, q_theta, v_max);
            s.horizon = horizon;
            s.backend = if riccati { BackendKind::Riccati } else { BackendKind::Clarabel };
            if contraction {
                s.contraction = Some(mpcc::contraction::ContractionSettings::paper());
            }
            let mut sim = SimulationSettings::nominal(Discretisation::Zoh);
            sim.max_steps = Some(800);
            let r = simulate(&path, &sim, &s).unwrap();
            prop_assert!(!r.log.is_empty());
            match &r.status {
                RunStatus::Completed => prop_assert!(r.summary.traversal_time.is_some()),
                RunStatus::MaxSteps => prop_assert_eq!(Some(r.log.len()), sim.max_steps.map(|n| n + 1)),
                RunStatus::SolverFailures { .. } => prop_assert!(r.summary.solver_failures >= s.max_consecutive_failures),
                // every input here is finite and in range: a NaN or ∞ would be a defect, not an outcome
                // (the NonFinite statuses are checked on injected values above)
                RunStatus::NonFinite { location, k } => prop_assert!(false, "non-finite {location} at k = {k}"),
                RunStatus::Interrupted { .. } => prop_assert!(false, "simulate runs to the end"),
            }
            prop_assert!(r.summary.max_contour_error.is_finite());
        }

        #[test]
        fn the_config_parser_never_panics_on_arbitrary_text(text in "\\PC{0,200}") {
            let _ = RunConfig::from_toml(&text, "random.toml");
        }
    }
}

/// A config line, the field it sets, the field's allowed range (as a test and as the message says it).
type Field = (&'static str, &'static str, fn(f64) -> bool, &'static str);

/// Every number of six fields of a config, replaced by each of NaN, out-of-range and in-range
/// values: accepted exactly when inside its range, refused naming the field, the value and the range.
#[test]
fn a_mutated_number_is_accepted_or_named() {
    for value in [f64::NAN, -1.0, 0.0, 1e-300, 0.5, 5.5, 999.0, 1e300] {
        for field in 0..6 {
            // (line in the config, field, its allowed range as spec/config.md states it)
            let rows: [Field; 6] = [
                ("horizon = 50", "controller.horizon", |h| (1.0..=1000.0).contains(&h), "must be in [1, 1000]"),
                ("u_max = 1.0", "controller.u_max", |u| u > 0.0 && u <= 1e9, "must be finite and in (0, 1e9]"),
                ("v_max = 0.225", "controller.v_max", |v| v > 0.0 && v.is_finite(), "must be finite and > 0"),
                ("q_c = 10.0", "weights.q_c", |q| q > 0.0 && q <= 1e12, "must be finite and in (0, 1e12]"),
                ("p = 100.0", "contraction.p", |p| p > 0.0 && p <= 1e12, "must be finite and in (0, 1e12]"),
                ("alpha = 0.997", "contraction.alpha", |a| a > 0.0 && a < 1.0, "must be in (0, 1)"),
            ];
            let (line, name, allowed, range) = rows[field];
            let key = line.split(" = ").next().unwrap();
            let text =
                std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/table3_qc10_qt10.toml")).unwrap();
            assert!(text.lines().any(|l| l == line), "the config no longer has `{line}`");
            let (replaced, v) = if key == "horizon" {
                (format!("horizon = {}", value as i64), value as i64 as f64)
            } else {
                (format!("{key} = {value:?}").replace("NaN", "nan"), value)
            };
            let text = text.replacen(line, &replaced, 1);
            match mpcc::config::RunConfig::from_toml(&text, "mutated.toml") {
                Ok(c) => {
                    assert!(allowed(v), "{replaced} accepted");
                    assert!(c.controller.validate(8, 2).is_ok());
                }
                Err(e) => {
                    let m = e.to_string();
                    assert!(!allowed(v), "{replaced} refused: {m}");
                    if key == "horizon" && v < 0.0 {
                        // not a usize: the TOML parser's error, at the line of the file
                        assert!(m.contains("mutated.toml") && m.contains("line 8") && m.contains(&replaced), "{m}");
                    } else {
                        // the field, the value as written and the allowed range
                        // in the shorter of its decimal and exponent forms (src/error.rs::show)
                        let (d, e) = (format!("{v}"), format!("{v:e}"));
                        let shown = if key == "horizon" {
                            replaced["horizon = ".len()..].to_string()
                        } else if v.is_finite() && e.len() < d.len() {
                            e
                        } else {
                            d
                        };
                        assert!(m.contains(&format!("`{name}` = {shown}")) && m.contains(range), "{m}");
                    }
                }
            }
        }
    }
}
