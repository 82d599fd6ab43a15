//! Quintic spline through waypoints, approximately arc-length parameterised by the method of
//! the paper's ref. [9] (Wang, Kearney, Atkinson 2002):
//!
//! 1. fit a C² spline through the waypoints on chord-length parameters t (a quintic Hermite
//!    spline whose knot derivatives come from the natural cubic spline through the same points);
//! 2. compute each segment's arc length by Gauss–Legendre quadrature;
//! 3. re-sample every segment at equal arc-length steps, finding t by safeguarded Newton root
//!    finding on s(t) − s_j;
//! 4. re-fit a quintic Hermite spline on the arc-length knots, with the exact position, unit
//!    tangent and curvature vector d²P/ds² of the first curve at each new knot.
//!
//! New knots include the old ones, so every new segment lies inside one polynomial piece of the
//! first curve. Position, tangent and curvature are continuous at every knot by construction;
//! the speed |dP/dθ| equals 1 at the knots and deviates from 1 between them by an amount that
//! shrinks like h⁶ (measured in `tests/spec_path.rs`).

use super::{unwrap_near, Path, PathPoint};
use crate::error::{require_finite, require_in, OutOfRange, PathError};
use crate::limits::{MAX_COORDINATE, MAX_KNOTS, MAX_WAYPOINTS, MIN_FEATURE, MIN_KNOT_SPACING, SPEED_TOLERANCE};
use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

mod arclength;
use arclength::{arc_length, resample, speed_error, Work};

/// Settings of the arc-length re-fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SplineOptions {
    /// Largest arc-length step between knots of the re-fitted spline, mm.
    pub max_knot_spacing: f64,
    /// Target for max | ‖dP/dθ‖ − 1 |: a piece's knots are doubled until the speed error
    /// sampled between them is below it (at most 12 doublings, and within `max_knots`).
    pub speed_tolerance: f64,
    /// Most knots of the arc-length spline, both ends included: 2 to [`MAX_KNOTS`]. A path that
    /// needs more at `max_knot_spacing` is refused; the doubling stops where it would exceed it
    /// ([`SplineReport::within_tolerance`] then says so).
    pub max_knots: usize,
}

impl Default for SplineOptions {
    fn default() -> Self {
        SplineOptions { max_knot_spacing: 0.5, speed_tolerance: 1e-7, max_knots: MAX_KNOTS }
    }
}

/// What the construction of a [`QuinticSpline`] did (steps 2-4 of ref. \[9\]) and what it
/// achieved: the figures a user needs to trust the arc-length parameterisation of (2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SplineReport {
    /// Knots of the arc-length spline, both ends included.
    pub knots: usize,
    /// For each waypoint segment, how many times its knot count was doubled.
    pub doublings: Vec<u32>,
    /// max | ‖dP/dθ‖ − 1 | at 7 interior points (q/8, q = 1..7) of every piece: the figure
    /// compared with `speed_tolerance`.
    pub speed_error: f64,
    /// `speed_error ≤ speed_tolerance`. False when a segment stopped doubling at 12 doublings or
    /// at `max_knots`.
    pub within_tolerance: bool,
    /// Arc-length inversions s(t) = s_j solved, one per interior knot of every resampling.
    pub inversions: usize,
    /// Their iterations, Newton and bisection together (each one quadrature of s(t)).
    pub inversion_iterations: usize,
    /// Of those, the bisection steps: the Newton step left the bracket.
    pub bisections: usize,
    /// max |s(t_j) − s_j| over every inversion, mm.
    pub max_inversion_residual: f64,
}

/// One quintic Hermite piece on [t0, t0 + h], coefficients in the local variable (t − t0)/h.
#[derive(Debug, Clone, PartialEq)]
struct Piece {
    t0: f64,
    h: f64,
    cx: [f64; 6],
    cy: [f64; 6],
}

/// Position, first and second derivative at a knot.
#[derive(Debug, Clone, Copy)]
struct Jet {
    p: Vector2<f64>,
    d1: Vector2<f64>,
    d2: Vector2<f64>,
}

fn hermite5(p0: f64, d0: f64, dd0: f64, p1: f64, d1: f64, dd1: f64, h: f64) -> [f64; 6] {
    let dp = p1 - p0;
    let h2 = h * h;
    [
        p0,
        h * d0,
        0.5 * h2 * dd0,
        10.0 * dp - (6.0 * d0 + 4.0 * d1) * h - 0.5 * (3.0 * dd0 - dd1) * h2,
        -15.0 * dp + (8.0 * d0 + 7.0 * d1) * h + 0.5 * (3.0 * dd0 - 2.0 * dd1) * h2,
        6.0 * dp - 3.0 * (d0 + d1) * h - 0.5 * (dd0 - dd1) * h2,
    ]
}

/// Value, first and second derivative of Σ c_k τ^k with respect to τ.
#[inline]
fn poly5(c: &[f64; 6], t: f64) -> (f64, f64, f64) {
    let v = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))));
    let d = c[1] + t * (2.0 * c[2] + t * (3.0 * c[3] + t * (4.0 * c[4] + t * 5.0 * c[5])));
    let dd = 2.0 * c[2] + t * (6.0 * c[3] + t * (12.0 * c[4] + t * 20.0 * c[5]));
    (v, d, dd)
}

impl Piece {
    fn from_jets(t0: f64, h: f64, a: &Jet, b: &Jet) -> Piece {
        Piece {
            t0,
            h,
            cx: hermite5(a.p.x, a.d1.x, a.d2.x, b.p.x, b.d1.x, b.d2.x, h),
            cy: hermite5(a.p.y, a.d1.y, a.d2.y, b.p.y, b.d1.y, b.d2.y, h),
        }
    }

    /// Position and derivatives with respect to the global parameter.
    fn jet(&self, t: f64) -> Jet {
        let tl = (t - self.t0) / self.h;
        let (x, dx, ddx) = poly5(&self.cx, tl);
        let (y, dy, ddy) = poly5(&self.cy, tl);
        let ih = 1.0 / self.h;
        Jet { p: Vector2::new(x, y), d1: Vector2::new(dx, dy) * ih, d2: Vector2::new(ddx, ddy) * (ih * ih) }
    }

    fn speed(&self, t: f64) -> f64 {
        self.jet(t).d1.norm()
    }
}

/// The natural cubic spline through (t_i, y_i) (t increasing, at least 2 points): its first and
/// second derivatives at the knots, the Hermite data from which [`QuinticSpline::through`]
/// starts the arc-length spline of (2) (ref. \[9\], spec/s2-problem.md). The second derivatives solve `h_{i−1} M_{i−1} + 2 (h_{i−1} + h_i) M_i + h_i M_{i+1} =
/// 6 (Δ_i − Δ_{i−1})` with M_0 = M_n = 0 (h_i = t_{i+1} − t_i, Δ_i = (y_{i+1} − y_i)/h_i).
/// The error names the first bad argument: fewer than 2 points, y of another length, a t or y
/// that is not finite, or a t not above the one before it.
pub fn natural_cubic_derivatives(t: &[f64], y: &[f64]) -> Result<(Vec<f64>, Vec<f64>), OutOfRange> {
    if t.len() < 2 {
        return Err(OutOfRange::new("t", format!("{} points", t.len()), "at least 2 points"));
    }
    if y.len() != t.len() {
        return Err(OutOfRange::new("y", format!("{} points", y.len()), format!("{} points, as t", t.len())));
    }
    for i in 0..t.len() {
        require_finite(&format!("t[{i}]"), t[i])?;
        require_finite(&format!("y[{i}]"), y[i])?;
        if i > 0 && t[i] <= t[i - 1] {
            return Err(OutOfRange::new(format!("t[{i}]"), t[i], format!("above t[{}] = {}", i - 1, t[i - 1])));
        }
    }
    Ok(natural_cubic(t, y))
}

/// [`natural_cubic_derivatives`] on arguments known to be valid (the chord lengths of `through`).
fn natural_cubic(t: &[f64], y: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let n = t.len() - 1;
    let mut m = vec![0.0; n + 1];
    if n >= 2 {
        // Thomas algorithm on the interior equations, M_0 = M_n = 0.
        let h: Vec<f64> = (0..n).map(|i| t[i + 1] - t[i]).collect();
        let mut diag = vec![0.0; n + 1];
        let mut rhs = vec![0.0; n + 1];
        for i in 1..n {
            diag[i] = 2.0 * (h[i - 1] + h[i]);
            rhs[i] = 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1]);
        }
        for i in 2..n {
            let w = h[i - 1] / diag[i - 1];
            diag[i] -= w * h[i - 1];
            rhs[i] -= w * rhs[i - 1];
        }
        for i in (1..n).rev() {
            m[i] = (rhs[i] - h[i] * m[i + 1]) / diag[i];
        }
    }
    let mut d = vec![0.0; n + 1];
    for i in 0..n {
        let h = t[i + 1] - t[i];
        d[i] = (y[i + 1] - y[i]) / h - h * (2.0 * m[i] + m[i + 1]) / 6.0;
    }
    let h = t[n] - t[n - 1];
    d[n] = (y[n] - y[n - 1]) / h + h * (m[n - 1] + 2.0 * m[n]) / 6.0;
    (d, m)
}

/// Arc-length parameterised quintic spline (eq. (2) with ds/dθ ≈ 1; ref. \[9\]).
#[derive(Debug, Clone, PartialEq)]
pub struct QuinticSpline {
    pieces: Vec<Piece>,
    /// Unwrapped tangent angle at the start of each piece.
    phi0: Vec<f64>,
    theta_s: f64,
    waypoints: Vec<[f64; 2]>,
    report: SplineReport,
}

impl QuinticSpline {
    /// Fits the spline through `waypoints`: 2 to [`MAX_WAYPOINTS`] of them, each coordinate finite
    /// and within ±[`MAX_COORDINATE`] mm, no two consecutive within [`MIN_FEATURE`]; at most
    /// `options.max_knots` knots in all.
    pub fn through(waypoints: &[[f64; 2]], options: SplineOptions) -> Result<Self, PathError> {
        check_input(waypoints, &options)?;
        let base = first_curve(waypoints);
        let fit = refit(waypoints, &base, &options)?;
        Ok(assemble(fit, waypoints, &options))
    }

    /// What the construction did and achieved: knots, doublings, the sampled speed error and
    /// the work of the arc-length inversions.
    pub fn report(&self) -> &SplineReport {
        &self.report
    }

    /// The waypoints the spline passes through.
    pub fn waypoints(&self) -> &[[f64; 2]] {
        &self.waypoints
    }

    /// θ at the knots of the arc-length spline (θs first, 0 last).
    pub fn knots(&self) -> Vec<f64> {
        let mut k: Vec<f64> = self.pieces.iter().map(|p| p.t0).collect();
        k.push(0.0);
        k
    }

    fn piece_index(&self, theta: f64) -> usize {
        let idx = self.pieces.partition_point(|p| p.t0 <= theta);
        idx.saturating_sub(1).min(self.pieces.len() - 1)
    }
}

fn too_many_knots(count: f64, options: SplineOptions) -> PathError {
    PathError::Parameter(OutOfRange::new(
        "path.options.max_knot_spacing",
        options.max_knot_spacing,
        format!(
            "large enough for at most path.options.max_knots = {} knots (the path needs {count:e}: a shorter path or \
             a wider spacing)",
            options.max_knots
        ),
    ))
}

impl Path for QuinticSpline {
    fn theta_start(&self) -> f64 {
        self.theta_s
    }

    fn fit_report(&self) -> Option<&SplineReport> {
        Some(&self.report)
    }

    fn point(&self, theta: f64) -> PathPoint {
        let th = theta.clamp(self.theta_s, 0.0);
        let i = self.piece_index(th);
        let j = self.pieces[i].jet(th);
        let phi = unwrap_near(j.d1.y.atan2(j.d1.x), self.phi0[i]);
        PathPoint::new(th, j.p, j.d1, j.d2, phi)
    }

    fn jet(&self, theta: f64) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        let th = theta.clamp(self.theta_s, 0.0);
        let j = self.pieces[self.piece_index(th)].jet(th);
        (j.p, j.d1, j.d2)
    }

    fn breakpoints(&self) -> Vec<f64> {
        self.knots()
    }

    /// Per piece, ∇²p is a cubic in the local variable, so `∇²pᵀ S ∇²p` is a polynomial of degree
    /// 6 whose maximum on the piece is bounded by [`super::bound::max_on_unit_interval`]
    /// (Bernstein coefficients with subdivision, to 1e-10 relative); the bound is the largest over
    /// the pieces, ∞ if any coefficient is not finite.
    fn second_derivative_bound(&self, s: &Matrix2<f64>) -> f64 {
        let mut worst: f64 = 0.0;
        for p in &self.pieces {
            let ih2 = 1.0 / (p.h * p.h);
            let dd = |c: &[f64; 6]| [2.0 * c[2] * ih2, 6.0 * c[3] * ih2, 12.0 * c[4] * ih2, 20.0 * c[5] * ih2];
            let (ax, ay) = (dd(&p.cx), dd(&p.cy));
            let mut f = [0.0; 7];
            for i in 0..4 {
                for j in 0..4 {
                    f[i + j] += s[(0, 0)] * ax[i] * ax[j] + 2.0 * s[(0, 1)] * ax[i] * ay[j] + s[(1, 1)] * ay[i] * ay[j];
                }
            }
            let m = super::bound::max_on_unit_interval(&f, 1e-10);
            if !m.is_finite() {
                return f64::INFINITY;
            }
            worst = worst.max(m);
        }
        worst.max(0.0).sqrt()
    }
}

/// The options and the waypoints of [`QuinticSpline::through`] against their ranges
/// (spec/robustness.md).
fn check_input(waypoints: &[[f64; 2]], options: &SplineOptions) -> Result<(), PathError> {
    require_in("path.options.max_knot_spacing", options.max_knot_spacing, MIN_KNOT_SPACING, MAX_COORDINATE)?;
    require_in("path.options.speed_tolerance", options.speed_tolerance, SPEED_TOLERANCE.0, SPEED_TOLERANCE.1)?;
    if !(2..=MAX_KNOTS).contains(&options.max_knots) {
        return Err(PathError::Parameter(OutOfRange::new(
            "path.options.max_knots",
            options.max_knots,
            format!("2 to {MAX_KNOTS} knots"),
        )));
    }
    if waypoints.len() < 2 || waypoints.len() > MAX_WAYPOINTS {
        return Err(PathError::Parameter(OutOfRange::new(
            "path.waypoints",
            format!("{} points", waypoints.len()),
            format!("2 to {MAX_WAYPOINTS} points"),
        )));
    }
    for (i, w) in waypoints.iter().enumerate() {
        if !(w[0].is_finite() && w[1].is_finite() && w[0].abs() <= MAX_COORDINATE && w[1].abs() <= MAX_COORDINATE) {
            return Err(PathError::Parameter(OutOfRange::new(
                format!("path.waypoints[{i}]"),
                crate::error::show_point(*w),
                format!("finite coordinates within ±{MAX_COORDINATE:e} mm"),
            )));
        }
    }
    for i in 1..waypoints.len() {
        let d =
            ((waypoints[i][0] - waypoints[i - 1][0]).powi(2) + (waypoints[i][1] - waypoints[i - 1][1]).powi(2)).sqrt();
        if d <= MIN_FEATURE {
            return Err(PathError::Parameter(OutOfRange::new(
                format!("path.waypoints[{i}]"),
                crate::error::show_point(waypoints[i]),
                format!(
                    "more than {MIN_FEATURE:e} mm from path.waypoints[{}] (no repeated consecutive waypoints)",
                    i - 1
                ),
            )));
        }
    }
    Ok(())
}

/// Step 1: the first curve, a natural cubic on chord-length parameters, as quintic pieces.
fn first_curve(waypoints: &[[f64; 2]]) -> Vec<Piece> {
    // Step 1: the first curve, on chord-length parameters.
    let mut t = vec![0.0];
    for i in 1..waypoints.len() {
        let d =
            ((waypoints[i][0] - waypoints[i - 1][0]).powi(2) + (waypoints[i][1] - waypoints[i - 1][1]).powi(2)).sqrt();
        t.push(t[i - 1] + d);
    }
    let xs: Vec<f64> = waypoints.iter().map(|w| w[0]).collect();
    let ys: Vec<f64> = waypoints.iter().map(|w| w[1]).collect();
    let (dx, ddx) = natural_cubic(&t, &xs);
    let (dy, ddy) = natural_cubic(&t, &ys);
    let jets: Vec<Jet> = (0..waypoints.len())
        .map(|i| Jet {
            p: Vector2::new(xs[i], ys[i]),
            d1: Vector2::new(dx[i], dy[i]),
            d2: Vector2::new(ddx[i], ddy[i]),
        })
        .collect();
    (0..waypoints.len() - 1).map(|i| Piece::from_jets(t[i], t[i + 1] - t[i], &jets[i], &jets[i + 1])).collect()
}

/// What steps 2-4 give: the knots (s, the exact jet in s) and how they were reached.
struct Refit {
    knots: Vec<(f64, Jet)>,
    doublings: Vec<u32>,
    speed_error: f64,
    work: Work,
    /// The path length, mm (−θs).
    length: f64,
}

/// Steps 2-4: equal arc-length knots within each piece of the first curve, exact jets there, and
/// the re-fit; a piece's knot count doubles until its re-fitted speed is within the tolerance.
fn refit(waypoints: &[[f64; 2]], base: &[Piece], options: &SplineOptions) -> Result<Refit, PathError> {
    // Steps 2-4: equal arc-length knots within each piece, exact jets there, re-fit; the
    // knot count of a piece doubles until the re-fitted speed is within the tolerance.
    let mut work = Work::default();
    let mut knots: Vec<(f64, Jet)> = Vec::new(); // (s, jet in s)
    let mut s_acc = 0.0;
    let lengths: Vec<f64> = base.iter().map(|p| arc_length(p, p.t0, p.t0 + p.h)).collect();
    // in f64: a long path at a fine spacing overflows a count before the budget refuses it
    let planned: f64 = 1.0 + lengths.iter().map(|l| (l / options.max_knot_spacing).ceil().max(1.0)).sum::<f64>();
    // (a NaN length, which finite waypoints cannot give, is refused below as not regular)
    if planned > options.max_knots as f64 {
        return Err(too_many_knots(planned, *options));
    }
    // the knots of the whole spline as planned so far; a doubling of m adds m more
    let mut total = planned as usize;
    let mut doublings = Vec::with_capacity(base.len());
    let mut speed_error_max: f64 = 0.0;
    for (pi, piece) in base.iter().enumerate() {
        let len = lengths[pi];
        let mut m = ((len / options.max_knot_spacing).ceil() as usize).max(1);
        let mut local = resample(piece, len, m, &mut work);
        let mut error = speed_error(&local);
        let mut doubled = 0;
        while doubled < 12 && error > options.speed_tolerance && total + m <= options.max_knots {
            total += m;
            m *= 2;
            doubled += 1;
            local = resample(piece, len, m, &mut work);
            error = speed_error(&local);
        }
        // the arc-length jets divide by the first curve's speed: a waypoint where the curve
        // stops and turns back (a cusp, e.g. [0,0], [10,0], [0,0]) has none
        let regular =
            local.iter().all(|(_, j)| [j.p.x, j.p.y, j.d1.x, j.d1.y, j.d2.x, j.d2.y].iter().all(|v| v.is_finite()));
        if !(regular && len.is_finite()) {
            return Err(PathError::Parameter(OutOfRange::new(
                format!("path.waypoints[{}..={}]", pi, pi + 1),
                format!("{:?} to {:?}", waypoints[pi], waypoints[pi + 1]),
                "a regular curve: the spline through the waypoints stops (speed 0) on this segment, \
                 a cusp or reversal, so it has no arc-length parameterisation",
            )));
        }
        // a near-cusp: 12 doublings cannot resolve the turn, and a speed error above the
        // largest tolerance one may ask for (1) means θ is not arc length at all
        if error > SPEED_TOLERANCE.1 {
            return Err(PathError::Parameter(OutOfRange::new(
                format!("path.waypoints[{}..={}]", pi, pi + 1),
                format!("{:?} to {:?}", waypoints[pi], waypoints[pi + 1]),
                format!(
                    "a curve the arc-length re-fit can follow: its speed error on this segment is {error:.3e} \
                     after {doubled} doublings, above {:e} (a near-cusp or sharp reversal: smooth the turn or \
                     add waypoints)",
                    SPEED_TOLERANCE.1
                ),
            )));
        }
        doublings.push(doubled);
        speed_error_max = speed_error_max.max(error);
        let first = if pi == 0 { 0 } else { 1 };
        for (s, jet) in local.into_iter().skip(first) {
            knots.push((s_acc + s, jet));
        }
        s_acc += len;
    }
    debug_assert_eq!(knots.len(), total);
    Ok(Refit { knots, doublings, speed_error: speed_error_max, work, length: s_acc })
}

/// The spline from the re-fit's knots: the pieces over θ ∈ [θs, 0], the tangent angles unwrapped
/// from piece to piece, and the report.
fn assemble(fit: Refit, waypoints: &[[f64; 2]], options: &SplineOptions) -> QuinticSpline {
    let knots = &fit.knots;
    let theta_s = -fit.length;
    let mut pieces = Vec::with_capacity(knots.len() - 1);
    let mut phi0 = Vec::with_capacity(knots.len() - 1);
    let mut phi_prev = knots[0].1.d1.y.atan2(knots[0].1.d1.x);
    for w in knots.windows(2) {
        let (s0, a) = (w[0].0, &w[0].1);
        let (s1, b) = (w[1].0, &w[1].1);
        pieces.push(Piece::from_jets(s0 + theta_s, s1 - s0, a, b));
        let phi = unwrap_near(a.d1.y.atan2(a.d1.x), phi_prev);
        phi0.push(phi);
        phi_prev = phi;
    }
    let report = SplineReport {
        knots: knots.len(),
        doublings: fit.doublings,
        speed_error: fit.speed_error,
        within_tolerance: fit.speed_error <= options.speed_tolerance,
        inversions: fit.work.inversions,
        inversion_iterations: fit.work.iterations,
        bisections: fit.work.bisections,
        max_inversion_residual: fit.work.max_residual,
    };
    QuinticSpline { pieces, phi0, theta_s, waypoints: waypoints.to_vec(), report }
}
