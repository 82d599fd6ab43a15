//! The desired geometric path of eq. (2), parameterised by arc length θ ∈ [θs, 0] (§III).
//!
//! A [`Path`] gives the position (x_d, y_d), the first and second derivatives with respect to
//! θ, the tangent angle φ(θ) of (3) (continuous, unwrapped) and the signed curvature. Exact
//! arc-length paths ([`Line`], [`Arc`]) serve exact tests; [`QuinticSpline`] is the
//! approximately arc-length parameterised quintic spline of the paper's ref. \[9\].
//!
//! ```
//! use mpcc::path::{Path, QuinticSpline, SplineOptions};
//! let s = QuinticSpline::through(&[[0.0, 0.0], [10.0, 0.0], [20.0, 10.0]], SplineOptions::default())?;
//! assert!(s.theta_start() < -20.0); // θ ∈ [θs, 0], −θs the length in mm
//! let p = s.point(s.theta_start() / 2.0);
//! assert!((p.d1.norm() - 1.0).abs() < 1e-6); // arc length: |dP/dθ| = 1
//! # Ok::<(), mpcc::error::PathError>(())
//! ```

mod arc;
pub mod bound;
mod handle;
mod line;
mod segments;
mod spline;

pub use arc::Arc;
pub use handle::PathRef;
pub use line::Line;
pub use segments::{sample_segments, segment_fit, Segment, SegmentFit, JOIN_TOLERANCE};
pub use spline::{natural_cubic_derivatives, QuinticSpline, SplineOptions, SplineReport};

use nalgebra::{Matrix2, Vector2};

/// One evaluation of the path at θ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    /// The path parameter θ (mm), clamped into [θs, 0].
    pub theta: f64,
    /// (x_d(θ), y_d(θ)), mm.
    pub pos: Vector2<f64>,
    /// ∇(x_d, y_d) = d/dθ (x_d, y_d); unit length for an arc-length parameterisation.
    pub d1: Vector2<f64>,
    /// ∇²(x_d, y_d), 1/mm.
    pub d2: Vector2<f64>,
    /// Tangent angle φ(θ) of (3), rad, continuous along the path.
    pub phi: f64,
    /// dφ/dθ = (x'y'' − y'x'') / |∇|², rad/mm.
    pub dphi: f64,
}

impl PathPoint {
    /// Builds a point from position and derivatives; `phi` is the unwrapped angle.
    pub fn new(theta: f64, pos: Vector2<f64>, d1: Vector2<f64>, d2: Vector2<f64>, phi: f64) -> Self {
        let cross = d1.x * d2.y - d1.y * d2.x;
        PathPoint { theta, pos, d1, d2, phi, dphi: cross / d1.norm_squared() }
    }

    /// (cos φ, sin φ): the unit tangent.
    #[inline]
    pub fn tangent(&self) -> Vector2<f64> {
        self.d1 / self.d1.norm()
    }

    /// Signed curvature κ = (x'y'' − y'x'') / |∇|³, 1/mm (positive turning left).
    pub fn curvature(&self) -> f64 {
        self.dphi / self.d1.norm()
    }
}

/// A planar path over θ ∈ [θs, 0], eq. (2). Implementations are C² (Assumption 4).
pub trait Path: Send + Sync + std::fmt::Debug {
    /// θs < 0: the parameter at the start of the path; −θs is its length in mm.
    fn theta_start(&self) -> f64;

    /// Evaluates the path at θ, clamped into [θs, 0].
    fn point(&self, theta: f64) -> PathPoint;

    /// Position, first and second derivative at θ (clamped) without the tangent angle — the
    /// projection of (3) evaluates thousands of these per step, and φ needs an atan2.
    fn jet(&self, theta: f64) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        let p = self.point(theta);
        (p.pos, p.d1, p.d2)
    }

    /// Length of the path, mm.
    fn length(&self) -> f64 {
        -self.theta_start()
    }

    /// A certified upper bound of `sup over θ ∈ (θs, 0) of √(∇²p(θ)ᵀ S ∇²p(θ))`, p = (x_d, y_d), for
    /// a symmetric positive semi-definite S: with `S = MᵀM` and ξ_d = M p (Assumption 1's η_d linear
    /// in the position), this is `sup ‖∇²ξ_d‖ = 2G` of Assumption 4. `f64::INFINITY` when the path
    /// cannot be bounded (not C², or unknown): the default, so that a path type without a bound
    /// fails Theorem 1's audit rather than passing it.
    fn second_derivative_bound(&self, s: &Matrix2<f64>) -> f64 {
        let _ = s;
        f64::INFINITY
    }

    /// Parameter values at which the path's pieces join (empty for one-piece paths); used to
    /// bracket the projection of (3) and the maximum of Assumption 4.
    fn breakpoints(&self) -> Vec<f64> {
        vec![self.theta_start(), 0.0]
    }

    /// How well θ is arc length, for a path fitted to it (the quintic spline of ref. \[9\]); None
    /// for the exact lines and arcs.
    fn fit_report(&self) -> Option<&SplineReport> {
        None
    }

    /// Whether the path is closed: its end point (x_d(0), y_d(0)) is its start point within
    /// [`JOIN_TOLERANCE`] (a full circle, a slot, a figure-eight). θ then wraps: a stage a little
    /// past the end is a little past the start, and mismatches in θ are taken modulo the length.
    fn is_closed(&self) -> bool {
        (self.point(self.theta_start()).pos - self.point(0.0).pos).norm() <= JOIN_TOLERANCE
    }
}

/// Wraps `raw` by multiples of 2π so that it lies within π of `reference`.
pub(crate) fn unwrap_near(raw: f64, reference: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    raw + two_pi * ((reference - raw) / two_pi).round()
}
