//! Spec tests for (3), (5), (6) and the gradients used by (11)-(12) (spec/s2-problem.md).

use approx::assert_relative_eq;
use mpcc::contour::*;
use mpcc::path::*;
use proptest::prelude::*;

fn test_path(seed: u64) -> QuinticSpline {
    // A wavy spline whose shape depends on the seed.
    let a = 1.0 + (seed % 7) as f64;
    let w: Vec<[f64; 2]> = (0..6).map(|i| [i as f64 * 8.0, a * ((i as f64) * 1.3 + seed as f64).sin()]).collect();
    QuinticSpline::through(&w, SplineOptions::default()).unwrap()
}

#[test]
fn sign_convention_right_of_travel_is_positive_and_lag_is_positive_behind() {
    // Travel along +x: a point 1 mm to the right (y = −1) has ε̂c = +1; a point 2 mm behind
    // the reference point has ε̂l = +2.
    let l = Line::new([0.0, 0.0], [10.0, 0.0]).unwrap();
    let e = contour_errors(&l, 5.0, -1.0, -5.0);
    assert_relative_eq!(e.ec, 1.0, epsilon = 1e-15);
    assert_relative_eq!(e.el, 0.0, epsilon = 1e-15);
    let e = contour_errors(&l, 3.0, 0.0, -5.0);
    assert_relative_eq!(e.el, 2.0, epsilon = 1e-15);
    assert_relative_eq!(e.ec, 0.0, epsilon = 1e-15);
    // On a counter-clockwise circle, right of travel is outside.
    let c = Arc::new([0.0, 0.0], 5.0, 0.0, 1.0).unwrap();
    let e = contour_errors(&c, 6.0, 0.0, c.theta_start());
    assert_relative_eq!(e.ec, 1.0, epsilon = 1e-14);
}

#[test]
fn errors_on_an_arc_match_geometry() {
    // At angle a on a circle of radius r centred at 0, the point at radius ρ on the same ray has
    // ε̂c = ρ − r (outward = right for CCW travel) and ε̂l = 0.
    let r = 4.0;
    let c = Arc::new([0.0, 0.0], r, 0.0, 2.0).unwrap();
    let th = c.theta_start() + r * 0.7;
    let rho = 4.3;
    let e = contour_errors(&c, rho * 0.7f64.cos(), rho * 0.7f64.sin(), th);
    assert_relative_eq!(e.ec, rho - r, epsilon = 1e-12);
    assert_relative_eq!(e.el, 0.0, epsilon = 1e-12);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, .. ProptestConfig::default() })]

    #[test]
    fn gradients_match_central_differences(seed in 0u64..1000, frac in 0.05f64..0.95, dx in -2.0f64..2.0, dy in -2.0f64..2.0) {
        let p = test_path(seed);
        let th = p.theta_start() * frac;
        let base = p.point(th).pos;
        let (x, y) = (base.x + dx, base.y + dy);
        let e = contour_errors(&p, x, y, th);
        let h = 1e-6;
        let f = |x: f64, y: f64, t: f64| { let e = contour_errors(&p, x, y, t); [e.ec, e.el] };
        let d = [
            (f(x + h, y, th), f(x - h, y, th)),
            (f(x, y + h, th), f(x, y - h, th)),
            (f(x, y, th + h), f(x, y, th - h)),
        ];
        for (k, (a, b)) in d.iter().enumerate() {
            let fd_c = (a[0] - b[0]) / (2.0 * h);
            let fd_l = (a[1] - b[1]) / (2.0 * h);
            // O(h²) truncation ≈ 1e-12 plus rounding ≈ 1e-16·|ε|/h ≈ 1e-9, and a knot inside
            // [θ−h, θ+h] where φ'' jumps: O(h |Δφ''| |p − p_d|) ≲ 1e-5.
            prop_assert!((fd_c - e.grad_ec[k]).abs() < 1e-5, "∂ε̂c/∂{k}: fd {fd_c} vs {}", e.grad_ec[k]);
            prop_assert!((fd_l - e.grad_el[k]).abs() < 1e-5, "∂ε̂l/∂{k}: fd {fd_l} vs {}", e.grad_el[k]);
        }
    }

    #[test]
    fn at_the_projection_lag_vanishes_and_contour_error_is_the_distance(seed in 0u64..1000, frac in 0.1f64..0.9, off in -1.0f64..1.0) {
        let p = test_path(seed);
        let pp = p.point(p.theta_start() * frac);
        let n = nalgebra::Vector2::new(-pp.tangent().y, pp.tangent().x);
        let q = pp.pos + n * off;
        let pr = project(&p, q.x, q.y);
        let e = contour_errors(&p, q.x, q.y, pr.theta_r);
        // 1e-9 mm: the projection's Newton iteration stops at |∂d²/∂θ| ~ 1e-15.
        prop_assert!(e.el.abs() < 1e-9, "ε̂l at θ_r = {}", e.el);
        prop_assert!((e.ec.abs() - pr.distance).abs() < 1e-9);
        prop_assert!((e.ec - pr.ec).abs() < 1e-12);
        // The projection is the global minimum: no sampled path point is closer.
        for i in 0..=2000 {
            let s = p.point(p.theta_start() * (1.0 - i as f64 / 2000.0)).pos;
            prop_assert!((s - q).norm() >= pr.distance - 1e-9);
        }
    }

    #[test]
    fn errors_are_invariant_under_rigid_motion(seed in 0u64..1000, frac in 0.1f64..0.9, rot in -3.0f64..3.0, tx in -50.0f64..50.0, ty in -50.0f64..50.0, dx in -1.0f64..1.0, dy in -1.0f64..1.0) {
        let p = test_path(seed);
        let (c, s) = (rot.cos(), rot.sin());
        let tf = |q: [f64; 2]| [c * q[0] - s * q[1] + tx, s * q[0] + c * q[1] + ty];
        let a = 1.0 + (seed % 7) as f64;
        let w: Vec<[f64; 2]> = (0..6).map(|i| tf([i as f64 * 8.0, a * ((i as f64) * 1.3 + seed as f64).sin()])).collect();
        let moved = QuinticSpline::through(&w, SplineOptions::default()).unwrap();
        let th = p.theta_start() * frac;
        let b = p.point(th).pos;
        let q = [b.x + dx, b.y + dy];
        let qm = tf(q);
        let e1 = contour_errors(&p, q[0], q[1], th);
        let e2 = contour_errors(&moved, qm[0], qm[1], th);
        // The two splines are fitted independently; chord lengths agree to rounding, so the
        // errors agree to ~1e-9 mm (speed tolerance 1e-7 times distances ≲ 10 mm).
        prop_assert!((e1.ec - e2.ec).abs() < 1e-6 && (e1.el - e2.el).abs() < 1e-6, "{e1:?} vs {e2:?}");
    }
}

#[test]
fn projection_picks_the_earliest_of_equidistant_points() {
    // The centre of a semicircle is equidistant from all of it (Fig. 1's non-uniqueness):
    // the documented choice is the smallest θ.
    let c = Arc::new([0.0, 0.0], 3.0, 0.0, std::f64::consts::PI).unwrap();
    let pr = project(&c, 0.0, 0.0);
    assert_relative_eq!(pr.distance, 3.0, epsilon = 1e-12);
    assert!(pr.theta_r < c.theta_start() + 0.05, "θ_r = {}", pr.theta_r);
    // A point past the end projects onto the end point.
    let l = Line::new([0.0, 0.0], [10.0, 0.0]).unwrap();
    let pr = project(&l, 12.0, 1.0);
    assert_eq!(pr.theta_r, 0.0);
    assert_relative_eq!(pr.distance, (5.0f64).sqrt(), epsilon = 1e-12);
}

/// A "∩" of three straight legs, 10 mm each, traversed up x = a, across y = 10, down x = b
/// (a, b = 0, 10 or reversed): the points between the legs are equidistant from both.
#[derive(Debug)]
struct ThreeLegs {
    up: f64,
    down: f64,
}

impl Path for ThreeLegs {
    fn theta_start(&self) -> f64 {
        -30.0
    }
    fn point(&self, theta: f64) -> PathPoint {
        let th = theta.clamp(-30.0, 0.0);
        let s = th + 30.0;
        let dir = (self.down - self.up).signum();
        let (pos, d1) = if s <= 10.0 {
            ([self.up, s], [0.0, 1.0])
        } else if s <= 20.0 {
            ([self.up + dir * (s - 10.0), 10.0], [dir, 0.0])
        } else {
            ([self.down, 30.0 - s], [0.0, -1.0])
        };
        let v = |a: [f64; 2]| nalgebra::Vector2::new(a[0], a[1]);
        PathPoint::new(th, v(pos), v(d1), nalgebra::Vector2::zeros(), d1[1].atan2(d1[0]))
    }
}

/// Spec map: (3): θ_r is the global minimiser, and of two equidistant points the earliest.
#[test]
fn projection_finds_the_global_minimum_and_breaks_ties_towards_the_earliest_point() {
    for (up, down) in [(0.0, 10.0), (10.0, 0.0)] {
        let path = ThreeLegs { up, down };
        for y in [1.3, 2.0, 3.77, 4.9] {
            // (5, y), y < 5, is 5 mm from both legs (at θ = y − 30 on the first, at −y on the last)
            // and farther from the top
            let pr = project(&path, 5.0, y);
            assert_eq!(pr.distance, 5.0, "legs at {up}, {down}: y = {y}");
            assert!((pr.theta_r - (y - 30.0)).abs() <= 1e-12, "legs at {up}, {down}, y = {y}: θ_r = {}", pr.theta_r);
            // nearer the last leg by δ: within 1e-12 mm a tie (the first leg), beyond it the last
            // leg; the tolerance is on distances, |d₁² − d₂²| ≤ 1e-12 (d₁ + d₂)
            for (delta, tie) in [(3e-13, true), (0.9e-12, true), (2e-12, false), (1e-11, false)] {
                let pr = project(&path, 5.0 + 0.5 * delta * (down - up).signum(), y);
                let want = if tie { y - 30.0 } else { -y };
                assert!((pr.theta_r - want).abs() <= 1e-12, "legs at {up}, {down}, y = {y}, δ = {delta:e}: {pr:?}");
            }
            // nearer the last leg by 1e-6 mm: the last leg wins, whatever the order of the grid
            let x = 5.0 + 1e-6 * (down - up).signum();
            let pr = project(&path, x, y);
            assert!((pr.theta_r + y).abs() <= 1e-12 && (pr.distance - (5.0 - 1e-6)).abs() <= 1e-12, "{pr:?}");
        }
    }
}

/// A path that counts its evaluations.
#[derive(Debug)]
struct Counted<P: Path> {
    inner: P,
    jets: std::sync::atomic::AtomicUsize,
}

impl<P: Path> Path for Counted<P> {
    fn theta_start(&self) -> f64 {
        self.inner.theta_start()
    }
    fn point(&self, theta: f64) -> PathPoint {
        self.inner.point(theta)
    }
    fn jet(&self, theta: f64) -> (nalgebra::Vector2<f64>, nalgebra::Vector2<f64>, nalgebra::Vector2<f64>) {
        self.jets.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        self.inner.jet(theta)
    }
    fn length(&self) -> f64 {
        self.inner.length()
    }
}

/// Spec map: (3): the refinement of θ_r is Newton's method (quadratic), not only its bisection
/// safeguard, and it stops once converged.
#[test]
fn projection_refines_theta_r_by_newton_steps() {
    let path = Counted { inner: test_path(3), jets: Default::default() };
    let count = |p: &Counted<QuinticSpline>| p.jets.swap(0, std::sync::atomic::Ordering::Relaxed);
    let grid = ((path.length() / 0.05).ceil() as usize).clamp(8, PROJECTION_SAMPLES) + 1;
    let mut worst = 0;
    for i in 1..40 {
        let th = path.theta_start() * (1.0 - i as f64 / 40.0) + 0.0123;
        let p = path.inner.point(th);
        let n = nalgebra::Vector2::new(-p.tangent().y, p.tangent().x);
        let q = p.pos + 0.7 * n;
        count(&path);
        let pr = project(&path, q.x, q.y);
        // grid, then per candidate (at most 4): both bracket ends, the steps, one distance
        let refine = count(&path) - grid;
        worst = worst.max(refine);
        // 0.7 mm off a point of curvature radius > 0.7 mm: that point is the projection
        assert!((pr.theta_r - th).abs() <= 1e-9, "θ = {th}: θ_r = {}", pr.theta_r);
        // the basin's 2 bracket ends, ≤ 6 Newton steps (quadratic from the 0.05 mm grid: 5e-2,
        // 3e-3, 6e-6, 4e-11, rounding) and its distance, and 3 for a path end that is a local
        // minimum of the grid too: 12. Bisection alone needs ~38 steps (0.1 mm to 1e-14
        // relative) for the basin.
        assert!(refine <= 12, "θ = {th}: {refine} evaluations to refine");
    }
    eprintln!("at most {worst} evaluations to refine (measured 7)");
}

/// A shallow arc that almost surrounds the origin (radius 1.0003 about (0, 1e-4): nearest point
/// 1.0002 mm away, every grid sample of it within 1e-5 mm of that), then a straight line 1 mm
/// from the origin whose nearest point falls half-way between two grid samples.
#[derive(Debug)]
struct ArcThenLine {
    arc_len: f64,
    line_start: f64,
}

impl ArcThenLine {
    const R: f64 = 1.0003;
    const LINE_LEN: f64 = 2.0;
}

impl Path for ArcThenLine {
    fn theta_start(&self) -> f64 {
        -(self.arc_len + Self::LINE_LEN)
    }
    fn point(&self, theta: f64) -> PathPoint {
        let s = theta.clamp(self.theta_start(), 0.0) - self.theta_start();
        let v = nalgebra::Vector2::new;
        if s <= self.arc_len {
            // counter-clockwise through the bottom, φ from −π/2 − half to −π/2 + half
            let phi = -std::f64::consts::FRAC_PI_2 - 0.5 * self.arc_len / Self::R + s / Self::R;
            let (sn, cs) = phi.sin_cos();
            let pos = v(Self::R * cs, 1e-4 + Self::R * sn);
            PathPoint::new(theta, pos, v(-sn, cs), v(-cs / Self::R, -sn / Self::R), phi + std::f64::consts::FRAC_PI_2)
        } else {
            let t = s - self.arc_len;
            PathPoint::new(theta, v(self.line_start + t, 1.0), v(1.0, 0.0), v(0.0, 0.0), 0.0)
        }
    }
}

/// Spec map: (3): θ_r is the global minimiser even where a shallow basin offers more nearly-close
/// grid samples than the true minimum's basin does.
#[test]
fn projection_refines_every_local_minimum_not_only_the_closest_samples() {
    let arc_len = 1.0;
    let len = arc_len + ArcThenLine::LINE_LEN;
    let n = ((len / 0.05).ceil() as usize).clamp(8, PROJECTION_SAMPLES);
    let h = len / n as f64;
    // the nearest point of the line, (0, 1), at s = arc_len − line_start: put it at 10.5 spacings
    // past the arc's end, so the nearest line samples are h/2 off (1 + h²/4 > 1.0002²)
    let line_start = -(10.5 * h - (arc_len - (arc_len / h).floor() * h));
    let path = ArcThenLine { arc_len, line_start };
    let s_star = arc_len - line_start;
    let off = s_star / h - (s_star / h).floor();
    assert!((off - 0.5).abs() < 1e-9, "grid offset {off}");
    assert!(1.0 + (0.5 * h).powi(2) > (ArcThenLine::R - 1e-4).powi(2));
    let pr = project(&path, 0.0, 0.0);
    // the line's point (0, 1) at distance 1, not the arc's 1.0002
    assert!((pr.distance - 1.0).abs() <= 1e-12, "{pr:?}");
    assert!((pr.theta_r - (path.theta_start() + s_star)).abs() <= 1e-9, "{pr:?}");
}

/// A full circle of radius 10 mm about the origin, counter-clockwise from (10, 0), and a point
/// δ = 0.5 mm from its centre at the angle π/2 + 0.3: |p − p_d|² = R² + δ² − 2Rδ cos(ψ − ψ*), so the
/// closest point is at ψ* = π/2 + 0.3, θ* = R ψ* − 2Rπ, and on d/dθ = δ sin(ψ − ψ*) Newton steps
/// by −R tan(ψ − ψ*): far beyond the minimiser when ψ − ψ* nears ±π/2 (towards the farthest
/// point, ψ* + π, another root of d/dθ), uphill beyond.
fn near_centre() -> (Arc, [f64; 2], f64) {
    let (r, delta, psi) = (10.0, 0.5, std::f64::consts::FRAC_PI_2 + 0.3);
    let arc = Arc::new([0.0, 0.0], r, 0.0, std::f64::consts::TAU).unwrap();
    (arc, [delta * psi.cos(), delta * psi.sin()], r * psi - r * std::f64::consts::TAU)
}

#[test]
fn refine_projection_returns_the_nearer_end_of_a_bracket_without_the_minimiser() {
    let (arc, [x, y], star) = near_centre();
    // d/dθ has one sign on each bracket: the minimum of the distance on it is its end nearest θ*
    assert_eq!(refine_projection(&arc, x, y, star - 5.0, star - 8.0, star - 2.0).unwrap(), star - 2.0);
    assert_eq!(refine_projection(&arc, x, y, star + 5.0, star + 2.0, star + 8.0).unwrap(), star + 2.0);
}

#[test]
fn refine_projection_bisects_where_newton_leaves_the_bracket_or_ascends() {
    let (arc, [x, y], star) = near_centre();
    // the bracket is ψ − ψ* ∈ [−1.8, 1.2] rad, inside the circle's [−1.87, 4.41]
    let (lo, hi) = (star - 18.0, star + 12.0);
    // from ψ − ψ* = −1.4 rad Newton would step by +R tan 1.4 = +58 mm and from −1.55 by +480 mm,
    // out of the bracket; at −1.7 the curvature term is negative (cos < 0) and Newton ascends;
    // from 1.19 it stays inside
    for start in [star - 14.0, star - 15.5, star - 17.0, star + 11.9] {
        let th = refine_projection(&arc, x, y, start, lo, hi).unwrap();
        // the bracket's stop is 1e-14 relative; d/dθ has slope δ/R = 0.05 at the root
        assert!((th - star).abs() <= 1e-12, "from {start}: {th} vs {star}");
    }
    // near the root Newton converges (from ψ − ψ* = 0.2: 0.2 − tan 0.2 = −2.7e-3, then cubically
    // on sin): the bracket's 2 ends and ≤ 6 steps, where bisection alone needs ~50
    let counted = Counted { inner: arc, jets: Default::default() };
    let th = refine_projection(&counted, x, y, star + 2.0, lo, hi).unwrap();
    let evaluations = counted.jets.load(std::sync::atomic::Ordering::Relaxed);
    assert!((th - star).abs() <= 1e-12 && evaluations <= 8, "{th}: {evaluations} evaluations");
}

#[test]
fn refine_projection_names_the_argument_outside_its_bracket() {
    let (arc, [x, y], star) = near_centre();
    let field = |r: Result<f64, mpcc::error::OutOfRange>| r.unwrap_err().field;
    assert_eq!(field(refine_projection(&arc, f64::NAN, y, star, star - 1.0, star + 1.0)), "x");
    assert_eq!(field(refine_projection(&arc, x, f64::INFINITY, star, star - 1.0, star + 1.0)), "y");
    // the bracket within [θs, 0] = [−20π, 0], ordered, and the start inside it
    assert_eq!(field(refine_projection(&arc, x, y, star, -70.0, star + 1.0)), "lo");
    assert_eq!(field(refine_projection(&arc, x, y, star, star - 1.0, 0.5)), "hi");
    assert_eq!(field(refine_projection(&arc, x, y, star, star + 1.0, star - 1.0)), "hi");
    assert_eq!(field(refine_projection(&arc, x, y, star + 2.0, star - 1.0, star + 1.0)), "th");
    assert_eq!(refine_projection(&arc, x, y, star, star - 1.0, star + 1.0).map(|t| (t - star).abs() < 1e-12), Ok(true));
}
