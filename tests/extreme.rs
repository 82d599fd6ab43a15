//! Extreme configurations (issue 14): random values across the whole finite f64 range for every
//! field of a run configuration, and random short waypoint lists, go through the audit and the
//! closed loop. Every case ends in Ok or a named error — no panic, no abort, no run past its
//! bound. `MPCC_EXTREME_CASES` sets the number of cases (default 10 000).
//!
//! Each field is an extreme value (zero, ±subnormal, ±1e±300, ±f64::MAX, a random power of ten
//! with a random sign) with probability 1/4 and a value of the paper's kind otherwise, so that
//! valid and invalid configurations both occur. A configuration that passes validation runs its
//! first steps: Procedure 1 at most 3 iterations and 3 controller steps, enough to reach every
//! solver and the driver on it (the limits bound the work of a full run; spec/robustness.md).

use mpcc::config::{PathConfig, RunConfig, RunSection};
use mpcc::path::{Segment, SplineOptions};
use mpcc::{BackendKind, ContractionSettings, ControllerSettings, Discretisation, PlantParams, Weights};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

/// A value from the whole finite range: specials, or ±10^e for e in [−320, 308].
fn extreme() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(0.0),
        Just(-0.0),
        Just(5e-324),
        Just(-5e-324),
        Just(f64::MAX),
        Just(f64::MIN),
        Just(1e300),
        Just(-1e300),
        Just(1e-300),
        (-320i32..308, any::<bool>(), 1.0f64..10.0).prop_map(|(e, neg, m)| {
            let v = m * 10f64.powi(e);
            if neg {
                -v
            } else {
                v
            }
        }),
    ]
}

/// `typical` three times in four, an extreme value otherwise.
fn field(typical: std::ops::Range<f64>) -> impl Strategy<Value = f64> {
    prop_oneof![3 => typical, 1 => extreme()]
}

fn count(typical: std::ops::Range<usize>) -> impl Strategy<Value = usize> {
    prop_oneof![3 => typical, 1 => prop_oneof![Just(0usize), Just(usize::MAX), 0usize..100_000_000_000_000]]
}

fn point() -> impl Strategy<Value = [f64; 2]> {
    (field(-50.0..50.0), field(-50.0..50.0)).prop_map(|(x, y)| [x, y])
}

fn path() -> impl Strategy<Value = PathConfig> {
    prop_oneof![
        1 => Just(PathConfig::Reference),
        2 => (point(), point()).prop_map(|(start, end)| PathConfig::Segment(Segment::Line { start, end })),
        2 => (point(), field(1.0..60.0), field(-4.0..4.0), field(-6.3..6.3))
            .prop_map(|(centre, radius, start_angle, sweep)| PathConfig::Segment(Segment::Arc { centre, radius, start_angle, sweep })),
        4 => (prop::collection::vec(point(), 0..6), field(0.2..2.0), field(1e-9..1e-5))
            .prop_map(|(waypoints, max_knot_spacing, speed_tolerance)| PathConfig::Spline {
                waypoints,
                options: SplineOptions { max_knot_spacing, speed_tolerance, ..SplineOptions::default() },
            }),
    ]
}

fn plant() -> impl Strategy<Value = Option<PlantParams>> {
    let t = PlantParams::table_ii();
    prop_oneof![
        3 => Just(None),
        1 => (field(t.j_m..2.0 * t.j_m), field(t.k..2.0 * t.k), field(0.0..t.c), field(0.5e-3..2e-3), field(0.5..1.0))
            .prop_map(move |(j_m, k, c, ts, tau)| Some(PlantParams { j_m, k, c, ts, tau, ..t })),
    ]
}

fn controller() -> impl Strategy<Value = ControllerSettings> {
    let weights = (field(1.0..1000.0), field(100.0..2000.0), field(0.1..10.0), field(1.0..10.0), field(100.0..3000.0))
        .prop_map(|(q_c, q_l, q_theta, r_u, r_v)| Weights {
            q_c,
            q_l,
            q_theta,
            r: vec![vec![r_u, 0.0, 0.0], vec![0.0, r_u, 0.0], vec![0.0, 0.0, r_v]],
        });
    let contraction = prop_oneof![
        1 => Just(None),
        1 => (field(1e-6..10.0), field(1.0..200.0), field(0.1..0.999), field(1.0..500.0)).prop_map(
            |(pd, p, alpha, alpha_tilde)| Some(ContractionSettings {
                p_diag: Some(vec![pd; 8]),
                p_matrix: None,
                p,
                alpha,
                alpha_tilde
            })
        ),
    ];
    (count(5..60), weights, field(0.2..2.0), field(0.05..0.5), contraction, any::<bool>(), field(1e-11..1e-8)).prop_map(
        |(horizon, weights, u_max, v_max, contraction, riccati, tol)| {
            let mut s = ControllerSettings::paper(10.0, 10.0, v_max);
            s.horizon = horizon;
            s.weights = weights;
            s.u_max = u_max.into();
            s.contraction = contraction;
            s.backend = if riccati { BackendKind::Riccati } else { BackendKind::Clarabel };
            s.solver.tol = tol;
            s
        },
    )
}

fn config() -> impl Strategy<Value = RunConfig> {
    (plant(), any::<bool>(), path(), controller(), prop::option::of(count(1..100))).prop_map(
        |(plant, euler, path, controller, max_steps)| RunConfig {
            plant,
            discretisation: if euler { Discretisation::Euler } else { Discretisation::Zoh },
            model: None,
            path,
            controller,
            simulation: RunSection { max_steps },
        },
    )
}

/// What a case may end in.
#[derive(Debug, Default)]
struct Tally {
    invalid: usize,
    bad_path: usize,
    setup_error: usize,
    ran: usize,
}

/// One case: validation, the path, the audit, the first steps of the closed loop.
fn run_case(cfg: &RunConfig, tally: &mut Tally) -> Result<(), TestCaseError> {
    if let Err(e) = cfg.validate() {
        prop_assert!(!e.to_string().is_empty() && e.to_string().len() < 600, "{e}");
        tally.invalid += 1;
        return Ok(());
    }
    let path = match cfg.path.build() {
        Ok(p) => p,
        Err(e) => {
            prop_assert!(e.to_string().contains("path"), "{e}");
            tally.bad_path += 1;
            return Ok(());
        }
    };
    let model = cfg.controller_model().map_err(|e| TestCaseError::fail(e.to_string()))?;
    if let Some(c) = &cfg.controller.contraction {
        // a report, or an error that names the field (v_max beyond this path's length)
        match mpcc::audit(&model, path.as_ref(), cfg.controller.horizon, cfg.controller.v_max, c) {
            Ok(a) => prop_assert!(a.assumption4.g >= 0.0, "{a:?}"),
            Err(e) => prop_assert!(e.to_string().contains("controller.v_max"), "{e}"),
        }
    }
    let mut short = cfg.clone();
    short.controller.procedure1.max_iter = short.controller.procedure1.max_iter.min(3);
    short.simulation.max_steps = Some(3);
    match short.closed_loop(path.as_ref()) {
        Err(e) => {
            prop_assert!(!e.to_string().is_empty(), "{e}");
            tally.setup_error += 1;
        }
        Ok(run) => {
            let r = run.run();
            prop_assert!(r.log.len() <= 4, "{} rows", r.log.len());
            tally.ran += 1;
        }
    }
    Ok(())
}

#[test]
fn every_extreme_configuration_ends_in_ok_or_a_named_error() {
    let cases: u32 = std::env::var("MPCC_EXTREME_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(10_000);
    let mut runner = TestRunner::new(Config { cases, failure_persistence: None, ..Config::default() });
    let tally = std::cell::RefCell::new(Tally::default());
    let t0 = std::time::Instant::now();
    runner.run(&config(), |cfg| run_case(&cfg, &mut tally.borrow_mut())).unwrap();
    let tally = tally.into_inner();
    eprintln!("{cases} cases in {:.1} s: {tally:?}", t0.elapsed().as_secs_f64());
    // both kinds occur: the strategy reaches valid runs as well as every kind of refusal
    assert!(tally.ran > 20 && tally.invalid > 1000 && tally.bad_path > 100, "{tally:?}");
}
