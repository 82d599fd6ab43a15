//! Choosing the stability parameters (spec/s3b-stability.md, "Choosing the parameters"): the
//! (α, α̃) window where Theorem 1 applies and (20) can be met at the start, and a setting inside
//! it with margins on both sides.
//!
//! λ1, λ2 of Lemma 1 depend on P, p, G, N and v_max but not on α or α̃, so Theorem 1 is the
//! quadrant α < 1 − λ1, α̃ > λ2. At the start, V_0 = p|θs|, and (19) asks the first block for the
//! drop V_0 − rhs(V_0): α̃ itself while α̃ < V_0 (the start outside B_α̃), (1 − α) V_0 once
//! α̃ ≥ V_0. Progress alone cannot drop V by more than D = p·min(N v_max, |θs|) (the necessary
//! condition), and from rest the bounds (10) allow the drop V_0 − V_min, V_min the least V_N of
//! the exact start check. So the window has two parts: A, α ∈ (0, 1 − λ1) and α̃ ∈ (λ2, V_0 − V_min]
//! (α̃ < V_0); B, α ∈ [V_min / V_0, 1 − λ1) and α̃ ≥ max(V_0, λ2) (the start inside B_α̃).

use super::assumption3::RunCertificate;
use crate::contraction::ContractionSettings;
use crate::controller::ControllerSettings;
use crate::error::{OutOfRange, SetupError};
use crate::model::Model;
use crate::path::Path;
use serde::{Deserialize, Serialize};

/// One part of the admissible window: α in `alpha`, α̃ in `alpha_tilde` (ends as stated).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Window {
    /// "A" (α̃ < V_0, the start outside B_α̃) or "B" (α̃ ≥ V_0, the start inside it).
    pub part: String,
    /// α from (inclusive for B, exclusive for A) to 1 − λ1 (exclusive).
    pub alpha: (f64, f64),
    /// α̃ from (exclusive: λ2) to (inclusive; +inf for B).
    pub alpha_tilde: (f64, f64),
}

impl Window {
    /// Whether (α, α̃) lies in this part (with its ends as documented).
    pub fn contains(&self, alpha: f64, alpha_tilde: f64) -> bool {
        let a_lo_ok = if self.part == "B" { alpha >= self.alpha.0 } else { alpha > self.alpha.0 };
        a_lo_ok && alpha < self.alpha.1 && alpha_tilde > self.alpha_tilde.0 && alpha_tilde <= self.alpha_tilde.1
    }
}

/// A setting inside the window and how far it is from each edge.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Suggestion {
    /// α.
    pub alpha: f64,
    /// α̃.
    pub alpha_tilde: f64,
    /// The window part it is in.
    pub part: String,
    /// How it was chosen.
    pub rule: String,
    /// α's distance to the lower and the upper end of its range.
    pub alpha_margins: (f64, f64),
    /// α̃ over the lower end, and the upper end over α̃ (ratios; +inf without an upper end).
    pub alpha_tilde_ratios: (f64, f64),
}

/// The closed-loop side of the window at the suggested α (`mpcc design --simulate`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClosedLoopSearch {
    /// The largest α̃ in window A at which every block's QCQP stayed feasible and (19) held at
    /// every block end, found by bisection between λ2 and the start's upper end.
    pub largest_alpha_tilde: Option<f64>,
    /// (α̃, the run passed) for every run of the bisection, in order.
    pub runs: Vec<(f64, bool)>,
    /// The suggestion's own run.
    pub suggestion_run: RunCertificate,
}

/// One scale s of P = s·P₀ (`mpcc design --p-scale LO,HI`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScalePoint {
    /// s.
    pub scale: f64,
    /// λ1 at s (∝ √s).
    pub lambda1: f64,
    /// λ2 at s (∝ √s).
    pub lambda2: f64,
    /// Window A's α̃ range at s, None when it is empty.
    pub alpha_tilde: Option<(f64, f64)>,
}

/// `mpcc design`'s report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DesignReport {
    /// N.
    pub horizon: usize,
    /// v_max, mm per sample.
    pub v_max: f64,
    /// G of Assumption 4.
    pub g: f64,
    /// λ1 of Lemma 1.
    pub lambda1: f64,
    /// λ2 of Lemma 1.
    pub lambda2: f64,
    /// p_min of (32) at the configured α: the least p for which condition 1 holds.
    pub p_min: f64,
    /// V_0 = p|θs|.
    pub v_start: f64,
    /// D = p·min(N v_max, |θs|): the necessary condition's largest drop over the first block.
    pub drop_available: f64,
    /// V_min: the least V_N over the first block from rest under (10) (the exact start check),
    /// None if its SOCP did not solve.
    pub least_v: Option<f64>,
    /// The window's parts (empty when there is none).
    pub windows: Vec<Window>,
    /// Why the window is empty, when it is.
    pub closed_by: Option<String>,
    /// The configured (α, α̃) and whether it lies in the window.
    pub configured: (f64, f64, bool),
    /// A setting inside the window.
    pub suggestion: Option<Suggestion>,
    /// Whether `audit` (with the exact start check) passes the suggestion.
    pub suggestion_audit_pass: Option<bool>,
    /// The closed-loop search, with `--simulate`.
    pub closed_loop: Option<ClosedLoopSearch>,
    /// The window over P's scale, with `--p-scale`.
    pub scale_scan: Vec<ScalePoint>,
}

/// The window and a suggestion for `settings` (which must carry a contraction constraint: its P
/// and p are kept, its α and α̃ are what is designed) on `model` and `path`.
pub fn design(model: &Model, path: &dyn Path, settings: &ControllerSettings) -> Result<DesignReport, SetupError> {
    let c = settings.contraction.as_ref().ok_or_else(|| {
        OutOfRange::new("controller.contraction", "missing", "a [controller.contraction] section with P and p")
    })?;
    // the audit validates (N, v_max against the path, P against n) and computes every input of
    // the window: G, Lemma 1, the necessary condition and the exact start check
    let audit = super::audit_controller(model, path, settings)?;
    let (n, v_max) = (settings.horizon, settings.v_max);
    let (g, l) = (audit.assumption4.g, audit.theorem1.lemma1);
    let necessary = &audit.assumption3.necessary;
    let (v0, d) = (necessary.v_start, necessary.drop_available);
    let least_v = audit.assumption3.at_start.as_ref().filter(|s| s.status.is_usable()).map(|s| s.least_v);
    let (windows, closed_by) = windows_of(l.lambda1, l.lambda2, v0, d, least_v);
    let p_min = audit.theorem1.p_min_for_alpha;
    let configured = (c.alpha, c.alpha_tilde, windows.iter().any(|w| w.contains(c.alpha, c.alpha_tilde)));
    let suggestion = windows.first().map(suggest);
    let suggestion_audit_pass = match &suggestion {
        Some(s) => Some(super::audit_controller(model, path, &with_alpha(settings, s.alpha, s.alpha_tilde))?.pass),
        None => None,
    };
    Ok(DesignReport {
        horizon: n,
        v_max,
        g,
        lambda1: l.lambda1,
        lambda2: l.lambda2,
        p_min,
        v_start: v0,
        drop_available: d,
        least_v,
        windows,
        closed_by,
        configured,
        suggestion,
        suggestion_audit_pass,
        closed_loop: None,
        scale_scan: Vec::new(),
    })
}

/// The largest drop of V over the first block: from rest under (10) (V_0 − V_min) where the
/// exact start check solved, at most the necessary condition's D.
pub fn start_drop(v_start: f64, drop_available: f64, least_v: Option<f64>) -> f64 {
    least_v.map_or(drop_available, |v| (v_start - v).min(drop_available))
}

/// The window's parts from λ1, λ2, V_0, D and V_min (the module's derivation), or why it is empty.
pub fn windows_of(
    lambda1: f64,
    lambda2: f64,
    v_start: f64,
    drop_available: f64,
    least_v: Option<f64>,
) -> (Vec<Window>, Option<String>) {
    let alpha_max = 1.0 - lambda1;
    if alpha_max.is_nan() || alpha_max <= 0.0 || !lambda2.is_finite() {
        return (
            Vec::new(),
            Some(format!(
                "Theorem 1's condition 1 admits no α: λ1 = {} >= 1 (a smaller P, a larger p, or a shorter N v_max)",
                crate::error::show(lambda1)
            )),
        );
    }
    let drop = start_drop(v_start, drop_available, least_v);
    let mut parts = Vec::new();
    let mut reasons = Vec::new();
    let a_top = drop.min(v_start);
    if a_top > lambda2 {
        parts.push(Window { part: "A".into(), alpha: (0.0, alpha_max), alpha_tilde: (lambda2, a_top) });
    } else {
        reasons.push(format!(
            "Theorem 1 needs α̃ > λ2 = {} but the first block can drop V by at most {} (Assumption 3{})",
            crate::error::show(lambda2),
            crate::error::show(drop),
            if least_v.is_some() { ", the exact start check" } else { "'s necessary condition" }
        ));
    }
    // part B: the start inside B_α̃, (19) then asks (1 − α) V_0 ≤ drop
    let b_alpha = 1.0 - drop / v_start;
    if b_alpha < alpha_max {
        parts.push(Window {
            part: "B".into(),
            alpha: (b_alpha.max(0.0), alpha_max),
            alpha_tilde: (lambda2.max(v_start * (1.0 - 1e-12)), f64::INFINITY),
        });
    } else {
        reasons.push(format!(
            "with the start inside B_α̃, (19) needs α >= {} but condition 1 needs α < 1 − λ1 = {}",
            crate::error::show(b_alpha),
            crate::error::show(alpha_max)
        ));
    }
    let closed = parts.is_empty().then(|| reasons.join("; "));
    (parts, closed)
}

/// The middle of α's range, and for α̃ the geometric mean of its ends (equal ratios to both), or
/// twice the lower end of an open range.
fn suggest(w: &Window) -> Suggestion {
    let alpha = 0.5 * (w.alpha.0 + w.alpha.1);
    let (lo, hi) = w.alpha_tilde;
    let (alpha_tilde, rule) = if hi.is_finite() && lo > 0.0 {
        ((lo * hi).sqrt(), "α the middle of its range; α̃ the geometric mean of its ends (equal ratios to both)")
    } else if hi.is_finite() {
        (0.5 * hi, "α the middle of its range; α̃ half its upper end (λ2 = 0)")
    } else {
        (2.0 * lo.max(f64::MIN_POSITIVE), "α the middle of its range; α̃ twice its lower end (no upper end)")
    };
    Suggestion {
        alpha,
        alpha_tilde,
        part: w.part.clone(),
        rule: rule.into(),
        alpha_margins: (alpha - w.alpha.0, w.alpha.1 - alpha),
        alpha_tilde_ratios: (if lo > 0.0 { alpha_tilde / lo } else { f64::INFINITY }, hi / alpha_tilde),
    }
}

/// `settings` with (α, α̃) replaced.
pub fn with_alpha(settings: &ControllerSettings, alpha: f64, alpha_tilde: f64) -> ControllerSettings {
    let mut s = settings.clone();
    if let Some(c) = &mut s.contraction {
        c.alpha = alpha;
        c.alpha_tilde = alpha_tilde;
    }
    s
}

impl DesignReport {
    /// [`start_drop`] of this report: window A's upper end when it is open.
    pub fn start_drop(&self) -> f64 {
        start_drop(self.v_start, self.drop_available, self.least_v)
    }

    /// The closed-loop side (`--simulate`): bisects window A's α̃ at the suggested α for the
    /// largest value whose run keeps every QCQP feasible and (19) at every block end
    /// (`iterations` steps after the top), moves the suggestion to the geometric mean of λ2 and
    /// that value when it is below window A's top (so that the margin holds on the closed loop's
    /// side too), audits it again and runs it. `certify` runs the closed loop with the given
    /// contraction settings and certifies it ([`super::assumption3::run_certificate`]); `audit`
    /// says whether [`super::audit_controller`] passes them.
    pub fn with_closed_loop<E>(
        mut self,
        iterations: usize,
        certify: &mut dyn FnMut(&ContractionSettings) -> Result<RunCertificate, E>,
        audit: &mut dyn FnMut(&ContractionSettings) -> Result<bool, E>,
        base: &ContractionSettings,
    ) -> Result<Self, E> {
        let Some(mut s) = self.suggestion.clone() else { return Ok(self) };
        let at = |alpha_tilde: f64| ContractionSettings { alpha: s.alpha, alpha_tilde, ..base.clone() };
        let mut runs = Vec::new();
        let mut largest = None;
        if let Some(a) = self.windows.iter().find(|w| w.part == "A") {
            let (mut lo, mut hi) = a.alpha_tilde;
            let top = certify(&at(hi))?.pass;
            runs.push((hi, top));
            if top {
                largest = Some(hi);
            } else {
                for _ in 0..iterations {
                    let mid = if lo > 0.0 { (lo * hi).sqrt() } else { 0.5 * hi };
                    let pass = certify(&at(mid))?.pass;
                    runs.push((mid, pass));
                    if pass {
                        lo = mid;
                        largest = Some(mid);
                    } else {
                        hi = mid;
                    }
                }
            }
            if let Some(x) = largest.filter(|&x| x < a.alpha_tilde.1 && s.part == "A") {
                let lower = a.alpha_tilde.0;
                s.alpha_tilde = if lower > 0.0 { (lower * x).sqrt() } else { 0.5 * x };
                s.rule = "α the middle of its range; α̃ the geometric mean of λ2 and the largest α̃ whose closed loop keeps every block feasible".into();
                s.alpha_tilde_ratios =
                    (if lower > 0.0 { s.alpha_tilde / lower } else { f64::INFINITY }, x / s.alpha_tilde);
                self.suggestion_audit_pass = Some(audit(&at(s.alpha_tilde))?);
            }
        }
        let suggestion_run = certify(&at(s.alpha_tilde))?;
        self.suggestion = Some(s);
        self.closed_loop = Some(ClosedLoopSearch { largest_alpha_tilde: largest, runs, suggestion_run });
        Ok(self)
    }

    /// The window over P = s·P₀ for `scales`: λ1 and λ2 grow with √s, V_0 and D do not depend on
    /// P, and the upper end is the necessary condition's D (the exact start check depends on P
    /// and is made for P₀ only).
    pub fn with_scale_scan(mut self, scales: &[f64]) -> Self {
        self.scale_scan = scales
            .iter()
            .map(|&s| {
                let (l1, l2) = (self.lambda1 * s.sqrt(), self.lambda2 * s.sqrt());
                let (w, _) = windows_of(l1, l2, self.v_start, self.drop_available, None);
                let a = w.iter().find(|w| w.part == "A").map(|w| w.alpha_tilde);
                ScalePoint { scale: s, lambda1: l1, lambda2: l2, alpha_tilde: a }
            })
            .collect();
        self
    }
}
