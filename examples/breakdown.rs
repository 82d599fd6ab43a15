//! Where the LTV approximation loses the reference contour (spec/table3.md):
//! `cargo run --release --example breakdown`.
use mpcc::controller::ControllerSettings;
use mpcc::model::xy_table::Discretisation;
use mpcc::reference::reference_path;
use mpcc::simulation::*;

fn main() {
    let path = reference_path();
    let sim = SimulationSettings::nominal(Discretisation::Zoh);
    println!("| v_max (mm/sample) | q_c | q_θ | traversal (s) | max ε^c (mm) | max ε̂c (mm) | max |θ−θ_r| (mm) | path lost at k |");
    println!("|---|---|---|---|---|---|---|---|");
    for (v_max, q_c, q_theta) in [
        (mpcc::reference::REFERENCE_V_MAX, 10.0, 10.0),
        (0.4, 10.0, 10.0),
        (0.8, 10.0, 10.0),
        (0.4, 1.0, 10.0),
        (0.8, 1.0, 10.0),
        (0.8, 1.0, 100.0),
        (1.5, 1.0, 100.0),
        (2.0, 0.1, 100.0),
    ] {
        let s = ControllerSettings::paper(q_c, q_theta, v_max);
        let r = simulate(&path, &sim, &s).expect("valid settings");
        let m = &r.summary;
        println!(
            "| {v_max} | {q_c} | {q_theta} | {} | {:.3} | {:.3} | {:.3} | {} |",
            m.traversal_time.map_or("—".into(), |t| format!("{t:.3}")),
            m.max_contour_error,
            m.max_contour_error_hat,
            m.max_theta_mismatch,
            m.path_lost_at.map_or("—".into(), |k| k.to_string())
        );
    }
}
