//! `mpcc design`: the (α, α̃) window of Theorem 1 and Assumption 3 for a configuration, a
//! suggested setting, and its picture.

use crate::commands::read_config;
use crate::output::{output_dir, CliError};
use mpcc::error::ConfigError;
use mpcc::stability::design::{design as design_report, with_alpha, DesignReport};
use std::path::PathBuf;

/// Bisection steps of `--simulate` (each a closed loop): the largest feasible α̃ to within a
/// factor (upper / λ2)^(1/2^8) of itself.
const BISECTION_STEPS: usize = 8;

/// Points of the `--p-scale` scan, log-spaced.
const SCALE_POINTS: usize = 25;

pub(crate) struct DesignArgs {
    pub config: PathBuf,
    pub simulate: bool,
    pub json: bool,
    pub out: PathBuf,
    pub p_scale: Option<Vec<f64>>,
}

pub(crate) fn design(a: DesignArgs, quiet: bool) -> Result<bool, CliError> {
    let cfg = read_config(Some(&a.config))?;
    let path = cfg.path.build()?;
    let model = cfg.controller_model().map_err(ConfigError::from)?;
    let mut report = design_report(&model, path.as_ref(), &cfg.controller).map_err(ConfigError::from)?;
    if let Some(range) = &a.p_scale {
        let (lo, hi) = match range.as_slice() {
            [lo, hi] if *lo > 0.0 && hi > lo && hi.is_finite() => (*lo, *hi),
            _ => {
                return Err(mpcc::error::OutOfRange::new(
                    "--p-scale",
                    format!("{range:?}"),
                    "LO,HI with 0 < LO < HI, finite (scales of P)",
                )
                .into())
            }
        };
        let scales: Vec<f64> =
            (0..SCALE_POINTS).map(|i| lo * (hi / lo).powf(i as f64 / (SCALE_POINTS - 1) as f64)).collect();
        report = report.with_scale_scan(&scales);
    }
    if a.simulate {
        let base = cfg.controller.contraction.clone().expect("design checked the contraction section");
        // the Riccati backend: the same QCQPs as Clarabel's to 1e-6 A, two orders of magnitude faster
        let mut certify = |c: &mpcc::ContractionSettings| {
            let mut run_cfg = cfg.clone();
            run_cfg.controller = with_alpha(&cfg.controller, c.alpha, c.alpha_tilde);
            run_cfg.controller.backend = mpcc::BackendKind::Riccati;
            let run = run_cfg.closed_loop(path.as_ref())?;
            if !quiet && !a.json {
                errln!("design: closed loop at α = {}, α̃ = {}", c.alpha, mpcc::error::show(c.alpha_tilde));
            }
            let run = run.run();
            Ok(mpcc::stability::assumption3::run_certificate(&run, &model, path.as_ref(), c, cfg.controller.horizon))
        };
        let mut audit = |c: &mpcc::ContractionSettings| {
            let settings = with_alpha(&cfg.controller, c.alpha, c.alpha_tilde);
            Ok::<_, ConfigError>(mpcc::stability::audit_controller(&model, path.as_ref(), &settings)?.pass)
        };
        report = report.with_closed_loop(BISECTION_STEPS, &mut certify, &mut audit, &base)?;
    }
    output_dir(&a.out)?;
    let svg = a.out.join("design.svg");
    mpcc::plot::design(&svg, &report)?;
    let ok = report.suggestion.is_some()
        && report.suggestion_audit_pass == Some(true)
        && report.closed_loop.as_ref().map_or(true, |c| c.suggestion_run.pass);
    if a.json {
        let mut v = serde_json::to_value(&report).map_err(|e| CliError::Run(e.to_string()))?;
        v["config"] = serde_json::json!(a.config.display().to_string());
        v["figure"] = serde_json::json!(svg.display().to_string());
        outln!("{}", serde_json::to_string_pretty(&v).map_err(|e| CliError::Run(e.to_string()))?);
        return Ok(ok);
    }
    print_report(&report, &a.config, &svg, quiet)?;
    Ok(ok)
}

fn print_report(
    r: &DesignReport,
    config: &std::path::Path,
    svg: &std::path::Path,
    quiet: bool,
) -> Result<(), CliError> {
    let show = mpcc::error::show;
    let sig = |v: f64| if v.is_finite() { format!("{v:.4}") } else { "inf".into() };
    if !quiet {
        outln!("design of {} (N = {}, v_max = {} mm/sample)", config.display(), r.horizon, show(r.v_max));
        outln!(
            "  G = {:.5} 1/mm, λ1 = {:.5}, λ2 = {:.4}, p_min of (32) at the configured α = {:.4}",
            r.g,
            r.lambda1,
            r.lambda2,
            r.p_min
        );
        outln!(
            "  V_0 = p|θs| = {:.4}; the first block can drop V by at most D = {:.4} (necessary){}",
            r.v_start,
            r.drop_available,
            r.least_v
                .map_or(String::new(), |v| format!(", {:.4} from rest under (10) (exact start check)", r.v_start - v))
        );
    }
    if r.windows.is_empty() {
        outln!("window: empty: {}", r.closed_by.as_deref().unwrap_or("no admissible (α, α̃)"));
    }
    for w in &r.windows {
        let (lo_a, hi_a) = w.alpha;
        let (lo_t, hi_t) = w.alpha_tilde;
        let a_open = if w.part == "B" { "[" } else { "(" };
        let what = if w.part == "A" { "the start outside B_α̃" } else { "the start inside B_α̃" };
        let t_close = if hi_t.is_finite() { "]" } else { ")" };
        outln!(
            "window {}: α ∈ {a_open}{}, {}), α̃ ∈ ({}, {}{t_close} ({what})",
            w.part,
            sig(lo_a),
            sig(hi_a),
            sig(lo_t),
            sig(hi_t)
        );
    }
    let (alpha, alpha_tilde, inside) = r.configured;
    outln!(
        "configured: α = {}, α̃ = {}: {}",
        show(alpha),
        show(alpha_tilde),
        if inside { "inside the window" } else { "outside the window" }
    );
    if let Some(s) = &r.suggestion {
        outln!(
            "suggested: α = {:.4}, α̃ = {:.4} (window {}; {}); margins: α {:.4} / {:.4} to its ends, α̃ ×{:.3} above λ2 and ×{} below the upper end; audit: {}",
            s.alpha,
            s.alpha_tilde,
            s.part,
            s.rule,
            s.alpha_margins.0,
            s.alpha_margins.1,
            s.alpha_tilde_ratios.0,
            if s.alpha_tilde_ratios.1.is_finite() { format!("{:.3}", s.alpha_tilde_ratios.1) } else { "inf".into() },
            if r.suggestion_audit_pass == Some(true) { "PASS" } else { "FAIL" }
        );
    }
    if let Some(c) = &r.closed_loop {
        outln!(
            "closed loop at the suggested α: the suggestion {} ((19) {} at every block end, {} infeasible blocks); the largest α̃ keeping every block feasible: {}",
            if c.suggestion_run.pass { "passes" } else { "fails" },
            if c.suggestion_run.violated.is_empty() { "holds" } else { "fails" },
            c.suggestion_run.infeasible_blocks.len(),
            c.largest_alpha_tilde.map_or("none in window A".into(), |v| format!("{v:.4} ({} runs)", c.runs.len()))
        );
    }
    if !quiet {
        outln!("picture: {}", svg.display());
    }
    Ok(())
}
