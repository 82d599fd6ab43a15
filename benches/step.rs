//! One controller step (linearise (11)-(12) + solve (14)) at N = 50 for both backends, on
//! states taken from the (10, 10) Table III run: `cargo bench --bench step`.

use criterion::{criterion_group, criterion_main, Criterion};
use mpcc::model::xy_table::Discretisation;
use mpcc::qp::BackendKind;
use mpcc::reference::*;
use mpcc::simulation::{closed_loop, rest_at_start, SimulationSettings};

fn step(c: &mut Criterion) {
    let path = reference_path();
    let sim = SimulationSettings::nominal(Discretisation::Zoh);
    let (xi0, th0) = rest_at_start(&path, &sim.controller_model());
    for backend in [BackendKind::Clarabel, BackendKind::Riccati] {
        let opts = ReproduceOptions { contraction: false, backend, ..ReproduceOptions::default() };
        let s = settings_for(&TABLE_III[0], &opts);
        let start = || closed_loop(&path, &sim, &s, xi0.clone(), th0).expect("valid settings").without_log();
        let mut run = start();
        // Each iteration advances the closed loop by one step (restarting at the path's end), so
        // the warm starts are the ones the controller really sees.
        c.bench_function(&format!("step_n50_{backend:?}").to_lowercase(), |b| {
            b.iter(|| {
                if !run.has_next_step() {
                    run = start();
                }
                run.advance();
            })
        });
    }
}

criterion_group!(benches, step);
criterion_main!(benches);
