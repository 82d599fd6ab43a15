//! Contours given as lines and arcs (as machining programs give them), made C² for Assumption 4:
//! each segment is sampled at equal steps no longer than a spacing h, and the arc-length quintic
//! spline interpolates the samples. A line-arc joint has a curvature jump that no C² curve can
//! follow; the spline smooths it over about one step, and its deviation from the segments shrinks
//! like h² (spec/table3.md, "Reference contour": 1.5 µm at h = 0.25 mm on 1 mm corners).
//!
//! ```
//! use mpcc::path::{sample_segments, Path, QuinticSpline, Segment, SplineOptions};
//! use std::f64::consts::FRAC_PI_2;
//! let corner = [
//!     Segment::Line { start: [0.0, 0.0], end: [10.0, 0.0] },
//!     Segment::Arc { centre: [10.0, 2.0], radius: 2.0, start_angle: -FRAC_PI_2, sweep: FRAC_PI_2 },
//!     Segment::Line { start: [12.0, 2.0], end: [12.0, 10.0] },
//! ];
//! let waypoints = sample_segments(&corner, 0.25)?;
//! let path = QuinticSpline::through(&waypoints, SplineOptions::default())?;
//! assert!((path.length() - (18.0 + std::f64::consts::PI)).abs() < 1e-3);
//! # Ok::<(), mpcc::error::PathError>(())
//! ```

use super::{Arc, Line};
use crate::error::{require_in, OutOfRange, PathError};
use crate::limits::{MAX_COORDINATE, MAX_WAYPOINTS, MIN_KNOT_SPACING};
use serde::{Deserialize, Serialize};

/// One segment of a contour.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Segment {
    /// A straight segment, mm.
    Line {
        /// Start point, mm.
        start: [f64; 2],
        /// End point, mm.
        end: [f64; 2],
    },
    /// A circular arc.
    Arc {
        /// Centre, mm.
        centre: [f64; 2],
        /// Radius, mm.
        radius: f64,
        /// Angle of the start point seen from the centre, rad.
        start_angle: f64,
        /// Signed sweep, rad (positive counter-clockwise).
        sweep: f64,
    },
}

impl Segment {
    /// Length, mm.
    pub fn length(&self) -> f64 {
        match *self {
            Segment::Line { start, end } => (end[0] - start[0]).hypot(end[1] - start[1]),
            Segment::Arc { radius, sweep, .. } => radius * sweep.abs(),
        }
    }

    /// The point a fraction `f` ∈ [0, 1] of the way along (exact at both ends for lines).
    pub fn at(&self, f: f64) -> [f64; 2] {
        match *self {
            Segment::Line { start, end } => [start[0] + (end[0] - start[0]) * f, start[1] + (end[1] - start[1]) * f],
            Segment::Arc { centre, radius, start_angle, sweep } => {
                let (s, c) = (start_angle + sweep * f).sin_cos();
                [centre[0] + radius * c, centre[1] + radius * s]
            }
        }
    }

    /// The segment as a path, checked with the bounds of [`Line::new`] and [`Arc::new`].
    pub fn build(&self) -> Result<Box<dyn super::Path>, PathError> {
        Ok(match *self {
            Segment::Line { start, end } => Box::new(Line::new(start, end)?),
            Segment::Arc { centre, radius, start_angle, sweep } => {
                Box::new(Arc::new(centre, radius, start_angle, sweep)?)
            }
        })
    }
}

/// Largest gap between one segment's end and the next one's start, mm: the contour must be
/// continuous (a gap is a typing error, not a feature).
pub const JOIN_TOLERANCE: f64 = 1e-6;

fn segment_error(i: usize, e: PathError) -> PathError {
    let PathError::Parameter(mut o) = e;
    o.field = o.field.replacen("path.", &format!("path.segments[{i}]."), 1);
    PathError::Parameter(o)
}

/// The waypoints of a contour: each segment divided into ⌈length / spacing⌉ equal steps, the
/// joints once. Segments must join within [`JOIN_TOLERANCE`]; spacing in
/// [[`MIN_KNOT_SPACING`], [`MAX_COORDINATE`]] mm; at most [`MAX_WAYPOINTS`] points.
pub fn sample_segments(segments: &[Segment], spacing: f64) -> Result<Vec<[f64; 2]>, PathError> {
    require_in("path.spacing", spacing, MIN_KNOT_SPACING, MAX_COORDINATE)?;
    if segments.is_empty() {
        return Err(PathError::Parameter(OutOfRange::new("path.segments", "none", "at least one segment")));
    }
    let mut count = 1.0;
    for (i, s) in segments.iter().enumerate() {
        s.build().map(|_| ()).map_err(|e| segment_error(i, e))?;
        if i > 0 {
            let (a, b) = (segments[i - 1].at(1.0), s.at(0.0));
            let gap = (b[0] - a[0]).hypot(b[1] - a[1]);
            if gap > JOIN_TOLERANCE {
                return Err(PathError::Parameter(OutOfRange::new(
                    format!("path.segments[{i}]"),
                    format!("start [{}, {}] ({gap:e} mm from the end of segment {})", b[0], b[1], i - 1),
                    format!("within {JOIN_TOLERANCE:e} mm of [{}, {}], the end of segment {}", a[0], a[1], i - 1),
                )));
            }
        }
        count += (s.length() / spacing).ceil().max(1.0);
    }
    if count > MAX_WAYPOINTS as f64 {
        return Err(PathError::Parameter(OutOfRange::new(
            "path.spacing",
            spacing,
            format!("large enough for at most {MAX_WAYPOINTS} waypoints (the contour needs {count:e})"),
        )));
    }
    let mut points = vec![segments[0].at(0.0)];
    for s in segments {
        let m = ((s.length() / spacing).ceil() as usize).max(1);
        points.extend((1..=m).map(|j| s.at(j as f64 / m as f64)));
    }
    Ok(points)
}

impl Segment {
    /// Distance from `q` to the segment (to its nearer end where `q` lies beyond it), mm.
    pub fn distance(&self, q: [f64; 2]) -> f64 {
        match *self {
            Segment::Line { start, end } => {
                let d = [end[0] - start[0], end[1] - start[1]];
                let w = [q[0] - start[0], q[1] - start[1]];
                let f = ((w[0] * d[0] + w[1] * d[1]) / (d[0] * d[0] + d[1] * d[1])).clamp(0.0, 1.0);
                (w[0] - f * d[0]).hypot(w[1] - f * d[1])
            }
            Segment::Arc { centre, radius, start_angle, sweep } => {
                let a = (q[1] - centre[1]).atan2(q[0] - centre[0]);
                // the fraction of the sweep at q's angle, in [0, 1) turns
                let f = ((a - start_angle) / sweep).rem_euclid(std::f64::consts::TAU / sweep.abs());
                if f <= 1.0 {
                    ((q[0] - centre[0]).hypot(q[1] - centre[1]) - radius).abs()
                } else {
                    let (p0, p1) = (self.at(0.0), self.at(1.0));
                    (q[0] - p0[0]).hypot(q[1] - p0[1]).min((q[0] - p1[0]).hypot(q[1] - p1[1]))
                }
            }
        }
    }
}

/// How closely a path follows the segments it was built from ([`segment_fit`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SegmentFit {
    /// Largest distance of a path point nearest this segment from it, mm.
    pub max_distance: f64,
    /// Largest |curvature| at those points, 1/mm (0 for a line followed exactly, 1/r for an arc).
    pub max_curvature: f64,
    /// Smallest radius of curvature there, 1/`max_curvature`, mm.
    pub min_radius: f64,
}

/// Samples `path` at `samples` + 1 equally spaced θ and attributes each point to its nearest
/// segment: per segment, the largest distance and curvature of the points attributed to it.
pub fn segment_fit(path: &dyn super::Path, segments: &[Segment], samples: usize) -> Vec<SegmentFit> {
    let mut fit = vec![SegmentFit { max_distance: 0.0, max_curvature: 0.0, min_radius: f64::INFINITY }; segments.len()];
    let ts = path.theta_start();
    for i in 0..=samples.max(1) {
        let p = path.point(ts - ts * i as f64 / samples.max(1) as f64);
        let q = [p.pos.x, p.pos.y];
        let nearest = segments.iter().map(|s| s.distance(q)).enumerate().min_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((j, d)) = nearest {
            let f = &mut fit[j];
            f.max_distance = f.max_distance.max(d);
            f.max_curvature = f.max_curvature.max(p.curvature().abs());
            f.min_radius = 1.0 / f.max_curvature;
        }
    }
    fit
}
