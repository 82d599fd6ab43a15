//! Spec tests for the construction of the arc-length spline of (2) (ref. [9], steps 2-4): its knot
//! budget, the doubling of a segment's knots, and the report of what it did (spec/s2-problem.md).

use mpcc::limits::MAX_KNOTS;
use mpcc::path::*;

/// max |‖dP/dθ‖ − 1| at θ_i + (θ_{i+1} − θ_i) q/8, q = 1..7, over every piece: the report's
/// sampling, recomputed from the spline's knots and its evaluation in θ.
fn sampled_speed_error(s: &QuinticSpline) -> f64 {
    let k = s.knots();
    let mut e: f64 = 0.0;
    for p in k.windows(2) {
        for q in 1..8 {
            let th = p[0] + (p[1] - p[0]) * q as f64 / 8.0;
            e = e.max((s.point(th).d1.norm() - 1.0).abs());
        }
    }
    e
}

fn options(max_knot_spacing: f64, speed_tolerance: f64, max_knots: usize) -> SplineOptions {
    SplineOptions { max_knot_spacing, speed_tolerance, max_knots }
}

/// A straight spline of 10.25 mm at 0.5 mm needs ⌈20.5⌉ = 21 pieces, 22 knots (the first curve
/// through two waypoints is the chord at unit speed, so no knot is doubled): 22 fit in a budget
/// of 22, not in 21. Its speed is uniform, so each arc-length inversion starts at its root.
#[test]
fn the_knot_budget_holds_at_its_boundary() {
    let w = [[0.0, 0.0], [10.25, 0.0]];
    let s = QuinticSpline::through(&w, options(0.5, 1e-7, 22)).unwrap();
    assert_eq!(s.knots().len(), 22);
    let r = s.report();
    assert_eq!((r.knots, r.doublings.as_slice(), r.within_tolerance), (22, &[0][..], true));
    // one inversion per interior knot, each accepted at its first evaluation
    assert_eq!((r.inversions, r.inversion_iterations, r.bisections), (20, 20, 0));
    let e = QuinticSpline::through(&w, options(0.5, 1e-7, 21)).unwrap_err().to_string();
    assert!(e.contains("path.options.max_knot_spacing") && e.contains("max_knots = 21") && e.contains("2.2e1"), "{e}");
    // the budget itself: 2 (one piece) to MAX_KNOTS
    assert_eq!(QuinticSpline::through(&[[0.0, 0.0], [0.3, 0.0]], options(0.5, 1e-7, 2)).unwrap().knots().len(), 2);
    for bad in [1, MAX_KNOTS + 1] {
        let e = QuinticSpline::through(&w, options(0.5, 1e-7, bad)).unwrap_err().to_string();
        assert!(e.contains("path.options.max_knots") && e.contains(&format!("2 to {MAX_KNOTS}")), "{bad}: {e}");
    }
    assert!(QuinticSpline::through(&w, options(0.5, 1e-7, MAX_KNOTS)).is_ok());
}

/// Two mirror-image segments of 3 pieces each at 1.3 mm (their arc length is 3.7 mm). The
/// doubling multiplies a segment's piece count by 2 each time, so a tight tolerance gives
/// 1 + 2 · 3 · 2^d knots. With one knot less of budget, the second segment's last doubling does
/// not fit: it keeps 3 · 2^(d−1) pieces, and the report says the tolerance is not met.
#[test]
fn doubling_multiplies_a_segment_s_pieces_by_two_within_the_budget() {
    let w = [[-3.0, 0.0], [0.0, 2.0], [3.0, 0.0]];
    let tol = 1e-8;
    let coarse = QuinticSpline::through(&w, options(1.3, 1.0, MAX_KNOTS)).unwrap();
    assert_eq!(coarse.knots().len(), 7, "3 pieces per segment before any doubling");
    let full = QuinticSpline::through(&w, options(1.3, tol, MAX_KNOTS)).unwrap();
    let r = full.report().clone();
    let d = r.doublings[0];
    assert!((2..12).contains(&d) && r.doublings == [d, d], "{:?}", r.doublings);
    let k = full.knots().len();
    assert_eq!(k, 1 + 2 * 3 * (1 << d));
    assert!(r.within_tolerance && r.speed_error <= tol, "{r:?}");
    // exactly the knots it needs: the same spline
    let exact = QuinticSpline::through(&w, options(1.3, tol, k)).unwrap();
    assert_eq!(exact.knots(), full.knots());
    // one fewer: the last doubling of the second segment is refused, not the spline
    let short = QuinticSpline::through(&w, options(1.3, tol, k - 1)).unwrap();
    let rs = short.report();
    assert_eq!(rs.doublings, [d, d - 1]);
    assert_eq!(short.knots().len(), 1 + 3 * (1 << d) + 3 * (1 << (d - 1)));
    assert!(!rs.within_tolerance && rs.speed_error > tol, "{rs:?}");
}

/// The report's speed error is the sampled one it states (q/8 of every piece, recomputed here in
/// θ; the report samples each piece in its own local parameter, so the two differ by the rounding
/// of θ − θ_i: measured 0 on this path and ≤ 2.2e-13 on a 400-knot one, hence 1e-12), its
/// inversions one per interior knot of every resampling, and each inversion within its stop,
/// |s(t) − s_j| ≤ 1e-14 (1 + s_j) with s_j below the 5.1 mm of the longest segment.
#[test]
fn the_report_states_the_speed_error_it_sampled_and_the_inversions_it_made() {
    let w = [[0.0, 0.0], [3.0, 1.0], [5.0, 4.0], [9.0, 4.5]];
    for (tol, doubled) in [(1.0, false), (1e-7, true)] {
        let s = QuinticSpline::through(&w, options(0.5, tol, MAX_KNOTS)).unwrap();
        let r = s.report();
        assert_eq!(r.knots, s.knots().len());
        assert!((r.speed_error - sampled_speed_error(&s)).abs() <= 1e-12, "{tol}: {r:?}");
        assert!(r.speed_error > 0.0 && r.within_tolerance == (r.speed_error <= tol));
        assert!(r.max_inversion_residual <= 1e-14 * (1.0 + 5.1), "{r:?}");
        assert_eq!(r.doublings.iter().any(|&d| d > 0), doubled, "{r:?}");
        if !doubled {
            // one resampling per segment, of m pieces: m − 1 inversions each
            assert_eq!(r.inversions, r.knots - 1 - (w.len() - 1));
        } else {
            assert!(r.inversions > r.knots - w.len(), "the discarded resamplings count too: {r:?}");
        }
        // Newton from the proportional guess: at most 5 quadratures per inversion on this path
        assert!(r.inversion_iterations <= 5 * r.inversions && r.bisections == 0, "{r:?}");
    }
    assert!(mpcc::reference::reference_path().report().within_tolerance);
}

/// A hairpin of 0.01 mm between 10 mm legs: after 12 doublings the re-fit still has a speed error
/// of ~8, so θ is not arc length, and the spline is refused naming the segment. At 0.1 mm the
/// error is 0.89 ≤ 1 and it is built, with the error in its report.
#[test]
fn a_near_cusp_the_re_fit_cannot_follow_is_refused() {
    let o = options(0.5, 1.0, MAX_KNOTS);
    let e = QuinticSpline::through(&[[0.0, 0.0], [10.0, 0.0], [0.0, 0.01]], o).unwrap_err().to_string();
    assert!(e.contains("path.waypoints[0..=1]") && e.contains("speed error") && e.contains("12 doublings"), "{e}");
    let s = QuinticSpline::through(&[[0.0, 0.0], [10.0, 0.0], [0.0, 0.1]], o).unwrap();
    let r = s.report();
    assert!(r.speed_error > 0.5 && r.speed_error <= 1.0 && r.within_tolerance, "{r:?}");
}
