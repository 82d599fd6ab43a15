//! The bounds every numeric input is validated against (spec/robustness.md, "Input validation"),
//! in one place. They keep the memory and work an input implies bounded and the numerics finite;
//! each is orders of magnitude beyond what a contouring stage needs.
//!
//! ```
//! use mpcc::limits::{required_steps, MAX_STEPS};
//! // the reference contour (165.4 mm) at v_max = 0.225 mm/sample needs at least 736 steps
//! assert_eq!(required_steps(165.4, 0.225), 736);
//! assert!(required_steps(165.4, 1e-9) > MAX_STEPS); // rejected before anything runs
//! ```

/// Largest horizon N: work per step and memory grow linearly with N (the paper: 50).
pub const MAX_HORIZON: usize = 1000;
/// Largest number of steps a run may take (set or derived), so that no run is unbounded.
pub const MAX_STEPS: usize = 10_000_000;
/// Largest |coordinate| of a path (mm): 1 km; beyond it the spline's chord lengths and squared
/// distances lose their digits long before they overflow.
pub const MAX_COORDINATE: f64 = 1e6;
/// Smallest radius of an arc and smallest distance between consecutive waypoints (mm).
pub const MIN_FEATURE: f64 = 1e-6;
/// Most waypoints of a spline.
pub const MAX_WAYPOINTS: usize = 100_000;
/// Most knots of the arc-length spline (each holds one quintic piece).
pub const MAX_KNOTS: usize = 1_000_000;
/// Smallest `max_knot_spacing` (mm).
pub const MIN_KNOT_SPACING: f64 = 1e-3;
/// Range of the spline's `speed_tolerance` (|‖dP/dθ‖ − 1|; 1 turns the refinement off).
pub const SPEED_TOLERANCE: (f64, f64) = (1e-12, 1.0);
/// Largest weight of (8) or entry of R, P, p, α̃: beyond it the QP's data overflow in products.
pub const MAX_WEIGHT: f64 = 1e12;
/// Largest u_max and state-box bound magnitude.
pub const MAX_INPUT: f64 = 1e9;
/// Range of the sample period T_s (s).
pub const SAMPLE_PERIOD: (f64, f64) = (1e-9, 1.0);
/// Range of the interior-point tolerance.
pub const SOLVER_TOL: (f64, f64) = (1e-14, 1e-2);
/// Most interior-point iterations per solve.
pub const MAX_SOLVER_ITER: u32 = 10_000;
/// Largest state dimension n of a model (the dense Riccati structure costs O(N n³) per solve).
pub const MAX_STATES: usize = 200;
/// Largest N (n + n_u + 1)³ of a controller: what one interior-point iteration of the dense
/// Riccati structure costs grows so. At the limit (n = 200, n_u = 50, N = 15: 2.4e8) a cold solve
/// of Procedure 1 takes 7.1 s and a warm step 0.87 s on a 2-core AMD EPYC
/// (`cargo run --release --example step_size`); at N = 1000 one step did not finish in 60 s.
/// The XY table at N = 50 is 6.7e4.
pub const MAX_STAGE_WORK: f64 = 2.5e8;
/// Largest input dimension n_u of a model.
pub const MAX_INPUTS: usize = 50;
/// Most Procedure 1 iterations.
pub const MAX_PROCEDURE1_ITER: usize = 1000;

/// The fewest steps that traverse a path of `length` mm at `v_max` mm per sample.
pub fn required_steps(length: f64, v_max: f64) -> usize {
    let n = (length / v_max).ceil();
    if n.is_finite() && n < usize::MAX as f64 {
        n as usize
    } else {
        usize::MAX
    }
}

/// The default step cap of a run: ten times the fewest steps plus a settling allowance of 1000,
/// within [`MAX_STEPS`] (a run that needs more is rejected, not capped).
pub fn default_max_steps(length: f64, v_max: f64) -> usize {
    required_steps(length, v_max).saturating_mul(10).saturating_add(1000).min(MAX_STEPS)
}
