//! Contouring control of one's own plant with `mpcc` as a library: a two-axis stage whose motors
//! are driven through current amplifiers of different ratings, sampled at 2 ms, a contour from
//! waypoints, the controller with the contraction constraint and a QP backend of one's own, owned
//! by a struct, and the closed loop stepped by hand while reading its step log.

use mpcc::model::{LinearEquilibrium, LinearModel, Matrix, Model};
use mpcc::path::{Path, QuinticSpline, SplineOptions};
use mpcc::simulation::{ClosedLoop, Plant, RunOptions};
use mpcc::{
    ContractionSettings, Controller, ControllerSettings, InputBounds, MpcProblem, QpBackend, QpSolution,
    RiccatiBackend, Weights,
};
use std::sync::Arc;

/// A backend of one's own: the Riccati backend, timed, under its own name (which the step log
/// then carries).
struct Timed {
    inner: RiccatiBackend,
    worst: std::time::Duration,
}

impl QpBackend for Timed {
    fn name(&self) -> &'static str {
        "timed-riccati"
    }

    fn solve(&mut self, problem: &MpcProblem) -> QpSolution {
        let mut out = QpSolution::empty();
        self.solve_into(problem, &mut out);
        out
    }

    fn solve_into(&mut self, problem: &MpcProblem, out: &mut QpSolution) {
        let t0 = std::time::Instant::now();
        self.inner.solve_into(problem, out);
        self.worst = self.worst.max(t0.elapsed());
        out.solver = self.name();
    }

    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }

    fn as_any_mut(&mut self) -> Option<&mut dyn std::any::Any> {
        Some(self)
    }
}

/// What a machine's software would hold: the closed loop, owning its contour and controller.
struct Job {
    name: String,
    run: ClosedLoop<'static>,
}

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
    LinearModel::new(e.view((0, 0), (6, 6)).into_owned(), e.view((0, 6), (6, 2)).into_owned(), [0, 1], ts)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let ts = 2e-3;
    let dynamics = stage(8000.0, 2.0, 4e-3, ts)?;
    // ξ_d(θ): at rest on the path (x_d, y_d, zero speeds and currents): an equilibrium with u = 0
    let model = Model::new(dynamics.clone(), LinearEquilibrium::at_rest(&dynamics))?;
    let path: Arc<dyn Path> = Arc::new(QuinticSpline::through(
        &[[0.0, 0.0], [20.0, 0.0], [30.0, 10.0], [30.0, 25.0], [15.0, 30.0]],
        SplineOptions::default(),
    )?);

    // Q = diag(q_c, q_l), q_θ, R over [Δi_x, Δi_y, Δv]
    let r = Matrix::from_diagonal(&nalgebra::DVector::from_vec(vec![5.0, 5.0, 2000.0]));
    let weights = Weights::new(100.0, 1000.0, 1.0, &r);
    // x's amplifier gives 0.6 A forwards and 0.8 A backwards, y's ±1 A
    let bounds = InputBounds::PerInput { lower: vec![-0.8, -1.0], upper: vec![0.6, 1.0] };
    let mut settings = ControllerSettings::new(40, weights, bounds, 0.25); // N, (8), 𝒰, v_max (mm/sample)
    // P of (18) for these six states (positions and currents weighted, speeds lightly)
    let contraction = ContractionSettings::diagonal(&[1.0, 1.0, 1e-4, 1e-4, 1.0, 1.0], 10.0, 0.5, 10.0);
    settings.contraction = Some(contraction.clone());

    // Theorem 1 for these parameters before running anything
    let audit = mpcc::audit(&model, path.as_ref(), settings.horizon, settings.v_max, &contraction)?;
    println!(
        "Theorem 1: {} (G = {:.4} 1/mm, alpha + lambda1 = {:.3})",
        if audit.pass { "holds" } else { "fails" },
        audit.assumption4.g,
        audit.theorem1.condition1.value
    );

    let backend = Timed { inner: RiccatiBackend::new(settings.solver), worst: Default::default() };
    let controller = Controller::new(path.clone(), model.clone(), settings)?.with_backend(Box::new(backend));
    // the real plant: here the model itself, with 10 µm of measurement noise; times are k T_s
    // with the model's T_s
    let options =
        RunOptions { noise: Some(mpcc::simulation::MeasurementNoise { std: 0.01, seed: 1 }), ..RunOptions::default() };
    let start = model.at_rest(path.as_ref(), path.theta_start());
    let run = ClosedLoop::new(controller, Plant::nominal(&model), options, start, path.theta_start())?;
    let mut job = Job { name: "five waypoints".into(), run };

    println!("{}", job.name);
    println!("{:>5} {:>7} {:>9} {:>9} {:>10} {:>8} {:>16}", "k", "t (s)", "x (mm)", "y (mm)", "ε^c (µm)", "v", "contraction");
    let mut u_x = (f64::INFINITY, f64::NEG_INFINITY);
    while let Some(step) = job.run.advance() {
        if let (Some(row), Some(out)) = (step.record, step.output) {
            u_x = (u_x.0.min(out.u[0]), u_x.1.max(out.u[0]));
            if out.qp_solver != "timed-riccati" {
                return Err(format!("step {} was solved by {}", row.k, out.qp_solver).into());
            }
            if step.k % 50 == 0 {
                println!(
                    "{:>5} {:>7.3} {:>9.3} {:>9.3} {:>10.2} {:>8.4} {:>16}",
                    row.k,
                    row.t,
                    row.position[0],
                    row.position[1],
                    row.ec_true * 1e3,
                    out.v,
                    out.contraction
                );
            }
        }
    }
    let worst = job.run.controller().backend_as::<Timed>().ok_or("the backend is not the timed one")?.worst;
    let result = job.run.finish();
    let s = &result.summary;
    println!(
        "{:?} in {:.3} s; max contouring error {:.2} µm; {}; u_x in [{:.3}, {:.3}] A; slowest solve {:.2} ms",
        result.status,
        s.traversal_time.unwrap_or(f64::NAN),
        s.max_contour_error * 1e3,
        s.qcqp_counts(),
        u_x.0,
        u_x.1,
        worst.as_secs_f64() * 1e3,
    );
    if result.status != mpcc::RunStatus::Completed {
        return Err("the run did not complete".into());
    }
    if !(u_x.0 >= -0.8 && u_x.1 <= 0.6) {
        return Err("u_x left its bounds".into());
    }
    Ok(())
}
