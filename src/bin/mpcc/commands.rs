//! One function per command: call the library, print, and say whether the verdict is positive.

use crate::args::{Backend, Disc};
use crate::output::{output_dir, write, CliError, Progress};
use mpcc::config::RunConfig;
use mpcc::error::{ConfigError, OutOfRange};
use mpcc::golden::{StateColumns, Trajectory};
use mpcc::qp::BackendKind;
use mpcc::reference::{golden_header, ReproduceOptions, PAPER_STEP_TIME, TABLE_III};
use mpcc::simulation::RunStatus;
use std::path::PathBuf;

/// `golden/` of the mpcc checkout that the working directory is in: the nearest folder at or
/// above it whose Cargo.toml is the `mpcc` package's and which has `golden/` (not the tree the
/// binary was built in, which an installed binary may not even have).
fn checkout_golden() -> Result<PathBuf, CliError> {
    let cwd = std::env::current_dir().map_err(|e| CliError::Run(format!("--bless: the working directory: {e}")))?;
    for dir in cwd.ancestors() {
        let manifest = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap_or_default();
        if manifest.lines().any(|l| l.trim() == "name = \"mpcc\"") && dir.join("golden").is_dir() {
            return Ok(dir.join("golden"));
        }
    }
    Err(OutOfRange::new(
        "--bless",
        format!("run in {}", cwd.display()),
        "inside an mpcc checkout (a folder at or above the working directory with the mpcc Cargo.toml and golden/)",
    )
    .into())
}

fn file_name(q_c: f64, q_theta: f64) -> String {
    format!("table3_qc{q_c}_qt{q_theta}.csv")
}

pub(crate) fn reproduce(
    out: PathBuf,
    no_contraction: bool,
    disc: Disc,
    backend: Backend,
    bless: bool,
    quiet: bool,
) -> Result<bool, CliError> {
    let opts = ReproduceOptions {
        contraction: !no_contraction,
        backend: backend.into(),
        discretisation: disc.into(),
        ..ReproduceOptions::default()
    };
    let dir = if bless { checkout_golden()? } else { out.clone() };
    output_dir(&dir)?;
    output_dir(&out)?;
    let runs = run_table_iii(&opts, quiet)?;
    let path = mpcc::reference::reference_path();
    let traces: Vec<mpcc::plot::Trace> = TABLE_III
        .iter()
        .zip(&runs)
        .map(|(row, run)| mpcc::plot::Trace {
            label: format!("q_c = {}, q_θ = {}", row.q_c, row.q_theta),
            log: &run.log,
        })
        .collect();
    let pictures = mpcc::plot::run_pictures(
        &out,
        "Table III runs on the reference contour (cf. the paper's Fig. 3)",
        &path,
        &traces,
        1e-3,
    )?;
    let mut written = Vec::new();
    for (row, run) in TABLE_III.iter().zip(&runs) {
        let t = Trajectory::from_log(&run.log, golden_header(row, &opts), StateColumns::XyTable);
        let file = dir.join(file_name(row.q_c, row.q_theta));
        write(&file, &t.to_csv())?;
        written.push(file.display().to_string());
    }
    if bless {
        outln!("blessed: {}", written.join(", "));
    }
    print_table_iii(&opts, &runs, quiet)?;
    if !quiet {
        outln!(
            "trajectories written to {}; pictures: {}",
            dir.display(),
            pictures.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
        );
    }
    Ok(runs.iter().all(|r| r.status == RunStatus::Completed))
}

/// Both Table III rows, one thread each, with a progress line per row.
fn run_table_iii(opts: &ReproduceOptions, quiet: bool) -> Result<Vec<mpcc::RunResult>, CliError> {
    let multi = indicatif::MultiProgress::new();
    let results: Vec<_> = std::thread::scope(|s| {
        let handles: Vec<_> = TABLE_III
            .iter()
            .map(|row| {
                let mut p = Progress::new(Some(&multi), &format!("({}, {})", row.q_c, row.q_theta), quiet);
                s.spawn(move || {
                    let r = mpcc::reference::run_row_observed(row, opts, &mut |step| p.update(step));
                    p.finish();
                    r
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().map_err(|_| CliError::Run("a run panicked".into()))).collect()
    });
    let mut runs = Vec::new();
    for r in results {
        runs.push(r??);
    }
    Ok(runs)
}

/// The side-by-side table with the paper, the error ratio, and (unless quiet) each run's timing.
fn print_table_iii(opts: &ReproduceOptions, runs: &[mpcc::RunResult], quiet: bool) -> Result<(), CliError> {
    outln!(
        "Table III: paper vs mpcc on the reference contour (spec/table3.md); N = 50, v_max = {} mm/sample, {}, {}, {}",
        opts.v_max,
        opts.discretisation,
        format!("{:?}", opts.backend).to_lowercase(),
        if opts.contraction { "contraction (20) on" } else { "no contraction" }
    );
    outln!(
        "{:>6} {:>6} | {:>12} {:>12} | {:>10} {:>10} | status",
        "q_c",
        "q_θ",
        "max ε^c paper",
        "mpcc (mm)",
        "T paper",
        "mpcc (s)"
    );
    for (row, run) in TABLE_III.iter().zip(runs) {
        let t = run.summary.traversal_time.map_or("—".to_string(), |t| format!("{t:.3}"));
        outln!(
            "{:>6} {:>6} | {:>12} {:>12.4} | {:>10} {:>10} | {}",
            row.q_c,
            row.q_theta,
            row.max_contour_error,
            run.summary.max_contour_error,
            row.traversal_time,
            t,
            run.status
        );
    }
    let ratio_paper = TABLE_III[0].max_contour_error / TABLE_III[1].max_contour_error;
    let ratio_ours = runs[0].summary.max_contour_error / runs[1].summary.max_contour_error;
    outln!("error ratio (10,10)/(1000,0.1): paper {ratio_paper:.0}x, mpcc {ratio_ours:.1}x");
    if !quiet {
        for (row, run) in TABLE_III.iter().zip(runs) {
            let s = &run.summary;
            outln!(
                "({}, {}): per-step linearise+solve median {:.2} ms, max {:.2} ms (paper {:.0} ms: {:.0}x); {} steps, {}; QP failures {}; Procedure 1: {} iterations, converged {}",
                row.q_c,
                row.q_theta,
                s.median_solve_time * 1e3,
                s.max_solve_time * 1e3,
                PAPER_STEP_TIME * 1e3,
                PAPER_STEP_TIME / s.median_solve_time.max(1e-12),
                s.steps,
                s.qcqp_counts(),
                s.solver_failures,
                run.procedure1.iterations.len(),
                run.procedure1.converged
            );
        }
    }
    Ok(())
}

pub(crate) fn read_config(config: Option<&PathBuf>) -> Result<RunConfig, ConfigError> {
    match config {
        Some(p) => RunConfig::read(p),
        None => RunConfig::from_toml(
            include_str!("../../../configs/table3_qc10_qt10.toml"),
            "configs/table3_qc10_qt10.toml",
        ),
    }
}

/// An output path that names the input (`--out X.toml --config X.toml`) is refused before
/// anything runs, also through another spelling of the same file.
/// Refuses before anything runs if an output file is one of the inputs (compared as canonical
/// paths where they exist): `--out` is never allowed to replace a configuration or its waypoints.
pub(crate) fn refuse_overwriting_inputs(
    outputs: &[std::path::PathBuf],
    inputs: &[std::path::PathBuf],
) -> Result<(), CliError> {
    for out in outputs {
        for input in inputs {
            let same = match (std::fs::canonicalize(out), std::fs::canonicalize(input)) {
                (Ok(a), Ok(b)) => a == b,
                _ => out == input,
            };
            if same {
                return Err(OutOfRange::new(
                    "--out",
                    out.display(),
                    format!("a place where no output replaces an input: this is the input {}", input.display()),
                )
                .into());
            }
        }
    }
    Ok(())
}

/// The binding reference run, built into the binary so that `mpcc bench` runs from any directory.
const BINDING_CONFIG: &str = include_str!("../../../configs/contraction_binding.toml");

/// A plant that is not (33), on the general structure: 3 states per axis on a closed slot, where
/// Assumption 3 fails on some blocks with (20) on.
const SLOT_CONFIG: &str = include_str!("../../../configs/slot_three_state_axes.toml");

/// Table III's first row as a configuration, for the budgeted run.
const TABLE_III_CONFIG: &str = include_str!("../../../configs/table3_qc10_qt10.toml");

/// Most `--repeats` of `mpcc bench`: each repeat runs every row (about 40 s), so 100 is over an
/// hour.
const MAX_REPEATS: usize = 100;

pub(crate) fn bench(no_horizons: bool, repeats: usize, json: bool) -> Result<bool, CliError> {
    if !(1..=MAX_REPEATS).contains(&repeats) {
        return Err(OutOfRange::new("--repeats", repeats, format!("in 1..={MAX_REPEATS}")).into());
    }
    let build = mpcc::bench::riccati_build();
    let mut rows = mpcc::bench::table_iii(repeats)?;
    let cfg = RunConfig::from_toml(BINDING_CONFIG, "configs/contraction_binding.toml")?;
    rows.extend(mpcc::bench::configured(&cfg, "binding", repeats)?);
    let mut slot = RunConfig::from_toml(SLOT_CONFIG, "configs/slot_three_state_axes.toml")?;
    rows.extend(mpcc::bench::configured(&slot, "slot (20)", repeats)?);
    // the same within a budget of 0.5 ms a step: nothing goes to Clarabel
    let mut budgeted = slot.clone();
    budgeted.controller.step_budget = Some(mpcc::controller::StepBudget::time_ms(0.5));
    rows.extend(mpcc::bench::configured_on(&budgeted, "slot (20) 0.5ms", repeats, &[BackendKind::Riccati])?);
    slot.controller.contraction = None;
    rows.extend(mpcc::bench::configured(&slot, "slot", repeats)?);
    // Table III's (10, 10) within 3 factorisations a step
    let mut table = RunConfig::from_toml(TABLE_III_CONFIG, "configs/table3_qc10_qt10.toml")?;
    table.controller.step_budget = Some(mpcc::controller::StepBudget::iterations(3));
    rows.extend(mpcc::bench::configured_on(&table, "(10, 10) 3 its", repeats, &[BackendKind::Riccati])?);
    let horizons = if no_horizons { Vec::new() } else { mpcc::bench::horizons(repeats)? };
    if json {
        let doc = serde_json::json!({ "build": build, "repeats": repeats.max(1), "rows": rows, "horizons": horizons });
        outln!("{}", serde_json::to_string_pretty(&doc).map_err(|e| CliError::Run(e.to_string()))?);
        return Ok(true);
    }
    outln!(
        "per-step time = linearise (11)-(12) + solve (14) and, where needed, (20), wall clock, release build, one thread; median over {} runs each; Riccati iterations built for: {build}",
        repeats.max(1),
    );
    outln!(
        "{:>16} {:>9} {:>6} {:>9} {:>14} {:>8} {:>8} {:>7} {:>6} {:>9} {:>9} {:>8} {:>7}",
        "setting",
        "backend",
        "steps",
        "median ms",
        "run medians ms",
        "p99 ms",
        "max ms",
        "max/med",
        "its",
        "QCQP n",
        "QCQP ms",
        "ratio",
        "run s"
    );
    for r in &rows {
        outln!(
            "{:>16} {:>9} {:>6} {:>9.3} {:>14} {:>8.3} {:>8.3} {:>7.2} {:>6.2} {:>9} {:>9.3} {:>7.1}x {:>7.2}",
            r.setting,
            r.backend,
            r.steps,
            r.median_ms,
            format!("{:.3}-{:.3}", r.run_medians_ms.0, r.run_medians_ms.1),
            r.p99_ms,
            r.max_ms,
            r.max_ms / r.median_ms,
            r.mean_iterations,
            if r.qcqp_by_clarabel > 0 && r.backend == "riccati" {
                format!("{} ({} C)", r.qcqp_steps, r.qcqp_by_clarabel)
            } else {
                r.qcqp_steps.to_string()
            },
            r.qcqp_median_ms,
            r.ratio_to_riccati,
            r.run_s
        );
    }
    outln!("ratio: median over the Riccati backend's on the same setting; (n C): QCQPs handed to Clarabel");
    let both: f64 = rows.iter().filter(|r| r.backend == "riccati" && r.setting != "binding").map(|r| r.run_s).sum();
    outln!("both Table III closed loops with the Riccati backend: {both:.2} s wall (including logging and projection)");
    if !no_horizons {
        outln!(
            "horizon sweep, (10, 10), Riccati backend, no contraction, horizons interleaved in each of {} runs:",
            repeats.max(1)
        );
        outln!(
            "{:>6} {:>10} {:>16} {:>10} {:>14} {:>16}",
            "N",
            "median ms",
            "run medians ms",
            "max ms",
            "t(N)/t(50)",
            "IPM its mean/max"
        );
        for h in &horizons {
            outln!(
                "{:>6} {:>10.3} {:>16} {:>10.3} {:>14.2} {:>16}",
                h.horizon,
                h.median_ms,
                format!("{:.3}-{:.3}", h.run_medians_ms.0, h.run_medians_ms.1),
                h.max_ms,
                h.ratio_to_50,
                format!("{:.2}/{:.0}", h.iterations.0, h.iterations.1)
            );
        }
    }
    Ok(true)
}

pub(crate) fn simulate_cmd(config: PathBuf, out: PathBuf, quiet: bool) -> Result<bool, CliError> {
    let cfg = RunConfig::read(&config)?;
    let stem = config.file_stem().map_or("run".into(), |s| s.to_string_lossy().to_string());
    let file = out.join(format!("{stem}.csv"));
    let mut outputs = vec![file.clone(), out.join("contraction.svg")];
    outputs.extend(mpcc::plot::RUN_PICTURE_FILES.iter().map(|f| out.join(f)));
    refuse_overwriting_inputs(&outputs, &[vec![config.clone()], cfg.input_files()].concat())?;
    let path = cfg.path.build()?;
    output_dir(&out)?;
    let mut progress = Progress::new(None, &config.display().to_string(), quiet);
    let run = cfg.closed_loop(path.as_ref())?.run_observed(&mut |step| progress.update(step));
    progress.finish();
    let header = cfg.golden_header(&config.display().to_string());
    write(&file, &Trajectory::from_log(&run.log, header, cfg.state_columns()).to_csv())?;
    let label = format!("q_c = {}, q_θ = {}", cfg.controller.weights.q_c, cfg.controller.weights.q_theta);
    let mut pictures = mpcc::plot::run_pictures(
        &out,
        &format!("{}", config.display()),
        path.as_ref(),
        &[mpcc::plot::Trace { label, log: &run.log }],
        cfg.ts(),
    )?;
    if !run.blocks.is_empty() {
        let f = out.join("contraction.svg");
        let series = mpcc::plot::block_series("this run", &run.blocks, cfg.ts(), cfg.controller.horizon);
        mpcc::plot::block_norms(&f, "the contraction constraint: (19) at every block start", &series)?;
        pictures.push(f);
    }
    let s = &run.summary;
    outln!(
        "{}: {}; traversal {} s, max contouring error {:.4} mm, {} steps, {} QP failures, {}, {}",
        config.display(),
        run.status,
        s.traversal_time.map_or("—".into(), |t| format!("{t:.3}")),
        s.max_contour_error,
        s.steps,
        s.solver_failures,
        s.qcqp_counts(),
        s.path_lost_at.map_or("path kept".into(), |k| format!("path lost at step {k}"))
    );
    if !quiet {
        outln!(
            "trajectory written to {}; pictures: {}",
            file.display(),
            pictures.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
        );
    }
    Ok(run.status == RunStatus::Completed)
}

pub(crate) fn export_qp(config: PathBuf, step: usize, out: PathBuf) -> Result<bool, CliError> {
    let cfg = RunConfig::read(&config)?;
    refuse_overwriting_inputs(std::slice::from_ref(&out), &[vec![config.clone()], cfg.input_files()].concat())?;
    let path = cfg.path.build()?;
    let export = mpcc::export::qp_at_step(cfg.closed_loop(path.as_ref())?, step)?;
    let v = mpcc::export::to_json(&export, &config.display().to_string());
    write(&out, &serde_json::to_string(&v).map_err(|e| CliError::Run(e.to_string()))?)?;
    outln!(
        "QP of step {step} ({} variables, {} constraint rows, status {}) written to {}",
        export.qp.q.len(),
        export.qp.b.len(),
        export.solution.status,
        out.display()
    );
    Ok(true)
}

pub(crate) fn robustness() -> Result<bool, CliError> {
    let rows = mpcc::study::robustness();
    out!("{}", mpcc::study::robustness_markdown(&rows));
    Ok(rows.iter().all(|r| r.runs.len() == TABLE_III.len() && r.runs.iter().all(|x| x.status == RunStatus::Completed)))
}
