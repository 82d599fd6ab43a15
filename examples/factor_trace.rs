//! What the Riccati backend's factorisations change, step by step, and what a partial
//! refactorisation could save at most (spec/performance.md, "Tried and not kept"):
//!
//! ```sh
//! cargo run --release --features trace --example factor_trace -- RUN [STEPS FACTOR]
//! ```
//!
//! RUN is `10,10` or `1000,0.1` (Table III, contraction off) or `binding` (the binding reference
//! run). One line per step: `k qcqp factorisations solves forward backward`, where `forward` and
//! `backward` count the factorisations in units of a full one, each after the step's first at the
//! share of stages a forward recursion (stages from the lowest changed to N) or the backward one
//! (stages 1 to the highest changed) would have to redo. Given STEPS, a file of instructions per
//! `Controller::step` in the same order (callgrind, spec/performance.md, "How the figures are measured"
//! instructions"), and FACTOR, the instructions of one full factorisation, it ends with the
//! median, p99 and max of the steps as measured and with each saving taken off.
use mpcc::config::RunConfig;
use mpcc::controller::ContractionOutcome;
use mpcc::path::Path;
use mpcc::qp::riccati::trace::{self, Event};
use mpcc::qp::BackendKind;
use mpcc::reference::*;
use mpcc::simulation::SimulationSettings;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let run = args.first().map(String::as_str).unwrap_or("binding");
    let (path, sim, settings): (Box<dyn Path>, _, _) = match run {
        "binding" => {
            let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/contraction_binding.toml");
            let cfg = RunConfig::read(&file)?;
            let sim = cfg.simulation().ok_or("the binding configuration is not an XY table")?;
            let mut settings = cfg.controller.clone();
            settings.backend = BackendKind::Riccati;
            (cfg.path.build()?, sim, settings)
        }
        _ => {
            let row = TABLE_III
                .iter()
                .find(|r| format!("{},{}", r.q_c, r.q_theta) == run)
                .ok_or_else(|| format!("RUN is `10,10`, `1000,0.1` or `binding`, not `{run}`"))?;
            let opts =
                ReproduceOptions { contraction: false, backend: BackendKind::Riccati, ..ReproduceOptions::default() };
            (Box::new(reference_path()), SimulationSettings::nominal(opts.discretisation), settings_for(row, &opts))
        }
    };
    // Procedure 1 runs here, before the first step's marker: its factorisations are not a step's
    let (xi0, theta0) = mpcc::simulation::rest_at_start(path.as_ref(), &sim.controller_model());
    let closed_loop = mpcc::simulation::closed_loop(path.as_ref(), &sim, &settings, xi0, theta0)?;
    trace::take();
    trace::step();
    let out = closed_loop.run_observed(&mut |_| trace::step());
    let mut steps = trace::take();
    // the markers after the last step (and after the final row) open steps that never ran
    while steps.last().is_some_and(Vec::is_empty) {
        steps.pop();
    }
    let qcqp: Vec<bool> =
        out.log[..out.summary.steps].iter().map(|r| matches!(r.contraction, ContractionOutcome::QcqpSolved)).collect();
    if steps.len() != qcqp.len() {
        return Err(format!("{} traced steps against {} in the run's log", steps.len(), qcqp.len()).into());
    }
    let mut rows = Vec::with_capacity(steps.len());
    for (k, (events, &q)) in steps.iter().zip(&qcqp).enumerate() {
        let (mut factors, mut solves, mut forward, mut backward) = (0u32, 0u32, 0.0, 0.0);
        for e in events {
            match *e {
                Event::Solve => solves += 1,
                Event::Factor { changed, n, .. } => {
                    let (f, b) = match changed {
                        _ if factors == 0 => (1.0, 1.0),
                        None => (0.0, 0.0),
                        Some((lo, hi)) => ((n + 1 - lo) as f64 / n as f64, hi as f64 / n as f64),
                    };
                    factors += 1;
                    forward += f;
                    backward += b;
                }
            }
        }
        println!("{k} {} {factors} {solves} {forward:.3} {backward:.3}", u8::from(q));
        rows.push((factors, forward, backward));
    }
    let rest = args.get(1..).unwrap_or_default();
    if !matches!(rest.len(), 0 | 2) {
        return Err(
            format!("after RUN, STEPS and FACTOR come together or not at all: {} arguments given", rest.len()).into()
        );
    }
    if let [file, factor] = rest {
        let factor: f64 = factor.parse().map_err(|_| format!("FACTOR is a number of instructions, not `{factor}`"))?;
        let measured: Vec<f64> =
            std::fs::read_to_string(file)?.split_whitespace().map(str::parse).collect::<Result<_, _>>()?;
        if measured.len() != rows.len() {
            return Err(format!("{file} has {} steps, the run {}", measured.len(), rows.len()).into());
        }
        let summary = |name: &str, saving: &dyn Fn(&(u32, f64, f64)) -> f64| {
            let mut v: Vec<f64> = measured.iter().zip(&rows).map(|(m, r)| m - factor * saving(r)).collect();
            v.sort_by(f64::total_cmp);
            let (median, max) = (v[v.len() / 2], v[v.len() - 1]);
            let over = v.iter().filter(|&&x| x > 3.0 * median).count();
            println!(
                "# {name}: median {median:.0} p99 {:.0} max {max:.0} max/median {:.2}, {over} steps over 3 x median",
                v[v.len() * 99 / 100],
                max / median
            );
        };
        summary("measured", &|_| 0.0);
        summary("forward partial refactorisation", &|r| r.0 as f64 - r.1);
        summary("backward partial refactorisation", &|r| r.0 as f64 - r.2);
    }
    Ok(())
}
