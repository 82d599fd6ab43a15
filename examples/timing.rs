//! Median per-step time of the Riccati backend along both Table III runs, and its IPM
//! iteration counts (`cargo run --release --example timing`); for profiling under `perf` or
//! callgrind. `timing 1 steps` prints one line per step instead, `k iterations`, in the order of
//! the steps (spec/performance.md, "How the figures are measured"); `timing 1 binding` the same for
//! the binding reference run (configs/contraction_binding.toml), `k iterations qcqp`, with
//! qcqp 1 on the steps that solved (20); `timing 1 general` runs both Table III runs on the
//! Riccati backend's general (dense) structure, to compare the two structures' cost; `timing 1
//! slot` the 6-state slot (configs/slot_three_state_axes.toml) without (20), a plant that is not
//! (33); `timing 1 slot20` the slot with (20), where Assumption 3 fails on some blocks, one line
//! per step, `k iterations qcqp`.
use mpcc::config::RunConfig;
use mpcc::controller::ContractionOutcome;
use mpcc::qp::BackendKind;
use mpcc::reference::*;

fn main() {
    let passes: usize = std::env::args().nth(1).map_or(3, |v| v.parse().unwrap_or(3));
    let mode = std::env::args().nth(2);
    let per_step = mode.as_deref() == Some("steps");
    if mode.as_deref() == Some("binding") {
        let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/contraction_binding.toml");
        let cfg = RunConfig::read(&file).expect("the binding configuration");
        let path = cfg.path.build().expect("its path");
        let sim = cfg.simulation().expect("an XY table");
        let mut settings = cfg.controller.clone();
        settings.backend = BackendKind::Riccati;
        for _ in 0..passes {
            let run = mpcc::simulation::simulate(path.as_ref(), &sim, &settings).expect("valid settings");
            for r in &run.log[..run.summary.steps] {
                let qcqp = matches!(r.contraction, ContractionOutcome::QcqpSolved);
                println!("{} {} {}", r.k, r.iterations, u8::from(qcqp));
            }
        }
        return;
    }
    if mode.as_deref() == Some("slot20") {
        let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/slot_three_state_axes.toml");
        let mut cfg = RunConfig::read(&file).expect("the slot configuration");
        cfg.controller.backend = BackendKind::Riccati;
        let path = cfg.path.build().expect("its path");
        for _ in 0..passes {
            let run = cfg.closed_loop(path.as_ref()).expect("valid settings").run();
            for r in &run.log[..run.summary.steps] {
                let qcqp = matches!(r.contraction, ContractionOutcome::QcqpSolved);
                println!("{} {} {}", r.k, r.iterations, u8::from(qcqp));
            }
        }
        return;
    }
    if mode.as_deref() == Some("slot") {
        let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/slot_three_state_axes.toml");
        let mut cfg = RunConfig::read(&file).expect("the slot configuration");
        cfg.controller.contraction = None;
        cfg.controller.backend = BackendKind::Riccati;
        let path = cfg.path.build().expect("its path");
        for _ in 0..passes {
            let run = cfg.closed_loop(path.as_ref()).expect("valid settings").run();
            let its: u32 = run.log[..run.summary.steps].iter().map(|r| r.iterations).sum();
            println!("slot: {} steps, {its} iterations", run.summary.steps);
        }
        return;
    }
    if mode.as_deref() == Some("general") {
        for _ in 0..passes {
            for row in &TABLE_III {
                let opts = ReproduceOptions {
                    contraction: false,
                    backend: BackendKind::Riccati,
                    ..ReproduceOptions::default()
                };
                let path = reference_path();
                let s = settings_for(row, &opts);
                let sim = mpcc::simulation::SimulationSettings::nominal(mpcc::Discretisation::Zoh);
                let backend = mpcc::qp::RiccatiBackend::new(s.solver).with_general_structure();
                let c = mpcc::Controller::new(&path, sim.controller_model(), s).expect("valid settings");
                let (xi, th) = mpcc::simulation::rest_at_start(&path, &sim.controller_model());
                let run = mpcc::simulation::ClosedLoop::new(
                    c.with_backend(Box::new(backend)),
                    sim.plant_model(),
                    sim.options(),
                    xi,
                    th,
                )
                .expect("valid settings")
                .run();
                let its: u32 = run.log[..run.summary.steps].iter().map(|r| r.iterations).sum();
                println!("({}, {}): {} steps, {its} iterations", row.q_c, row.q_theta, run.summary.steps);
            }
        }
        return;
    }
    for pass in 0..passes {
        if !per_step {
            println!("pass {pass}");
        }
        for row in &TABLE_III {
            let opts =
                ReproduceOptions { contraction: false, backend: BackendKind::Riccati, ..ReproduceOptions::default() };
            let run = run_row(row, &opts).expect("valid settings");
            let n = run.summary.steps;
            if per_step {
                run.log[..n].iter().for_each(|r| println!("{} {}", r.k, r.iterations));
                continue;
            }
            let mut t: Vec<f64> = run.log[..n].iter().map(|r| r.solve_time).collect();
            let mut it: Vec<u32> = run.log[..n].iter().map(|r| r.iterations).collect();
            t.sort_by(f64::total_cmp);
            it.sort();
            println!(
                "({}, {}): median {:.3} ms, p99 {:.3} ms, max {:.3} ms; iterations median {} max {}",
                row.q_c,
                row.q_theta,
                t[n / 2] * 1e3,
                t[n * 99 / 100] * 1e3,
                t[n - 1] * 1e3,
                it[n / 2],
                it[n - 1]
            );
        }
    }
}
