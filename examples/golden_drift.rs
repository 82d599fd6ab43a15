//! The drift table of spec/golden-format.md ("mpcc's own regression"): how far a rounding-level
//! change ε of x_0 moves each of the three golden runs, per column group, against the same run
//! from the exact x_0. `regression_tolerance` in tests/spec_closed_loop.rs is 10× the largest.
//! Run: `cargo run --release --example golden_drift` (about 12 closed loops).
use mpcc::config::RunConfig;
use mpcc::golden::{compare, StateColumns, Trajectory};
use mpcc::model::xy_table::Discretisation;
use mpcc::reference::*;
use mpcc::simulation::*;

const GROUPS: [(&str, &[&str]); 4] = [
    ("x, y, ψ, θ, ε̂, θ_r (mm)", &["x", "y", "psi_x", "psi_y", "theta", "ec_hat", "el_hat", "ec_true", "theta_r"]),
    ("ψ̇, φ̇ (rad/s)", &["dpsi_x", "dphi_x", "dpsi_y", "dphi_y"]),
    ("u (A)", &["u_x", "u_y"]),
    ("v (mm/sample)", &["v"]),
];

/// The three golden runs with ε added to x_0[0], as trajectories.
fn runs(eps: f64) -> Result<Vec<Trajectory>, String> {
    let mut out = Vec::new();
    for row in &TABLE_III {
        let opts = ReproduceOptions::default();
        let s = settings_for(row, &opts);
        let sim = SimulationSettings::nominal(Discretisation::Zoh);
        let (mut xi, th) = rest_at_start(&reference_path(), &sim.controller_model());
        xi[0] += eps;
        let r = simulate_from(&reference_path(), &sim, &s, xi, th).map_err(|e| e.to_string())?;
        out.push(Trajectory::from_log(&r.log, golden_header(row, &opts), StateColumns::XyTable));
    }
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/contraction_binding.toml");
    let cfg = RunConfig::read(&file).map_err(|e| e.to_string())?;
    let path = cfg.path.build().map_err(|e| e.to_string())?;
    let (mut xi, th) = rest_at_start(path.as_ref(), &cfg.controller_model().map_err(|e| e.to_string())?);
    xi[0] += eps;
    let sim = cfg.simulation().ok_or("an XY-table configuration")?;
    let r = simulate_from(path.as_ref(), &sim, &cfg.controller, xi, th).map_err(|e| e.to_string())?;
    out.push(Trajectory::from_log(
        &r.log,
        cfg.golden_header("configs/contraction_binding.toml"),
        StateColumns::XyTable,
    ));
    Ok(out)
}

fn main() -> Result<(), String> {
    let exact = runs(0.0)?;
    println!("| ε (mm) | {} |", GROUPS.map(|g| g.0).join(" | "));
    println!("|---|---|---|---|---|");
    for eps in [1e-15, 1e-13, 1e-11] {
        let mut worst = [0.0f64; 4];
        for (a, b) in exact.iter().zip(runs(eps)?) {
            if a.rows.len() != b.rows.len() {
                return Err(format!("ε = {eps:e}: {} rows against {}", b.rows.len(), a.rows.len()));
            }
            for d in compare(a, &b, |_| 0.0).columns {
                if let Some(g) = GROUPS.iter().position(|g| g.1.contains(&d.column.as_str())) {
                    worst[g] = worst[g].max(d.max_abs);
                }
            }
        }
        println!("| {eps:e} | {} |", worst.map(|w| format!("{w:.1e}")).join(" | "));
    }
    Ok(())
}
