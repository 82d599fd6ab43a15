//! The drift tables of spec/golden-format.md ("mpcc's own regression"): how far a rounding-level
//! change ε of x_0 moves each golden run, per column group, against the same run from the exact
//! x_0: the three XY-table runs in one table, the 6-state slot (configs/slot_three_state_axes.toml,
//! its own columns) in another. `regression_tolerance` in tests/spec_closed_loop.rs is 10× the
//! largest. Run: `cargo run --release --example golden_drift` (about 16 closed loops).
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

/// The slot's columns: its states are `xi_0` … `xi_5` = x, ẋ, i_x, y, ẏ, i_y.
const SLOT_GROUPS: [(&str, &[&str]); 5] = [
    ("x, y, θ, ε̂, θ_r (mm)", &["x", "y", "xi_0", "xi_3", "theta", "ec_hat", "el_hat", "ec_true", "theta_r"]),
    ("ẋ, ẏ (mm/s)", &["xi_1", "xi_4"]),
    ("i_x, i_y (A)", &["xi_2", "xi_5"]),
    ("u (1)", &["u_x", "u_y"]),
    ("v (mm/sample)", &["v"]),
];

/// The slot's golden run with ε added to x_0[0].
fn slot(eps: f64) -> Result<Trajectory, String> {
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/slot_three_state_axes.toml");
    let cfg = RunConfig::read(&file).map_err(|e| e.to_string())?;
    let path = cfg.path.build().map_err(|e| e.to_string())?;
    let model = cfg.controller_model().map_err(|e| e.to_string())?;
    let (mut xi, th) = rest_at_start(path.as_ref(), &model);
    xi[0] += eps;
    let options = RunOptions { max_steps: cfg.simulation.max_steps, ..RunOptions::default() };
    let c = mpcc::Controller::new(path.as_ref(), model.clone(), cfg.controller.clone()).map_err(|e| e.to_string())?;
    let r = ClosedLoop::new(c, Plant::nominal(&model), options, xi, th).map_err(|e| e.to_string())?.run();
    Ok(Trajectory::from_log(&r.log, cfg.golden_header("configs/slot_three_state_axes.toml"), StateColumns::Indexed))
}

/// The worst drift of each group between two runs of the same rows.
fn drift<const G: usize>(groups: &[(&str, &[&str]); G], a: &Trajectory, b: &Trajectory) -> Result<[f64; G], String> {
    if a.rows.len() != b.rows.len() {
        return Err(format!("{} rows against {}", b.rows.len(), a.rows.len()));
    }
    let mut worst = [0.0f64; G];
    for d in compare(a, b, |_| 0.0).columns {
        if let Some(g) = groups.iter().position(|g| g.1.contains(&d.column.as_str())) {
            worst[g] = worst[g].max(d.max_abs);
        }
    }
    Ok(worst)
}

/// The three XY-table golden runs with ε added to x_0[0], as trajectories.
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
            let w = drift(&GROUPS, a, &b).map_err(|e| format!("ε = {eps:e}: {e}"))?;
            worst = std::array::from_fn(|g| worst[g].max(w[g]));
        }
        println!("| {eps:e} | {} |", worst.map(|w| format!("{w:.1e}")).join(" | "));
    }
    let exact = slot(0.0)?;
    println!("\n| ε (mm), slot | {} |", SLOT_GROUPS.map(|g| g.0).join(" | "));
    println!("|---|---|---|---|---|---|");
    for eps in [1e-15, 1e-13, 1e-11] {
        let w = drift(&SLOT_GROUPS, &exact, &slot(eps)?).map_err(|e| format!("slot, ε = {eps:e}: {e}"))?;
        println!("| {eps:e} | {} |", w.map(|w| format!("{w:.1e}")).join(" | "));
    }
    Ok(())
}
