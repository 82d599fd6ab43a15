//! The golden trajectory format (spec/golden-format.md): CSV with `#` header lines, lossless
//! floats (Rust's shortest round-trip formatting), one row per time step; and the comparison of
//! two such files.
//!
//! ```
//! use mpcc::golden::{compare, default_tolerance, Trajectory};
//! let file = concat!(env!("CARGO_MANIFEST_DIR"), "/golden/table3_qc10_qt10.csv");
//! let gold = Trajectory::read(std::path::Path::new(file))?;
//! let c = compare(&gold, &gold, default_tolerance);
//! assert!(c.matches(0));
//! assert_eq!(gold.column("theta").map(|t| t.len()), Some(gold.rows.len()));
//! # Ok::<(), mpcc::error::FormatError>(())
//! ```

use crate::error::FormatError;
use crate::simulation::StepRecord;
use std::collections::BTreeMap;

/// Format version written in the header.
pub const FORMAT_VERSION: u32 = 2;

/// The numeric columns, in order.
pub const COLUMNS: [&str; NCOL] = [
    "k", "t", "x", "y", "psi_x", "dpsi_x", "dphi_x", "psi_y", "dpsi_y", "dphi_y", "theta", "u_x", "u_y", "v", "ec_hat",
    "el_hat", "ec_true", "theta_r",
];

/// Number of numeric columns.
pub const NCOL: usize = 18;

/// A trajectory read from or written to the golden format.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectory {
    /// Header entries (`# key: value`).
    pub header: BTreeMap<String, String>,
    /// Rows of [`COLUMNS`] values.
    pub rows: Vec<[f64; NCOL]>,
    /// The `status` column (QP status of each step).
    pub status: Vec<String>,
    /// The `contraction` column ([`crate::controller::ContractionOutcome`] of each step; format
    /// 2 on, empty for format 1 files).
    pub contraction: Vec<String>,
}

impl Trajectory {
    /// Builds a trajectory from a step log with the given header entries. The state columns are
    /// those of the XY table's ξ of (33); a model with other states fills the first of them (NaN
    /// where it has fewer).
    pub fn from_log(log: &[StepRecord], header: BTreeMap<String, String>) -> Self {
        let mut rows = Vec::with_capacity(log.len());
        let mut status = Vec::with_capacity(log.len());
        let mut contraction = Vec::with_capacity(log.len());
        for r in log {
            let mut row = [0.0; NCOL];
            row[0] = r.k as f64;
            row[1] = r.t;
            for (j, cell) in row[2..10].iter_mut().enumerate() {
                *cell = r.xi.get(j).copied().unwrap_or(f64::NAN);
            }
            row[10] = r.theta;
            row[11] = r.u.first().copied().unwrap_or(f64::NAN);
            row[12] = r.u.get(1).copied().unwrap_or(f64::NAN);
            row[13] = r.v;
            row[14] = r.ec_hat;
            row[15] = r.el_hat;
            row[16] = r.ec_true;
            row[17] = r.theta_r;
            rows.push(row);
            status.push(if r.fallback { format!("{}+fallback", r.status) } else { r.status.to_string() });
            contraction.push(r.contraction.name().to_string());
        }
        Trajectory { header, rows, status, contraction }
    }

    /// The CSV text.
    pub fn to_csv(&self) -> String {
        let mut s = String::new();
        s.push_str(&format!("# mpcc golden trajectory, format {FORMAT_VERSION}\n"));
        for (k, v) in &self.header {
            s.push_str(&format!("# {k}: {v}\n"));
        }
        s.push_str(&COLUMNS.join(","));
        s.push_str(",status,contraction\n");
        for ((row, st), c) in self.rows.iter().zip(&self.status).zip(&self.contraction) {
            let cells: Vec<String> = row.iter().map(|v| format!("{v:?}")).collect();
            s.push_str(&cells.join(","));
            s.push(',');
            s.push_str(st);
            s.push(',');
            s.push_str(c);
            s.push('\n');
        }
        s
    }

    /// Parses the CSV text; `file` names the source in errors (with line and column).
    pub fn from_csv(text: &str, file: &str) -> Result<Self, FormatError> {
        let err =
            |line: usize, col: usize, msg: String| FormatError::new(file, format!("line {line}, column {col}: {msg}"));
        let mut t = Trajectory::default();
        let mut saw_columns = false;
        let mut text_columns = 2;
        let mut first_line = true;
        for (i, line) in text.lines().enumerate() {
            let ln = i + 1;
            if let Some(rest) = line.strip_prefix('#') {
                if first_line && !rest.contains("mpcc golden trajectory") {
                    return Err(err(ln, 1, "first line must be `# mpcc golden trajectory, format N`".into()));
                }
                first_line = false;
                if let Some((k, v)) = rest.trim().split_once(": ") {
                    t.header.insert(k.trim().to_string(), v.trim().to_string());
                }
                continue;
            }
            if first_line {
                return Err(err(ln, 1, "first line must be `# mpcc golden trajectory, format N`".into()));
            }
            if line.trim().is_empty() {
                continue;
            }
            let cells: Vec<&str> = line.split(',').collect();
            if !saw_columns {
                // format 2 (with `contraction`), or format 1 without it
                let v2: Vec<&str> = COLUMNS.iter().copied().chain(["status", "contraction"]).collect();
                let v1 = &v2[..v2.len() - 1];
                if cells == v2 {
                    text_columns = 2;
                } else if cells == v1 {
                    text_columns = 1;
                } else {
                    return Err(err(ln, 1, format!("column line must be `{}`", v2.join(","))));
                }
                saw_columns = true;
                continue;
            }
            if cells.len() != NCOL + text_columns {
                return Err(err(
                    ln,
                    1,
                    format!("expected {} fields, found {} (truncated row?)", NCOL + text_columns, cells.len()),
                ));
            }
            let mut row = [0.0; NCOL];
            let mut col = 1;
            for (j, c) in cells[..NCOL].iter().enumerate() {
                row[j] = c
                    .trim()
                    .parse::<f64>()
                    .map_err(|_| err(ln, col, format!("`{c}` in column `{}` is not a number", COLUMNS[j])))?;
                col += c.len() + 1;
            }
            t.rows.push(row);
            t.status.push(cells[NCOL].trim().to_string());
            t.contraction.push(cells.get(NCOL + 1).map_or(String::new(), |c| c.trim().to_string()));
        }
        if !saw_columns {
            return Err(FormatError::new(file, "no column line: empty or truncated file"));
        }
        if t.rows.is_empty() {
            return Err(FormatError::new(file, "no data rows: empty or truncated trajectory"));
        }
        Ok(t)
    }

    /// Reads a golden CSV file.
    pub fn read(path: &std::path::Path) -> Result<Self, FormatError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| FormatError::new(name.clone(), e.to_string()))?;
        Self::from_csv(&text, &name)
    }

    /// The values of one column.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = COLUMNS.iter().position(|c| *c == name)?;
        Some(self.rows.iter().map(|r| r[j]).collect())
    }
}

/// Per-column result of [`compare`].
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnDiff {
    /// Column name.
    pub column: String,
    /// Largest |a − b| over the common rows.
    pub max_abs: f64,
    /// Row index of that largest deviation.
    pub at_row: usize,
    /// Tolerance applied.
    pub tol: f64,
    /// First row where |a − b| > tol.
    pub first_divergence: Option<usize>,
}

/// A row where the text columns (`status`, `contraction`) differ.
#[derive(Debug, Clone, PartialEq)]
pub struct TextDiff {
    /// Row index.
    pub row: usize,
    /// `status` or `contraction`.
    pub column: &'static str,
    /// The value in a.
    pub a: String,
    /// The value in b.
    pub b: String,
}

/// Result of comparing two trajectories.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// Per-column deviations.
    pub columns: Vec<ColumnDiff>,
    /// Row counts (a, b).
    pub rows: (usize, usize),
    /// The first row (any numeric column) beyond tolerance, if any.
    pub first_divergence: Option<usize>,
    /// Rows where `status` or `contraction` differ (format 1 files have no `contraction`: not
    /// compared).
    pub text: Vec<TextDiff>,
}

impl Comparison {
    /// True when the row counts agree within `row_tol`, no column exceeds its tolerance and the
    /// status and contraction columns agree.
    pub fn matches(&self, row_tol: usize) -> bool {
        self.rows.0.abs_diff(self.rows.1) <= row_tol && self.first_divergence.is_none() && self.text.is_empty()
    }
}

/// Default absolute tolerance per column for [`compare`] (spec/golden-format.md explains each).
pub fn default_tolerance(column: &str) -> f64 {
    match column {
        "k" | "t" => 0.0,
        "x" | "y" | "theta" | "theta_r" | "ec_hat" | "el_hat" | "ec_true" => 1e-3,
        "psi_x" | "psi_y" => 2e-3,
        "dpsi_x" | "dphi_x" | "dpsi_y" | "dphi_y" => 1e-1,
        "u_x" | "u_y" => 5e-3,
        "v" => 1e-5,
        _ => 1e-6,
    }
}

/// Checks a comparison tolerance: finite and ≥ 0 (a NaN tolerance would make every comparison
/// false, i.e. a silent MATCH).
pub fn check_tolerance(name: &str, tol: f64) -> Result<(), crate::error::OutOfRange> {
    crate::error::require_nonnegative(name, tol)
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

/// Compares `a` and `b` column by column over their common rows with `tol(column)`, and their
/// status and contraction columns row by row.
pub fn compare(a: &Trajectory, b: &Trajectory, tol: impl Fn(&str) -> f64) -> Comparison {
    let n = a.rows.len().min(b.rows.len());
    let mut columns = Vec::new();
    let mut first: Option<usize> = None;
    for (j, name) in COLUMNS.iter().enumerate() {
        let t = tol(name);
        let mut d = ColumnDiff { column: name.to_string(), max_abs: 0.0, at_row: 0, tol: t, first_divergence: None };
        for i in 0..n {
            let e = difference(a.rows[i][j], b.rows[i][j]);
            if e > d.max_abs {
                d.max_abs = e;
                d.at_row = i;
            }
            // a NaN tolerance is refused by check_tolerance; here NaN compares as a divergence
            if (e > t || t.is_nan()) && d.first_divergence.is_none() {
                d.first_divergence = Some(i);
            }
        }
        if let Some(i) = d.first_divergence {
            first = Some(first.map_or(i, |f: usize| f.min(i)));
        }
        columns.push(d);
    }
    let mut text = Vec::new();
    for i in 0..n {
        if a.status.get(i) != b.status.get(i) {
            text.push(TextDiff { row: i, column: "status", a: a.status[i].clone(), b: b.status[i].clone() });
        }
        let (ca, cb) = (a.contraction.get(i), b.contraction.get(i));
        if ca.is_some_and(|c| !c.is_empty()) && cb.is_some_and(|c| !c.is_empty()) && ca != cb {
            text.push(TextDiff {
                row: i,
                column: "contraction",
                a: a.contraction[i].clone(),
                b: b.contraction[i].clone(),
            });
        }
    }
    Comparison { columns, rows: (a.rows.len(), b.rows.len()), first_divergence: first, text }
}
