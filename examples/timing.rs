//! Profiles one Riccati solve (`cargo run --release --example timing`).
use mpcc::closed_loop::{Controller, SimulationSettings};
use mpcc::plant::Discretisation;
use mpcc::qp::{QpBackend, RiccatiBackend};
use mpcc::reference::*;
use std::time::Instant;
fn main() {
    let opts = ReproduceOptions { contraction: false, ..ReproduceOptions::default() };
    let path = reference_path();
    let s = settings_for(&TABLE_III[0], &opts);
    let sim = SimulationSettings::nominal(Discretisation::Zoh);
    let mut c = Controller::new(&path, sim.model, Discretisation::Zoh, s.clone()).unwrap();
    let (xi, th0) = mpcc::closed_loop::rest_at_start(&path, &sim.model);
    c.initialise(&xi, th0);
    let prob = c.problem(&xi, th0, c.warm_start());
    let mut sv = s.solver;
    if let Some(t) = std::env::args().nth(2) {
        sv.tol = t.parse().unwrap();
    }
    let mut r = RiccatiBackend::new(sv);
    let n = std::env::args().nth(1).map_or(200, |v| v.parse().unwrap());
    let t = Instant::now();
    let mut it = 0;
    for _ in 0..n {
        it = r.solve(&prob).iterations;
    }
    println!("riccati solve: {:?} ({it} iterations)", t.elapsed() / n as u32);
}
