use mpcc::path::Path;
use mpcc::reference::*;
fn main() {
    let opts = ReproduceOptions::default();
    let path = reference_path();
    let mut s = settings_for(&TABLE_III[1], &opts);
    s.solver.tol = std::env::var("TOL").unwrap().parse().unwrap();
    let sim = mpcc::closed_loop::SimulationSettings::nominal(opts.discretisation);
    let mut c = mpcc::closed_loop::Controller::new(&path, sim.model, sim.model_discretisation, s).unwrap();
    let p0 = path.point(path.theta_start()).pos;
    let xi0 = sim.plant.equilibrium(p0.x, p0.y);
    let r = c.initialise(&xi0, path.theta_start());
    for it in &r.iterations {
        println!("{:.3e} {:.3e} {:.6} {:.6} {}", it.du, it.dv, it.cost_ltv, it.cost_true, it.status);
    }
}
