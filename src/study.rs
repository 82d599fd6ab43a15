//! Studies built on the closed loop: the accuracy/productivity sweep over the weights of (8)
//! (`mpcc sweep`) and the model-mismatch and disturbance cases of spec/robustness.md
//! (`mpcc robustness`).
//!
//! ```
//! use mpcc::study::{sweep, Shard, SweepGrid};
//! let grid = SweepGrid { q_c: vec![10.0], q_theta: vec![10.0], v_max: vec![0.3], contraction: false };
//! let points = sweep(&grid, Shard::WHOLE, &|_, _| {})?;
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
    /// Its index in the grid's order (v_max, q_c, q_θ), from 0.
    pub point: usize,
    /// The number of points of the whole grid.
    pub grid_points: usize,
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

/// One deterministic share of a grid, for a batch scheduler's job array: share `index` of
/// `count` (1-based, as `--shard 3/8` and SLURM's `--array=1-8` count) holds the points i with
/// i mod count = index − 1. The shares of one grid are disjoint and together hold every point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Which share, 1 to `count`.
    pub index: usize,
    /// How many shares.
    pub count: usize,
}

impl Shard {
    /// The whole grid in one share.
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    /// `I/N` with 1 ≤ I ≤ N ≤ [`MAX_GRID_POINTS`].
    pub fn parse(text: &str) -> Result<Shard, OutOfRange> {
        let bad =
            || OutOfRange::new("--shard", text, format!("I/N with 1 <= I <= N <= {MAX_GRID_POINTS} (share I of N)"));
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let (index, count) =
            (i.trim().parse::<usize>().map_err(|_| bad())?, n.trim().parse::<usize>().map_err(|_| bad())?);
        if index == 0 || index > count || count > MAX_GRID_POINTS {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// Whether grid point `i` is in this share.
    pub fn holds(&self, i: usize) -> bool {
        i % self.count == self.index - 1
    }
}

/// Runs the grid points of `shard` on the reference contour (Riccati backend, all cores),
/// calling `progress(done, total)` as points finish (total: the share's points).
pub fn sweep(
    grid: &SweepGrid,
    shard: Shard,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<SweepPoint>, SetupError> {
    let all = grid.settings()?;
    let grid_points = all.len();
    let jobs: Vec<_> = all.into_iter().enumerate().filter(|(i, _)| shard.holds(*i)).collect();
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
                let Some((point, (c, t, v, st))) = jobs.get(i) else { break };
                let r = simulate(&path, &sim, st);
                if let Ok(mut g) = results.lock() {
                    g.push((*point, *c, *t, *v, r));
                }
                progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, jobs.len());
            });
        }
    });
    let mut rows = results.into_inner().unwrap_or_else(|p| p.into_inner());
    rows.sort_by_key(|r| r.0);
    let mut points = Vec::with_capacity(rows.len());
    for (point, q_c, q_theta, v_max, r) in rows {
        points.push(SweepPoint { point, grid_points, q_c, q_theta, v_max, result: r? });
    }
    Ok(points)
}

/// The columns of `sweep.csv` (spec/table3.md, "The sweep's files").
pub const SWEEP_COLUMNS: &str = "point,grid_points,q_c,q_theta,v_max,status,traversal_time_s,max_contour_error_mm,max_theta_mismatch_mm,path_lost_at,solver_failures,qcqp_solved,qcqp_failed,qcqp_infeasible,on_front";

/// The CSV of `mpcc sweep` (spec/table3.md, "The sweep's files"): one row per point in grid
/// order; `on_front` marks the completed runs that no other completed run of the file beats in
/// both traversal time and max contouring error.
pub fn sweep_csv(points: &[SweepPoint]) -> String {
    let rows: Vec<String> = points.iter().map(sweep_row).collect();
    let front = pareto_front(
        &points
            .iter()
            .map(|p| p.result.summary.traversal_time.map(|t| (t, p.result.summary.max_contour_error)))
            .collect::<Vec<_>>(),
    );
    let mut csv = format!("{SWEEP_COLUMNS}\n");
    for (row, on) in rows.iter().zip(front) {
        csv.push_str(&format!("{row},{on}\n"));
    }
    csv
}

/// Which of the (traversal time, max contouring error) pairs are non-dominated: no other pair is
/// at most as large in both and smaller in one. None (a run that did not complete) is never on
/// the front.
pub fn pareto_front(points: &[Option<(f64, f64)>]) -> Vec<bool> {
    points
        .iter()
        .map(|p| {
            p.is_some_and(|(t, e)| !points.iter().flatten().any(|&(t2, e2)| t2 <= t && e2 <= e && (t2 < t || e2 < e)))
        })
        .collect()
}

/// A completed point of a `sweep.csv`, as the Pareto picture draws it.
#[derive(Debug, Clone, PartialEq)]
pub struct TradeOff {
    /// Its grid index (`point`).
    pub point: usize,
    /// Traversal time, s.
    pub time: f64,
    /// Max contouring error, mm.
    pub error: f64,
    /// (q_c, q_θ, v_max).
    pub setting: (f64, f64, f64),
    /// One of Table III's weight pairs at its calibrated v_max.
    pub table3: bool,
    /// Non-dominated among the file's completed points.
    pub on_front: bool,
}

/// The completed points of a `sweep.csv` written by [`sweep_csv`] or [`merge_sweep_csv`].
pub fn trade_offs(csv: &str) -> Vec<TradeOff> {
    csv.lines()
        .skip(1)
        .filter_map(|line| {
            let c: Vec<&str> = line.split(',').collect();
            let num = |i: usize| c.get(i).and_then(|s| s.parse::<f64>().ok());
            let setting = (num(2)?, num(3)?, num(4)?);
            let table3 = TABLE_III.iter().any(|r| r.q_c == setting.0 && r.q_theta == setting.1)
                && setting.2 == crate::reference::REFERENCE_V_MAX;
            Some(TradeOff {
                point: c.first()?.parse().ok()?,
                time: num(6)?,
                error: num(7)?,
                setting,
                table3,
                on_front: c.last() == Some(&"true"),
            })
        })
        .collect()
}

/// Joins the `sweep.csv` of every share of one grid (`mpcc sweep --shard I/N`), given as (file
/// name, text), into the file the whole grid writes in one run: the rows in grid order and
/// `on_front` taken over all of them. Refused, naming the files: another header, shares of
/// different grids, a point in two files, or points that no file holds.
pub fn merge_sweep_csv(shares: &[(String, String)]) -> Result<String, crate::error::FormatError> {
    use crate::error::FormatError;
    let mut rows: std::collections::BTreeMap<usize, (&str, Vec<&str>)> = Default::default();
    let mut grid: Option<(usize, &str)> = None;
    for (name, text) in shares {
        let mut lines = text.lines();
        if lines.next() != Some(SWEEP_COLUMNS) {
            return Err(FormatError::new(name, format!("line 1: not the header of a sweep.csv (`{SWEEP_COLUMNS}`)")));
        }
        for (i, line) in lines.enumerate() {
            let cells: Vec<&str> = line.split(',').collect();
            let at = |what: &str| FormatError::new(name, format!("line {}: {what}", i + 2));
            if cells.len() != SWEEP_COLUMNS.split(',').count() {
                return Err(at("not a row of the header's columns"));
            }
            let (point, of) = match (cells[0].parse::<usize>(), cells[1].parse::<usize>()) {
                (Ok(p), Ok(n)) if p < n => (p, n),
                _ => return Err(at("`point` and `grid_points` must be whole numbers, point < grid_points")),
            };
            match grid {
                Some((n, first)) if n != of => {
                    return Err(at(&format!(
                        "a grid of {of} points, but {first} holds a grid of {n}: shares of different sweeps"
                    )));
                }
                None => grid = Some((of, name)),
                _ => {}
            }
            if let Some((other, _)) = rows.insert(point, (name, cells[..cells.len() - 1].to_vec())) {
                return Err(at(&format!("point {point} is also in {other}: shares overlap")));
            }
        }
    }
    let Some((n, _)) = grid else {
        return Err(FormatError::new(shares.first().map_or("", |s| &s.0), "no rows to merge"));
    };
    let missing: Vec<usize> = (0..n).filter(|p| !rows.contains_key(p)).collect();
    if !missing.is_empty() {
        let shown: Vec<String> = missing.iter().take(10).map(usize::to_string).collect();
        return Err(FormatError::new(
            shares.iter().map(|s| s.0.as_str()).collect::<Vec<_>>().join(", "),
            format!(
                "{} of the grid's {n} points are in no file (points {}{}): a share is missing",
                missing.len(),
                shown.join(", "),
                if missing.len() > 10 { ", …" } else { "" }
            ),
        ));
    }
    let pairs: Vec<Option<(f64, f64)>> =
        rows.values().map(|(_, c)| Some((c[6].parse::<f64>().ok()?, c[7].parse::<f64>().ok()?))).collect();
    let front = pareto_front(&pairs);
    let mut csv = format!("{SWEEP_COLUMNS}\n");
    for ((_, cells), on) in rows.values().zip(front) {
        csv.push_str(&format!("{},{on}\n", cells.join(",")));
    }
    Ok(csv)
}

/// One row of [`sweep_csv`] without `on_front`.
fn sweep_row(p: &SweepPoint) -> String {
    let s = &p.result.summary;
    let tt = s.traversal_time.map_or(String::new(), |x| format!("{x:?}"));
    let lost = s.path_lost_at.map_or(String::new(), |k| k.to_string());
    format!(
        "{},{},{:?},{:?},{:?},{},{tt},{:?},{:?},{lost},{},{},{},{}",
        p.point,
        p.grid_points,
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
    )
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
        let csv = sweep_csv(&[SweepPoint { point: 0, grid_points: 1, q_c: 10.0, q_theta: 10.0, v_max: 0.3, result }]);
        let mut lines = csv.lines();
        let columns = lines.next().unwrap().split(',').count();
        let row = lines.next().unwrap();
        assert_eq!(row.split(',').count(), columns, "{row}");
        assert!(row.contains("NonFinite (plant state after applying u_k) at step 7"), "{row}");
    }
}
