//! The `mpcc` command line: parse, call the library, print. Exit codes: 0 success, 1 a negative
//! verdict (audit FAIL, compare MISMATCH, a run that does not complete), 2 an error (bad input, an
//! unreadable or unwritable file).

/// A line on stdout through the output layer: a failed write is an error of the command
/// (`?`), a closed pipe ends it quietly (`output::OutputError`).
macro_rules! outln {
    ($($t:tt)*) => {
        $crate::output::out(format_args!("{}\n", format_args!($($t)*)))?
    };
}

/// Text on stdout through the output layer, without a newline.
macro_rules! out {
    ($($t:tt)*) => {
        $crate::output::out(format_args!($($t)*))?
    };
}

/// A line on stderr that never panics: progress and notes are lost, not fatal, when stderr fails.
macro_rules! errln {
    ($($t:tt)*) => {
        $crate::output::err(format_args!("{}\n", format_args!($($t)*)))
    };
}

mod args;
mod audit;
mod commands;
mod compare;
mod conformance;
mod design;
mod output;
mod sweep;

use args::{Cli, Command};
use audit::audit;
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

/// The exit code of a command whose stdout was closed by its reader (`mpcc … | head`): 128 + 13,
/// what a shell reports for a tool that SIGPIPE ended.
const BROKEN_PIPE_EXIT: u8 = 141;

fn calibrate(lo: f64, hi: f64, iterations: usize) -> Result<bool, CliError> {
    calibrate_bracket(lo, hi, iterations)?;
    let target = TABLE_III[0].traversal_time;
    let (v, t) = mpcc::reference::calibrate_v_max(target, lo, hi, iterations, Discretisation::Zoh)?;
    outln!("v_max = {v} mm/sample achieves traversal time {t} s for (q_c, q_θ) = (10, 10) (target {target})");
    Ok(true)
}

fn main() -> ExitCode {
    // help and usage errors through the same rule: a failed write is exit 2, not a silent 0
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            return match e.print() {
                Ok(()) => ExitCode::from(code),
                Err(w) if w.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::from(BROKEN_PIPE_EXIT),
                Err(w) => {
                    errln!("error: cannot write the output: {w}");
                    ExitCode::from(2)
                }
            };
        }
    };
    let result = match cli.command {
        Command::Reproduce { out, no_contraction, discretisation, backend, bless } => {
            reproduce(out, no_contraction, discretisation, backend, bless, cli.quiet)
        }
        Command::Calibrate { lo, hi, iterations } => calibrate(lo, hi, iterations),
        Command::Compare { a, b, tol, row_tol, metrics, traversal_samples, contour_error_rel, config, json } => {
            let rules = mpcc::golden::MetricRules { traversal_samples, contour_error_rel, ..Default::default() };
            let metrics = metrics.then_some(rules);
            compare_cmd(CompareArgs { a, b, tol, row_tol, metrics, config, json, quiet: cli.quiet })
        }
        Command::Conformance { action } => conformance::run(action, cli.quiet),
        Command::Audit { config, json, simulate } => audit(config, json, simulate, cli.quiet),
        Command::Design { config, simulate, json, out, p_scale } => {
            design::design(design::DesignArgs { config, simulate, json, out, p_scale }, cli.quiet)
        }
        Command::Bench { no_horizons, repeats, json } => bench(no_horizons, repeats, json),
        Command::Robustness => robustness(),
        Command::Simulate { config, out } => simulate_cmd(config, out, cli.quiet),
        Command::ExportQp { config, step, out } => export_qp(config, step, out),
        Command::Sweep { action: Some(args::SweepAction::Merge { dirs, out }), .. } => sweep::merge(dirs, out),
        Command::Sweep { action: None, q_c, q_theta, v_max, shard, out, no_contraction } => {
            mpcc::study::Shard::parse(&shard).map_err(CliError::from).and_then(|shard| {
                let grid = mpcc::study::SweepGrid { q_c, q_theta, v_max, contraction: !no_contraction };
                sweep::sweep(grid, shard, out, cli.quiet)
            })
        }
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) if e.is_broken_pipe() => ExitCode::from(BROKEN_PIPE_EXIT),
        Err(e) => {
            errln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
