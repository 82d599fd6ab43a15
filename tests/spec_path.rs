//! Spec tests for the path (2) and the arc-length spline of ref. [9] (spec/s2-problem.md).

use approx::assert_relative_eq;
use mpcc::path::*;
use proptest::prelude::*;

fn max_speed_error(path: &dyn Path, samples: usize) -> f64 {
    (0..=samples)
        .map(|i| path.theta_start() * (1.0 - i as f64 / samples as f64))
        .map(|th| (path.point(th).d1.norm() - 1.0).abs())
        .fold(0.0, f64::max)
}

#[test]
fn line_is_exactly_arc_length() {
    let l = Line::new([1.0, 2.0], [4.0, 6.0]).unwrap();
    assert_relative_eq!(l.theta_start(), -5.0);
    let p = l.point(-2.5);
    assert_relative_eq!(p.pos.x, 2.5, epsilon = 1e-14);
    assert_relative_eq!(p.pos.y, 4.0, epsilon = 1e-14);
    assert_relative_eq!(p.phi, (4.0f64).atan2(3.0));
    assert_eq!(p.curvature(), 0.0);
    assert!(max_speed_error(&l, 100) < 1e-15);
    // clamping outside [θs, 0]
    assert_eq!(l.point(1.0).pos, l.point(0.0).pos);
    assert!(Line::new([0.0, 0.0], [0.0, 0.0]).is_err());
}

#[test]
fn arc_is_exactly_arc_length_with_curvature_one_over_r() {
    let a = Arc::new([0.0, 0.0], 2.0, 0.0, std::f64::consts::PI).unwrap();
    assert_relative_eq!(a.length(), 2.0 * std::f64::consts::PI, max_relative = 1e-15);
    let mid = a.point(a.theta_start() / 2.0);
    assert_relative_eq!(mid.pos.x, 0.0, epsilon = 1e-14);
    assert_relative_eq!(mid.pos.y, 2.0, epsilon = 1e-14);
    assert_relative_eq!(mid.curvature(), 0.5, max_relative = 1e-14);
    assert_relative_eq!(mid.phi, std::f64::consts::PI, max_relative = 1e-14);
    let cw = Arc::new([0.0, 0.0], 2.0, 0.0, -1.0).unwrap();
    assert_relative_eq!(cw.point(-1.0).curvature(), -0.5, max_relative = 1e-14);
    assert!(max_speed_error(&a, 100) < 1e-14);
    assert!(Arc::new([0.0, 0.0], -1.0, 0.0, 1.0).is_err());
    assert!(Arc::new([0.0, 0.0], 1.0, 0.0, 0.0).is_err());
}

#[test]
fn phi_is_unwrapped_along_a_full_circle() {
    // One and a half turns through a spline of a circle: φ grows monotonically past 2π.
    let w: Vec<[f64; 2]> = (0..=18)
        .map(|i| {
            let a = i as f64 * std::f64::consts::PI / 6.0;
            [5.0 * a.cos(), 5.0 * a.sin()]
        })
        .collect();
    let s = QuinticSpline::through(&w, SplineOptions::default()).unwrap();
    let mut prev = s.point(s.theta_start()).phi;
    for i in 1..=1000 {
        let phi = s.point(s.theta_start() * (1.0 - i as f64 / 1000.0)).phi;
        assert!(phi > prev - 1e-9, "φ decreased: {prev} -> {phi}");
        assert!(phi - prev < 0.1, "φ jumped: {prev} -> {phi}");
        prev = phi;
    }
    assert!(prev > 2.9 * std::f64::consts::PI, "total turning {prev}");
}

fn waypoints() -> impl Strategy<Value = Vec<[f64; 2]>> {
    // Random walks: 3-8 steps of 2-20 mm with turns up to ±100°, so no two points coincide.
    (3usize..8, any::<u64>()).prop_map(|(n, seed)| {
        let mut rng = seed;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut pts = vec![[0.0, 0.0]];
        let mut heading = next() * std::f64::consts::TAU;
        for _ in 0..n {
            heading += (next() - 0.5) * 3.5;
            let step = 2.0 + 18.0 * next();
            let last = pts[pts.len() - 1];
            pts.push([last[0] + step * heading.cos(), last[1] + step * heading.sin()]);
        }
        pts
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, .. ProptestConfig::default() })]

    #[test]
    fn spline_is_arc_length_to_1e6_and_hits_its_ends(w in waypoints()) {
        let s = QuinticSpline::through(&w, SplineOptions::default()).unwrap();
        // The re-fit targets 1e-7 at 7 points per piece; 1e-6 allows for the sampling here
        // falling between those points (spec/s2-problem.md, "Accuracy").
        let e = max_speed_error(&s, 20_000);
        prop_assert!(e <= 1e-6, "speed error {e}");
        let first = s.point(s.theta_start()).pos;
        let last = s.point(0.0).pos;
        prop_assert!((first.x - w[0][0]).abs() < 1e-12 && (first.y - w[0][1]).abs() < 1e-12);
        let n = w.len() - 1;
        prop_assert!((last.x - w[n][0]).abs() < 1e-9 && (last.y - w[n][1]).abs() < 1e-9);
        // every waypoint lies on the curve
        for p in &w {
            let d = mpcc::contour::project(&s, p[0], p[1]).distance;
            prop_assert!(d < 1e-9, "waypoint {p:?} is {d} mm off the path");
        }
    }

    /// Spec map: Assumption 4: the path is C² (at the spline knots).
    #[test]
    fn spline_is_c2_at_its_knots(w in waypoints()) {
        let s = QuinticSpline::through(&w, SplineOptions::default()).unwrap();
        let h = 1e-9;
        for &k in s.knots().iter().skip(1).rev().skip(1) {
            let (a, b) = (s.point(k - h), s.point(k + h));
            // Left and right limits 2e-9 apart: position moves by ~2e-9, the tangent by
            // ~2e-9 κ, the curvature vector by ~2e-9 |d³P| — all far below the tolerances.
            prop_assert!((a.pos - b.pos).norm() < 1e-8);
            prop_assert!((a.d1 - b.d1).norm() < 1e-7);
            prop_assert!((a.d2 - b.d2).norm() < 1e-5 * (1.0 + a.d2.norm()), "curvature jump at {k}: {} vs {}", a.d2, b.d2);
            prop_assert!((a.phi - b.phi).abs() < 1e-7);
        }
    }

    #[test]
    fn derivatives_match_finite_differences(w in waypoints(), frac in 0.01f64..0.99) {
        let s = QuinticSpline::through(&w, SplineOptions::default()).unwrap();
        let th = s.theta_start() * frac;
        let h = 1e-5;
        let (m, p, c) = (s.point(th - h), s.point(th + h), s.point(th));
        let fd1 = (p.pos - m.pos) / (2.0 * h);
        let fd2 = (p.d1 - m.d1) / (2.0 * h);
        // central differences: O(h²|d³P|) ≈ 1e-10 plus a possible knot inside [θ−h, θ+h]
        // where d³P jumps: O(h|Δd³P|) ≲ 1e-4.
        prop_assert!((fd1 - c.d1).norm() < 1e-6, "{fd1} vs {}", c.d1);
        prop_assert!((fd2 - c.d2).norm() < 1e-3 * (1.0 + c.d2.norm()), "{fd2} vs {}", c.d2);
        let fdphi = (p.phi - m.phi) / (2.0 * h);
        prop_assert!((fdphi - c.dphi).abs() < 1e-3 * (1.0 + c.dphi.abs()));
    }
}

#[test]
fn spline_speed_error_shrinks_with_knot_spacing() {
    // Quintic Hermite interpolation of the arc-length curve has speed error O(h⁵):
    // halving the spacing divides it by ≈ 32; accept ≥ 16 for the sampled maximum.
    // A gentle curve (radius 20 mm ≫ spacing) so the asymptotic regime applies.
    let w: Vec<[f64; 2]> = (0..=8)
        .map(|i| {
            let a = i as f64 * 0.35;
            [20.0 * a.cos(), 20.0 * a.sin()]
        })
        .collect();
    let coarse = SplineOptions { max_knot_spacing: 1.0, speed_tolerance: 1.0, ..SplineOptions::default() };
    let fine = SplineOptions { max_knot_spacing: 0.5, speed_tolerance: 1.0, ..SplineOptions::default() };
    let e1 = max_speed_error(&QuinticSpline::through(&w, coarse).unwrap(), 50_000);
    let e2 = max_speed_error(&QuinticSpline::through(&w, fine).unwrap(), 50_000);
    assert!(e1 / e2 > 16.0, "coarse {e1:e}, fine {e2:e}");
    // and the adaptive default meets its target on the reference contour
    let e = max_speed_error(&mpcc::reference::reference_path(), 200_000);
    assert!(e < 2e-7, "reference speed error {e:e}");
}

#[test]
fn bad_waypoints_are_rejected_with_field_names() {
    let o = SplineOptions::default();
    let e = QuinticSpline::through(&[[0.0, 0.0]], o).unwrap_err().to_string();
    assert!(e.contains("path.waypoints") && e.contains("2 to 100000 points"), "{e}");
    let e = QuinticSpline::through(&[[0.0, 0.0], [1.0, 0.0], [1.0, 0.0]], o).unwrap_err().to_string();
    assert!(e.contains("path.waypoints[2]") && e.contains("repeated"), "{e}");
    // each coordinate on its own: not finite, or beyond ±1e6 mm (the other one valid)
    for bad in [[f64::NAN, 0.0], [0.0, f64::NAN], [2e6, 0.0], [0.0, -2e6]] {
        let e = QuinticSpline::through(&[[0.0, 0.0], bad], o).unwrap_err().to_string();
        assert!(e.contains("path.waypoints[1]") && e.contains("finite"), "{bad:?}: {e}");
    }
    // a repeat is measured in both coordinates: 1e-7 mm apart at y = 5 is one, 1 mm apart is not
    let e = QuinticSpline::through(&[[0.0, 5.0], [1e-7, 5.0]], o).unwrap_err().to_string();
    assert!(e.contains("path.waypoints[1]") && e.contains("repeated"), "{e}");
    let e = QuinticSpline::through(&[[5.0, 0.0], [5.0, 1e-7]], o).unwrap_err().to_string();
    assert!(e.contains("path.waypoints[1]") && e.contains("repeated"), "{e}");
    assert!(QuinticSpline::through(&[[0.0, 5.0], [1.0, 5.0]], o).is_ok());
    // a reversal (cusp) has no arc-length parameterisation: refused, naming its segment
    let e = QuinticSpline::through(&[[0.0, 0.0], [10.0, 0.0], [0.0, 0.0]], o).unwrap_err().to_string();
    assert!(e.contains("path.waypoints[0..=1]") && e.contains("cusp"), "{e}");
    let bad = SplineOptions { max_knot_spacing: 0.0, ..o };
    assert!(QuinticSpline::through(&[[0.0, 0.0], [1.0, 0.0]], bad)
        .unwrap_err()
        .to_string()
        .contains("max_knot_spacing"));
}

#[test]
fn segment_distance_is_exact_on_both_sides_and_beyond_the_ends() {
    use std::f64::consts::{FRAC_PI_2, PI};
    let line = Segment::Line { start: [0.0, 0.0], end: [4.0, 0.0] };
    assert_eq!(line.distance([2.0, 0.5]), 0.5);
    assert_eq!(line.distance([2.0, -0.5]), 0.5);
    assert_eq!(line.distance([7.0, 4.0]), 5.0); // beyond the end: to (4, 0)
    assert_eq!(line.length(), 4.0);
    // quarter circle of radius 2 from angle π clockwise (sweep −π/2): (−2, 0) to (0, 2)
    let arc = Segment::Arc { centre: [0.0, 0.0], radius: 2.0, start_angle: PI, sweep: -FRAC_PI_2 };
    assert_relative_eq!(arc.distance([-3.0, 3.0]), 18f64.sqrt() - 2.0, epsilon = 1e-15);
    assert_relative_eq!(arc.distance([-0.5, 0.5]), 2.0 - 0.5f64.sqrt(), epsilon = 1e-15);
    // the point at angle −π/4 lies outside the swept angles: distance to the nearer end (−2, 0)
    let q = [3.0 * (-PI / 4.0).cos(), 3.0 * (-PI / 4.0).sin()];
    assert_relative_eq!(arc.distance(q), (q[0] + 2.0).hypot(q[1]).min(q[0].hypot(q[1] - 2.0)), epsilon = 1e-15);
    assert!(arc.distance(q) > 1.0);
    // the same off the origin, with ends (−1, −1) and (1, 1) and a point nearer the start
    let arc2 = Segment::Arc { centre: [1.0, -1.0], radius: 2.0, start_angle: PI, sweep: -FRAC_PI_2 };
    let ends = |q: [f64; 2]| ((q[0] + 1.0).hypot(q[1] + 1.0), (q[0] - 1.0).hypot(q[1] - 1.0));
    let q = [1.0 + 3.0 * (-PI / 3.0).cos(), -1.0 + 3.0 * (-PI / 3.0).sin()];
    let (to_start, to_end) = ends(q);
    assert!(to_start < to_end - 0.4);
    assert_relative_eq!(arc2.distance(q), to_start, epsilon = 1e-14);
    // and one at π/3, off the sweep beyond its end
    let q = [1.0 + 3.0 * (PI / 3.0).cos(), -1.0 + 3.0 * (PI / 3.0).sin()];
    let (to_start, to_end) = ends(q);
    assert!(to_end < to_start - 0.4);
    assert_relative_eq!(arc2.distance(q), to_end, epsilon = 1e-14);
    assert_relative_eq!(arc.at(1.0)[1], 2.0, epsilon = 1e-15);
    assert_relative_eq!(arc.length(), PI, epsilon = 1e-15);
}

#[test]
fn contours_of_segments_must_join_and_name_the_bad_segment() {
    let a = Segment::Line { start: [0.0, 0.0], end: [1.0, 0.0] };
    let gap = Segment::Line { start: [1.0, 1e-3], end: [2.0, 0.0] };
    let e = sample_segments(&[a, gap], 0.1).unwrap_err().to_string();
    assert!(e.contains("path.segments[1]") && e.contains("the end of segment 0"), "{e}");
    let bad = Segment::Arc { centre: [0.0, 0.0], radius: -1.0, start_angle: 0.0, sweep: 1.0 };
    let e = sample_segments(&[a, bad], 0.1).unwrap_err().to_string();
    assert!(e.contains("path.segments[1].radius"), "{e}");
    let e = sample_segments(&[a], 0.0).unwrap_err().to_string();
    assert!(e.contains("path.spacing"), "{e}");
    assert!(sample_segments(&[], 0.1).unwrap_err().to_string().contains("path.segments"));
    // ⌈1 / 0.3⌉ = 4 equal steps, the joint once
    let b = Segment::Line { start: [1.0, 0.0], end: [1.0, 1.0] };
    let w = sample_segments(&[a, b], 0.3).unwrap();
    assert_eq!(w.len(), 9);
    assert_eq!(w[4], [1.0, 0.0]);
    assert_eq!(w[2], [0.5, 0.0]);
}

/// The natural cubic spline that seeds the quintic one, against its definition: the tridiagonal
/// system for M, M_0 = M_n = 0, and first derivatives that agree from both sides of every knot
/// (C¹), on knots 1, 2 and 3 apart so that no two h or diagonals are equal. On three pieces the
/// solution by hand is M = (0, −27/14, 9/7, 0).
#[test]
fn the_natural_cubic_spline_solves_its_tridiagonal_system_and_is_c1() {
    let (t, y) = ([0.0, 1.0, 3.0, 6.0], [0.0, 1.0, 0.0, 3.0]);
    let (_, m) = natural_cubic_derivatives(&t, &y).unwrap();
    let hand = [0.0, -27.0 / 14.0, 9.0 / 7.0, 0.0];
    for (a, b) in m.iter().zip(hand) {
        assert_relative_eq!(*a, b, max_relative = 1e-14, epsilon = 1e-300); // a few roundings
    }
    // a longer, irregular case: the defining equations hold to rounding
    let t: Vec<f64> = (0..12).map(|i| (i * i) as f64 * 0.3 + i as f64).collect();
    let y: Vec<f64> = t.iter().map(|t| (0.7 * t).sin() * 5.0).collect();
    let (d, m) = natural_cubic_derivatives(&t, &y).unwrap();
    let n = t.len() - 1;
    assert_eq!((m[0], m[n]), (0.0, 0.0));
    let h = |i: usize| t[i + 1] - t[i];
    let slope = |i: usize| (y[i + 1] - y[i]) / h(i);
    for i in 1..n {
        let lhs = h(i - 1) * m[i - 1] + 2.0 * (h(i - 1) + h(i)) * m[i] + h(i) * m[i + 1];
        assert_relative_eq!(lhs, 6.0 * (slope(i) - slope(i - 1)), epsilon = 1e-12);
    }
    // y' at the left end of piece i and at the right end of piece i − 1 (the cubic's own formulas)
    for i in 0..=n {
        if i < n {
            assert_relative_eq!(d[i], slope(i) - h(i) * (2.0 * m[i] + m[i + 1]) / 6.0, epsilon = 1e-12);
        }
        if i > 0 {
            let right = slope(i - 1) + h(i - 1) * (m[i - 1] + 2.0 * m[i]) / 6.0;
            assert_relative_eq!(d[i], right, epsilon = 1e-12);
        }
    }
}

#[test]
fn the_natural_cubic_spline_names_its_first_bad_argument() {
    let field = |t: &[f64], y: &[f64]| natural_cubic_derivatives(t, y).unwrap_err().field;
    assert_eq!(field(&[0.0], &[1.0]), "t");
    assert_eq!(field(&[0.0, 1.0], &[1.0]), "y");
    assert_eq!(field(&[0.0, f64::NAN], &[1.0, 2.0]), "t[1]");
    assert_eq!(field(&[0.0, 1.0], &[1.0, f64::INFINITY]), "y[1]");
    assert_eq!(field(&[0.0, 1.0, 1.0], &[1.0, 2.0, 3.0]), "t[2]");
    // two points: a line, M = 0 and the slope at both ends
    assert_eq!(natural_cubic_derivatives(&[0.0, 2.0], &[1.0, 2.0]), Ok((vec![0.5, 0.5], vec![0.0, 0.0])));
}

/// `QuinticSpline::through` takes up to `MAX_WAYPOINTS` waypoints: one more is refused by name
/// before any fitting. (Fitting exactly `MAX_WAYPOINTS` is the limit's other side; it costs
/// seconds, so the count is checked through the error of a later limit instead: 100 000 points
/// 1e-7 mm apart pass the count and are refused for their spacing, under `MIN_FEATURE`.)
#[test]
fn a_spline_takes_at_most_max_waypoints_waypoints() {
    use mpcc::limits::MAX_WAYPOINTS;
    let line = |n: usize, step: f64| (0..n).map(|i| [i as f64 * step, 0.0]).collect::<Vec<_>>();
    let e = QuinticSpline::through(&line(MAX_WAYPOINTS + 1, 1.0), SplineOptions::default()).unwrap_err().to_string();
    assert!(e.contains("path.waypoints") && e.contains(&format!("2 to {MAX_WAYPOINTS} points")), "{e}");
    let e = QuinticSpline::through(&line(MAX_WAYPOINTS, 1e-7), SplineOptions::default()).unwrap_err().to_string();
    assert!(e.contains("path.waypoints[1]") && e.contains("more than 1e-6 mm"), "{e}");
}

/// The spline keeps its waypoints and reports its knots: θs first, 0 last, increasing, no gap
/// wider than `max_knot_spacing`, its breakpoints, and where its pieces meet: 1e-9 mm either side
/// of an interior knot the two pieces are within 1e-8 mm (no jump between them).
#[test]
fn a_spline_keeps_its_waypoints_and_reports_its_knots() {
    let w = [[0.0, 0.0], [3.0, 1.0], [5.0, 4.0], [9.0, 4.5]];
    let o = SplineOptions::default();
    let s = QuinticSpline::through(&w, o).unwrap();
    assert_eq!(s.waypoints(), &w[..]);
    let k = s.knots();
    assert!(k.len() > w.len(), "{} knots", k.len());
    assert_eq!((k[0], k[k.len() - 1]), (s.theta_start(), 0.0));
    // its pieces are what the projection of (3) and Assumption 4's maximum bracket by
    assert_eq!(s.breakpoints(), k);
    assert!(k.windows(2).all(|p| p[1] > p[0] && p[1] - p[0] <= o.max_knot_spacing * (1.0 + 1e-12)));
    // either side of an interior knot, the two pieces meet (C⁰ by construction, to rounding)
    for &t in &k[1..k.len() - 1] {
        let (a, b) = (s.point(t - 1e-9).pos, s.point(t + 1e-9).pos);
        assert!((a - b).norm() < 1e-8, "knot {t}: {a} vs {b}");
    }
}

/// The limits of `sample_segments` (spec/config.md, path section), each at its boundary: a joint
/// gap of exactly `JOIN_TOLERANCE` passes and the next float refuses; a contour of exactly
/// `MAX_WAYPOINTS` points passes and one more refuses. The gaps and lengths are exact in binary
/// (hypot(x, 0) = |x|, L / 0.5 = 2L), so each limit is met with equality, not within rounding.
#[test]
fn sample_segments_limits_hold_at_their_boundaries() {
    use mpcc::limits::MAX_WAYPOINTS;
    let a = Segment::Line { start: [-1.0, 0.0], end: [0.0, 0.0] };
    let join = |x: f64, y: f64| sample_segments(&[a, Segment::Line { start: [x, y], end: [1.0, 1.0] }], 0.5);
    assert!(join(JOIN_TOLERANCE, 0.0).is_ok());
    assert!(join(0.0, -JOIN_TOLERANCE).is_ok());
    let e = join(f64::from_bits(JOIN_TOLERANCE.to_bits() + 1), 0.0).unwrap_err().to_string();
    assert!(e.contains("path.segments[1]") && e.contains("mm of [0, 0]"), "{e}");
    // one line of length L at spacing 1/2: 1 + 2L points (2L exact)
    let line = |l: f64| sample_segments(&[Segment::Line { start: [0.0, 0.0], end: [l, 0.0] }], 0.5);
    let last = (MAX_WAYPOINTS - 1) as f64 / 2.0;
    let w = line(last).unwrap();
    assert_eq!(w.len(), MAX_WAYPOINTS);
    assert_relative_eq!(w[1][0], 0.5, max_relative = 1e-15); // L · (1/m) rounded twice
    assert_eq!(w[MAX_WAYPOINTS - 1], [last, 0.0]);
    let e = line(MAX_WAYPOINTS as f64 / 2.0).unwrap_err().to_string();
    assert!(e.contains("path.spacing") && e.contains(&format!("at most {MAX_WAYPOINTS} waypoints")), "{e}");
    // the count sums over segments: two halves of the same length need one point more (the joint
    // once, each half rounded up), and that point is over the limit
    let half = (MAX_WAYPOINTS / 4) as f64 - 0.25;
    let halves = [
        Segment::Line { start: [0.0, 0.0], end: [half, 0.0] },
        Segment::Line { start: [half, 0.0], end: [2.0 * half, 0.0] },
    ];
    assert!(sample_segments(&halves, 0.5).unwrap_err().to_string().contains("path.spacing"));
}

/// `segment_fit` against a closed form: FastCircle (R = 4 mm, θ ∈ [−3, 0], angle θ/2) and its
/// chord. A point at angle a lies R (cos(a + 0.75) − cos 0.75) from the chord, largest at the
/// middle (θ = −1.5, sample 500 of 1000, exact in binary): the sagitta R (1 − cos 0.75). Every
/// sample is attributed to the chord, none to a far segment, whose fit stays empty.
#[test]
fn segment_fit_finds_the_sagitta_of_a_chord_and_attributes_by_distance() {
    let chord = Segment::Line { start: FastCircle.point(-3.0).pos.into(), end: FastCircle.point(0.0).pos.into() };
    let far = Segment::Line { start: [100.0, 0.0], end: [101.0, 0.0] };
    let fit = segment_fit(&FastCircle, &[far, chord], 1000);
    // the sagitta's rounding: a few ulps of R
    assert_relative_eq!(fit[1].max_distance, 4.0 * (1.0 - 0.75f64.cos()), max_relative = 1e-14);
    assert_relative_eq!(fit[1].max_curvature, 0.25, max_relative = 1e-15);
    assert_relative_eq!(fit[1].min_radius, 4.0, max_relative = 1e-15);
    assert_eq!((fit[0].max_distance, fit[0].max_curvature, fit[0].min_radius), (0.0, 0.0, f64::INFINITY));
}

/// The reference contour's spline follows its lines and arcs (spec/table3.md, "Reference
/// contour"): the design requirement is that straights be straight at the scale of the accurate
/// setting's contouring error (4 µm), so every segment within 2 µm (measured: 1.46 µm on the
/// 1 mm corners' neighbours). The 29 waypoints used before deviated by up to 563 µm.
#[test]
fn reference_spline_follows_its_segments_within_two_microns() {
    use mpcc::reference::{reference_path, REFERENCE_CONTOUR};
    let fit = segment_fit(&reference_path(), &REFERENCE_CONTOUR, 200_000);
    for (s, f) in REFERENCE_CONTOUR.iter().zip(&fit) {
        assert!(f.max_distance < 2e-3, "{s:?}: {f:?}");
        if let Segment::Arc { radius, .. } = s {
            // C² cannot follow the curvature jump at a line-arc joint: the spline overshoots it by
            // ≈ 14 % (Gibbs-like, measured 13-15 % at every spacing from 1 to 0.1 mm)
            assert!(f.min_radius > 0.85 * radius && f.min_radius < *radius, "{s:?}: {f:?}");
        }
    }
    // the deviation is the joints' smoothing and shrinks like h²: halving the spacing quarters it
    let coarse =
        QuinticSpline::through(&sample_segments(&REFERENCE_CONTOUR, 0.5).unwrap(), SplineOptions::default()).unwrap();
    let worst = |f: &[SegmentFit]| f.iter().map(|f| f.max_distance).fold(0.0, f64::max);
    let ratio = worst(&segment_fit(&coarse, &REFERENCE_CONTOUR, 200_000)) / worst(&fit);
    assert!(ratio > 3.5 && ratio < 4.5, "h² ratio {ratio}");
}

/// A circle of radius 4 mm traversed at twice the arc-length speed: |∇p| = 2, so the parameter is
/// not arc length. It states neither a bound on ∇²p nor its breakpoints.
#[derive(Debug)]
struct FastCircle;

impl Path for FastCircle {
    fn theta_start(&self) -> f64 {
        -3.0
    }
    fn point(&self, theta: f64) -> PathPoint {
        let a = 2.0 * theta.clamp(-3.0, 0.0) / 4.0;
        let (s, c) = a.sin_cos();
        let pos = nalgebra::Vector2::new(4.0 * c, 4.0 * s);
        let d1 = nalgebra::Vector2::new(-2.0 * s, 2.0 * c);
        let d2 = nalgebra::Vector2::new(-c, -s); // −(2²/4)(cos, sin)
        PathPoint::new(theta, pos, d1, d2, a + std::f64::consts::FRAC_PI_2)
    }
}

#[test]
fn curvature_is_per_unit_length_whatever_the_parameterisation() {
    let p = FastCircle.point(-1.0);
    // dφ/dθ = 2/R for a speed of 2, and κ = dφ/ds = 1/R
    assert_relative_eq!(p.dphi, 0.5, max_relative = 1e-15);
    assert_relative_eq!(p.curvature(), 0.25, max_relative = 1e-15);
}

#[test]
fn a_path_that_states_no_bound_and_no_pieces_gets_the_safe_defaults() {
    // no bound on ∇²p: infinite, so Assumption 4 (and Theorem 1) fails rather than passes
    assert_eq!(FastCircle.second_derivative_bound(&nalgebra::Matrix2::identity()), f64::INFINITY);
    // one piece: its ends bracket the projection of (3) and the maximum of Assumption 4
    assert_eq!(FastCircle.breakpoints(), vec![-3.0, 0.0]);
    assert_eq!(FastCircle.length(), 3.0);
}

/// max over [0, 1] of Σ a_j t^j by 200 001 samples and a parabola through the best three: an
/// independent value for the certified bound.
fn sampled_max(a: &[f64]) -> f64 {
    let f = |t: f64| a.iter().rev().fold(0.0, |acc, c| acc * t + c);
    let n = 200_000;
    let (i, _) =
        (0..=n).map(|i| (i, f(i as f64 / n as f64))).fold((0, f64::NEG_INFINITY), |b, x| if x.1 > b.1 { x } else { b });
    if i == 0 || i == n {
        return f(i as f64 / n as f64);
    }
    let h = 1.0 / n as f64;
    let (l, c, r) = (f((i - 1) as f64 * h), f(i as f64 * h), f((i + 1) as f64 * h));
    let dt = 0.5 * h * (l - r) / (l - 2.0 * c + r);
    f(i as f64 * h + dt).max(c)
}

#[test]
fn the_bernstein_bound_is_certified_and_tight_on_polynomials_with_known_maxima() {
    use mpcc::path::bound::max_on_unit_interval;
    // (coefficients, maximum): interior, at t = 0, at t = 1, negative, and a degree-6 one whose
    // maximum is interior and is sampled
    let six = [0.2, -1.3, 4.1, -2.2, -3.0, 2.5, 0.4];
    let cases: [(&[f64], f64); 5] = [
        (&[0.0, 4.0, -4.0], 1.0),
        (&[0.0, -1.0, 0.0, 1.0], 0.0),
        (&[0.5, 0.0, -3.0, 4.0], 1.5),
        (&[-1.0, 0.0, -1.0], -1.0),
        (&six, sampled_max(&six)),
    ];
    for (a, max) in cases {
        let size: f64 = a.iter().map(|v| v.abs()).sum();
        let b = max_on_unit_interval(a, 1e-12);
        // above the maximum (the sampled one is below the true one by ≤ the parabola's error,
        // ~1e-16 here), and within the requested 1e-12 of the coefficients' size plus the
        // documented rounding margin of 256 ε per unit of size (the bound's size counts both
        // coefficient sets: ≤ 2^6 + 1 times that of the monomials)
        assert!(b >= max - 1e-13, "{a:?}: {b} < {max}");
        assert!(b <= max + (1e-12 + 256.0 * f64::EPSILON) * 65.0 * size, "{a:?}: {b} vs {max}");
    }
    assert_eq!(max_on_unit_interval(&[], 1e-9), f64::NEG_INFINITY);
}

#[test]
fn second_derivative_bounds_of_arcs_and_splines_against_their_curves() {
    // an arc: ∇²p = −(cos a, sin a)/r, so √(∇²pᵀ S ∇²p) peaks at √λmax(S)/r
    let arc = Arc::new([1.0, 2.0], 4.0, 0.0, std::f64::consts::TAU).unwrap();
    assert_relative_eq!(arc.second_derivative_bound(&nalgebra::Matrix2::identity()), 0.25, max_relative = 1e-15);
    assert_relative_eq!(
        arc.second_derivative_bound(&nalgebra::Matrix2::new(4.0, 0.0, 0.0, 1.0)),
        0.5,
        max_relative = 1e-15
    );
    // a spline: the bound is at or above the sampled maximum and within 1e-6 of it (the pieces
    // are bounded to 1e-10 relative; 20 001 samples per mm miss the peak by ≪ 1e-6)
    let spline =
        QuinticSpline::through(&[[0.0, 0.0], [10.0, 2.0], [14.0, 9.0], [6.0, 12.0]], SplineOptions::default()).unwrap();
    let s = nalgebra::Matrix2::new(2.0, 0.3, 0.3, 1.0);
    let n = (spline.length() * 20_000.0) as usize;
    let sampled = (0..=n)
        .map(|i| {
            let d2 = spline.point(spline.theta_start() * (1.0 - i as f64 / n as f64)).d2;
            (d2.transpose() * s * d2)[0].sqrt()
        })
        .fold(0.0, f64::max);
    let b = spline.second_derivative_bound(&s);
    assert!(b >= sampled && b <= sampled * (1.0 + 1e-6), "{b} vs sampled {sampled}");
}

#[test]
fn a_line_has_no_curvature_to_bound_and_a_segment_line_its_euclidean_length() {
    let line = Line::new([1.0, -2.0], [4.0, 2.0]).unwrap();
    assert_eq!(line.second_derivative_bound(&nalgebra::Matrix2::new(3.0, 1.0, 1.0, 2.0)), 0.0);
    // (3, 4, 5): the length of a segment that starts off the axes
    assert_eq!(Segment::Line { start: [1.0, -2.0], end: [4.0, 2.0] }.length(), 5.0);
    assert_eq!(line.length(), 5.0);
}
