use super::{Path, PathPoint};
use crate::error::{OutOfRange, PathError};
use nalgebra::{Matrix2, Vector2};

/// A straight segment from `start` to `end`, exactly arc-length parameterised.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    start: Vector2<f64>,
    dir: Vector2<f64>,
    len: f64,
}

impl Line {
    /// A segment; the two ends must be finite and distinct.
    pub fn new(start: [f64; 2], end: [f64; 2]) -> Result<Self, PathError> {
        for (name, p) in [("path.start", start), ("path.end", end)] {
            if !(p[0].is_finite() && p[1].is_finite()) {
                return Err(PathError::Parameter(OutOfRange::new(name, format!("{p:?}"), "finite coordinates")));
            }
        }
        let s = Vector2::from(start);
        let d = Vector2::from(end) - s;
        let len = d.norm();
        if len <= 1e-9 {
            return Err(PathError::Parameter(OutOfRange::new(
                "path.end",
                format!("{end:?}"),
                "distinct from path.start",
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
