//! Comparing two trajectories: column by column on the rows of equal k ([`compare`]), and on
//! the summary metrics an implementer checks ([`compare_metrics`]). spec/golden-format.md
//! states every default tolerance and rule with its reason.

use super::{Trajectory, COLUMNS, NCOL};
use serde::Serialize;
use std::collections::HashMap;

/// Default absolute tolerance per column for [`compare`] (spec/golden-format.md explains each).
pub fn default_tolerance(column: &str) -> f64 {
    match column {
        "k" => 0.0,
        "t" => 1e-9,
        "x" | "y" | "theta" | "theta_r" | "ec_hat" | "el_hat" | "ec_true" => 1e-3,
        "psi_x" | "psi_y" => 2e-3,
        "dpsi_x" | "dphi_x" | "dpsi_y" | "dphi_y" => 1e-1,
        "u_x" | "u_y" => 5e-3,
        // a model of one's own: its states and inputs are in its own units; as x, y (the
        // position rows are among them), which --tol overrides
        c if super::is_own_column(c) => 1e-3,
        "v" => 1e-5,
        _ => 1e-6,
    }
}

/// Per-column result of [`compare`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ColumnDiff {
    /// Column name.
    pub column: String,
    /// Largest |a − b| over the rows of equal k.
    pub max_abs: f64,
    /// The k of that largest deviation.
    pub at_k: i64,
    /// Tolerance applied.
    pub tol: f64,
    /// First k where |a − b| > tol.
    pub first_divergence: Option<i64>,
}

/// A row where the text columns (`status`, `contraction`) differ.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TextDiff {
    /// The row's k.
    pub k: i64,
    /// `status` or `contraction`.
    pub column: &'static str,
    /// The value in a.
    pub a: String,
    /// The value in b.
    pub b: String,
}

/// A range of k, first and last inclusive.
pub type KRange = (i64, i64);

/// Result of comparing two trajectories.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Per-column deviations, for the columns both files have.
    pub columns: Vec<ColumnDiff>,
    /// Row counts (a, b).
    pub rows: (usize, usize),
    /// The k ranges (first, last) of a and b.
    pub k_ranges: ((i64, i64), (i64, i64)),
    /// Rows with a k both files have.
    pub common_rows: usize,
    /// Columns only one file has (a's, b's), not compared.
    pub only_in: (Vec<String>, Vec<String>),
    /// The first k (any numeric column) beyond tolerance, if any.
    pub first_divergence: Option<i64>,
    /// Rows where `status` or `contraction` differ (compared where both files have the column).
    pub text: Vec<TextDiff>,
    /// The k ranges (first, last, inclusive) that a (`.0`) and b (`.1`) lack inside their own
    /// first and last k: rows missing from the middle of a file. Never allowed by `row_tol`.
    pub gaps: (Vec<KRange>, Vec<KRange>),
}

impl Comparison {
    /// True when the k ranges agree at both ends within `row_tol` rows, no column exceeds its
    /// tolerance and the status and contraction columns agree.
    pub fn matches(&self, row_tol: usize) -> bool {
        self.ranges_agree(row_tol)
            && self.common_rows > 0
            && !self.has_gaps()
            && self.first_divergence.is_none()
            && self.text.is_empty()
    }

    /// Whether either file lacks rows between its first and its last k.
    pub fn has_gaps(&self) -> bool {
        !self.gaps.0.is_empty() || !self.gaps.1.is_empty()
    }

    /// One sentence naming the missing k ranges, e.g. "a lacks k = 300..399; b lacks none";
    /// empty when neither file has a gap.
    pub fn gaps_message(&self) -> String {
        let list = |g: &[KRange]| {
            let mut parts: Vec<String> =
                g.iter().take(5).map(|&(s, e)| if s == e { format!("{s}") } else { format!("{s}..{e}") }).collect();
            if g.len() > 5 {
                parts.push(format!("… ({} ranges)", g.len()));
            }
            parts.join(", ")
        };
        let mut out = Vec::new();
        for (name, g) in [("a", &self.gaps.0), ("b", &self.gaps.1)] {
            if !g.is_empty() {
                out.push(format!("{name} lacks k = {}", list(g)));
            }
        }
        out.join("; ")
    }

    /// Whether the first and the last k of a and b differ by at most `row_tol`.
    pub fn ranges_agree(&self, row_tol: usize) -> bool {
        let ((a0, a1), (b0, b1)) = self.k_ranges;
        a0.abs_diff(b0) <= row_tol as u64 && a1.abs_diff(b1) <= row_tol as u64
    }

    /// One sentence on the rows compared, e.g. "a has k = 0..759 (760 rows), b has k = 1..759
    /// (759 rows): 759 rows compared".
    pub fn rows_message(&self) -> String {
        let ((a0, a1), (b0, b1)) = self.k_ranges;
        format!(
            "a has k = {a0}..{a1} ({} rows), b has k = {b0}..{b1} ({} rows): {} rows of equal k compared",
            self.rows.0, self.rows.1, self.common_rows
        )
    }
}

/// |a − b| with NaN in both counted as equal and NaN in one as an infinite difference.
fn difference(a: f64, b: f64) -> f64 {
    match (a.is_nan(), b.is_nan()) {
        (true, true) => 0.0,
        (false, false) if a == b => 0.0, // equal infinities
        (false, false) => {
            let e = (a - b).abs();
            if e.is_nan() {
                f64::INFINITY
            } else {
                e
            }
        }
        _ => f64::INFINITY,
    }
}

/// One column's deviations over the rows of equal k (`pairs`: k and the row in a and in b).
fn column_diff(
    name: &str,
    tol: f64,
    pairs: &[(i64, usize, usize)],
    a: impl Fn(usize) -> f64,
    b: impl Fn(usize) -> f64,
) -> ColumnDiff {
    let mut d = ColumnDiff { column: name.to_string(), max_abs: 0.0, at_k: 0, tol, first_divergence: None };
    for &(k, i, j) in pairs {
        let e = difference(a(i), b(j));
        if e > d.max_abs {
            d.max_abs = e;
            d.at_k = k;
        }
        // a NaN tolerance is refused by check_tolerance; here NaN compares as a divergence
        if (e > tol || tol.is_nan()) && d.first_divergence.is_none() {
            d.first_divergence = Some(k);
        }
    }
    d
}

/// The k ranges missing between consecutive rows (k is strictly increasing: the reader checks it).
fn k_gaps(t: &Trajectory) -> Vec<KRange> {
    t.rows.windows(2).filter(|w| w[1][0] - w[0][0] > 1.0).map(|w| (w[0][0] as i64 + 1, w[1][0] as i64 - 1)).collect()
}

/// Compares `a` and `b` on the rows of equal k, column by column with `tol(column)` over the
/// columns both have, and their status and contraction columns row by row. Rows missing inside
/// either file's k range are listed in [`Comparison::gaps`] and make it a mismatch.
pub fn compare(a: &Trajectory, b: &Trajectory, tol: impl Fn(&str) -> f64) -> Comparison {
    let b_index: HashMap<i64, usize> = b.rows.iter().enumerate().map(|(i, r)| (r[0] as i64, i)).collect();
    let pairs: Vec<(i64, usize, usize)> = a
        .rows
        .iter()
        .enumerate()
        .filter_map(|(i, r)| b_index.get(&(r[0] as i64)).map(|&j| (r[0] as i64, i, j)))
        .collect();
    let mut columns = Vec::new();
    let mut first: Option<i64> = None;
    let mut only_in = (Vec::new(), Vec::new());
    for (c, name) in COLUMNS.iter().enumerate() {
        match (a.present[c], b.present[c]) {
            (true, true) => {}
            (true, false) => {
                only_in.0.push(name.to_string());
                continue;
            }
            (false, true) => {
                only_in.1.push(name.to_string());
                continue;
            }
            (false, false) => continue,
        }
        let d = column_diff(name, tol(name), &pairs, |i| a.rows[i][c], |j| b.rows[j][c]);
        if let Some(k) = d.first_divergence {
            first = Some(first.map_or(k, |f: i64| f.min(k)));
        }
        columns.push(d);
    }
    // the states (and further inputs) of a model of one's own, by name
    for (name, va) in &a.own {
        let Some((_, vb)) = b.own.iter().find(|(n, _)| n == name) else {
            only_in.0.push(name.clone());
            continue;
        };
        let cell = |v: &Vec<f64>, i: usize| v.get(i).copied().unwrap_or(f64::NAN);
        let d = column_diff(name, tol(name), &pairs, |i| cell(va, i), |j| cell(vb, j));
        if let Some(k) = d.first_divergence {
            first = Some(first.map_or(k, |f: i64| f.min(k)));
        }
        columns.push(d);
    }
    only_in.1.extend(b.own.iter().filter(|(n, _)| !a.own.iter().any(|(m, _)| m == n)).map(|(n, _)| n.clone()));
    let mut text = Vec::new();
    for (column, ta, tb) in [("status", &a.status, &b.status), ("contraction", &a.contraction, &b.contraction)] {
        match (ta.is_empty(), tb.is_empty()) {
            (false, false) => {}
            (false, true) => only_in.0.push(column.to_string()),
            (true, false) => only_in.1.push(column.to_string()),
            (true, true) => {}
        }
        if ta.is_empty() || tb.is_empty() {
            continue;
        }
        for &(k, i, j) in &pairs {
            if ta[i] != tb[j] {
                text.push(TextDiff { k, column, a: ta[i].clone(), b: tb[j].clone() });
            }
        }
    }
    text.sort_by_key(|d| d.k);
    Comparison {
        columns,
        rows: (a.rows.len(), b.rows.len()),
        k_ranges: (a.k_range(), b.k_range()),
        common_rows: pairs.len(),
        only_in,
        first_divergence: first,
        text,
        gaps: (k_gaps(a), k_gaps(b)),
    }
}

/// The summary metrics of a trajectory (spec/golden-format.md, "Summary metrics").
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Metrics {
    /// t of the last row when it completes the path (θ ≥ −δ), s.
    pub traversal_time: Option<f64>,
    /// max |ε^c| over the rows (ec_true), mm.
    pub max_contour_error: f64,
    /// θ of the last row, mm.
    pub final_theta: f64,
    /// k of the last row.
    pub steps: i64,
    /// Rows whose status ends in `+fallback` (None without a status column).
    pub fallbacks: Option<usize>,
    /// Rows whose contraction is `qcqp_solved` (None without a contraction column).
    pub qcqp_solves: Option<usize>,
    /// The sample period, (t_last − t_first)/(k_last − k_first), s.
    pub sample_period: f64,
}

impl Metrics {
    /// The metrics of `t`, with the path complete once θ ≥ −`delta` (mm; mpcc: 1e-3).
    pub fn of(t: &Trajectory, delta: f64) -> Metrics {
        // NaN for a missing row (an empty file); the names are all of COLUMNS
        let col = |name: &str| COLUMNS.iter().position(|c| *c == name);
        let (first, last) = (t.rows.first(), t.rows.last());
        let get = |r: Option<&[f64; NCOL]>, name: &str| r.zip(col(name)).map_or(f64::NAN, |(r, j)| r[j]);
        let final_theta = get(last, "theta");
        let dk = get(last, "k") - get(first, "k");
        Metrics {
            traversal_time: (final_theta >= -delta).then(|| get(last, "t")),
            max_contour_error: t.rows.iter().map(|r| get(Some(r), "ec_true").abs()).fold(0.0, f64::max),
            final_theta,
            steps: get(last, "k") as i64,
            fallbacks: (!t.status.is_empty()).then(|| t.status.iter().filter(|s| s.ends_with("+fallback")).count()),
            qcqp_solves: (!t.contraction.is_empty())
                .then(|| t.contraction.iter().filter(|s| s.as_str() == "qcqp_solved").count()),
            sample_period: if dk > 0.0 { (get(last, "t") - get(first, "t")) / dk } else { f64::NAN },
        }
    }
}

/// The pass rule of `mpcc compare --metrics` (spec/golden-format.md, "Summary metrics").
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MetricRules {
    /// Largest |Δ traversal time| in samples of a's sample period (default 1).
    pub traversal_samples: f64,
    /// Largest |Δ max |ε^c|| relative to a's (default 0.01).
    pub contour_error_rel: f64,
    /// δ of the end test θ ≥ −δ, mm (default 1e-3, as mpcc's runs).
    pub delta: f64,
}

impl Default for MetricRules {
    fn default() -> Self {
        MetricRules { traversal_samples: 1.0, contour_error_rel: 0.01, delta: 1e-3 }
    }
}

/// One metric side by side.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MetricDiff {
    /// Metric name.
    pub metric: &'static str,
    /// Value in a (None: not defined, e.g. no traversal time for an incomplete run).
    pub a: Option<f64>,
    /// Value in b.
    pub b: Option<f64>,
    /// |a − b|.
    pub abs: Option<f64>,
    /// |a − b| / |a|.
    pub rel: Option<f64>,
    /// The pass rule, if the metric has one.
    pub rule: Option<String>,
    /// Whether the rule holds (None: the metric has no rule).
    pub pass: Option<bool>,
}

/// The summary metrics of a and b side by side with the [`MetricRules`] verdicts.
pub fn compare_metrics(a: &Trajectory, b: &Trajectory, rules: &MetricRules) -> Vec<MetricDiff> {
    let (ma, mb) = (Metrics::of(a, rules.delta), Metrics::of(b, rules.delta));
    let row = |metric: &'static str, va: Option<f64>, vb: Option<f64>, rule: Option<(String, f64)>| {
        let abs = va.zip(vb).map(|(x, y)| difference(x, y));
        let rel = va.zip(abs).map(|(x, d)| if d == 0.0 { 0.0 } else { d / x.abs() });
        let pass = rule.as_ref().map(|(_, bound)| abs.is_some_and(|d| d <= *bound));
        MetricDiff { metric, a: va, b: vb, abs, rel, rule: rule.map(|r| r.0), pass }
    };
    let ts = ma.sample_period;
    let traversal_bound = rules.traversal_samples * ts + 1e-9;
    let ec_bound = rules.contour_error_rel * ma.max_contour_error;
    let count = |c: Option<usize>| c.map(|c| c as f64);
    vec![
        row(
            "traversal_time_s",
            ma.traversal_time,
            mb.traversal_time,
            Some((
                format!("both complete, within {} sample(s) ({traversal_bound:.3e} s)", rules.traversal_samples),
                traversal_bound,
            )),
        ),
        row(
            "max_contour_error_mm",
            Some(ma.max_contour_error),
            Some(mb.max_contour_error),
            Some((format!("within {} relative ({ec_bound:.3e} mm)", rules.contour_error_rel), ec_bound)),
        ),
        row(
            "final_theta_mm",
            Some(ma.final_theta),
            Some(mb.final_theta),
            Some((format!("within δ = {} mm", rules.delta), rules.delta)),
        ),
        row("steps", Some(ma.steps as f64), Some(mb.steps as f64), Some(("within 1 step".to_string(), 1.0))),
        row("fallbacks", count(ma.fallbacks), count(mb.fallbacks), None),
        row("qcqp_solves", count(ma.qcqp_solves), count(mb.qcqp_solves), None),
    ]
}
