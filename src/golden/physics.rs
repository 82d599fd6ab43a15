//! The physics of a submitted trajectory, checked against itself, the reference run and the path
//! (`mpcc compare --metrics`; spec/golden-format.md, "Physics"). Summary metrics alone pass a file
//! in the wrong units, with a flipped sign or shifted by a row; these checks do not.

use super::{Trajectory, COLUMNS, NCOL};
use crate::path::Path;
use serde::Serialize;

/// One check of [`check_physics`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PhysicsCheck {
    /// What is checked, e.g. "start state", "v = Δθ".
    pub check: &'static str,
    /// The column it concerns.
    pub column: String,
    /// What was found: the worst value against its bound, and where.
    pub detail: String,
    /// Whether it holds.
    pub pass: bool,
}

/// How far the start state may differ from the reference run's, mm (x, y, θ): the format's
/// tolerance of the position columns.
pub const START_TOL: f64 = 1e-3;

/// How far v_k may differ from θ_{k+1} − θ_k, mm per sample: a file rounded to 10 significant
/// digits (spec/golden-format.md's second example) keeps θ ≈ 165 mm to 5e-8 mm.
pub const PROGRESS_TOL: f64 = 1e-6;

/// How far ε^c may differ from its recomputation from x, y on the path, mm: the column's
/// tolerance; an implementation's projection is exact to far better.
pub const CONTOUR_TOL: f64 = 1e-3;

/// The factor within which each column's largest magnitude must agree with the reference run's:
/// the two Table III settings differ in max |ε^c| by 100×, but one setting run by two
/// implementations agrees in every column's scale to 20 %, while a unit error is 57× (degrees),
/// or 1000× (metres, mm/s, mA).
pub const SCALE_FACTOR: f64 = 2.0;

/// Checks `b` against itself, the reference run `a` and, when given, the path both follow:
/// - the start state: b's first row has a's first k, θ, x, y;
/// - time: t_k = t_0 + (k − k_0) T_s with a's sample period;
/// - progress: v_k = θ_{k+1} − θ_k on consecutive rows (row k holds v_k applied over [k, k+1));
/// - the final row: no input (u = 0, v = 0) and status `none`;
/// - scales: each numeric column's max |·| within 2× of a's (units; `SCALE_FACTOR`);
/// - the contraction constraint on in both runs or in neither;
/// - with the path: ε^c of (3) recomputed from b's x, y agrees with b's `ec_true` (its sign
///   included), and x, y lie within max |ε^c| of a plus 1 mm of the path.
pub fn check_physics(a: &Trajectory, b: &Trajectory, path: Option<&dyn Path>) -> Vec<PhysicsCheck> {
    let col = |name: &str| COLUMNS.iter().position(|c| *c == name).unwrap_or(0);
    let (k, t, x, y, theta, v, ec) = (col("k"), col("t"), col("x"), col("y"), col("theta"), col("v"), col("ec_true"));
    let mut out = Vec::new();
    let mut push = |check: &'static str, column: &str, pass: bool, detail: String| {
        out.push(PhysicsCheck { check, column: column.to_string(), detail, pass })
    };
    let (Some(a0), Some(b0)) = (a.rows.first(), b.rows.first()) else {
        push("start state", "k", false, "an empty trajectory".to_string());
        return out;
    };
    push("start state", "k", a0[k] == b0[k], format!("first k {} against {}", b0[k], a0[k]));
    for (name, j) in [("x", x), ("y", y), ("theta", theta)] {
        let d = (a0[j] - b0[j]).abs();
        push(
            "start state",
            name,
            d <= START_TOL,
            format!("{} against {} (|Δ| {d:.3e} mm, ≤ {START_TOL:e})", b0[j], a0[j]),
        );
    }
    let ts = super::Metrics::of(a, 0.0).sample_period;
    let worst_t = worst(b.rows.iter().map(|r| (r[k], (r[t] - (b0[t] + (r[k] - b0[k]) * ts)).abs())));
    let t_tol = 1e-9 * (1.0 + b.rows.len() as f64);
    push(
        "t = k T_s",
        "t",
        worst_t.1 <= t_tol,
        format!("worst |t − k T_s| {:.3e} s at k = {} (T_s = {ts} s from a)", worst_t.1, worst_t.0),
    );
    let worst_v = worst(
        b.rows
            .windows(2)
            .filter(|w| w[1][k] == w[0][k] + 1.0)
            .map(|w| (w[0][k], (w[0][v] - (w[1][theta] - w[0][theta])).abs())),
    );
    push(
        "v = Δθ",
        "v",
        worst_v.1 <= PROGRESS_TOL,
        format!(
            "worst |v_k − (θ_(k+1) − θ_k)| {:.3e} mm at k = {} (≤ {PROGRESS_TOL:e}: row k holds v_k)",
            worst_v.1, worst_v.0
        ),
    );
    if let Some(last) = b.rows.last() {
        let inputs = [col("u_x"), col("u_y"), v].iter().map(|&j| last[j].abs()).fold(0.0, f64::max);
        let status_ok = b.status.last().map_or(true, |s| s == super::FINAL_ROW);
        push(
            "final row",
            "u_x, u_y, v, status",
            inputs == 0.0 && status_ok,
            format!(
                "largest input {inputs:e}, status `{}` (the final row applies nothing)",
                b.status.last().map_or("-", String::as_str)
            ),
        );
    }
    let max_abs =
        |tr: &Trajectory, j: usize| tr.rows.iter().map(|r| r[j].abs()).filter(|v| v.is_finite()).fold(0.0, f64::max);
    for j in (0..NCOL).filter(|&j| a.present[j] && b.present[j] && j != k && j != t) {
        let (ma, mb) = (max_abs(a, j), max_abs(b, j));
        if ma > 0.0 {
            let ratio = mb / ma;
            push(
                "scale",
                COLUMNS[j],
                (1.0 / SCALE_FACTOR..=SCALE_FACTOR).contains(&ratio),
                format!("max |·| {mb:.4e} against {ma:.4e}: {ratio:.3}× (units?)"),
            );
        }
    }
    if !a.contraction.is_empty() && !b.contraction.is_empty() {
        let on = |tr: &Trajectory| tr.contraction.iter().any(|c| c != "off" && c != super::FINAL_ROW);
        push("contraction on", "contraction", on(a) == on(b), format!("on in a: {}, in b: {}", on(a), on(b)));
    }
    if let Some(path) = path {
        let max_ec_a = max_abs(a, ec);
        let projections: Vec<(f64, crate::contour::Projection)> =
            b.rows.iter().map(|r| (r[k], crate::contour::project(path, r[x], r[y]))).collect();
        let worst_ec = worst(b.rows.iter().zip(&projections).map(|(r, (kr, p))| (*kr, (p.ec - r[ec]).abs())));
        let worst_off = worst(projections.iter().map(|(kr, p)| (*kr, p.distance)));
        let off_bound = max_ec_a + 1.0;
        push(
            "on the path",
            "x, y",
            worst_off.1 <= off_bound,
            format!(
                "up to {:.4e} mm off the path at k = {} (≤ {off_bound:.4} mm: a's max |ε^c| + 1; units?)",
                worst_off.1, worst_off.0
            ),
        );
        push(
            "ε^c of (3)",
            "ec_true",
            worst_ec.1 <= CONTOUR_TOL,
            format!(
                "worst |ec_true − ε^c(x, y)| {:.3e} mm at k = {} (≤ {CONTOUR_TOL:e}; signed: + right of travel)",
                worst_ec.1, worst_ec.0
            ),
        );
    }
    out
}

/// The largest of (k, e) by e, a NaN counting as the largest; (0, 0) for none.
fn worst(values: impl Iterator<Item = (f64, f64)>) -> (f64, f64) {
    values.fold((0.0, 0.0), |m, e| if e.1 > m.1 || e.1.is_nan() { e } else { m })
}

/// The verdict of `mpcc compare --metrics`: MATCH when no rows are missing, the summary metrics
/// meet their rules and b passes every physics check; else the reasons, each naming what failed.
pub fn metrics_verdict(
    comparison: &super::Comparison,
    metrics: &[super::MetricDiff],
    physics: &[PhysicsCheck],
) -> Result<(), Vec<String>> {
    let mut reasons = Vec::new();
    if comparison.has_gaps() {
        reasons.push(format!("rows missing ({})", comparison.gaps_message()));
    }
    let failed: Vec<&str> = metrics.iter().filter(|m| m.pass == Some(false)).map(|m| m.metric).collect();
    if !failed.is_empty() {
        reasons.push(format!("summary metrics {} outside their rules", failed.join(", ")));
    }
    let broken: Vec<String> =
        physics.iter().filter(|p| !p.pass).map(|p| format!("{} ({})", p.check, p.column)).collect();
    if !broken.is_empty() {
        reasons.push(format!("b fails the physics checks {}", broken.join(", ")));
    }
    if reasons.is_empty() {
        Ok(())
    } else {
        Err(reasons)
    }
}

#[cfg(test)]
mod tests {
    use super::worst;

    #[test]
    fn the_worst_is_the_first_of_the_largest_and_a_nan_counts_as_largest() {
        // the details name the first row where a check is worst: a tie keeps the earlier k
        assert_eq!(worst([(1.0, 2.0), (5.0, 2.0), (3.0, 1.0)].into_iter()), (1.0, 2.0));
        assert_eq!(worst([(1.0, 2.0), (4.0, f64::NAN), (5.0, 3.0)].into_iter()).0, 4.0);
        assert_eq!(worst(std::iter::empty()), (0.0, 0.0));
    }
}
