//! The `mpcc` command line: parse, call the library, print. Exit codes: 0 success, 1 a negative
//! verdict (audit FAIL, compare MISMATCH, a run that does not complete), 2 an error (bad input, an
//! unreadable or unwritable file).

mod args;
mod commands;
mod compare;
mod conformance;
mod output;

use args::{Cli, Command};
use clap::Parser;
use commands::*;
use compare::{compare_cmd, CompareArgs};
use mpcc::reference::TABLE_III;
use mpcc::Discretisation;
use output::CliError;
use std::process::ExitCode;

/// `--lo` < `--hi`, both positive and finite, 1 to 60 bisection steps: checked before the runs,
/// naming the option (the library then checks that the bracket contains the target).
fn calibrate_bracket(lo: f64, hi: f64, iterations: usize) -> Result<(), CliError> {
    mpcc::error::require_positive("--lo", lo)?;
    mpcc::error::require_positive("--hi", hi)?;
    if hi <= lo {
        return Err(mpcc::error::OutOfRange::new("--hi", hi, format!("greater than --lo = {lo}")).into());
    }
    if !(1..=60).contains(&iterations) {
        return Err(mpcc::error::OutOfRange::new("--iterations", iterations, "in 1..=60").into());
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Reproduce { out, no_contraction, discretisation, backend, bless } => {
            reproduce(out, no_contraction, discretisation, backend, bless, cli.quiet)
        }
        Command::Calibrate { lo, hi, iterations } => calibrate_bracket(lo, hi, iterations).and_then(|()| {
            mpcc::reference::calibrate_v_max(TABLE_III[0].traversal_time, lo, hi, iterations, Discretisation::Zoh)
                .map(|(v, t)| {
                    println!(
                        "v_max = {v} mm/sample achieves traversal time {t} s for (q_c, q_θ) = (10, 10) (target {})",
                        TABLE_III[0].traversal_time
                    );
                    true
                })
                .map_err(CliError::from)
        }),
        Command::Compare { a, b, tol, row_tol, metrics, traversal_samples, contour_error_rel, config, json } => {
            let rules = mpcc::golden::MetricRules { traversal_samples, contour_error_rel, ..Default::default() };
            let metrics = metrics.then_some(rules);
            compare_cmd(CompareArgs { a, b, tol, row_tol, metrics, config, json, quiet: cli.quiet })
        }
        Command::Conformance { action } => conformance::run(action, cli.quiet),
        Command::Audit { config, json, simulate } => audit(config, json, simulate, cli.quiet),
        Command::Bench { no_horizons, repeats, json } => bench(no_horizons, repeats, json),
        Command::Robustness => robustness(),
        Command::Simulate { config, out } => simulate_cmd(config, out, cli.quiet),
        Command::ExportQp { config, step, out } => export_qp(config, step, out),
        Command::Sweep { q_c, q_theta, v_max, out, no_contraction } => {
            sweep(mpcc::study::SweepGrid { q_c, q_theta, v_max, contraction: !no_contraction }, out, cli.quiet)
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
