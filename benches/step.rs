//! One controller step (linearise (11)-(12) + solve (14)) at N = 50 for both backends, on
//! states taken from the (10, 10) Table III run: `cargo bench --bench step`.

use criterion::{criterion_group, criterion_main, Criterion};
use mpcc::closed_loop::{Controller, SimulationSettings};
use mpcc::plant::Discretisation;
use mpcc::qp::BackendKind;
use mpcc::reference::*;
use std::hint::black_box;

fn step(c: &mut Criterion) {
    let path = reference_path();
    let sim = SimulationSettings::nominal(Discretisation::Zoh);
    for backend in [BackendKind::Clarabel, BackendKind::Riccati] {
        let opts = ReproduceOptions { contraction: false, backend, ..ReproduceOptions::default() };
        let s = settings_for(&TABLE_III[0], &opts);
        let mut ctrl = Controller::new(&path, sim.model, Discretisation::Zoh, s).expect("valid settings");
        let plant = sim.plant.discrete(Discretisation::Zoh);
        let (mut xi, mut th) = mpcc::closed_loop::rest_at_start(&path, &sim.model);
        ctrl.initialise(&xi, th);
        // Each iteration advances the closed loop by one step (restarting at the path's end), so
        // the warm starts are the ones the controller really sees.
        c.bench_function(&format!("step_n50_{backend:?}").to_lowercase(), |b| {
            b.iter(|| {
                let out = ctrl.step(black_box(&xi), th);
                xi = plant.step(&xi, &out.u);
                th += out.v;
                if th >= -1e-3 {
                    (xi, th) = mpcc::closed_loop::rest_at_start(&path, &sim.model);
                    ctrl.initialise(&xi, th);
                }
            })
        });
    }
}

criterion_group!(benches, step);
criterion_main!(benches);
