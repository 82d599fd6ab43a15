//! Studies built on the closed loop: the accuracy/productivity sweep over the weights of (8)
//! (`mpcc sweep`) and the model-mismatch and disturbance cases of spec/robustness.md
//! (`mpcc robustness`).
//!
//! ```
//! use mpcc::study::{sweep, SweepGrid};
//! let grid = SweepGrid { q_c: vec![10.0], q_theta: vec![10.0], v_max: vec![0.3], contraction: false };
//! let points = sweep(&grid, &|_, _| {})?;
//! assert_eq!(points.len(), 1);
//! assert!(points[0].result.summary.traversal_time.is_some());
//! # Ok::<(), mpcc::error::SetupError>(())
//! ```

use crate::contraction::ContractionSettings;
use crate::controller::ControllerSettings;
use crate::error::{OutOfRange, SetupError};
use crate::model::xy_table::Discretisation;
use crate::qp::BackendKind;
use crate::reference::{reference_path, robustness_cases, settings_for, ReproduceOptions, TABLE_III};
use crate::simulation::{simulate, RunResult, RunStatus, SimulationSettings};

/// The grid of `mpcc sweep`: every (q_c, q_θ, v_max) on the reference contour.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepGrid {
    /// Contouring weights q_c.
    pub q_c: Vec<f64>,
    /// Progress weights q_θ.
    pub q_theta: Vec<f64>,
    /// v_max values, mm per sample.
    pub v_max: Vec<f64>,
    /// Run Control Algorithm 1 with §IV's contraction constraint (else the plain LTV QP (14)).
    pub contraction: bool,
}

/// One point of the sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPoint {
    /// q_c.
    pub q_c: f64,
    /// q_θ.
    pub q_theta: f64,
    /// v_max.
    pub v_max: f64,
    /// The run.
    pub result: RunResult,
}

/// Most points of a sweep's grid: each is a closed loop of about a second on one core, so 10 000
/// are hours on the 2-core reference machine.
pub const MAX_GRID_POINTS: usize = 10_000;

impl SweepGrid {
    /// The controller settings of every grid point, in the order v_max, q_c, q_θ; each validated
    /// before anything runs (an error names the command-line option).
    pub fn settings(&self) -> Result<Vec<(f64, f64, f64, ControllerSettings)>, OutOfRange> {
        let points = self.v_max.len().saturating_mul(self.q_c.len()).saturating_mul(self.q_theta.len());
        if !(1..=MAX_GRID_POINTS).contains(&points) {
            return Err(OutOfRange::new(
                "--q-c × --q-theta × --v-max",
                format!("{} × {} × {} = {points} points", self.q_c.len(), self.q_theta.len(), self.v_max.len()),
                format!("1 to {MAX_GRID_POINTS} grid points (each is a closed loop of about a second)"),
            ));
        }
        let length = crate::path::Path::length(&reference_path());
        let mut out = Vec::new();
        for &v in &self.v_max {
            for &c in &self.q_c {
                for &t in &self.q_theta {
                    let mut s = ControllerSettings::paper(c, t, v);
                    s.backend = BackendKind::Riccati;
                    if self.contraction {
                        s.contraction = Some(ContractionSettings::paper());
                    }
                    s.validate(8, 2).and_then(|()| s.validate_for_path(length)).map_err(|e| {
                        let option = match e.field.as_str() {
                            "weights.q_c" => "--q-c",
                            "weights.q_theta" => "--q-theta",
                            "controller.v_max" => "--v-max",
                            other => return OutOfRange { field: other.to_string(), ..e.clone() },
                        };
                        OutOfRange { field: option.to_string(), ..e.clone() }
                    })?;
                    out.push((c, t, v, s));
                }
            }
        }
        Ok(out)
    }
}

/// Runs every grid point on the reference contour (Riccati backend, all cores), calling
/// `progress(done, total)` as points finish.
pub fn sweep(grid: &SweepGrid, progress: &(dyn Fn(usize, usize) + Sync)) -> Result<Vec<SweepPoint>, SetupError> {
    let jobs = grid.settings()?;
    let path = reference_path();
    let sim = SimulationSettings::nominal(Discretisation::Zoh);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results = std::sync::Mutex::new(Vec::new());
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).min(jobs.len().max(1));
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some((c, t, v, st)) = jobs.get(i) else { break };
                let r = simulate(&path, &sim, st);
                if let Ok(mut g) = results.lock() {
                    g.push((i, *c, *t, *v, r));
                }
                progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, jobs.len());
            });
        }
    });
    let mut rows = results.into_inner().unwrap_or_else(|p| p.into_inner());
    rows.sort_by_key(|r| r.0);
    let mut points = Vec::with_capacity(rows.len());
    for (_, q_c, q_theta, v_max, r) in rows {
        points.push(SweepPoint { q_c, q_theta, v_max, result: r? });
    }
    Ok(points)
}

/// The CSV of `mpcc sweep` (spec/table3.md).
pub fn sweep_csv(points: &[SweepPoint]) -> String {
    let mut csv = String::from("q_c,q_theta,v_max,status,traversal_time_s,max_contour_error_mm,max_theta_mismatch_mm,path_lost_at,solver_failures,qcqp_solved,qcqp_failed,qcqp_infeasible\n");
    for p in points {
        let s = &p.result.summary;
        let tt = s.traversal_time.map_or(String::new(), |x| format!("{x:?}"));
        let lost = s.path_lost_at.map_or(String::new(), |k| k.to_string());
        csv.push_str(&format!(
            "{:?},{:?},{:?},{},{tt},{:?},{:?},{lost},{},{},{},{}\n",
            p.q_c,
            p.q_theta,
            p.v_max,
            p.result.status,
            s.max_contour_error,
            s.max_theta_mismatch,
            s.solver_failures,
            s.qcqp_solves,
            s.qcqp_failures,
            s.qcqp_infeasible
        ));
    }
    csv
}

/// One case of spec/robustness.md: both Table III settings under it.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustnessRow {
    /// The case.
    pub case: String,
    /// The (10, 10) and (1000, 0.1) runs.
    pub runs: Vec<RunResult>,
}

/// Both Table III settings (Riccati backend, §IV's contraction) under every case of
/// [`robustness_cases`].
pub fn robustness() -> Vec<RobustnessRow> {
    let path = reference_path();
    let opts = ReproduceOptions { backend: BackendKind::Riccati, ..ReproduceOptions::default() };
    robustness_cases()
        .into_iter()
        .map(|(case, sim)| {
            let runs =
                TABLE_III.iter().filter_map(|row| simulate(&path, &sim, &settings_for(row, &opts)).ok()).collect();
            RobustnessRow { case, runs }
        })
        .collect()
}

/// The markdown table of `mpcc robustness`.
pub fn robustness_markdown(rows: &[RobustnessRow]) -> String {
    let mut s = String::from(
        "| case | (10, 10) max ε^c (mm) | (10, 10) T (s) | (1000, 0.1) max ε^c (mm) | (1000, 0.1) T (s) | status |\n|---|---|---|---|---|---|\n",
    );
    for row in rows {
        let mut cells = Vec::new();
        let mut statuses = Vec::new();
        for r in &row.runs {
            cells.push(format!("{:.4}", r.summary.max_contour_error));
            cells.push(r.summary.traversal_time.map_or("—".into(), |t| format!("{t:.3}")));
            statuses.push(match r.status {
                RunStatus::Completed => "Completed".to_string(),
                ref other => format!("{other} (θ stalled at {:.3} mm)", r.log.last().map_or(f64::NAN, |l| l.theta)),
            });
        }
        s.push_str(&format!("| {} | {} | {} |\n", row.case, cells.join(" | "), statuses.join(", ")));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::path::Line;
    use crate::simulation::summarise;

    #[test]
    fn every_sweep_csv_row_has_the_header_s_columns_whatever_the_run_s_status() {
        // the Debug form of NonFinite { location, k } put a comma inside the status cell
        let line = Line::new([0.0, 0.0], [10.0, 0.0]).unwrap();
        let status = RunStatus::NonFinite { location: crate::controller::NonFinite::PlantState, k: 7 };
        let summary = summarise(&line, &[], 1e-3, &status, 0.1);
        let result = RunResult { log: vec![], procedure1: Default::default(), summary, status, blocks: vec![] };
        let csv = sweep_csv(&[SweepPoint { q_c: 10.0, q_theta: 10.0, v_max: 0.3, result }]);
        let mut lines = csv.lines();
        let columns = lines.next().unwrap().split(',').count();
        let row = lines.next().unwrap();
        assert_eq!(row.split(',').count(), columns, "{row}");
        assert!(row.contains("NonFinite (plant state after applying u_k) at step 7"), "{row}");
    }
}
