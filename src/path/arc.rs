use super::{Path, PathPoint};
use crate::error::{require_in, OutOfRange, PathError};
use crate::limits::{MAX_COORDINATE, MIN_FEATURE};
use nalgebra::{Matrix2, Vector2};

/// A circular arc, exactly arc-length parameterised: centre, radius, start angle (rad, of
/// the start point seen from the centre) and signed sweep (rad, positive counter-clockwise).
#[derive(Debug, Clone, PartialEq)]
pub struct Arc {
    centre: Vector2<f64>,
    radius: f64,
    start_angle: f64,
    sweep: f64,
}

impl Arc {
    /// An arc: centre within ±[`MAX_COORDINATE`], radius in [[`MIN_FEATURE`], [`MAX_COORDINATE`]] mm,
    /// |start angle| ≤ 1e6 rad, 0 < |sweep| ≤ 2π with a length radius·|sweep| ≥ [`MIN_FEATURE`].
    pub fn new(centre: [f64; 2], radius: f64, start_angle: f64, sweep: f64) -> Result<Self, PathError> {
        require_in("path.centre[0]", centre[0], -MAX_COORDINATE, MAX_COORDINATE)?;
        require_in("path.centre[1]", centre[1], -MAX_COORDINATE, MAX_COORDINATE)?;
        require_in("path.radius", radius, MIN_FEATURE, MAX_COORDINATE)?;
        require_in("path.start_angle", start_angle, -1e6, 1e6)?;
        if !(sweep.is_finite() && sweep.abs() <= std::f64::consts::TAU && radius * sweep.abs() >= MIN_FEATURE) {
            return Err(PathError::Parameter(OutOfRange::new(
                "path.sweep",
                sweep,
                format!("with |sweep| <= 2π and a length radius·|sweep| >= {MIN_FEATURE:e} mm"),
            )));
        }
        Ok(Arc { centre: Vector2::from(centre), radius, start_angle, sweep })
    }
}

impl Path for Arc {
    fn theta_start(&self) -> f64 {
        -self.radius * self.sweep.abs()
    }

    fn point(&self, theta: f64) -> PathPoint {
        let th = theta.clamp(self.theta_start(), 0.0);
        let s = th - self.theta_start();
        let sign = self.sweep.signum();
        let ang = self.start_angle + sign * s / self.radius;
        let (sn, cs) = ang.sin_cos();
        let pos = self.centre + Vector2::new(cs, sn) * self.radius;
        let d1 = Vector2::new(-sn, cs) * sign;
        let d2 = Vector2::new(-cs, -sn) / self.radius;
        PathPoint::new(th, pos, d1, d2, ang + sign * std::f64::consts::FRAC_PI_2)
    }

    /// ∇²p = −(cos a, sin a)/r, so the bound is `max over the swept angles of √(uᵀSu)/r`; taken
    /// as `√λmax(S)/r`, exact when S is a multiple of I (every η_d built from (33)) and an upper
    /// bound otherwise.
    fn second_derivative_bound(&self, s: &Matrix2<f64>) -> f64 {
        let l = s.symmetric_eigenvalues().max();
        if l.is_finite() {
            l.max(0.0).sqrt() / self.radius
        } else {
            f64::INFINITY
        }
    }
}
