//! Riccati vs Clarabel on every step of both Table III runs (spec/performance.md):
//! `cargo run --release --example cmp_backends`.
use mpcc::model::xy_table::Discretisation;
use mpcc::qp::{kkt::kkt_residuals, ClarabelBackend, QpBackend, RiccatiBackend};
use mpcc::reference::*;
use mpcc::simulation::{closed_loop, rest_at_start, SimulationSettings};

fn main() {
    for row in &TABLE_III {
        let opts = ReproduceOptions { contraction: false, ..ReproduceOptions::default() };
        let path = reference_path();
        let mut s = settings_for(row, &opts);
        s.backend = mpcc::qp::BackendKind::Riccati;
        let sim = SimulationSettings::nominal(Discretisation::Zoh);
        let (xi, th) = rest_at_start(&path, &sim.controller_model());
        let mut run = closed_loop(&path, &sim, &s, xi, th).expect("valid settings");
        let mut cl = ClarabelBackend::new(s.solver);
        let mut rc = RiccatiBackend::new(s.solver).with_full_duals();
        let (mut du, mut dobj, mut kkt, mut its) = (Vec::new(), 0.0f64, 0.0f64, Vec::new());
        let (mut dc, mut dcobj) = (Vec::new(), 0.0f64);
        let mut nsol = 0;
        while run.has_next_step() {
            let k = run.k();
            let prob = {
                let ((xi, th), c) = (run.state(), run.controller());
                c.problem(xi, th, c.warm_start()).expect("the loop's state is valid")
            };
            let a = cl.solve(&prob);
            let b = rc.solve(&prob);
            assert!(b.status.is_usable(), "k {k}: riccati {}", b.status);
            if a.status != mpcc::qp::QpStatus::Solved {
                nsol += 1;
            }
            du.push((&a.plan.u[0] - &b.plan.u[0]).norm());
            if k % 10 == 0 {
                let cs = mpcc::qp::condensed::solve_condensed(&prob, &s.solver);
                dc.push((&cs.plan.u[0] - &b.plan.u[0]).norm());
                dcobj = dcobj.max((cs.objective - b.objective) / b.objective.abs());
            }
            dobj = dobj.max((a.objective - b.objective) / a.objective.abs());
            kkt = kkt.max(kkt_residuals(&prob.to_sparse(), &b.x, &b.z).max());
            its.push(b.iterations);
            run.advance();
        }
        let k = run.k();
        du.sort_by(f64::total_cmp);
        dc.sort_by(f64::total_cmp);
        println!("  clarabel not Solved: {nsol}");
        println!(
            "  condensed vs riccati: |u0| median {:.1e} max {:.1e}; (J_cond − J_ric)/|J| max {:.1e}",
            dc[dc.len() / 2],
            dc[dc.len() - 1],
            dcobj
        );
        its.sort();
        println!(
            "({}, {}): {k} steps; |u0 clarabel − riccati| median {:.1e} max {:.1e} A; (J_clarabel − J_riccati)/|J| max {:.1e}; riccati KKT max {:.1e}; iterations median {} max {}",
            row.q_c, row.q_theta, du[du.len() / 2], du[du.len() - 1], dobj, kkt, its[its.len() / 2], its[its.len() - 1]
        );
    }
}
