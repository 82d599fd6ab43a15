//! `mpcc audit`: Theorem 1's conditions, Lemma 1's bounds and Assumptions 1, 3 and 4 of a
//! configuration, with the closed loop's certificate of (19) under `--simulate`.

use crate::commands::read_config;
use crate::output::{CliError, Progress};
use mpcc::error::{ConfigError, OutOfRange};
use std::path::PathBuf;

pub(crate) fn audit(config: Option<PathBuf>, json: bool, simulate: bool, quiet: bool) -> Result<bool, CliError> {
    let cfg = read_config(config.as_ref())?;
    let contraction = cfg.controller.contraction.clone().ok_or_else(|| {
        OutOfRange::new("controller.contraction", "missing", "a [controller.contraction] section: nothing to audit")
    })?;
    let path = cfg.path.build()?;
    let model = cfg.controller_model().map_err(ConfigError::from)?;
    let mut report =
        mpcc::stability::audit_controller(&model, path.as_ref(), &cfg.controller).map_err(ConfigError::from)?;
    if simulate {
        let name = config.as_ref().map_or("configs/table3_qc10_qt10.toml".to_string(), |p| p.display().to_string());
        let mut progress = Progress::new(None, &name, quiet || json);
        let run = cfg.closed_loop(path.as_ref())?.run_observed(&mut |step| progress.update(step));
        progress.finish();
        report = report.with_run(&run, &model, path.as_ref());
    }
    let (t, g, pass) = (&report.theorem1, report.assumption4.g, report.pass);
    if json {
        let mut v = serde_json::to_value(&report).map_err(|e| CliError::Run(e.to_string()))?;
        v["config"] = serde_json::json!(config.as_ref().map(|p| p.display().to_string()));
        outln!("{}", serde_json::to_string_pretty(&v).map_err(|e| CliError::Run(e.to_string()))?);
        return Ok(pass);
    }
    let verdict = |p: bool| if p { "PASS" } else { "FAIL" };
    if quiet {
        outln!("verdict: {}", report.verdict);
        return Ok(pass);
    }
    outln!(
        "audit of {} (N = {}, v_max = {} mm/sample, σmax(P) = {:e}, p = {}, α = {}, α̃ = {})",
        config.as_ref().map_or("configs/table3_qc10_qt10.toml (built in)".to_string(), |p| p.display().to_string()),
        cfg.controller.horizon,
        cfg.controller.v_max,
        report.sigma_max,
        contraction.p,
        contraction.alpha,
        contraction.alpha_tilde
    );
    outln!("{:<34} {:<28} {:>12} {:>12} {:>12}  verdict", "item", "condition", "value", "bound", "margin");
    outln!(
        "{:<34} {:<28} {:>12.3e} {:>12.1e} {:>12}  {}",
        "Assumption 1",
        "xi_d(0) is an equilibrium",
        report.assumption1.equilibrium_residual,
        1e-9,
        "",
        verdict(report.assumption1.pass)
    );
    print_assumption3(&report.assumption3)?;
    outln!(
        "{:<34} {:<28} {:>12.5} {:>12} {:>12}  {} (1/mm, certified upper bound)",
        "Assumption 4",
        "G >= max |1/2 d2 xi_d|",
        g,
        "",
        "",
        verdict(report.assumption4.pass)
    );
    outln!("{:<34} {:<28} {:>12.5e} {:>12} {:>12}", "Lemma 1", "lambda1", t.lemma1.lambda1, "", "");
    outln!("{:<34} {:<28} {:>12.5e} {:>12} {:>12}", "Lemma 1", "lambda2", t.lemma1.lambda2, "", "");
    let conditions = [
        (&t.condition1, ""),
        (&t.condition2, ""),
        (&t.remark3, ""),
        (&t.condition1_as_printed, " (errata E4: not used)"),
    ];
    for (c, note) in conditions {
        outln!(
            "{:<34} {:<28} {:>12.6} {:>12.6} {:>12.3e}  {}{note}",
            c.name,
            c.statement,
            c.value,
            c.bound,
            c.margin,
            verdict(c.pass)
        );
    }
    outln!(
        "admissible: alpha < {:.6}, alpha_tilde > {:.6}; from (32): p > {:.4} for alpha = {}",
        t.alpha_max,
        t.alpha_tilde_min,
        t.p_min_for_alpha,
        contraction.alpha
    );
    match &report.path_fit {
        Some(f) => outln!(
            "path: arc-length spline, {} knots, max | |dP/dθ| − 1 | = {:.2e}{} ({} arc-length inversions, max residual \
             {:.1e} mm); Theorem 1's v is path speed only as far as θ is arc length",
            f.knots,
            f.speed_error,
            if f.within_tolerance { ", within its tolerance" } else { ", NOT within its tolerance" },
            f.inversions,
            f.max_inversion_residual
        ),
        None => outln!("path: lines and arcs, exactly arc-length parameterised"),
    }
    outln!("verdict: {}", report.verdict);
    Ok(pass)
}

/// The audit's Assumption 3 rows: the necessary condition, the start state, the run.
fn print_assumption3(a3: &mpcc::stability::Assumption3Report) -> Result<(), CliError> {
    let verdict = |p: bool| if p { "PASS" } else { "FAIL" };
    let n = &a3.necessary;
    outln!(
        "{:<34} {:<28} {:>12.6} {:>12.6} {:>12.3e}  {} (drop of V over block 0 from rest: demanded by (19) vs p min(N v_max, |θs|))",
        "Assumption 3, necessary",
        "drop demanded <= available",
        n.drop_demanded,
        n.drop_available,
        n.margin,
        verdict(n.pass)
    );
    match &a3.at_start {
        Some(s) => outln!(
            "{:<34} {:<28} {:>12.6} {:>12.6} {:>12.3e}  {} (least V at k = N under (10), SOCP {:?}, {} linearisations; V_0 = {:.6})",
            "Assumption 3, start state",
            "least V_N <= rhs of (19)",
            s.least_v,
            s.demanded,
            s.margin,
            verdict(s.pass),
            s.status,
            s.linearisations,
            s.v_start
        ),
        None => outln!("{:<34} {:<28}  not checked", "Assumption 3, start state", ""),
    }
    match &a3.along_run {
        Some(r) => {
            outln!(
                "{:<34} {:<28} {:>12} {:>12} {:>12.3e}  {} ({} block ends checked, (19) violated at {}, QCQP infeasible on {} steps in blocks {:?}, failed on {}; run {})",
                "Assumption 3, closed loop",
                "(19) at every block end",
                r.violated.len(),
                0,
                r.min_margin,
                verdict(r.pass),
                r.blocks.len(),
                if r.violated.is_empty() { "none".to_string() } else { format!("l = {:?}", r.violated) },
                r.infeasible_steps,
                r.infeasible_blocks,
                r.failed_steps,
                r.run_status
            );
        }
        None => {
            outln!("{:<34} {:<28}  not checked (--simulate runs the closed loop)", "Assumption 3, closed loop", "")
        }
    }
    Ok(())
}
