//! Closed contours (spec/table3.md, "Metrics"): a path knows whether it is closed, θ_r of (3) is
//! continued from step to step, and a mismatch in θ is taken modulo the length, so that "path
//! lost" means the stage left the path, not that it crossed the joint of a closed contour or the
//! crossing of a figure-eight.

use mpcc::contour::{project, refine_projection, theta_mismatch, track_projection};
use mpcc::controller::ControllerSettings;
use mpcc::model::xy_table::Discretisation;
use mpcc::path::{sample_segments, Arc, Line, Path, QuinticSpline, Segment, SplineOptions};
use mpcc::qp::BackendKind;
use mpcc::simulation::{simulate, RunStatus, SimulationSettings};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// A figure-eight (20 sin t, 10 sin 2t) from the tip of its right lobe, t = π/2 … π/2 + 2π: it
/// crosses itself at the origin at a quarter and at three quarters of its length.
fn figure_eight() -> QuinticSpline {
    let mut w: Vec<[f64; 2]> = (0..=40)
        .map(|i| {
            let t = FRAC_PI_2 + TAU * i as f64 / 40.0;
            [20.0 * t.sin(), 10.0 * (2.0 * t).sin()]
        })
        .collect();
    w[40] = w[0];
    QuinticSpline::through(&w, SplineOptions::default()).unwrap()
}

/// A limaçon r = 15 + 20 cos t (60 waypoints) from its outer tip: its inner loop crosses the
/// outer one at the origin where both are curved, so a stage that cuts the curve lies nearer the
/// other pass there.
fn limacon() -> QuinticSpline {
    limacon_at([0.0, 0.0])
}

/// [`limacon`] with its crossing at `at` instead of the origin (a machine's own coordinates): a
/// step's motion must then be measured as a difference of positions, not from their size.
fn limacon_at(at: [f64; 2]) -> QuinticSpline {
    limacon_of(20.0, 60, at)
}

/// The limaçon r = 15 + b cos t through `points` waypoints, its crossing at `at`: the smaller b,
/// the smaller its inner loop.
fn limacon_of(b: f64, points: usize, at: [f64; 2]) -> QuinticSpline {
    let mut w: Vec<[f64; 2]> = (0..=points)
        .map(|i| {
            let t = TAU * i as f64 / points as f64;
            let r = 15.0 + b * t.cos();
            [at[0] + r * t.cos(), at[1] + r * t.sin()]
        })
        .collect();
    w[points] = w[0];
    QuinticSpline::through(&w, SplineOptions::default()).unwrap()
}

/// Two 30 mm lines joined by half circles of radius 8 mm, sampled every 0.25 mm.
fn slot() -> QuinticSpline {
    let segments = [
        Segment::Line { start: [0.0, 0.0], end: [30.0, 0.0] },
        Segment::Arc { centre: [30.0, 8.0], radius: 8.0, start_angle: -FRAC_PI_2, sweep: PI },
        Segment::Line { start: [30.0, 16.0], end: [0.0, 16.0] },
        Segment::Arc { centre: [0.0, 8.0], radius: 8.0, start_angle: FRAC_PI_2, sweep: PI },
    ];
    QuinticSpline::through(&sample_segments(&segments, 0.25).unwrap(), SplineOptions::default()).unwrap()
}

/// The crossing of the figure-eight: the two θ at which it passes through the origin.
fn crossing(eight: &dyn Path) -> (f64, f64) {
    let (ts, l) = (eight.theta_start(), eight.length());
    let near = |a: f64, b: f64| refine_projection(eight, 0.0, 0.0, 0.5 * (a + b), a, b).unwrap();
    (near(ts + 0.15 * l, ts + 0.35 * l), near(ts + 0.65 * l, ts + 0.85 * l))
}

#[test]
fn a_path_knows_whether_it_is_closed() {
    let circle = Arc::new([0.0, 0.0], 10.0, 0.0, TAU).unwrap();
    assert!(circle.is_closed() && figure_eight().is_closed() && slot().is_closed());
    assert!(!Arc::new([0.0, 0.0], 10.0, 0.0, PI).unwrap().is_closed());
    assert!(!Line::new([0.0, 0.0], [10.0, 0.0]).unwrap().is_closed());
    assert!(!mpcc::reference::reference_path().is_closed());
    // an arc 1e-3 rad short of a full turn leaves a 10 µm gap: open
    assert!(!Arc::new([0.0, 0.0], 10.0, 0.0, TAU - 1e-3).unwrap().is_closed());
}

#[test]
fn a_mismatch_in_theta_is_taken_modulo_the_length_on_a_closed_path_only() {
    let circle = Arc::new([0.0, 0.0], 10.0, 0.0, TAU).unwrap();
    let l = circle.length();
    // θ 1 µm before the end against a projection 1 µm past the start: 2 µm apart along the path,
    // not a whole turn (1e-9: the rounding of θ + L at L = 62.8 mm)
    assert!((theta_mismatch(&circle, -1e-3, -l + 1e-3) + 2e-3).abs() < 1e-9);
    assert_eq!(theta_mismatch(&circle, -5.0, -7.0), 2.0);
    let half = Arc::new([0.0, 0.0], 10.0, 0.0, PI).unwrap();
    // an open half circle: its ends are 20 mm apart, the mismatch is the whole length (rounding)
    assert!((theta_mismatch(&half, -1e-3, -half.length() + 1e-3) - (half.length() - 2e-3)).abs() < 1e-12);
}

#[test]
fn the_tracked_projection_stays_on_its_branch_at_a_crossing() {
    let eight = figure_eight();
    let (t1, t2) = crossing(&eight);
    assert!(eight.point(t1).pos.norm() < 1e-9 && eight.point(t2).pos.norm() < 1e-9, "{t1} {t2}");
    // a point 0.1 mm off the second pass, to its left: the first pass is closer (the branches
    // cross at an angle), so the global projection (3) jumps to it
    let p2 = eight.point(t2);
    let n2 = nalgebra::Vector2::new(-p2.tangent().y, p2.tangent().x);
    for side in [1.0, -1.0] {
        let q = p2.pos + 0.1 * side * n2;
        let global = project(&eight, q.x, q.y);
        let tracked = track_projection(&eight, q.x, q.y, t2 - 0.2, 1.0, 1.0);
        let own = refine_projection(&eight, q.x, q.y, t2, t2 - 1.0, t2 + 1.0).unwrap();
        assert!((global.theta_r - t1).abs() < 0.2, "global {} vs the first pass {t1}", global.theta_r);
        // tracked from the second pass, θ_r is the second pass's closest point
        assert!((tracked.theta_r - own).abs() < 1e-9, "tracked {} vs {own}", tracked.theta_r);
        assert!(tracked.distance >= global.distance);
    }
    // far from any crossing, tracking returns the global projection itself
    let q = eight.point(eight.theta_start() + 10.0).pos;
    assert_eq!(
        track_projection(&eight, q.x + 0.05, q.y, eight.theta_start() + 9.8, 1.0, 1.0),
        project(&eight, q.x + 0.05, q.y)
    );
}

/// The XY table at Table III's first row of weights, where the stage lags and cuts curves by up
/// to 0.9 mm, on four closed contours.
#[test]
fn closed_contours_run_to_the_end_without_a_false_loss() {
    let mut settings = ControllerSettings::paper(10.0, 10.0, 0.225);
    settings.backend = BackendKind::Riccati;
    let sim = SimulationSettings::nominal(Discretisation::Zoh);
    let circle = Arc::new([0.0, 0.0], 10.0, 0.0, TAU).unwrap();
    let (eight, slot, limacon, moved) = (figure_eight(), slot(), limacon(), limacon_at([240.0, -130.0]));
    let paths: [(&str, &dyn Path); 5] = [
        ("full circle", &circle),
        ("slot", &slot),
        ("figure-eight", &eight),
        ("limaçon", &limacon),
        ("limaçon at (240, -130)", &moved),
    ];
    for (name, path) in paths {
        let run = simulate(path, &sim, &settings).unwrap();
        let s = &run.summary;
        assert_eq!(run.status, RunStatus::Completed, "{name}");
        assert_eq!(s.path_lost_at, None, "{name}: {s:?}");
        // θ follows the projection to within the stage's lag (Table III: 0.8 mm of contouring error)
        assert!(s.max_theta_mismatch < 1.0, "{name}: {}", s.max_theta_mismatch);
        // θ_r moves continuously: no step moves it by more than a few samples' progress (across
        // the joint it wraps by the length)
        for w in run.log.windows(2) {
            let step = theta_mismatch(path, w[1].theta_r, w[0].theta_r).abs();
            assert!(step < 1.0, "{name}: θ_r jumps by {step} at k = {}", w[1].k);
        }
        // the global projection alone calls these runs lost (the reproduction): at the
        // joint on every closed path (θ − θ_r ≈ ±L), and at the crossing on the limaçon
        let l = path.length();
        let global: Vec<f64> =
            run.log.iter().map(|r| r.theta - project(path, r.position[0], r.position[1]).theta_r).collect();
        let at_joint = global.iter().filter(|d| (d.abs() - l).abs() < 1.0).count();
        let at_crossing = global.iter().filter(|d| d.abs() > 1.0 && (d.abs() - l).abs() >= 1.0).count();
        assert!(at_joint > 0, "{name}: nothing at the joint for the tracking to do");
        assert_eq!(at_crossing > 0, name.starts_with("limaçon"), "{name}: {at_crossing} rows nearer another pass");
    }
}

/// A small inner loop (r = 15 + 18.5 cos t, 120 waypoints, crossing at (240, -130)) at 0.15 mm
/// per sample: where the stage cuts the loop's curve it lies nearer the other pass, 8 mm further
/// along the path (measured: the global projection of (3) differs from θ by up to 8.2 mm). θ_r's
/// window, δ_lost + 10 × one step's motion (2.5 mm here), keeps the tracked pass; a window of
/// 11 mm or more would take the other one.
#[test]
fn a_small_inner_loop_keeps_its_pass_where_the_other_is_8_mm_along() {
    let mut settings = ControllerSettings::paper(10.0, 10.0, 0.15);
    settings.backend = BackendKind::Riccati;
    let path = limacon_of(18.5, 120, [240.0, -130.0]);
    let run = simulate(&path, &SimulationSettings::nominal(Discretisation::Zoh), &settings).unwrap();
    assert_eq!((&run.status, run.summary.path_lost_at), (&RunStatus::Completed, None));
    // θ − θ_r(global) modulo the length: the joint does not count
    let other_pass = run
        .log
        .iter()
        .map(|r| theta_mismatch(&path, r.theta, project(&path, r.position[0], r.position[1]).theta_r).abs())
        .fold(0.0, f64::max);
    assert!(other_pass > 5.0 && other_pass < 11.0, "the other pass is {other_pass} mm along");
    // a jump to the other pass would move θ_r by more than 5 mm in one step
    for w in run.log.windows(2) {
        let step = theta_mismatch(&path, w[1].theta_r, w[0].theta_r).abs();
        assert!(step < 2.0, "θ_r jumps by {step} at k = {}", w[1].k);
    }
}
