//! The golden trajectory format (spec/golden-format.md): CSV with `#` header lines, lossless
//! floats (Rust's shortest round-trip formatting), one row per time step keyed by `k`; and the
//! comparison of two such files ([`compare`], [`compare_metrics`]).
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

mod compare;
mod csv;
mod physics;

pub use physics::{check_physics, metrics_verdict, PhysicsCheck};

pub use compare::{
    compare, compare_metrics, default_tolerance, ColumnDiff, Comparison, KRange, MetricDiff, MetricRules, Metrics,
    TextDiff,
};

use crate::simulation::StepRecord;
use std::collections::BTreeMap;

/// Format version written in the first line; versions 1 and 2 are read too.
pub const FORMAT_VERSION: u32 = 3;

/// The numeric columns, in the order mpcc writes them.
pub const COLUMNS: [&str; NCOL] = [
    "k", "t", "x", "y", "psi_x", "dpsi_x", "dphi_x", "psi_y", "dpsi_y", "dphi_y", "theta", "u_x", "u_y", "v", "ec_hat",
    "el_hat", "ec_true", "theta_r",
];

/// Number of numeric columns.
pub const NCOL: usize = 18;

/// The columns every file must have (spec/golden-format.md, "Columns").
pub const REQUIRED: [&str; 9] = ["k", "t", "x", "y", "theta", "u_x", "u_y", "v", "ec_true"];

/// The text columns (optional): the QP status and the contraction outcome of each step.
pub const TEXT_COLUMNS: [&str; 2] = ["status", "contraction"];

/// The `status` values: a [`crate::qp::QpStatus`], optionally with `+fallback` when the fallback
/// plan was applied, or `none` on the final row, where no QP is solved.
pub const STATUSES: [&str; 8] = [
    "solved",
    "almost_solved",
    "max_iterations",
    "infeasible",
    "numerical_error",
    "invalid_data",
    "over_budget",
    "none",
];

/// The `contraction` values: a [`crate::controller::ContractionOutcome`] name, or `none` on the
/// final row.
pub const CONTRACTION_VALUES: [&str; 8] =
    ["off", "qp_failed", "satisfied_by_qp", "qcqp_solved", "qcqp_failed", "infeasible", "over_budget", "none"];

/// The value of `status` and `contraction` on the final row.
pub const FINAL_ROW: &str = "none";

/// A trajectory read from or written to the golden format.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectory {
    /// Header entries (`# key: value`).
    pub header: BTreeMap<String, String>,
    /// Rows of [`COLUMNS`] values; NaN in the columns the file does not have.
    pub rows: Vec<[f64; NCOL]>,
    /// Which of [`COLUMNS`] the file has.
    pub present: [bool; NCOL],
    /// The `status` column (empty when the file has none).
    pub status: Vec<String>,
    /// The `contraction` column (empty when the file has none).
    pub contraction: Vec<String>,
    /// Columns of the file that are not part of the format, ignored.
    pub ignored: Vec<String>,
    /// The state and input columns of a model of one's own ([`is_own_column`]: `xi_0` …
    /// `xi_{n−1}`, and `u_2` … beyond the first two inputs), by name, in file order.
    pub own: Vec<(String, Vec<f64>)>,
}

/// Whether `name` is a column of a model of one's own: `xi_<i>` (state i of ξ) or `u_<i>` with
/// i ≥ 2 (inputs beyond `u_x`, `u_y`), i a decimal integer without leading zeros.
pub fn is_own_column(name: &str) -> bool {
    let index = |rest: &str| {
        !rest.is_empty() && rest.bytes().all(|b| b.is_ascii_digit()) && (rest == "0" || !rest.starts_with('0'))
    };
    match (name.strip_prefix("xi_"), name.strip_prefix("u_")) {
        (Some(i), _) => index(i),
        (_, Some(i)) => index(i) && i.parse::<usize>().is_ok_and(|i| i >= 2),
        _ => false,
    }
}

/// How [`Trajectory::from_log`] names the states of ξ.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StateColumns {
    /// The XY table's ξ of (33): `psi_x`, `dpsi_x`, `dphi_x`, `psi_y`, `dpsi_y`, `dphi_y` beside
    /// the positions `x`, `y`.
    XyTable,
    /// A model of one's own: every state as `xi_0` … `xi_{n−1}`, the positions also as `x`, `y`
    /// (from the model's position rows).
    Indexed,
}

/// Whether a `status` value is in the vocabulary ([`STATUSES`], with `+fallback` allowed).
pub fn valid_status(s: &str) -> bool {
    let base = s.strip_suffix("+fallback").unwrap_or(s);
    STATUSES.contains(&base) && !(base == FINAL_ROW && s != base)
}

impl Trajectory {
    /// Builds a trajectory from a step log with the given header entries: `x`, `y` from the
    /// model's position rows, the other states named as `states` says, u_0 and u_1 as `u_x`, `u_y`
    /// (further inputs as `u_2` …).
    pub fn from_log(log: &[StepRecord], header: BTreeMap<String, String>, states: StateColumns) -> Self {
        let mut t = Trajectory { header, present: [true; NCOL], ..Default::default() };
        let (nx, nu) = log.first().map_or((0, 0), |r| (r.xi.len(), r.u.len()));
        if states == StateColumns::Indexed {
            for j in [4, 5, 6, 7, 8, 9] {
                t.present[j] = false;
            }
            t.own.extend((0..nx).map(|i| (format!("xi_{i}"), Vec::with_capacity(log.len()))));
            t.own.extend((2..nu).map(|i| (format!("u_{i}"), Vec::with_capacity(log.len()))));
        }
        for r in log {
            let mut row = [f64::NAN; NCOL];
            row[0] = r.k as f64;
            row[1] = r.t;
            row[2] = r.position[0];
            row[3] = r.position[1];
            if states == StateColumns::XyTable {
                for (j, cell) in row[4..10].iter_mut().enumerate() {
                    *cell = r.xi.get(j + 2).copied().unwrap_or(f64::NAN);
                }
            } else {
                let values = r.xi.iter().chain(r.u.iter().skip(2));
                for ((_, column), v) in t.own.iter_mut().zip(values) {
                    column.push(*v);
                }
            }
            row[10] = r.theta;
            row[11] = r.u.first().copied().unwrap_or(f64::NAN);
            row[12] = r.u.get(1).copied().unwrap_or(f64::NAN);
            row[13] = r.v;
            row[14] = r.ec_hat;
            row[15] = r.el_hat;
            row[16] = r.ec_true;
            row[17] = r.theta_r;
            t.rows.push(row);
            if r.stepped {
                let fallback = if r.fallback { "+fallback" } else { "" };
                t.status.push(format!("{}{fallback}", r.status));
                t.contraction.push(r.contraction.name().to_string());
            } else {
                t.status.push(FINAL_ROW.to_string());
                t.contraction.push(FINAL_ROW.to_string());
            }
        }
        t
    }

    /// Reads a golden CSV file.
    pub fn read(path: &std::path::Path) -> Result<Self, crate::error::FormatError> {
        let name = path.display().to_string();
        let text = crate::io::read_text(path, crate::io::MAX_DATA_BYTES)?;
        Self::from_csv(&text, &name)
    }

    /// The values of one column (NaN where the file does not have it), a column of the format or
    /// one of a model of one's own.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        if let Some((_, v)) = self.own.iter().find(|(n, _)| n == name) {
            return Some(v.clone());
        }
        let j = COLUMNS.iter().position(|c| *c == name)?;
        Some(self.rows.iter().map(|r| r[j]).collect())
    }

    /// Whether the file has the column `name` (numeric, own or text).
    pub fn has(&self, name: &str) -> bool {
        match name {
            "status" => !self.status.is_empty(),
            "contraction" => !self.contraction.is_empty(),
            _ => {
                COLUMNS.iter().position(|c| *c == name).is_some_and(|j| self.present[j])
                    || self.own.iter().any(|(n, _)| n == name)
            }
        }
    }

    /// The range of k, (first, last).
    pub fn k_range(&self) -> (i64, i64) {
        let k = |r: Option<&[f64; NCOL]>| r.map_or(0, |r| r[0] as i64);
        (k(self.rows.first()), k(self.rows.last()))
    }
}

/// The header every mpcc command writes (spec/golden-format.md, "Header"): `crate`, `source`
/// (the command or configuration file), `path`, `discretisation`, `ts`, `backend`, `horizon`,
/// `q_c`, `q_theta`, `v_max` and `controller` (all settings as one-line JSON).
pub fn header(
    source: &str,
    path: &str,
    discretisation: &str,
    ts: f64,
    settings: &crate::controller::ControllerSettings,
) -> BTreeMap<String, String> {
    let mut h = BTreeMap::new();
    let mut put = |k: &str, v: String| h.insert(k.to_string(), v);
    put("crate", format!("mpcc {}", env!("CARGO_PKG_VERSION")));
    put("source", source.to_string());
    put("path", path.to_string());
    put("discretisation", discretisation.to_string());
    put("ts", format!("{ts:?}"));
    put("backend", format!("{:?}", settings.backend).to_lowercase());
    put("horizon", settings.horizon.to_string());
    put("q_c", format!("{:?}", settings.weights.q_c));
    put("q_theta", format!("{:?}", settings.weights.q_theta));
    put("v_max", format!("{:?}", settings.v_max));
    put("controller", serde_json::to_string(settings).unwrap_or_default());
    h
}

/// The header keys [`header`] writes (the file lists them in alphabetical order).
pub const HEADER_KEYS: [&str; 11] =
    ["crate", "source", "path", "discretisation", "ts", "backend", "horizon", "q_c", "q_theta", "v_max", "controller"];

/// Checks a comparison tolerance: finite and ≥ 0 (a NaN tolerance would make every comparison
/// false, i.e. a silent MATCH).
pub fn check_tolerance(name: &str, tol: f64) -> Result<(), crate::error::OutOfRange> {
    crate::error::require_nonnegative(name, tol)
}
