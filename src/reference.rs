//! The Table III setup: the reference contour (the paper's Fig. 3 contour is not given in the
//! text, see spec/table3.md), the two weight settings, and the paper's reported numbers.
//!
//! ```
//! use mpcc::reference::{reference_path, TABLE_III};
//! use mpcc::path::Path;
//! assert_eq!(TABLE_III[0].max_contour_error, 0.932); // the paper's Table III, row 1
//! assert!((reference_path().length() - 165.41).abs() < 0.01); // mm (spec/table3.md)
//! ```

use crate::controller::ControllerSettings;
use crate::error::SetupError;
use crate::path::{sample_segments, QuinticSpline, Segment, SplineOptions};
use crate::simulation::{RunResult, SimulationSettings, Step};
use std::f64::consts::{FRAC_PI_2, PI};

/// The reference contour (spec/table3.md, "Reference contour"), mm: a machining test profile of
/// lines and arcs — a 29 mm straight run, a 90° corner of radius 1 mm, a 17 mm straight, a hairpin
/// 4 mm wide, a U-turn of radius 4 mm, a second 1 mm corner, a straight, a wide 180° arc of
/// radius 10 mm and a 32 mm straight run back.
pub const REFERENCE_CONTOUR: [Segment; 11] = [
    Segment::Line { start: [0.0, 0.0], end: [29.0, 0.0] },
    Segment::Arc { centre: [29.0, 1.0], radius: 1.0, start_angle: -FRAC_PI_2, sweep: FRAC_PI_2 },
    Segment::Line { start: [30.0, 1.0], end: [30.0, 18.0] },
    Segment::Arc { centre: [32.0, 18.0], radius: 2.0, start_angle: PI, sweep: -PI },
    Segment::Line { start: [34.0, 18.0], end: [34.0, 6.0] },
    Segment::Arc { centre: [38.0, 6.0], radius: 4.0, start_angle: PI, sweep: PI },
    Segment::Line { start: [42.0, 6.0], end: [42.0, 19.0] },
    Segment::Arc { centre: [43.0, 19.0], radius: 1.0, start_angle: PI, sweep: -FRAC_PI_2 },
    Segment::Line { start: [43.0, 20.0], end: [52.0, 20.0] },
    Segment::Arc { centre: [52.0, 30.0], radius: 10.0, start_angle: -FRAC_PI_2, sweep: PI },
    Segment::Line { start: [52.0, 40.0], end: [20.0, 40.0] },
];

/// Largest step between the samples of [`REFERENCE_CONTOUR`] that the spline interpolates, mm:
/// the straights then deviate from their lines by ≤ 1.5 µm, a third of the (1000, 0.1) run's
/// contouring error (spec/table3.md).
pub const REFERENCE_SPACING: f64 = 0.25;

/// The waypoints of the reference spline: [`REFERENCE_CONTOUR`] sampled at [`REFERENCE_SPACING`]
/// (also `golden/vectors/reference_waypoints.csv`, for implementations without sin/cos
/// agreeing to the last bit).
pub fn reference_waypoints() -> Vec<[f64; 2]> {
    match sample_segments(&REFERENCE_CONTOUR, REFERENCE_SPACING) {
        Ok(w) => w,
        // The segments are constants; tests/spec_path.rs builds them.
        Err(e) => unreachable!("reference segments are valid: {e}"),
    }
}

/// v_max of (4) for the reference runs, mm per sample (calibrated, spec/table3.md).
pub const REFERENCE_V_MAX: f64 = 0.225;

/// One row of Table III.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TableIIIRow {
    /// q_c.
    pub q_c: f64,
    /// q_θ.
    pub q_theta: f64,
    /// Max. contouring error, mm.
    pub max_contour_error: f64,
    /// Traversal time, s.
    pub traversal_time: f64,
}

/// Table III as printed.
pub const TABLE_III: [TableIIIRow; 2] = [
    TableIIIRow { q_c: 10.0, q_theta: 10.0, max_contour_error: 0.932, traversal_time: 0.759 },
    TableIIIRow { q_c: 1000.0, q_theta: 0.1, max_contour_error: 0.0074, traversal_time: 0.832 },
];

/// The paper's average computation time per step (§IV, MATLAB), s.
pub const PAPER_STEP_TIME: f64 = 0.19;

/// The reference contour as an arc-length quintic spline.
pub fn reference_path() -> QuinticSpline {
    match QuinticSpline::through(&reference_waypoints(), SplineOptions::default()) {
        Ok(p) => p,
        // The waypoints are constants; every closed-loop test builds this path.
        Err(e) => unreachable!("reference waypoints are valid: {e}"),
    }
}

/// §IV's controller settings for one row of Table III on the reference contour.
pub fn reference_settings(row: &TableIIIRow) -> ControllerSettings {
    ControllerSettings::paper(row.q_c, row.q_theta, REFERENCE_V_MAX)
}

/// Options of the Table III reproduction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReproduceOptions {
    /// Run the full Control Algorithm 1 with §IV's contraction constraint (else the LTV QP (14)).
    pub contraction: bool,
    /// QP backend.
    pub backend: crate::qp::BackendKind,
    /// Discretisation of model and plant.
    pub discretisation: crate::model::xy_table::Discretisation,
    /// v_max, mm per sample.
    pub v_max: f64,
}

impl Default for ReproduceOptions {
    fn default() -> Self {
        ReproduceOptions {
            contraction: true,
            backend: crate::qp::BackendKind::Clarabel,
            discretisation: crate::model::xy_table::Discretisation::Zoh,
            v_max: REFERENCE_V_MAX,
        }
    }
}

/// The controller settings of one Table III row under `opts`.
pub fn settings_for(row: &TableIIIRow, opts: &ReproduceOptions) -> ControllerSettings {
    let mut s = ControllerSettings::paper(row.q_c, row.q_theta, opts.v_max);
    s.backend = opts.backend;
    if opts.contraction {
        s.contraction = Some(crate::contraction::ContractionSettings::paper());
    }
    s
}

/// Runs one row of Table III on the reference contour.
pub fn run_row(row: &TableIIIRow, opts: &ReproduceOptions) -> Result<RunResult, SetupError> {
    run_row_observed(row, opts, &mut |_| {})
}

/// [`run_row`] calling `observe` after every step (see [`crate::simulation::ClosedLoop::run_observed`]).
pub fn run_row_observed(
    row: &TableIIIRow,
    opts: &ReproduceOptions,
    observe: &mut dyn FnMut(&Step<'_, '_>),
) -> Result<RunResult, SetupError> {
    let path = reference_path();
    let sim = SimulationSettings::nominal(opts.discretisation);
    let (xi0, theta0) = crate::simulation::rest_at_start(&path, &sim.controller_model());
    let run = crate::simulation::closed_loop(&path, &sim, &settings_for(row, opts), xi0, theta0)?;
    Ok(run.run_observed(observe))
}

/// The `path` header entry of the reference runs.
pub const REFERENCE_PATH_NAME: &str = "reference contour (src/reference.rs, spec/table3.md)";

/// The header of a golden file for one row (spec/golden-format.md).
#[cfg(feature = "golden")]
pub fn golden_header(row: &TableIIIRow, opts: &ReproduceOptions) -> std::collections::BTreeMap<String, String> {
    let ts = crate::model::xy_table::PlantParams::table_ii().ts;
    let discretisation = opts.discretisation.to_string();
    crate::golden::header("mpcc reproduce", REFERENCE_PATH_NAME, &discretisation, ts, &settings_for(row, opts))
}

/// Finds the v_max at which the (q_c, q_θ) = (10, 10) run's traversal time is closest to
/// `target` s by bisection on [lo, hi] (traversal time decreases with v_max), without the
/// contraction constraint. Returns (v_max, traversal time).
///
/// The bracket must contain the target, t(hi) ≤ target ≤ t(lo) (a run that does not complete
/// counts as an infinite time), and `iterations` is in 1..=60; otherwise an error names `--lo` /
/// `--hi` with the times at both ends, or `--iterations` (the command's options).
pub fn calibrate_v_max(
    target: f64,
    mut lo: f64,
    mut hi: f64,
    iterations: usize,
    discretisation: crate::model::xy_table::Discretisation,
) -> Result<(f64, f64), SetupError> {
    let row = TABLE_III[0];
    let time_at = |v: f64| -> Result<f64, SetupError> {
        let opts = ReproduceOptions { contraction: false, v_max: v, discretisation, ..ReproduceOptions::default() };
        Ok(run_row(&row, &opts)?.summary.traversal_time.unwrap_or(f64::INFINITY))
    };
    if !(1..=60).contains(&iterations) {
        return Err(crate::error::OutOfRange::new("--iterations", iterations, "in 1..=60").into());
    }
    crate::error::require_positive("--lo", lo)?;
    if !(hi.is_finite() && hi > lo) {
        return Err(crate::error::OutOfRange::new("--hi", hi, format!("finite and greater than --lo = {lo}")).into());
    }
    let (t_lo, t_hi) = (time_at(lo)?, time_at(hi)?);
    if !(t_hi <= target && target <= t_lo) {
        return Err(crate::error::OutOfRange::new(
            "--lo, --hi",
            format!("[{lo}, {hi}] mm/sample, whose runs take {t_lo} s and {t_hi} s"),
            format!("a bracket whose traversal times enclose the target {target} s (time falls as v_max grows)"),
        )
        .into());
    }
    let mut best = if (t_lo - target).abs() < (t_hi - target).abs() { (lo, t_lo) } else { (hi, t_hi) };
    for _ in 0..iterations {
        let mid = 0.5 * (lo + hi);
        let t = time_at(mid)?;
        if (t - target).abs() < (best.1 - target).abs() {
            best = (mid, t);
        }
        if t > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(best)
}

/// The model-mismatch and disturbance cases of spec/robustness.md: (name, simulation settings).
/// The controller always uses Table II with ZOH (except the Euler-model case).
pub fn robustness_cases() -> Vec<(String, SimulationSettings)> {
    use crate::model::xy_table::{Discretisation, PlantParams};
    use crate::simulation::{Disturbance, MeasurementNoise};
    let nominal = SimulationSettings::nominal(Discretisation::Zoh);
    let with_plant = |name: &str, f: &dyn Fn(&mut PlantParams)| {
        let mut s = nominal.clone();
        f(&mut s.plant);
        (name.to_string(), s)
    };
    let mut cases = vec![("nominal".to_string(), nominal.clone())];
    for scale in [0.8, 1.2] {
        let pct = ((scale - 1.0) * 100.0_f64).round();
        cases.push(with_plant(&format!("inertia J_m, J_l {pct:+}%"), &|p| {
            p.j_m *= scale;
            p.j_l *= scale;
        }));
        cases.push(with_plant(&format!("stiffness k {pct:+}%"), &|p| p.k *= scale));
        cases.push(with_plant(&format!("friction b_m, b_l {pct:+}%"), &|p| {
            p.b_m *= scale;
            p.b_l *= scale;
        }));
    }
    let mut euler = nominal.clone();
    euler.model_discretisation = Discretisation::Euler;
    cases.push(("controller on Euler (33), plant ZOH".to_string(), euler));
    let mut dist = nominal.clone();
    dist.disturbance = Some(Disturbance { start: 200, torque: [0.05, -0.05] });
    dist.max_steps = Some(2000);
    cases.push(("step torque ±0.05 N m on the loads from 0.2 s".to_string(), dist));
    for std in [1e-3, 1e-2] {
        let mut n = nominal.clone();
        n.noise = Some(MeasurementNoise { std, seed: 7 });
        cases.push((format!("measurement noise σ = {} µm on x, y", std * 1e3), n));
    }
    cases
}
