//! The time of one controller step at large model sizes, behind `limits::MAX_STAGE_WORK`:
//! a cold solve (Procedure 1, one iteration) and a warm step of the Riccati backend's dense
//! structure on a plant of n states and n_u inputs. `cargo run --release --example step_size`.

use mpcc::controller::{Controller, ControllerSettings};
use mpcc::model::{LinearEquilibrium, LinearModel, Matrix, Model};
use mpcc::path::{Line, Path};
use mpcc::qp::BackendKind;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = Line::new([0.0, 0.0], [100.0, 0.0])?;
    println!("| n | n_u | N | N (n + n_u + 1)³ | cold solve (s) | warm step (s) | iterations |");
    println!("|---|---|---|---|---|---|---|");
    for (n, nu, horizon) in [(50usize, 10usize, 50usize), (100, 25, 50), (200, 50, 15), (200, 50, 50)] {
        // a lightly damped chain: positions in rows 0, 1, each input driving two states
        let mut a = Matrix::identity(n, n) * 0.999;
        a[(0, 0)] = 1.0;
        a[(1, 1)] = 1.0;
        let mut b = Matrix::zeros(n, nu);
        for j in 0..nu {
            b[(j % n, j)] = 0.01;
            b[((j + 2) % n, j)] = 0.5;
        }
        let lm = LinearModel::new(a, b, [0, 1], 1e-3)?;
        let model = Model::new(lm.clone(), LinearEquilibrium::at_rest(&lm))?;
        let mut s = ControllerSettings::paper(10.0, 10.0, 0.1);
        s.backend = BackendKind::Riccati;
        s.weights.r = (0..=nu).map(|i| (0..=nu).map(|j| if i == j { 5.0 } else { 0.0 }).collect()).collect();
        s.procedure1.max_iter = 1;
        s.horizon = horizon;
        let work = horizon as f64 * ((n + nu + 1) as f64).powi(3);
        let mut c = match Controller::new(&path, model.clone(), s) {
            Ok(c) => c,
            Err(e) => {
                println!("| {n} | {nu} | {horizon} | {work:.2e} | refused: {e} | | |");
                continue;
            }
        };
        let xi = model.at_rest(&path, path.theta_start());
        let t0 = std::time::Instant::now();
        c.initialise(&xi, path.theta_start())?;
        let cold = t0.elapsed().as_secs_f64();
        let t0 = std::time::Instant::now();
        let out = c.step(&xi, path.theta_start())?;
        println!(
            "| {n} | {nu} | {horizon} | {work:.2e} | {cold:.2} | {:.2} | {} |",
            t0.elapsed().as_secs_f64(),
            out.iterations
        );
    }
    Ok(())
}
