//! Contouring control of one's own plant with `mpcc` as a library: a two-axis stage whose motors
//! are driven through current amplifiers, a contour from waypoints, the controller with the
//! contraction constraint, and the closed loop stepped by hand while reading its step log.

use mpcc::model::{LinearEquilibrium, LinearModel, Matrix, Model};
use mpcc::path::{Path, QuinticSpline, SplineOptions};
use mpcc::simulation::{ClosedLoop, Plant, RunOptions};
use mpcc::{BackendKind, ContractionSettings, Controller, ControllerSettings};

/// Per axis ξ = [position (mm), velocity (mm/s), current (A)], the current command as input:
/// ẋ = v, v̇ = a i − b v, i̇ = (u − i)/τ_e; zero-order hold at T_s.
fn stage(a: f64, b: f64, tau_e: f64, ts: f64) -> Result<LinearModel, mpcc::ModelError> {
    let mut ac = Matrix::zeros(6, 6);
    let mut bc = Matrix::zeros(6, 2);
    for axis in 0..2 {
        let (p, v, i) = (axis, 2 + axis, 4 + axis);
        ac[(p, v)] = 1.0;
        ac[(v, v)] = -b;
        ac[(v, i)] = a;
        ac[(i, i)] = -1.0 / tau_e;
        bc[(i, axis)] = 1.0 / tau_e;
    }
    let mut m = Matrix::zeros(8, 8);
    m.view_mut((0, 0), (6, 6)).copy_from(&(ac * ts));
    m.view_mut((0, 6), (6, 2)).copy_from(&(bc * ts));
    let e = m.exp();
    LinearModel::new(e.view((0, 0), (6, 6)).into_owned(), e.view((0, 6), (6, 2)).into_owned(), [0, 1])
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let ts = 1e-3;
    let dynamics = stage(8000.0, 2.0, 4e-3, ts)?;
    // ξ_d(θ): at rest on the path (x_d, y_d, zero speeds and currents): an equilibrium with u = 0
    let model = Model::new(dynamics.clone(), LinearEquilibrium::at_rest(&dynamics))?;
    let path = QuinticSpline::through(
        &[[0.0, 0.0], [20.0, 0.0], [30.0, 10.0], [30.0, 25.0], [15.0, 30.0]],
        SplineOptions::default(),
    )?;

    let mut settings = ControllerSettings::paper(100.0, 1.0, 0.25); // q_c, q_θ, v_max (mm/sample)
    settings.horizon = 40;
    settings.backend = BackendKind::Riccati;
    let contraction = ContractionSettings {
        p_diag: Some(vec![1.0, 1.0, 1e-4, 1e-4, 1.0, 1.0]),
        p_matrix: None,
        p: 10.0,
        alpha: 0.5,
        alpha_tilde: 10.0,
    };
    settings.contraction = Some(contraction.clone());

    // Theorem 1 for these parameters before running anything
    let audit = mpcc::audit(&model, &path, settings.horizon, settings.v_max, &contraction)?;
    println!(
        "Theorem 1: {} (G = {:.4} 1/mm, alpha + lambda1 = {:.3})",
        if audit.pass { "holds" } else { "fails" },
        audit.assumption4.g,
        audit.theorem1.condition1.value
    );

    let controller = Controller::new(&path, model.clone(), settings)?;
    // the real plant: here the model itself, with 10 µm of measurement noise
    let options = RunOptions {
        noise: Some(mpcc::simulation::MeasurementNoise { std: 0.01, seed: 1 }),
        ts,
        ..RunOptions::default()
    };
    let start = model.at_rest(&path, path.theta_start());
    let mut run = ClosedLoop::new(controller, Plant::nominal(&model), options, start, path.theta_start())?;

    println!("{:>5} {:>9} {:>9} {:>10} {:>8} {:>16}", "k", "x (mm)", "y (mm)", "ε^c (µm)", "v", "contraction");
    while let Some(step) = run.advance() {
        if let (Some(row), Some(out)) = (step.record, step.output) {
            if step.k % 100 == 0 {
                println!(
                    "{:>5} {:>9.3} {:>9.3} {:>10.2} {:>8.4} {:>16}",
                    row.k,
                    row.position[0],
                    row.position[1],
                    row.ec_true * 1e3,
                    out.v,
                    out.contraction
                );
            }
        }
    }
    let result = run.finish();
    let s = &result.summary;
    println!(
        "{:?} in {:.3} s; max contouring error {:.2} µm; {}",
        result.status,
        s.traversal_time.unwrap_or(f64::NAN),
        s.max_contour_error * 1e3,
        s.qcqp_counts()
    );
    if result.status != mpcc::RunStatus::Completed {
        return Err("the run did not complete".into());
    }
    Ok(())
}
