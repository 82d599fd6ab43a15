//! Per-step timing of the closed loop (`mpcc bench`, spec/performance.md): the statistics, and the
//! measurements of both backends on the Table III runs and of the Riccati backend over horizons.
//!
//! ```
//! use mpcc::bench::{median_and_range, percentile};
//! let sorted = [1.0, 2.0, 3.0, 4.0, 100.0];
//! assert_eq!(percentile(&sorted, 0.5), 3.0);
//! assert_eq!(median_and_range(&[4.0, 1.0, 3.0]), (3.0, (1.0, 4.0)));
//! ```

#[cfg(feature = "cli")]
use crate::config::RunConfig;
use crate::controller::ContractionOutcome;
#[cfg(feature = "cli")]
use crate::error::ConfigError;
use crate::error::SetupError;
use crate::model::xy_table::Discretisation;
use crate::qp::{BackendKind, RiccatiBackend, SolverSettings};
use crate::reference::{reference_path, run_row, settings_for, ReproduceOptions, PAPER_STEP_TIME, TABLE_III};
use crate::simulation::{simulate, RunResult, SimulationSettings};
use serde::Serialize;

/// The value at fraction `p` of `sorted` (nearest rank; NaN if empty).
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// The median of unsorted values and their (smallest, largest).
pub fn median_and_range(values: &[f64]) -> (f64, (f64, f64)) {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    (percentile(&v, 0.5), (v.first().copied().unwrap_or(f64::NAN), v.last().copied().unwrap_or(f64::NAN)))
}

/// The sorted per-step times (linearise + solve) of a run's controlled steps, s.
pub fn step_times(run: &RunResult) -> Vec<f64> {
    let mut t: Vec<f64> = run.log[..run.summary.steps].iter().map(|r| r.solve_time).collect();
    t.sort_by(f64::total_cmp);
    t
}

/// Per-step statistics of one setting and backend over repeated runs (medians over the runs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchRow {
    /// `clarabel` or `riccati`.
    pub backend: String,
    /// `(q_c, q_theta)` or a configuration's name.
    pub setting: String,
    /// Controlled steps of one run.
    pub steps: usize,
    /// Median per-step time, ms.
    pub median_ms: f64,
    /// The smallest and largest per-run median, ms.
    pub run_medians_ms: (f64, f64),
    /// 99th percentile, ms.
    pub p99_ms: f64,
    /// Largest, ms.
    pub max_ms: f64,
    /// Mean interior-point iterations per step.
    pub mean_iterations: f64,
    /// Steps that solved the QCQP (20).
    pub qcqp_steps: usize,
    /// Of those, the steps whose QCQP Clarabel solved (with the Riccati backend: its fallbacks).
    pub qcqp_by_clarabel: usize,
    /// Their median time, ms (NaN if none).
    pub qcqp_median_ms: f64,
    /// Wall time of one whole run, s.
    pub run_s: f64,
    /// The paper's 0.19 s over the median.
    pub vs_paper: f64,
    /// This row's median over the Riccati backend's on the same setting, measured in the same
    /// invocation (1 for the Riccati rows).
    pub ratio_to_riccati: f64,
    /// The build of the Riccati iterations: "avx2" or "baseline".
    pub build: String,
}

/// Measures `repeats` runs of `run` (medians over the runs of each statistic).
pub fn measure<E>(
    backend: &str,
    setting: &str,
    repeats: usize,
    mut run: impl FnMut() -> Result<RunResult, E>,
) -> Result<BenchRow, E> {
    let mut stats: Vec<[f64; 7]> = Vec::new();
    let mut steps = 0;
    let mut qcqp_steps = 0;
    let mut qcqp_by_clarabel = 0;
    for _ in 0..repeats.max(1) {
        let t0 = std::time::Instant::now();
        let r = run()?;
        let wall = t0.elapsed().as_secs_f64();
        let t = step_times(&r);
        steps = t.len();
        let controlled = &r.log[..r.summary.steps];
        let its = controlled.iter().map(|l| f64::from(l.iterations)).sum::<f64>() / steps.max(1) as f64;
        let mut q: Vec<f64> = controlled
            .iter()
            .filter(|l| l.contraction == ContractionOutcome::QcqpSolved)
            .map(|l| l.solve_time)
            .collect();
        q.sort_by(f64::total_cmp);
        qcqp_steps = q.len();
        qcqp_by_clarabel = r.summary.qcqp_by_clarabel;
        stats.push([
            percentile(&t, 0.5),
            percentile(&t, 0.99),
            t.last().copied().unwrap_or(f64::NAN),
            wall,
            its,
            percentile(&q, 0.5),
            0.0,
        ]);
    }
    let med = |j: usize| median_and_range(&stats.iter().map(|s| s[j]).collect::<Vec<_>>());
    let (median, spread) = med(0);
    Ok(BenchRow {
        backend: backend.to_string(),
        setting: setting.to_string(),
        steps,
        median_ms: median * 1e3,
        run_medians_ms: (spread.0 * 1e3, spread.1 * 1e3),
        p99_ms: med(1).0 * 1e3,
        max_ms: med(2).0 * 1e3,
        mean_iterations: med(4).0,
        qcqp_steps,
        qcqp_by_clarabel,
        qcqp_median_ms: med(5).0 * 1e3,
        run_s: med(3).0,
        vs_paper: PAPER_STEP_TIME / median,
        ratio_to_riccati: f64::NAN,
        build: riccati_build().to_string(),
    })
}

/// Fills [`BenchRow::ratio_to_riccati`] from the Riccati row of each setting.
fn set_ratios(rows: &mut [BenchRow]) {
    let riccati: Vec<(String, f64)> =
        rows.iter().filter(|r| r.backend == "riccati").map(|r| (r.setting.clone(), r.median_ms)).collect();
    for r in rows.iter_mut() {
        if let Some((_, m)) = riccati.iter().find(|(s, _)| *s == r.setting) {
            r.ratio_to_riccati = r.median_ms / m;
        }
    }
}

/// Both backends on both Table III runs (§IV's settings, contraction on), in one process.
pub fn table_iii(repeats: usize) -> Result<Vec<BenchRow>, SetupError> {
    let mut rows = Vec::new();
    for row in &TABLE_III {
        for backend in [BackendKind::Clarabel, BackendKind::Riccati] {
            let opts = ReproduceOptions { backend, ..ReproduceOptions::default() };
            let name = format!("{backend:?}").to_lowercase();
            rows.push(measure(&name, &format!("({}, {})", row.q_c, row.q_theta), repeats, || run_row(row, &opts))?);
        }
    }
    set_ratios(&mut rows);
    Ok(rows)
}

#[cfg(feature = "cli")]
/// Both backends on the nominal closed loop of a configuration (the binding reference run,
/// configs/contraction_binding.toml, in `mpcc bench`), named `setting`.
pub fn configured(cfg: &RunConfig, setting: &str, repeats: usize) -> Result<Vec<BenchRow>, ConfigError> {
    configured_on(cfg, setting, repeats, &[BackendKind::Clarabel, BackendKind::Riccati])
}

#[cfg(feature = "cli")]
/// [`configured`] on the given backends only.
pub fn configured_on(
    cfg: &RunConfig,
    setting: &str,
    repeats: usize,
    backends: &[BackendKind],
) -> Result<Vec<BenchRow>, ConfigError> {
    let path = cfg.path.build()?;
    let mut rows = Vec::new();
    for &backend in backends {
        let mut c = cfg.clone();
        c.controller.backend = backend;
        let name = format!("{backend:?}").to_lowercase();
        rows.push(measure(&name, setting, repeats, || Ok::<_, ConfigError>(c.closed_loop(path.as_ref())?.run()))?);
    }
    set_ratios(&mut rows);
    Ok(rows)
}

/// One horizon of [`horizons`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HorizonRow {
    /// N.
    pub horizon: usize,
    /// Median per-step time, ms.
    pub median_ms: f64,
    /// The smallest and largest per-run median, ms.
    pub run_medians_ms: (f64, f64),
    /// Largest, ms.
    pub max_ms: f64,
    /// t(N)/t(50), the median of the per-run ratios.
    pub ratio_to_50: f64,
    /// Mean and largest interior-point iterations per step (first run).
    pub iterations: (f64, f64),
}

/// The Riccati backend on the (10, 10) run over N ∈ {10, 25, 50, 100, 200}, without the
/// contraction constraint. The horizons are interleaved within each repeat, and t(N)/t(50) is
/// taken within a repeat: the machine's speed drifts between phases of a run, which a sweep
/// measured one N after the other turns into a false trend.
pub fn horizons(repeats: usize) -> Result<Vec<HorizonRow>, SetupError> {
    const HORIZONS: [usize; 5] = [10, 25, 50, 100, 200];
    let path = reference_path();
    let sim = SimulationSettings::nominal(Discretisation::Zoh);
    let opts = ReproduceOptions { contraction: false, backend: BackendKind::Riccati, ..ReproduceOptions::default() };
    let settings: Vec<_> = HORIZONS
        .iter()
        .map(|&n| crate::controller::ControllerSettings { horizon: n, ..settings_for(&TABLE_III[0], &opts) })
        .collect();
    // per horizon, per repeat: (median, max, mean iterations, max iterations)
    let mut runs: Vec<Vec<[f64; 4]>> = vec![Vec::new(); HORIZONS.len()];
    for _ in 0..repeats.max(1) {
        for (h, s) in settings.iter().enumerate() {
            let r = simulate(&path, &sim, s)?;
            let t = step_times(&r);
            let its: Vec<f64> = r.log[..r.summary.steps].iter().map(|l| f64::from(l.iterations)).collect();
            let mean_its = its.iter().sum::<f64>() / its.len().max(1) as f64;
            let max_its = its.iter().copied().fold(0.0, f64::max);
            runs[h].push([percentile(&t, 0.5), t.last().copied().unwrap_or(f64::NAN), mean_its, max_its]);
        }
    }
    Ok(horizon_rows(&HORIZONS, &runs))
}

/// [`horizons`]' rows from its measurements: per horizon, per repeat, (median s, max s, mean
/// iterations, max iterations). t(N)/t(50) is taken within each repeat (N = 50, or the first
/// horizon where 50 is not one).
fn horizon_rows(horizons: &[usize], runs: &[Vec<[f64; 4]>]) -> Vec<HorizonRow> {
    let i50 = horizons.iter().position(|&n| n == 50).unwrap_or(0);
    horizons
        .iter()
        .zip(runs)
        .map(|(&n, run)| {
            let (med, spread) = median_and_range(&run.iter().map(|r| r[0]).collect::<Vec<_>>());
            let (max, _) = median_and_range(&run.iter().map(|r| r[1]).collect::<Vec<_>>());
            let ratios: Vec<f64> = run.iter().zip(&runs[i50]).map(|(r, b)| r[0] / b[0]).collect();
            HorizonRow {
                horizon: n,
                median_ms: med * 1e3,
                run_medians_ms: (spread.0 * 1e3, spread.1 * 1e3),
                max_ms: max * 1e3,
                ratio_to_50: median_and_range(&ratios).0,
                iterations: run.first().map_or((f64::NAN, f64::NAN), |r| (r[2], r[3])),
            }
        })
        .collect()
}

/// The build of the Riccati iterations on this CPU: "avx2" or "baseline".
pub fn riccati_build() -> &'static str {
    RiccatiBackend::new(SolverSettings::default()).simd()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn horizon_rows_are_medians_over_the_repeats_in_ms_with_ratios_within_a_repeat() {
        // two horizons, three repeats each of (median s, max s, mean iterations, max iterations)
        let runs = vec![
            vec![[1e-3, 4e-3, 2.0, 3.0], [3e-3, 9e-3, 5.0, 7.0], [2e-3, 5e-3, 4.0, 6.0]],
            vec![[4e-3, 8e-3, 1.5, 2.0], [4e-3, 6e-3, 9.0, 9.0], [1e-3, 7e-3, 9.0, 9.0]],
        ];
        let rows = horizon_rows(&[10, 50], &runs);
        // a conversion to ms and a quotient of two decimals each round once
        let near = |a: f64, b: f64| (a - b).abs() <= 1e-15 * b.abs();
        let r = &rows[0];
        assert_eq!(r.horizon, 10);
        // medians 1, 3, 2 ms: median 2, range 1-3; maxima 4, 9, 5 ms: their median 5
        assert!(near(r.median_ms, 2.0) && near(r.run_medians_ms.0, 1.0) && near(r.run_medians_ms.1, 3.0), "{r:?}");
        assert!(near(r.max_ms, 5.0), "{r:?}");
        // t(10)/t(50) per repeat: 1/4, 3/4, 2/1, whose median is 3/4 (not 2/4, the medians' ratio)
        assert!(near(r.ratio_to_50, 0.75), "{r:?}");
        // the iterations are the first repeat's
        assert_eq!(r.iterations, (2.0, 3.0));
        let r = &rows[1];
        assert_eq!(r.horizon, 50);
        assert!(near(r.median_ms, 4.0) && near(r.run_medians_ms.0, 1.0) && near(r.run_medians_ms.1, 4.0), "{r:?}");
        assert!(near(r.max_ms, 7.0), "{r:?}");
        assert_eq!((r.ratio_to_50, r.iterations), (1.0, (1.5, 2.0)));
    }
}
