//! The binding reference run (configs/contraction_binding.toml) as spec/s3b-stability.md quotes it:
//! QCQP counts per block, (19) at every block end with the linearisation error of (21), the same
//! run without (20), per-step times by outcome, and the figure spec/figures/contraction_binding.svg.
//! Run: `cargo run --release --example contraction_binding`.
use mpcc::config::RunConfig;
use mpcc::contraction::{linearisation_error_21, xi_tilde};
use mpcc::controller::ContractionOutcome;
use mpcc::model::Vector;
use mpcc::plot::{block_norms, block_series, BlockSeries};
use mpcc::simulation::{simulate, RunResult};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

fn main() -> Result<(), String> {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let cfg = RunConfig::read(&root.join("configs/contraction_binding.toml")).map_err(|e| e.to_string())?;
    let path = cfg.path.build().map_err(|e| e.to_string())?;
    let c = cfg.controller.contraction.clone().ok_or("no contraction")?;
    let model = cfg.controller_model().map_err(|e| e.to_string())?;
    let n = cfg.controller.horizon;
    let sim = cfg.simulation().ok_or("an XY-table configuration")?;
    let run = simulate(path.as_ref(), &sim, &cfg.controller).map_err(|e| e.to_string())?;
    let mut plain = cfg.controller.clone();
    plain.contraction = None;
    let free: RunResult = simulate(path.as_ref(), &sim, &plain).map_err(|e| e.to_string())?;
    println!("with (20): {:?}, {} steps, {}", run.status, run.summary.steps, run.summary.qcqp_counts());
    println!(
        "traversal {:.3} s (without (20): {:.3} s), max contouring error {:.4} mm (without: {:.4} mm)",
        run.summary.traversal_time.unwrap_or(f64::NAN),
        free.summary.traversal_time.unwrap_or(f64::NAN),
        run.summary.max_contour_error,
        free.summary.max_contour_error
    );
    println!("| l | QCQP steps | V_lN | bound for (l+1)N | V_(l+1)N | V − bound | error of (21) | without (20): V_(l+1)N − bound |");
    println!("|---|---|---|---|---|---|---|---|");
    let v_at = |k: usize, log: &RunResult| {
        let r = &log.log[k];
        c.v_norm(&xi_tilde(&model, path.as_ref(), &Vector::from_column_slice(&r.xi), r.theta), r.theta)
    };
    for w in run.blocks.windows(2) {
        let qcqp = run.log[w[0].k..w[1].k].iter().filter(|r| r.contraction == ContractionOutcome::QcqpSolved).count();
        let lin = linearisation_error_21(&c, &model, path.as_ref(), w[0].theta_hat_end, w[1].theta);
        let free_excess = if w[1].k < free.log.len() {
            format!("{:.1}", v_at(w[1].k, &free) - c.bound(v_at(w[0].k, &free)))
        } else {
            "—".into()
        };
        println!(
            "| {} | {qcqp} | {:.3} | {:.3} | {:.3} | {:.2e} | {:.2e} | {free_excess} |",
            w[0].l,
            w[0].v_norm,
            w[0].bound,
            w[1].v_norm,
            w[1].v_norm - w[0].bound,
            lin
        );
    }
    let times = |o: ContractionOutcome| {
        let t: Vec<f64> =
            run.log[..run.summary.steps].iter().filter(|r| r.contraction == o).map(|r| r.solve_time).collect();
        (t.len(), median(t) * 1e3)
    };
    for o in [ContractionOutcome::SatisfiedByQp, ContractionOutcome::QcqpSolved] {
        let (count, ms) = times(o);
        println!("{o}: {count} steps, median linearise + solve {ms:.2} ms (Clarabel)");
    }
    let iterations: Vec<f64> = run.log[..run.summary.steps]
        .iter()
        .filter(|r| r.contraction == ContractionOutcome::QcqpSolved)
        .map(|r| f64::from(r.iterations))
        .collect();
    println!("QCQP steps: median {:.0} interior-point iterations (QP + QCQP)", median(iterations));
    let ts = cfg.ts();
    let [v, bound] = block_series("with (20)", &run.blocks, ts, n);
    let without = BlockSeries {
        label: "without (20): ‖ξ̃_lN, θ_lN‖_V".into(),
        points: (0..free.log.len()).step_by(n).map(|k| (k as f64 * ts, v_at(k, &free))).collect(),
        bound: false,
    };
    let file = root.join("spec/figures/contraction_binding.svg");
    block_norms(
        &file,
        "configs/contraction_binding.toml: the contraction constraint (19)-(20) at work",
        &[v, bound, without],
    )
    .map_err(|e| e.to_string())?;
    println!("figure written to {}", file.display());
    Ok(())
}
