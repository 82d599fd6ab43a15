//! `mpcc compare`: two trajectories on the rows of equal k, and their summary metrics.

use crate::output::CliError;
use mpcc::golden::{compare, default_tolerance, Trajectory};
use std::path::PathBuf;

/// What `mpcc compare` was asked.
pub(crate) struct CompareArgs {
    pub a: PathBuf,
    pub b: PathBuf,
    pub tol: Option<f64>,
    pub row_tol: usize,
    /// Judge by the summary metrics with these rules.
    pub metrics: Option<mpcc::golden::MetricRules>,
    /// The configuration whose path both runs follow (for the physics checks of --metrics).
    pub config: Option<PathBuf>,
    pub json: bool,
    pub quiet: bool,
}

pub(crate) fn compare_cmd(args: CompareArgs) -> Result<bool, CliError> {
    if let Some(t) = args.tol {
        mpcc::golden::check_tolerance("--tol", t)?;
    }
    let rules = args.metrics.unwrap_or_default();
    mpcc::golden::check_tolerance("--traversal-samples", rules.traversal_samples)?;
    mpcc::golden::check_tolerance("--contour-error-rel", rules.contour_error_rel)?;
    let ta = Trajectory::read(&args.a)?;
    let tb = Trajectory::read(&args.b)?;
    let c = compare(&ta, &tb, |col| args.tol.unwrap_or_else(|| default_tolerance(col)));
    let metrics = mpcc::golden::compare_metrics(&ta, &tb, &rules);
    let physics = match args.metrics {
        Some(_) => {
            let path = metrics_path(&args, &ta)?;
            mpcc::golden::check_physics(&ta, &tb, path.as_deref())
        }
        None => Vec::new(),
    };
    let (ok, verdict) = match args.metrics {
        Some(_) => match mpcc::golden::metrics_verdict(&c, &metrics, &physics) {
            Ok(()) => (true, "MATCH (summary metrics and physics)".to_string()),
            Err(reasons) => (false, format!("MISMATCH: {}", reasons.join("; "))),
        },
        None => {
            let ok = c.matches(args.row_tol);
            let verdict = match (c.first_divergence, c.text.first()) {
                _ if c.common_rows == 0 => format!("MISMATCH: no rows of equal k ({})", c.rows_message()),
                _ if c.has_gaps() => format!("MISMATCH: rows missing ({})", c.gaps_message()),
                (Some(k), _) => format!("MISMATCH: first divergence beyond tolerance at k = {k}"),
                (None, Some(t)) => format!("MISMATCH: {} differs first at k = {}", t.column, t.k),
                (None, None) if !ok => {
                    format!("MISMATCH: the k ranges differ by more than {} ({})", args.row_tol, c.rows_message())
                }
                (None, None) => "MATCH".to_string(),
            };
            (ok, verdict)
        }
    };
    if args.json {
        let report = serde_json::json!({
            "a": args.a.display().to_string(),
            "b": args.b.display().to_string(),
            "mode": if args.metrics.is_some() { "metrics" } else { "trajectory" },
            "pass": ok,
            "verdict": verdict,
            "ignored_columns": {"a": ta.ignored, "b": tb.ignored},
            "comparison": c,
            "metrics": metrics,
            "physics": physics,
        });
        outln!("{}", serde_json::to_string_pretty(&report).unwrap_or_default());
        return Ok(ok);
    }
    if !args.quiet {
        print_comparison(&c, &metrics, [&ta.ignored, &tb.ignored])?;
        if !physics.is_empty() {
            outln!("physics of b (--metrics):");
            for p in &physics {
                outln!("  {:<16} {:<22} {}  {}", p.check, p.column, if p.pass { "pass" } else { "FAIL" }, p.detail);
            }
        }
    }
    outln!("{verdict}");
    Ok(ok)
}

/// The path of --metrics's checks on the path: from `--config`, or the reference contour when a's
/// header names it; none otherwise (those checks are then not made, and the report says so).
fn metrics_path(args: &CompareArgs, a: &Trajectory) -> Result<Option<Box<dyn mpcc::path::Path>>, CliError> {
    if let Some(file) = &args.config {
        let cfg = mpcc::config::RunConfig::read(file)?;
        return Ok(Some(cfg.path.build()?));
    }
    if a.header.get("path").map(String::as_str) == Some(mpcc::reference::REFERENCE_PATH_NAME) {
        return Ok(Some(Box::new(mpcc::reference::reference_path())));
    }
    Ok(None)
}

fn print_comparison(
    c: &mpcc::golden::Comparison,
    metrics: &[mpcc::golden::MetricDiff],
    ignored: [&Vec<String>; 2],
) -> Result<(), CliError> {
    outln!("rows: {}", c.rows_message());
    if c.has_gaps() {
        outln!("rows missing: {}", c.gaps_message());
    }
    for (name, cols) in [("a", &c.only_in.0), ("b", &c.only_in.1)] {
        if !cols.is_empty() {
            outln!("columns only in {name} (not compared): {}", cols.join(", "));
        }
    }
    for (name, cols) in [("a", ignored[0]), ("b", ignored[1])] {
        if !cols.is_empty() {
            outln!("columns of {name} outside the format (ignored): {}", cols.join(", "));
        }
    }
    outln!("{:>8} {:>14} {:>8} {:>10} {:>12}", "column", "max |a-b|", "at k", "tol", "first k >tol");
    for d in &c.columns {
        let f = d.first_divergence.map_or("-".to_string(), |k| k.to_string());
        outln!("{:>8} {:>14.3e} {:>8} {:>10.1e} {:>12}", d.column, d.max_abs, d.at_k, d.tol, f);
    }
    for t in c.text.iter().take(5) {
        outln!("k = {}: {} `{}` vs `{}`", t.k, t.column, t.a, t.b);
    }
    if c.text.len() > 5 {
        outln!("… {} rows with status or contraction differences in all", c.text.len());
    }
    let num = |v: Option<f64>| match v {
        Some(v) if v.fract() == 0.0 && v.abs() < 1e15 => format!("{}", v as i64),
        Some(v) => format!("{v:.6}"),
        None => "-".to_string(),
    };
    let sci = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.2e}"));
    outln!("summary metrics:");
    outln!("{:>22} {:>14} {:>14} {:>10} {:>10}  rule of --metrics", "metric", "a", "b", "|a-b|", "rel");
    for m in metrics {
        let verdict = match m.pass {
            Some(true) => " pass",
            Some(false) => " FAIL",
            None => "",
        };
        outln!(
            "{:>22} {:>14} {:>14} {:>10} {:>10}  {}{verdict}",
            m.metric,
            num(m.a),
            num(m.b),
            sci(m.abs),
            sci(m.rel),
            m.rule.as_deref().unwrap_or("(reported)")
        );
    }
    Ok(())
}
