//! Prints the derived numbers quoted in spec/ (run: cargo run --release --example numbers).
use mpcc::contraction::ContractionSettings;
use mpcc::model::xy_table::{Discretisation, PlantParams};
use mpcc::path::{sample_segments, segment_fit, Path, QuinticSpline, Segment, SplineOptions};
use mpcc::reference::*;
use mpcc::stability::*;

fn max_speed_error(path: &dyn Path, samples: usize) -> f64 {
    (0..=samples)
        .map(|i| path.theta_start() * (1.0 - i as f64 / samples as f64))
        .map(|th| (path.point(th).d1.norm() - 1.0).abs())
        .fold(0.0, f64::max)
}

fn main() {
    let plant = PlantParams::table_ii();
    println!("rigid acceleration per A: {:.1} mm/s^2", plant.rigid_acceleration_per_amp());
    for m in [Discretisation::Euler, Discretisation::Zoh] {
        println!("spectral radius ({m}): {:.5}", plant.discrete(m).spectral_radius());
    }
    let path = reference_path();
    println!("reference contour: length {:.4} mm, {} knots", path.length(), path.knots().len());
    println!("reference speed error max |‖dP/dθ‖−1| (1e6 samples): {:.2e}", max_speed_error(&path, 1_000_000));
    // how closely the spline follows the lines and arcs it samples (spec/table3.md)
    for h in [1.0, 0.5, REFERENCE_SPACING] {
        let w = sample_segments(&REFERENCE_CONTOUR, h).unwrap();
        let p = QuinticSpline::through(&w, SplineOptions::default()).unwrap();
        let fit = segment_fit(&p, &REFERENCE_CONTOUR, 400_000);
        println!("  sample spacing {h} mm: {} waypoints, length {:.4} mm", w.len(), p.length());
        for (s, f) in REFERENCE_CONTOUR.iter().zip(&fit) {
            let kind = match s {
                Segment::Line { start, end } => format!("line {start:?} -> {end:?}"),
                Segment::Arc { centre, radius, .. } => format!("arc r = {radius} about {centre:?}"),
            };
            println!(
                "    {kind:<36} length {:7.3}: max deviation {:6.3} um, min radius of curvature {:.3} mm",
                s.length(),
                f.max_distance * 1e3,
                f.min_radius
            );
        }
    }
    let g = g_assumption4(&plant.model(Discretisation::Zoh), &path);
    let c = ContractionSettings::paper();
    let t = theorem1(g, 50, REFERENCE_V_MAX, &c);
    println!("G = {g:.5} 1/mm; G v_max = {:.5}; G v_max^2 = {:.5}", g * REFERENCE_V_MAX, g * REFERENCE_V_MAX.powi(2));
    println!("lambda1 = {:.4e}, lambda2 = {:.5}", t.lemma1.lambda1, t.lemma1.lambda2);
    println!(
        "alpha + lambda1 = {:.6} (margin {:.3e}); alpha_tilde - lambda2 = {:.4}",
        0.997 + t.lemma1.lambda1,
        t.condition1.margin,
        t.condition2.margin
    );
    println!(
        "alpha_max = {:.6}, alpha_tilde_min = {:.5}, p_min(alpha=0.997) = {:.4}",
        t.alpha_max, t.alpha_tilde_min, t.p_min_for_alpha
    );
    let (gv, gv2) = implied_path_limits(50, &c);
    println!("implied by alpha=0.997, alpha_tilde=4.138: G v_max < {gv:.4}, G v_max^2 < {gv2:.5}");
}
