//! Contouring error (3), its approximation ε̂c (5), the lag approximation ε̂l (6), and their
//! gradients with respect to (x, y, θ), used by the linearisation (11)-(12).
//!
//! Sign convention: with the unit tangent t = (cos φ, sin φ) and the left normal
//! n = (−sin φ, cos φ), ε̂c = −n·(p − p_d) is **positive when the stage is to the right of the
//! direction of travel**, and ε̂l = −t·(p − p_d) is **positive when the stage lags behind**
//! the point (x_d(θ), y_d(θ)).
//!
//! ```
//! use mpcc::contour::{contour_errors, project};
//! use mpcc::path::{Line, Path};
//! let line = Line::new([0.0, 0.0], [10.0, 0.0])?; // travel in +x
//! let e = contour_errors(&line, 3.0, -0.5, -6.0); // half a mm to the right, 1 mm behind θ
//! assert!((e.ec - 0.5).abs() < 1e-12 && (e.el - 1.0).abs() < 1e-12);
//! let pr = project(&line, 3.0, -0.5); // θ_r of (3): the closest point
//! assert!((pr.theta_r - (-7.0)).abs() < 1e-9 && (pr.ec - 0.5).abs() < 1e-12);
//! # Ok::<(), mpcc::error::PathError>(())
//! ```

use crate::error::{require_finite, require_in, OutOfRange};
use crate::path::Path;

/// ε̂c, ε̂l of (5)-(6) at one (x, y, θ) with their gradients ∇ = (∂/∂x, ∂/∂y, ∂/∂θ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContourErrors {
    /// ε̂c of (5), mm.
    pub ec: f64,
    /// ε̂l of (6), mm.
    pub el: f64,
    /// ∇ε̂c with respect to (x, y, θ).
    pub grad_ec: [f64; 3],
    /// ∇ε̂l with respect to (x, y, θ).
    pub grad_el: [f64; 3],
}

/// Eq. (5)-(6) and their gradients at the stage position (x, y) and path parameter θ.
pub fn contour_errors(path: &dyn Path, x: f64, y: f64, theta: f64) -> ContourErrors {
    let pp = path.point(theta);
    let t = pp.tangent();
    let (c, s) = (t.x, t.y);
    let dx = x - pp.pos.x;
    let dy = y - pp.pos.y;
    let w = pp.dphi;
    let (xd1, yd1) = (pp.d1.x, pp.d1.y);
    // ∂/∂θ by the product rule: d(cos φ)/dθ = −sin φ φ', d(sin φ)/dθ = cos φ φ'.
    // Outside [θs, 0] the path is clamped; the derivative of the end point is used there.
    let gc = c * w * dx + s * w * dy - s * xd1 + c * yd1;
    let gl = s * w * dx - c * w * dy + c * xd1 + s * yd1;
    ContourErrors { ec: s * dx - c * dy, el: -c * dx - s * dy, grad_ec: [s, -c, gc], grad_el: [-c, -s, gl] }
}

/// Most samples of the projection's grid: on the 1 km paths the limits allow, 0.05 mm apart.
pub const PROJECTION_SAMPLES: usize = 20_000;

/// The projection θ_r(x, y) of (3) and the true contouring error there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// θ_r: the path parameter of the closest path point (global minimum).
    pub theta_r: f64,
    /// Distance from (x, y) to the path, mm.
    pub distance: f64,
    /// ε^c of (3): sin φ(θ_r)(x − x_d(θ_r)) − cos φ(θ_r)(y − y_d(θ_r)), mm.
    pub ec: f64,
}

/// θ_r(x, y) of (3): the global minimiser of the distance to the path.
///
/// θ_r need not be unique (Fig. 1: a point equidistant from two parts of the path); this returns
/// the smallest minimiser found among the local minima, i.e. the earliest point along the path
/// when two are equally close to within 1e-12 mm (squared distances within 1e-12 (d₁ + d₂)). Method: a uniform grid of at most
/// [`PROJECTION_SAMPLES`] samples (no closer than 0.05 mm) finds every basin wider than its
/// spacing, then a safeguarded Newton refinement of the best few on d/dθ |p − p_d(θ)|² = 0, plus
/// both ends. The cost is independent of the number of spline pieces.
pub fn project(path: &dyn Path, x: f64, y: f64) -> Projection {
    let ts = path.theta_start();
    let len = path.length();
    let n = ((len / 0.05).ceil() as usize).clamp(8, PROJECTION_SAMPLES);
    let mut grid: Vec<f64> = (0..n).map(|j| ts + len * j as f64 / n as f64).collect();
    grid.push(0.0);
    let mut best = (ts, f64::INFINITY);
    best_on_grid(path, x, y, &grid, &mut best);
    projection_at(path, x, y, best)
}

/// Refines the best few local minima of the sampled distance on `grid` (increasing θ) and keeps
/// the closest in `best` (θ, squared distance), the earliest θ on a tie.
fn best_on_grid(path: &dyn Path, x: f64, y: f64, grid: &[f64], best: &mut (f64, f64)) {
    let dist2 = |th: f64| {
        let p = path.jet(th).0;
        (p.x - x).powi(2) + (p.y - y).powi(2)
    };
    let d: Vec<f64> = grid.iter().map(|&t| dist2(t)).collect();
    // Local minima of the sampled distance, best first.
    let mut cand: Vec<usize> = (0..grid.len())
        .filter(|&i| (i == 0 || d[i] <= d[i - 1]) && (i + 1 == grid.len() || d[i] <= d[i + 1]))
        .collect();
    cand.sort_by(|&a, &b| d[a].total_cmp(&d[b]));
    cand.truncate(4);
    for &i in &cand {
        let lo = grid[i.saturating_sub(1)];
        let hi = grid[(i + 1).min(grid.len() - 1)];
        let th = refine(path, x, y, grid[i], lo, hi);
        let dd = dist2(th);
        // a tie is distances within 1e-12 mm: |d² − b²| ≤ 1e-12 (d + b), relative to the
        // squared distance (an absolute 1e-24 mm² is below the rounding of any d² ≳ 1e-8 mm²)
        let tie = 1e-12 * (dd.sqrt() + best.1.sqrt());
        if best.1.is_infinite() || dd < best.1 - tie || (dd <= best.1 + tie && th < best.0) {
            *best = (th, dd);
        }
    }
}

fn projection_at(path: &dyn Path, x: f64, y: f64, best: (f64, f64)) -> Projection {
    let pp = path.point(best.0);
    let t = pp.tangent();
    Projection { theta_r: best.0, distance: best.1.sqrt(), ec: t.y * (x - pp.pos.x) - t.x * (y - pp.pos.y) }
}

/// θ − θ_r as a mismatch along the path: on a closed path ([`Path::is_closed`]) taken modulo the
/// length into [−L/2, L/2], since θs and 0 are the same point.
pub fn theta_mismatch(path: &dyn Path, theta: f64, theta_r: f64) -> f64 {
    let d = theta - theta_r;
    if path.is_closed() {
        let l = path.length();
        d - l * (d / l).round()
    } else {
        d
    }
}

/// θ_r of (3) continued from the previous step's `previous` (a tracked projection): the global
/// projection when it lies within `window` mm of `previous` along the path (modulo the length on
/// a closed path), else the closest point within that window, unless the global projection is
/// nearer than that point by more than `slack` mm (then the stage has left this part of the path,
/// and θ_r goes with it). Where two parts of the path are about equally near (the crossing of a
/// figure-eight, the joint of a closed contour, a curve the stage cuts) the global minimiser
/// jumps between them; the stage does not, so neither does θ_r. `window` is how far θ_r may move
/// in one step; the closed loop uses the lost threshold plus ten times the stage's displacement,
/// and the lost threshold as `slack`.
pub fn track_projection(path: &dyn Path, x: f64, y: f64, previous: f64, window: f64, slack: f64) -> Projection {
    track_from(path, x, y, project(path, x, y), previous, window, slack)
}

/// [`track_projection`] given the global projection `global` of (x, y), for a caller that needs
/// that as well (the closed loop's ε^c): the projection is the costly part.
pub(crate) fn track_from(
    path: &dyn Path,
    x: f64,
    y: f64,
    global: Projection,
    previous: f64,
    window: f64,
    slack: f64,
) -> Projection {
    if theta_mismatch(path, global.theta_r, previous).abs() <= window {
        return global;
    }
    let ts = path.theta_start();
    let mut intervals = vec![((previous - window).max(ts), (previous + window).min(0.0))];
    if path.is_closed() {
        let l = path.length();
        if previous + window > 0.0 {
            intervals.push((ts, (ts + previous + window).min(0.0)));
        }
        if previous - window < ts {
            intervals.push(((previous - window + l).max(ts), 0.0));
        }
    }
    let mut best = (previous.clamp(ts, 0.0), f64::INFINITY);
    for (a, b) in intervals.into_iter().filter(|(a, b)| b > a) {
        let n = (((b - a) / 0.05).ceil() as usize).clamp(8, PROJECTION_SAMPLES);
        let mut grid: Vec<f64> = (0..n).map(|j| a + (b - a) * j as f64 / n as f64).collect();
        grid.push(b);
        best_on_grid(path, x, y, &grid, &mut best);
    }
    if best.1.is_infinite() || best.1.sqrt() > global.distance + slack {
        return global;
    }
    projection_at(path, x, y, best)
}

/// The local step of [`project`] (θ_r of (3)): a minimiser of |p − p_d(θ)|² on [lo, hi], from
/// `th` inside it (Newton on d/dθ, bisection when Newton leaves the bracket or the curvature term
/// makes it ascend; an end of the bracket when d/dθ has one sign on it). For callers that track
/// θ_r from a known neighbourhood, and for checks of the method. x, y must be finite and
/// θs ≤ lo ≤ th ≤ hi ≤ 0; the error names the first argument that is not.
pub fn refine_projection(path: &dyn Path, x: f64, y: f64, th: f64, lo: f64, hi: f64) -> Result<f64, OutOfRange> {
    require_finite("x", x)?;
    require_finite("y", y)?;
    require_in("lo", lo, path.theta_start(), 0.0)?;
    require_in("hi", hi, lo, 0.0)?;
    require_in("th", th, lo, hi)?;
    Ok(refine(path, x, y, th, lo, hi))
}

/// [`refine_projection`] on arguments known to be valid (the grid of [`project`]).
fn refine(path: &dyn Path, x: f64, y: f64, mut th: f64, mut lo: f64, mut hi: f64) -> f64 {
    let g = |t: f64| {
        let (pos, d1, d2) = path.jet(t);
        let r = pos - nalgebra::Vector2::new(x, y);
        (r.dot(&d1), d1.norm_squared() + r.dot(&d2))
    };
    let (glo, _) = g(lo);
    let (ghi, _) = g(hi);
    // Minimum at an end of the bracket.
    if glo >= 0.0 && ghi >= 0.0 {
        return lo;
    }
    if glo <= 0.0 && ghi <= 0.0 {
        return hi;
    }
    for _ in 0..100 {
        let (gv, h) = g(th);
        if gv == 0.0 {
            return th;
        }
        if gv < 0.0 {
            lo = th;
        } else {
            hi = th;
        }
        if hi - lo <= 1e-14 * (1.0 + th.abs()) {
            break;
        }
        let newton = if h > 0.0 { th - gv / h } else { f64::NAN };
        // converged: the Newton step is at the rounding of θ (a bisection step from here would
        // walk away from the minimiser and back, ~40 evaluations for nothing)
        if (newton - th).abs() <= 4.0 * f64::EPSILON * (1.0 + th.abs()) {
            return th;
        }
        let next = if newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
        if next == th {
            return th;
        }
        th = next;
    }
    th
}
