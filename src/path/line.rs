use super::{Path, PathPoint};
use crate::error::{OutOfRange, PathError};
use crate::limits::{MAX_COORDINATE, MIN_FEATURE};
use nalgebra::{Matrix2, Vector2};

/// A straight segment from `start` to `end`, exactly arc-length parameterised.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    start: Vector2<f64>,
    dir: Vector2<f64>,
    len: f64,
}

impl Line {
    /// A segment; the ends must have finite coordinates within ±[`MAX_COORDINATE`] mm and be more
    /// than [`MIN_FEATURE`] apart.
    pub fn new(start: [f64; 2], end: [f64; 2]) -> Result<Self, PathError> {
        for (name, p) in [("path.start", start), ("path.end", end)] {
            if !(p[0].is_finite() && p[1].is_finite() && p[0].abs() <= MAX_COORDINATE && p[1].abs() <= MAX_COORDINATE) {
                return Err(PathError::Parameter(OutOfRange::new(
                    name,
                    crate::error::show_point(p),
                    format!("finite coordinates within ±{MAX_COORDINATE:e} mm"),
                )));
            }
        }
        let s = Vector2::from(start);
        let d = Vector2::from(end) - s;
        let len = d.norm();
        if len <= MIN_FEATURE {
            return Err(PathError::Parameter(OutOfRange::new(
                "path.end",
                crate::error::show_point(end),
                format!("more than {MIN_FEATURE:e} mm from path.start"),
            )));
        }
        Ok(Line { start: s, dir: d / len, len })
    }
}

impl Path for Line {
    fn theta_start(&self) -> f64 {
        -self.len
    }

    fn point(&self, theta: f64) -> PathPoint {
        let th = theta.clamp(-self.len, 0.0);
        let s = th + self.len;
        PathPoint::new(th, self.start + self.dir * s, self.dir, Vector2::zeros(), self.dir.y.atan2(self.dir.x))
    }

    /// Exact: ∇²p = 0.
    fn second_derivative_bound(&self, _s: &Matrix2<f64>) -> f64 {
        0.0
    }
}
