use mpcc::path::Path;
use mpcc::qp::*;
use mpcc::reference::*;
fn main() {
    let opts = ReproduceOptions::default();
    let path = reference_path();
    let row = TABLE_III[std::env::args().nth(1).unwrap().parse::<usize>().unwrap()];
    let mut s = settings_for(&row, &opts);
    s.solver.tol = std::env::var("TOL").map(|t| t.parse().unwrap()).unwrap_or(1e-9);
    let sim = mpcc::closed_loop::SimulationSettings::nominal(opts.discretisation);
    let mut c = mpcc::closed_loop::Controller::new(&path, sim.model, sim.model_discretisation, s.clone()).unwrap();
    let plant = sim.plant.discrete(sim.plant_discretisation);
    let p0 = path.point(path.theta_start()).pos;
    let mut xi = sim.plant.equilibrium(p0.x, p0.y);
    let mut th = path.theta_start();
    c.initialise(&xi, th);
    let mut worst = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..1200 {
        if th > -1e-3 {
            break;
        }
        let prob = c.problem(&xi, th, c.warm_start());
        let out = c.step(&xi, th);
        if k % 10 == 0 {
            let Some(sol) = out.solution.as_ref() else {
                println!("k {k} FAILED {}", out.status);
                xi = plant.step(&xi, &out.u);
                th += out.v;
                continue;
            };
            let qp = prob.to_sparse();
            let r = mpcc::qp::kkt::kkt_residuals(&qp, &sol.x, &sol.z);
            let cs = mpcc::qp::condensed::solve_condensed(&prob, &s.solver);
            let du = (cs.plan.u[0] - sol.plan.u[0]).norm();
            let dobj = (cs.objective - sol.objective) / sol.objective.abs().max(1.0);
            worst = (worst.0.max(r.max()), worst.1.max(du), worst.2.max(dobj.abs()));
            // condensed plan evaluated on the staged QP
            let (xs, ts) = mpcc::ltv::rollout(&prob.model, &prob.xi0, prob.theta0, &cs.plan);
            let mut x = vec![0.0; qp.q.len()];
            for i in 0..prob.horizon() {
                x[StageLayout::u(i, 0)] = cs.plan.u[i][0];
                x[StageLayout::u(i, 1)] = cs.plan.u[i][1];
                x[StageLayout::v(i)] = cs.plan.v[i];
                for j in 0..8 {
                    x[StageLayout::xi(i, j)] = xs[i][j];
                }
                x[StageLayout::theta(i)] = ts[i];
            }
            let ax = qp.a.mul(&x);
            let viol =
                qp.b.iter()
                    .zip(&ax)
                    .enumerate()
                    .map(|(r, (b, a))| if r < 9 * prob.horizon() { (b - a).abs() } else { (a - b).max(0.0) })
                    .fold(0.0, f64::max);
            let axs = qp.a.mul(&sol.x);
            let px = qp.p.mul_symmetric_upper(&sol.x);
            let atz = qp.a.mul_transpose(&sol.z);
            let stat = (0..x.len()).map(|i| (px[i] + qp.q[i] + atz[i]).abs()).fold(0.0, f64::max);
            let gap: f64 =
                qp.b.iter().zip(&axs).zip(&sol.z).skip(9 * prob.horizon()).map(|((b, a), z)| (b - a) * z).sum();
            if k == 100 {
                let n9 = 9 * prob.horizon();
                let mut v: Vec<(usize, f64, f64)> =
                    (n9..qp.b.len()).map(|r| (r - n9, qp.b[r] - axs[r], sol.z[r])).collect();
                v.sort_by(|a, b| (b.1 * b.2).abs().total_cmp(&(a.1 * a.2).abs()));
                println!("top {:?}", &v[..6]);
            }
            let minz = sol.z.iter().skip(9 * prob.horizon()).fold(0.0f64, |m, v| m.min(*v));
            if k % 100 == 0 {
                println!(
                    "   stat {:.2e} gap {:.3e} minz {:.2e} atz {:.2e}",
                    stat,
                    gap,
                    minz,
                    atz.iter().fold(0.0f64, |m, v| m.max(v.abs()))
                );
            }
            if k % 100 == 0 {
                println!(
                    "   staged obj {} condensed-on-staged {} viol {:.1e} zmax {:.1e}",
                    sol.objective,
                    qp.objective(&x),
                    viol,
                    sol.z.iter().fold(0.0f64, |m, v| m.max(v.abs()))
                );
            }
            if k % 100 == 0 {
                println!(
                    "k {k} kkt {:.2e} du0 {:.2e} dobj {:.2e} status {} {}",
                    r.max(),
                    du,
                    dobj,
                    sol.status,
                    cs.status
                );
            }
        }
        xi = plant.step(&xi, &out.u);
        th += out.v;
    }
    println!("worst {:?}", worst);
}
