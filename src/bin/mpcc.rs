//! The `mpcc` command line: parse, call the library, print.

use clap::{Parser, Subcommand};
use mpcc::golden::{compare, default_tolerance, Trajectory};
use mpcc::plant::Discretisation;
use mpcc::qp::BackendKind;
use mpcc::reference::{golden_header, run_row, ReproduceOptions, PAPER_STEP_TIME, TABLE_III};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "mpcc", version, about = "Model Predictive Contouring Control (Lam, Manzie, Good, CDC 2010)")]
struct Cli {
    /// Print only the essential result lines.
    #[arg(long, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Reproduce Table III: both weight settings on the reference contour, side by side with the paper.
    ///
    /// Example: mpcc reproduce --out out
    Reproduce {
        /// Directory for the trajectories (golden CSV format).
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Run the plain LTV QP (14) without the contraction constraint (20).
        #[arg(long)]
        no_contraction: bool,
        /// Discretisation of model and plant: zoh or euler (33).
        #[arg(long, default_value = "zoh")]
        discretisation: String,
        /// QP backend: clarabel (reference) or riccati (real time).
        #[arg(long, default_value = "clarabel")]
        backend: String,
        /// Write the trajectories into golden/ as the new baselines.
        #[arg(long)]
        bless: bool,
    },
    /// Find the v_max at which the (10, 10) run takes the paper's 0.759 s.
    ///
    /// Example: mpcc calibrate --lo 0.15 --hi 0.3
    Calibrate {
        /// Lower end of the bracket, mm per sample.
        #[arg(long, default_value_t = 0.15)]
        lo: f64,
        /// Upper end of the bracket, mm per sample.
        #[arg(long, default_value_t = 0.30)]
        hi: f64,
        /// Bisection steps.
        #[arg(long, default_value_t = 8)]
        iterations: usize,
    },
    /// Audit Theorem 1's conditions for a configuration (default: Table III's first row); exits 1 on FAIL.
    ///
    /// Example: mpcc audit --config configs/violating.toml --json
    Audit {
        /// TOML configuration (configs/*.toml); the reference (10, 10) setup if omitted.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Time both backends on both Table III runs in this process, one core, and the Riccati
    /// backend over horizons N ∈ {10, 25, 50, 100, 200}.
    ///
    /// Example: mpcc bench
    Bench {
        /// Skip the horizon sweep.
        #[arg(long)]
        no_horizons: bool,
        /// Runs per measurement; each figure is the median over the runs, and the spread of
        /// the per-run medians is printed (the machine's speed drifts between runs).
        #[arg(long, default_value_t = 3)]
        repeats: usize,
    },
    /// Run one closed loop from a TOML configuration and write its trajectory (golden format).
    ///
    /// Example: mpcc simulate --config configs/circle.toml --out out
    Simulate {
        /// TOML configuration (spec/config.md).
        #[arg(long)]
        config: PathBuf,
        /// Directory for the trajectory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
    /// Write the QP (14) of step K of a configuration's closed loop as JSON (spec/config.md).
    ///
    /// Example: mpcc export-qp --config configs/table3_qc10_qt10.toml --step 100 --out qp.json
    ExportQp {
        /// TOML configuration.
        #[arg(long)]
        config: PathBuf,
        /// Time step k whose QP is written.
        #[arg(long, default_value_t = 0)]
        step: usize,
        /// Output file.
        #[arg(long, default_value = "qp.json")]
        out: PathBuf,
    },
    /// The accuracy/productivity trade-off: a grid over (q_c, q_θ) on the reference contour with
    /// §IV's contraction constraint, run on all cores; writes CSV (max contouring error vs
    /// traversal time, QCQP counts).
    ///
    /// Example: mpcc sweep --q-c 1,10,100,1000 --q-theta 0.1,1,10 --out out
    Sweep {
        /// Contouring weights.
        #[arg(long, value_delimiter = ',', default_value = "1,10,100,1000")]
        q_c: Vec<f64>,
        /// Progress weights.
        #[arg(long, value_delimiter = ',', default_value = "0.1,1,10")]
        q_theta: Vec<f64>,
        /// v_max values, mm per sample.
        #[arg(long, value_delimiter = ',', default_value = "0.22")]
        v_max: Vec<f64>,
        /// Directory for sweep.csv.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Run the plain LTV QP (14) without §IV's contraction constraint (20).
        #[arg(long)]
        no_contraction: bool,
    },
    /// Model mismatch and disturbances: both Table III settings under each case of
    /// spec/robustness.md (Riccati backend), as a markdown table.
    ///
    /// Example: mpcc robustness
    Robustness,
    /// Compare two trajectories in the golden format; exits 1 on mismatch.
    ///
    /// Example: mpcc compare golden/table3_qc10_qt10.csv out/table3_qc10_qt10.csv
    Compare {
        /// Reference trajectory.
        a: PathBuf,
        /// Trajectory to check.
        b: PathBuf,
        /// One absolute tolerance for every column (default: per-column, spec/golden-format.md).
        #[arg(long)]
        tol: Option<f64>,
        /// Allowed difference in row count.
        #[arg(long, default_value_t = 0)]
        row_tol: usize,
    },
}

fn parse_discretisation(s: &str) -> Result<Discretisation, String> {
    match s {
        "zoh" => Ok(Discretisation::Zoh),
        "euler" => Ok(Discretisation::Euler),
        _ => Err(format!("invalid --discretisation `{s}`: must be `zoh` or `euler`")),
    }
}

fn parse_backend(s: &str) -> Result<BackendKind, String> {
    match s {
        "clarabel" => Ok(BackendKind::Clarabel),
        "riccati" => Ok(BackendKind::Riccati),
        _ => Err(format!("invalid --backend `{s}`: must be `clarabel` or `riccati`")),
    }
}

/// Progress on stderr: a bar when stderr is a terminal, otherwise a plain line at each quarter.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    label: String,
    quarter: usize,
    quiet: bool,
}

impl Progress {
    fn new(multi: Option<&indicatif::MultiProgress>, label: &str, quiet: bool) -> Self {
        use std::io::IsTerminal;
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = indicatif::ProgressBar::new(1000);
            let style = indicatif::ProgressStyle::with_template("{prefix:>18} [{bar:40}] {percent:>3}% {msg}")
                .map(|s| s.progress_chars("=> "))
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
            b.set_style(style);
            b.set_prefix(label.to_string());
            match multi {
                Some(m) => m.add(b),
                None => b,
            }
        });
        Progress { bar, label: label.to_string(), quarter: 0, quiet }
    }

    fn update(&mut self, k: usize, fraction: f64) {
        if let Some(b) = &self.bar {
            b.set_position((fraction * 1000.0) as u64);
            b.set_message(format!("k = {k}"));
        } else if !self.quiet && fraction * 4.0 >= (self.quarter + 1) as f64 {
            self.quarter += 1;
            eprintln!("{}: {}% of the path at k = {k}", self.label, self.quarter * 25);
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish();
        }
    }
}

fn file_name(q_c: f64, q_theta: f64) -> String {
    format!("table3_qc{q_c}_qt{q_theta}.csv")
}

fn reproduce(
    out: PathBuf,
    no_contraction: bool,
    disc: &str,
    backend: &str,
    bless: bool,
    quiet: bool,
) -> Result<(), String> {
    let opts = ReproduceOptions {
        contraction: !no_contraction,
        backend: parse_backend(backend)?,
        discretisation: parse_discretisation(disc)?,
        ..ReproduceOptions::default()
    };
    let multi = indicatif::MultiProgress::new();
    let results: Vec<_> = std::thread::scope(|s| {
        let handles: Vec<_> = TABLE_III
            .iter()
            .map(|row| {
                let mut p = Progress::new(Some(&multi), &format!("({}, {})", row.q_c, row.q_theta), quiet);
                s.spawn(move || {
                    let r = mpcc::reference::run_row_observed(row, &opts, &mut |k, f| p.update(k, f));
                    p.finish();
                    r
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().map_err(|_| "a run panicked".to_string())).collect()
    });
    let mut runs = Vec::new();
    for r in results {
        runs.push(r?.map_err(|e| e.to_string())?);
    }
    let dir = if bless { PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("golden") } else { out.clone() };
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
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
    for (row, run) in TABLE_III.iter().zip(&runs) {
        let t = Trajectory::from_log(&run.log, golden_header(row, &opts));
        let f = dir.join(file_name(row.q_c, row.q_theta));
        std::fs::write(&f, t.to_csv()).map_err(|e| format!("{}: {e}", f.display()))?;
    }
    println!(
        "Table III: paper vs mpcc on the reference contour (spec/table3.md); N = 50, v_max = {} mm/sample, {}, {}, {}",
        opts.v_max,
        opts.discretisation,
        backend,
        if opts.contraction { "contraction (20) on" } else { "no contraction" }
    );
    println!(
        "{:>6} {:>6} | {:>12} {:>12} | {:>10} {:>10} | status",
        "q_c", "q_θ", "max ε^c paper", "mpcc (mm)", "T paper", "mpcc (s)"
    );
    for (row, run) in TABLE_III.iter().zip(&runs) {
        let t = run.summary.traversal_time.map_or("—".to_string(), |t| format!("{t:.3}"));
        println!(
            "{:>6} {:>6} | {:>12} {:>12.4} | {:>10} {:>10} | {:?}",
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
    println!("error ratio (10,10)/(1000,0.1): paper {ratio_paper:.0}x, mpcc {ratio_ours:.1}x");
    if !quiet {
        for (row, run) in TABLE_III.iter().zip(&runs) {
            let s = &run.summary;
            println!(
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
        println!(
            "trajectories written to {}; pictures: {}",
            dir.display(),
            pictures.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
        );
    }
    Ok(())
}

fn compare_cmd(a: PathBuf, b: PathBuf, tol: Option<f64>, row_tol: usize) -> Result<bool, String> {
    let ta = Trajectory::read(&a).map_err(|e| e.to_string())?;
    let tb = Trajectory::read(&b).map_err(|e| e.to_string())?;
    let c = compare(&ta, &tb, |col| tol.unwrap_or_else(|| default_tolerance(col)));
    println!("rows: {} vs {}", c.rows.0, c.rows.1);
    println!("{:>8} {:>14} {:>8} {:>10} {:>10}", "column", "max |a-b|", "at row", "tol", "first >tol");
    for d in &c.columns {
        let f = d.first_divergence.map_or("-".to_string(), |i| i.to_string());
        println!("{:>8} {:>14.3e} {:>8} {:>10.1e} {:>10}", d.column, d.max_abs, d.at_row, d.tol, f);
    }
    let ok = c.matches(row_tol);
    match c.first_divergence {
        Some(i) => println!("MISMATCH: first divergence beyond tolerance at row {i}"),
        None if !ok => println!("MISMATCH: row counts differ by more than {row_tol}"),
        None => println!("MATCH"),
    }
    Ok(ok)
}

fn audit(config: Option<PathBuf>, json: bool) -> Result<bool, String> {
    let cfg = match &config {
        Some(p) => mpcc::config::RunConfig::read(p).map_err(|e| e.to_string())?,
        None => mpcc::config::RunConfig::from_toml(
            include_str!("../../configs/table3_qc10_qt10.toml"),
            "configs/table3_qc10_qt10.toml",
        )
        .map_err(|e| e.to_string())?,
    };
    let contraction = cfg
        .controller
        .contraction
        .ok_or_else(|| "the configuration has no [controller.contraction]: nothing to audit".to_string())?;
    let path = cfg.path.build().map_err(|e| e.to_string())?;
    let report = mpcc::stability::audit(
        &cfg.plant,
        cfg.discretisation,
        path.as_ref(),
        cfg.controller.horizon,
        cfg.controller.v_max,
        &contraction,
    );
    let (t, g, pass) = (&report.theorem1, report.assumption4.g, report.pass);
    let (eq_residual, a1_pass) = (report.assumption1.equilibrium_residual, report.assumption1.pass);
    if json {
        let mut v = serde_json::to_value(&report).map_err(|e| e.to_string())?;
        v["config"] = serde_json::json!(config.as_ref().map(|p| p.display().to_string()));
        println!("{}", serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?);
        return Ok(pass);
    }
    let verdict = |p: bool| if p { "PASS" } else { "FAIL" };
    println!(
        "audit of {} (N = {}, v_max = {} mm/sample, σmax(P) = {:e}, p = {}, α = {}, α̃ = {})",
        config.as_ref().map_or("configs/table3_qc10_qt10.toml (built in)".to_string(), |p| p.display().to_string()),
        cfg.controller.horizon,
        cfg.controller.v_max,
        report.sigma_max,
        contraction.p,
        contraction.alpha,
        contraction.alpha_tilde
    );
    println!("{:<34} {:<28} {:>12} {:>12} {:>12}  verdict", "item", "condition", "value", "bound", "margin");
    println!(
        "{:<34} {:<28} {:>12.3e} {:>12.1e} {:>12}  {}",
        "Assumption 1",
        "xi_d(0) is an equilibrium",
        eq_residual,
        1e-9,
        "",
        verdict(a1_pass)
    );
    println!(
        "{:<34} {:<28} {:>12.5} {:>12} {:>12}  {} (1/mm, certified upper bound)",
        "Assumption 4",
        "G >= max |1/2 d2 xi_d|",
        g,
        "",
        "",
        verdict(report.assumption4.pass)
    );
    println!("{:<34} {:<28} {:>12.5e} {:>12} {:>12}", "Lemma 1", "lambda1", t.lemma1.lambda1, "", "");
    println!("{:<34} {:<28} {:>12.5e} {:>12} {:>12}", "Lemma 1", "lambda2", t.lemma1.lambda2, "", "");
    let conditions = [
        (&t.condition1, ""),
        (&t.condition2, ""),
        (&t.remark3, ""),
        (&t.condition1_as_printed, " (errata E4: not used)"),
    ];
    for (c, note) in conditions {
        println!(
            "{:<34} {:<28} {:>12.6} {:>12.6} {:>12.3e}  {}{note}",
            c.name,
            c.statement,
            c.value,
            c.bound,
            c.margin,
            verdict(c.pass)
        );
    }
    println!(
        "admissible: alpha < {:.6}, alpha_tilde > {:.6}; from (32): p > {:.4} for alpha = {}",
        t.alpha_max, t.alpha_tilde_min, t.p_min_for_alpha, contraction.alpha
    );
    println!(
        "verdict: {}",
        if pass { "PASS — Theorem 1's conditions hold" } else { "FAIL — Theorem 1's conditions do not hold" }
    );
    Ok(pass)
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// The median of unsorted values and their (smallest, largest).
fn median_and_range(values: &[f64]) -> (f64, (f64, f64)) {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    (percentile(&v, 0.5), (v.first().copied().unwrap_or(f64::NAN), v.last().copied().unwrap_or(f64::NAN)))
}

fn step_times(run: &mpcc::closed_loop::RunResult) -> Vec<f64> {
    let mut t: Vec<f64> = run.log[..run.summary.steps].iter().map(|r| r.solve_time).collect();
    t.sort_by(f64::total_cmp);
    t
}

/// Per-step statistics of `repeats` runs: medians over the runs of (median, p99, max, wall),
/// the smallest and largest per-run median, and the step count.
type Measured = ([f64; 4], (f64, f64), usize);

fn measure(
    repeats: usize,
    mut run: impl FnMut() -> Result<mpcc::closed_loop::RunResult, String>,
) -> Result<Measured, String> {
    let mut stats: Vec<[f64; 4]> = Vec::new();
    let mut steps = 0;
    for _ in 0..repeats.max(1) {
        let t0 = std::time::Instant::now();
        let r = run()?;
        let wall = t0.elapsed().as_secs_f64();
        let t = step_times(&r);
        steps = t.len();
        stats.push([percentile(&t, 0.5), percentile(&t, 0.99), t.last().copied().unwrap_or(f64::NAN), wall]);
    }
    let med = |j: usize| median_and_range(&stats.iter().map(|s| s[j]).collect::<Vec<_>>());
    Ok(([med(0).0, med(1).0, med(2).0, med(3).0], med(0).1, steps))
}

fn bench(no_horizons: bool, repeats: usize) -> Result<bool, String> {
    println!(
        "per-step time = linearise (11)-(12) + solve (14), wall clock, release build, one thread; median over {} runs each; Riccati iterations built for: {}",
        repeats.max(1),
        mpcc::qp::RiccatiBackend::new(mpcc::qp::SolverSettings::default()).simd()
    );
    println!(
        "{:>12} {:>10} {:>8} {:>10} {:>16} {:>10} {:>10} {:>12} {:>8}",
        "setting", "backend", "steps", "median ms", "run medians ms", "p99 ms", "max ms", "paper/median", "run s"
    );
    let mut medians = Vec::new();
    for row in &TABLE_III {
        for backend in [BackendKind::Clarabel, BackendKind::Riccati] {
            let opts = ReproduceOptions { backend, ..ReproduceOptions::default() };
            let (m, spread, steps) = measure(repeats, || run_row(row, &opts).map_err(|e| e.to_string()))?;
            medians.push((row.q_c, backend, m[0], m[3]));
            println!(
                "{:>12} {:>10} {:>8} {:>10.3} {:>16} {:>10.3} {:>10.3} {:>11.0}x {:>8.2}",
                format!("({}, {})", row.q_c, row.q_theta),
                format!("{backend:?}").to_lowercase(),
                steps,
                m[0] * 1e3,
                format!("{:.3}-{:.3}", spread.0 * 1e3, spread.1 * 1e3),
                m[1] * 1e3,
                m[2] * 1e3,
                PAPER_STEP_TIME / m[0],
                m[3]
            );
        }
    }
    for q_c in [10.0, 1000.0] {
        let c = medians.iter().find(|m| m.0 == q_c && m.1 == BackendKind::Clarabel).map(|m| m.2);
        let r = medians.iter().find(|m| m.0 == q_c && m.1 == BackendKind::Riccati).map(|m| m.2);
        if let (Some(c), Some(r)) = (c, r) {
            println!("q_c = {q_c}: Clarabel/Riccati median ratio {:.1}x", c / r);
        }
    }
    let both: f64 = medians.iter().filter(|m| m.1 == BackendKind::Riccati).map(|m| m.3).sum();
    println!(
        "both Table III closed loops with the Riccati backend: {both:.2} s wall (including logging and projection)"
    );
    if !no_horizons {
        // The horizons are interleaved within each repeat, and t(N)/t(50) is taken within a
        // repeat: the VM's speed drifts between phases of a run, which a sweep measured one N
        // after the other turns into a false trend.
        println!(
            "horizon sweep, (10, 10), Riccati backend, no contraction, horizons interleaved in each of {} runs:",
            repeats.max(1)
        );
        println!(
            "{:>6} {:>10} {:>16} {:>10} {:>14} {:>16}",
            "N", "median ms", "run medians ms", "max ms", "t(N)/t(50)", "IPM its mean/max"
        );
        const HORIZONS: [usize; 5] = [10, 25, 50, 100, 200];
        let path = mpcc::reference::reference_path();
        let sim = mpcc::closed_loop::SimulationSettings::nominal(Discretisation::Zoh);
        // per horizon, per repeat: (median, max, mean iterations, max iterations)
        let settings: Vec<_> = HORIZONS
            .iter()
            .map(|&n| {
                let opts = ReproduceOptions {
                    contraction: false,
                    backend: BackendKind::Riccati,
                    ..ReproduceOptions::default()
                };
                mpcc::closed_loop::ControllerSettings {
                    horizon: n,
                    ..mpcc::reference::settings_for(&TABLE_III[0], &opts)
                }
            })
            .collect();
        let mut runs: Vec<Vec<[f64; 4]>> = vec![Vec::new(); HORIZONS.len()];
        for _ in 0..repeats.max(1) {
            for (h, s) in settings.iter().enumerate() {
                let r = mpcc::closed_loop::simulate(&path, &sim, s).map_err(|e| e.to_string())?;
                let t = step_times(&r);
                let its: Vec<f64> = r.log[..r.summary.steps].iter().map(|l| f64::from(l.iterations)).collect();
                let mean_its = its.iter().sum::<f64>() / its.len().max(1) as f64;
                let max_its = its.iter().copied().fold(0.0, f64::max);
                runs[h].push([percentile(&t, 0.5), t.last().copied().unwrap_or(f64::NAN), mean_its, max_its]);
            }
        }
        let i50 = HORIZONS.iter().position(|&n| n == 50).unwrap_or(0);
        for (h, &n) in HORIZONS.iter().enumerate() {
            let (med, spread) = median_and_range(&runs[h].iter().map(|r| r[0]).collect::<Vec<_>>());
            let (max, _) = median_and_range(&runs[h].iter().map(|r| r[1]).collect::<Vec<_>>());
            let ratios: Vec<f64> = runs[h].iter().zip(&runs[i50]).map(|(r, b)| r[0] / b[0]).collect();
            let (its_mean, its_max) = (runs[h][0][2], runs[h][0][3]);
            println!(
                "{n:>6} {:>10.3} {:>16} {:>10.3} {:>14.2} {:>16}",
                med * 1e3,
                format!("{:.3}-{:.3}", spread.0 * 1e3, spread.1 * 1e3),
                max * 1e3,
                median_and_range(&ratios).0,
                format!("{its_mean:.2}/{its_max:.0}")
            );
        }
    }
    Ok(true)
}

fn simulate_cmd(config: PathBuf, out: PathBuf, quiet: bool) -> Result<bool, String> {
    let cfg = mpcc::config::RunConfig::read(&config).map_err(|e| e.to_string())?;
    let path = cfg.path.build().map_err(|e| e.to_string())?;
    let run =
        mpcc::closed_loop::simulate(path.as_ref(), &cfg.simulation(), &cfg.controller).map_err(|e| e.to_string())?;
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let header = cfg.golden_header(&config.display().to_string());
    let stem = config.file_stem().map_or("run".into(), |s| s.to_string_lossy().to_string());
    let file = out.join(format!("{stem}.csv"));
    std::fs::write(&file, Trajectory::from_log(&run.log, header).to_csv())
        .map_err(|e| format!("{}: {e}", file.display()))?;
    let label = format!("q_c = {}, q_θ = {}", cfg.controller.weights.q_c, cfg.controller.weights.q_theta);
    let pictures = mpcc::plot::run_pictures(
        &out,
        &format!("{}", config.display()),
        path.as_ref(),
        &[mpcc::plot::Trace { label, log: &run.log }],
        cfg.plant.ts,
    )?;
    let mut pictures = pictures;
    if !run.blocks.is_empty() {
        let f = out.join("contraction.svg");
        let series = mpcc::plot::block_series("this run", &run.blocks, cfg.plant.ts, cfg.controller.horizon);
        mpcc::plot::block_norms(&f, "the contraction constraint: (19) at every block start", &series)?;
        pictures.push(f);
    }
    let s = &run.summary;
    println!(
        "{}: {:?}; traversal {} s, max contouring error {:.4} mm, {} steps, {} QP failures, {}, path lost at {:?}",
        config.display(),
        run.status,
        s.traversal_time.map_or("—".into(), |t| format!("{t:.3}")),
        s.max_contour_error,
        s.steps,
        s.solver_failures,
        s.qcqp_counts(),
        s.path_lost_at
    );
    if !quiet {
        println!(
            "trajectory written to {}; pictures: {}",
            file.display(),
            pictures.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
        );
    }
    Ok(run.status == mpcc::closed_loop::RunStatus::Completed)
}

fn export_qp(config: PathBuf, step: usize, out: PathBuf) -> Result<bool, String> {
    let cfg = mpcc::config::RunConfig::read(&config).map_err(|e| e.to_string())?;
    let path = cfg.path.build().map_err(|e| e.to_string())?;
    let sim = cfg.simulation();
    let mut ctrl =
        mpcc::closed_loop::Controller::new(path.as_ref(), sim.model, sim.model_discretisation, cfg.controller.clone())
            .map_err(|e| e.to_string())?;
    let plant = sim.plant.discrete(sim.plant_discretisation);
    let (mut xi, mut th) = mpcc::closed_loop::rest_at_start(path.as_ref(), &sim.plant);
    ctrl.initialise(&xi, th);
    for _ in 0..step {
        let o = ctrl.step(&xi, th);
        xi = plant.step(&xi, &o.u);
        th += o.v;
    }
    let problem = ctrl.problem(&xi, th, ctrl.warm_start());
    let qp = problem.to_sparse();
    let sol = mpcc::qp::QpBackend::solve(&mut mpcc::qp::ClarabelBackend::new(cfg.controller.solver), &problem);
    let trip = |t: &mpcc::qp::Triplets| -> serde_json::Value {
        serde_json::json!({
            "rows": t.rows, "cols": t.cols,
            "i": t.entries.iter().map(|e| e.0).collect::<Vec<_>>(),
            "j": t.entries.iter().map(|e| e.1).collect::<Vec<_>>(),
            "v": t.entries.iter().map(|e| e.2).collect::<Vec<_>>(),
        })
    };
    let cones: Vec<serde_json::Value> = qp
        .cones
        .iter()
        .map(|c| match c {
            mpcc::qp::Cone::Zero(n) => serde_json::json!({"zero": n}),
            mpcc::qp::Cone::Nonneg(n) => serde_json::json!({"nonneg": n}),
            mpcc::qp::Cone::Soc(n) => serde_json::json!({"soc": n}),
        })
        .collect();
    let v = serde_json::json!({
        "format": "mpcc qp 1: minimise 1/2 x'Px + q'x + constant s.t. Ax + s = b, s in cones (in row order); P upper triangle, triplets summed",
        "config": config.display().to_string(),
        "step": step,
        "variables": "stage i = 0..N-1: [u_i (2), v_i, xi_{i+1} (8), theta_{i+1}]",
        "P": trip(&qp.p), "q": qp.q, "constant": qp.constant, "A": trip(&qp.a), "b": qp.b, "cones": cones,
        "solution": { "status": sol.status.to_string(), "x": sol.x, "z": sol.z, "objective": sol.objective },
    });
    std::fs::write(&out, serde_json::to_string(&v).map_err(|e| e.to_string())?)
        .map_err(|e| format!("{}: {e}", out.display()))?;
    println!(
        "QP of step {step} ({} variables, {} constraint rows, status {}) written to {}",
        qp.q.len(),
        qp.b.len(),
        sol.status,
        out.display()
    );
    Ok(true)
}

fn sweep(
    q_c: Vec<f64>,
    q_theta: Vec<f64>,
    v_max: Vec<f64>,
    out: PathBuf,
    no_contraction: bool,
    quiet: bool,
) -> Result<bool, String> {
    let mut grid = Vec::new();
    for &v in &v_max {
        for &c in &q_c {
            for &t in &q_theta {
                grid.push((c, t, v));
            }
        }
    }
    let path = mpcc::reference::reference_path();
    let sim = mpcc::closed_loop::SimulationSettings::nominal(Discretisation::Zoh);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let bar = {
        use std::io::IsTerminal;
        (!quiet && std::io::stderr().is_terminal()).then(|| indicatif::ProgressBar::new(grid.len() as u64))
    };
    let results = std::sync::Mutex::new(Vec::new());
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(&(c, t, v)) = grid.get(i) else { break };
                let mut st = mpcc::closed_loop::ControllerSettings::paper(c, t, v);
                st.backend = BackendKind::Riccati;
                if !no_contraction {
                    st.contraction = Some(mpcc::contraction::ContractionSettings::paper());
                }
                let r = mpcc::closed_loop::simulate(&path, &sim, &st);
                if let Ok(mut g) = results.lock() {
                    g.push((i, c, t, v, r));
                }
                if let Some(b) = &bar {
                    b.inc(1);
                } else if !quiet {
                    eprintln!("sweep: run {}/{} done", i + 1, grid.len());
                }
            });
        }
    });
    if let Some(b) = &bar {
        b.finish();
    }
    let mut rows = results.into_inner().map_err(|_| "a sweep thread panicked".to_string())?;
    rows.sort_by_key(|r| r.0);
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut csv = String::from("q_c,q_theta,v_max,status,traversal_time_s,max_contour_error_mm,max_theta_mismatch_mm,path_lost_at,solver_failures,qcqp_solved,qcqp_failed,qcqp_infeasible\n");
    println!(
        "{:>8} {:>8} {:>6} {:>10} {:>12} {:>10} {:>16}",
        "q_c", "q_θ", "v_max", "T (s)", "max ε^c mm", "lost at", "QCQP s/f/inf"
    );
    let mut points = Vec::new();
    for (_, c, t, v, r) in rows {
        let r = r.map_err(|e| e.to_string())?;
        let s = &r.summary;
        if let Some(tt) = s.traversal_time {
            let table3 = TABLE_III.iter().any(|row| row.q_c == c && row.q_theta == t)
                && (v - mpcc::reference::REFERENCE_V_MAX).abs() < 1e-12;
            points.push((tt, s.max_contour_error.max(1e-6), format!(" ({c}, {t}, {v})"), table3));
        }
        let tt = s.traversal_time.map_or(String::new(), |x| format!("{x:?}"));
        let lost = s.path_lost_at.map_or(String::new(), |k| k.to_string());
        csv.push_str(&format!(
            "{c:?},{t:?},{v:?},{:?},{tt},{:?},{:?},{lost},{},{},{},{}\n",
            r.status,
            s.max_contour_error,
            s.max_theta_mismatch,
            s.solver_failures,
            s.qcqp_solves,
            s.qcqp_failures,
            s.qcqp_infeasible
        ));
        let tshow = s.traversal_time.map_or("—".to_string(), |x| format!("{x:.3}"));
        let qcqp = format!("{}/{}/{}", s.qcqp_solves, s.qcqp_failures, s.qcqp_infeasible);
        println!("{c:>8} {t:>8} {v:>6} {tshow:>10} {:>12.4} {lost:>10} {qcqp:>16}", s.max_contour_error);
    }
    let file = out.join("sweep.csv");
    std::fs::write(&file, csv).map_err(|e| format!("{}: {e}", file.display()))?;
    let svg = out.join("pareto.svg");
    mpcc::plot::pareto(&svg, &points)?;
    println!("written to {} and {}", file.display(), svg.display());
    Ok(true)
}

fn robustness() -> Result<bool, String> {
    let path = mpcc::reference::reference_path();
    println!(
        "| case | (10, 10) max ε^c (mm) | (10, 10) T (s) | (1000, 0.1) max ε^c (mm) | (1000, 0.1) T (s) | status |"
    );
    println!("|---|---|---|---|---|---|");
    let mut all_ok = true;
    for (name, sim) in mpcc::reference::robustness_cases() {
        let mut cells = Vec::new();
        let mut statuses = Vec::new();
        for row in &TABLE_III {
            let s = mpcc::reference::settings_for(
                row,
                &ReproduceOptions { backend: BackendKind::Riccati, ..ReproduceOptions::default() },
            );
            let r = mpcc::closed_loop::simulate(&path, &sim, &s).map_err(|e| e.to_string())?;
            cells.push(format!("{:.4}", r.summary.max_contour_error));
            cells.push(r.summary.traversal_time.map_or("—".into(), |t| format!("{t:.3}")));
            all_ok &= r.status == mpcc::closed_loop::RunStatus::Completed;
            statuses.push(match r.status {
                mpcc::closed_loop::RunStatus::Completed => "Completed".to_string(),
                ref other => format!("{other:?} (θ stalled at {:.3} mm)", r.log.last().map_or(f64::NAN, |l| l.theta)),
            });
        }
        println!("| {name} | {} | {} |", cells.join(" | "), statuses.join(", "));
    }
    Ok(all_ok)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Reproduce { out, no_contraction, discretisation, backend, bless } => {
            reproduce(out, no_contraction, &discretisation, &backend, bless, cli.quiet).map(|_| true)
        }
        Command::Calibrate { lo, hi, iterations } => {
            mpcc::reference::calibrate_v_max(TABLE_III[0].traversal_time, lo, hi, iterations, Discretisation::Zoh)
                .map(|(v, t)| {
                    println!(
                        "v_max = {v} mm/sample gives traversal time {t} s for (q_c, q_θ) = (10, 10) (target {})",
                        TABLE_III[0].traversal_time
                    );
                    true
                })
                .map_err(|e| e.to_string())
        }
        Command::Compare { a, b, tol, row_tol } => compare_cmd(a, b, tol, row_tol),
        Command::Audit { config, json } => audit(config, json),
        Command::Bench { no_horizons, repeats } => bench(no_horizons, repeats),
        Command::Robustness => robustness(),
        Command::Simulate { config, out } => simulate_cmd(config, out, cli.quiet),
        Command::ExportQp { config, step, out } => export_qp(config, step, out),
        Command::Sweep { q_c, q_theta, v_max, out, no_contraction } => {
            sweep(q_c, q_theta, v_max, out, no_contraction, cli.quiet)
        }
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
