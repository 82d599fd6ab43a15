//! Lemma 1's bounds and Theorem 1's conditions (with Remarks 3-5), Assumption 3 as far as it can
//! be checked ([`assumption3`]), and the audit built on them.

pub mod assumption3;
pub mod design;

pub use assumption3::{
    necessary_at_start, run_certificate, start_check, Assumption3Report, BlockCheck, NecessaryCondition,
    RunCertificate, StartCheck,
};

use crate::contraction::ContractionSettings;
use crate::controller::ControllerSettings;
use crate::error::{OutOfRange, SetupError};
use crate::limits::MAX_HORIZON;
use crate::model::Model;
use crate::path::Path;
use serde::{Deserialize, Serialize};

/// G of Assumption 4: an upper bound of sup over θ of ‖½∇²ξ_d(θ)‖ (Euclidean), including the η_d
/// components, so that Theorem 1's conditions evaluated with it are sufficient.
///
/// It is ½ of the model's [`Equilibrium::second_derivative_bound`]: for η_d linear in the position
/// (ξ_d = M (x_d, y_d), the XY table), ‖∇²ξ_d‖² = ∇²pᵀ (MᵀM) ∇²p and the bound is the path's
/// ([`Path::second_derivative_bound`]): exact for lines and arcs, certified per polynomial piece
/// for splines, and `f64::INFINITY` for a path or ξ_d that cannot be bounded (then Theorem 1
/// fails, never passes by default).
///
/// [`Equilibrium::second_derivative_bound`]: crate::model::Equilibrium::second_derivative_bound
pub fn g_assumption4(model: &Model, path: &dyn Path) -> f64 {
    let b = model.equilibrium().second_derivative_bound(path);
    if b.is_nan() {
        f64::INFINITY
    } else {
        0.5 * b
    }
}

/// λ1, λ2 of Lemma 1 (22), (25).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Lemma1Bounds {
    /// G of Assumption 4.
    pub g: f64,
    /// λ1 = (1/p) √σmax{P} G N v_max.
    pub lambda1: f64,
    /// λ2 = √σmax{P} G N² v_max².
    pub lambda2: f64,
}

/// Lemma 1: λ1 and λ2 for horizon N, v_max (mm per sample), P, p and G.
pub fn lemma1(g: f64, horizon: usize, v_max: f64, c: &ContractionSettings) -> Lemma1Bounds {
    let s = c.sigma_max().sqrt();
    let nv = horizon as f64 * v_max;
    Lemma1Bounds { g, lambda1: s * g * nv / c.p, lambda2: s * g * nv * nv }
}

impl Lemma1Bounds {
    /// The right-hand side of (22): min{λ1 ‖ξ̃_{lN}, θ_{lN}‖_V, λ2}.
    pub fn bound(&self, v_ln: f64) -> f64 {
        (self.lambda1 * v_ln).min(self.lambda2)
    }

    /// (25): √σmax G N v_max min{N v_max, |θ_{lN}|}, the bound before the proof's last step; it
    /// is at most [`Lemma1Bounds::bound`] (since p|θ_{lN}| ≤ ‖ξ̃_{lN}, θ_{lN}‖_V) and tighter when
    /// ξ̃_{lN} ≠ 0.
    pub fn bound_25(&self, c: &ContractionSettings, horizon: usize, v_max: f64, theta_ln: f64) -> f64 {
        let nv = horizon as f64 * v_max;
        c.sigma_max().sqrt() * self.g * nv * nv.min(theta_ln.abs())
    }
}

/// (24): the bound N v_max min{N v_max, |θ_{lN}|} on |θ_{(l+1)N} − θ̂*_{(l+1)N,lN}|², which holds
/// because both θ's lie in [θ_{lN}, min(θ_{lN} + N v_max, 0)] (v ∈ [0, v_max], θ ≤ 0).
pub fn theta_deviation_bound_24(horizon: usize, v_max: f64, theta_ln: f64) -> f64 {
    let nv = horizon as f64 * v_max;
    nv * nv.min(theta_ln.abs())
}

/// One checked condition: value, bound, margin (positive when it holds) and the verdict.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Check {
    /// Which item of the paper.
    pub name: String,
    /// The inequality, in words.
    pub statement: String,
    /// Left-hand side.
    pub value: f64,
    /// Right-hand side.
    pub bound: f64,
    /// bound − value for `<` conditions (value − bound for `>`): positive when it holds.
    pub margin: f64,
    /// True when it holds.
    pub pass: bool,
}

fn less(name: &str, statement: &str, value: f64, bound: f64) -> Check {
    Check { name: name.into(), statement: statement.into(), value, bound, margin: bound - value, pass: value < bound }
}

fn greater(name: &str, statement: &str, value: f64, bound: f64) -> Check {
    Check { name: name.into(), statement: statement.into(), value, bound, margin: value - bound, pass: value > bound }
}

/// Theorem 1 for given (N, v_max, P, p, α, α̃) and G.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Theorem1Report {
    /// λ1, λ2.
    pub lemma1: Lemma1Bounds,
    /// Condition 1 in the corrected form α + λ1 < 1, i.e. (32) (errata E4).
    pub condition1: Check,
    /// Condition 1 as printed, α − λ1 < 1 (kept for comparison; holds for every α < 1).
    pub condition1_as_printed: Check,
    /// Condition 2: α̃ > λ2, i.e. (28).
    pub condition2: Check,
    /// Remark 3's necessary condition λ1 < 1.
    pub remark3: Check,
    /// The largest admissible α: 1 − λ1.
    pub alpha_max: f64,
    /// The smallest admissible α̃: λ2 (strict).
    pub alpha_tilde_min: f64,
    /// From (32): the smallest p for which the chosen α satisfies α + λ1 < 1,
    /// p > √σmax G N v_max / (1 − α) (Remark 5 advises a large p; this says how large).
    pub p_min_for_alpha: f64,
    /// True when conditions 1 and 2 hold.
    pub stable: bool,
}

/// Checks Theorem 1's conditions 1)-2) (equivalently (32) and (28)); `stable` also needs a finite G
/// (Assumption 4).
pub fn theorem1(g: f64, horizon: usize, v_max: f64, c: &ContractionSettings) -> Theorem1Report {
    let l = lemma1(g, horizon, v_max, c);
    let condition1 = less("Theorem 1, condition 1 / (32)", "alpha + lambda1 < 1", c.alpha + l.lambda1, 1.0);
    let condition1_as_printed =
        less("Theorem 1, condition 1 as printed", "alpha - lambda1 < 1", c.alpha - l.lambda1, 1.0);
    let condition2 = greater("Theorem 1, condition 2 / (28)", "alpha_tilde > lambda2", c.alpha_tilde, l.lambda2);
    let remark3 = less("Remark 3", "lambda1 < 1", l.lambda1, 1.0);
    let p_min = c.sigma_max().sqrt() * g * horizon as f64 * v_max / (1.0 - c.alpha);
    let stable = condition1.pass && condition2.pass && c.alpha > 0.0 && g.is_finite();
    Theorem1Report {
        lemma1: l,
        condition1,
        condition1_as_printed,
        condition2,
        remark3,
        alpha_max: 1.0 - l.lambda1,
        alpha_tilde_min: l.lambda2,
        p_min_for_alpha: p_min,
        stable,
    }
}

/// What (α, α̃) implies about G v_max and G v_max² through Theorem 1 (for N, P, p):
/// G v_max < (1 − α) p / (√σmax N) and G v_max² < α̃ / (√σmax N²).
pub fn implied_path_limits(horizon: usize, c: &ContractionSettings) -> (f64, f64) {
    let s = c.sigma_max().sqrt();
    let n = horizon as f64;
    ((1.0 - c.alpha) * c.p / (s * n), c.alpha_tilde / (s * n * n))
}

/// Assumption 1 as checked by the audit: ξ_d(0) is an equilibrium of the model (1) with u = 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Assumption1Check {
    /// ‖A ξ_d(0) − ξ_d(0)‖.
    pub equilibrium_residual: f64,
    /// The residual is at most 1e-9 (1 + ‖ξ_d(0)‖): rounding of one step of (1).
    pub pass: bool,
}

/// Assumption 4 as checked by the audit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Assumption4Check {
    /// The certified G of [`g_assumption4`] (JSON `null` when unbounded).
    pub g: f64,
    /// G is finite: ξ_d is C² with bounded second derivative.
    pub pass: bool,
}

/// The audit of one configuration: Assumptions 1, 3 and 4, Lemma 1 and Theorem 1 (`mpcc audit`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AuditReport {
    /// N.
    pub horizon: usize,
    /// v_max, mm per sample.
    pub v_max: f64,
    /// P, p, α, α̃.
    pub contraction: ContractionSettings,
    /// σmax{P}.
    pub sigma_max: f64,
    /// Assumption 1.
    pub assumption1: Assumption1Check,
    /// Assumption 3: the necessary condition at the start, and where checked, the start state
    /// exactly and a closed-loop run.
    pub assumption3: Assumption3Report,
    /// Assumption 4.
    pub assumption4: Assumption4Check,
    /// Lemma 1 and Theorem 1.
    pub theorem1: Theorem1Report,
    /// For a path fitted to arc length (a spline), how well it is: Theorem 1 reads v as path speed
    /// in mm per sample, which holds only as far as ‖dP/dθ‖ = 1. Reported, not part of `pass`.
    #[serde(default)]
    pub path_fit: Option<crate::path::SplineReport>,
    /// Theorem 1's conditions and every assumption checked hold.
    pub pass: bool,
    /// What `pass` covers, in one sentence: which conditions hold or fail, and what was not checked.
    pub verdict: String,
}

impl AuditReport {
    /// Adds the certificate of a closed-loop run of the audited configuration (its model, path
    /// and horizon): (19) at every block end and the blocks whose QCQP (20) was proven infeasible.
    pub fn with_run(mut self, run: &crate::simulation::RunResult, model: &Model, path: &dyn Path) -> Self {
        let cert = assumption3::run_certificate(run, model, path, &self.contraction, self.horizon);
        self.assumption3.along_run = Some(cert);
        self.conclude();
        self
    }

    fn conclude(&mut self) {
        let a3 = &self.assumption3;
        self.pass = self.assumption1.pass && self.assumption4.pass && self.theorem1.stable && a3.pass();
        let holds = |p: bool| if p { "holds" } else { "FAILS" };
        let mut parts = vec![format!(
            "Theorem 1's conditions {}; Assumption 1 {}, Assumption 4 {}",
            if self.theorem1.stable { "hold" } else { "FAIL" },
            holds(self.assumption1.pass),
            holds(self.assumption4.pass)
        )];
        let mut a3_parts = vec![format!("the necessary condition at the start {}", holds(a3.necessary.pass))];
        match &a3.at_start {
            Some(s) => {
                a3_parts.push(format!("(20) at the start {}", if s.pass { "is feasible" } else { "is INFEASIBLE" }))
            }
            None => a3_parts.push("the start state not checked exactly".to_string()),
        }
        match &a3.along_run {
            Some(r) if r.pass => a3_parts.push(format!("(19) holds at all {} block ends of the run", r.blocks.len())),
            Some(r) => a3_parts.push(format!(
                "along the run (19) FAILS at {} of {} block ends and (20) was infeasible on {} steps",
                r.violated.len(),
                r.blocks.len(),
                r.infeasible_steps
            )),
            None => a3_parts.push("not checked along a run".to_string()),
        }
        parts.push(format!("Assumption 3: {}", a3_parts.join(", ")));
        self.verdict = format!("{}: {}", if self.pass { "PASS" } else { "FAIL" }, parts.join("; "));
    }
}

/// Checks the audit's inputs against the model and the path: N in [1, MAX_HORIZON],
/// 0 < v_max ≤ the path length, and P, p, α, α̃ by [`ContractionSettings::validate`] (P of the
/// model's state size, symmetric positive definite).
fn validate_audit(
    model: &Model,
    path: &dyn Path,
    horizon: usize,
    v_max: f64,
    contraction: &ContractionSettings,
) -> Result<(), SetupError> {
    if horizon == 0 || horizon > MAX_HORIZON {
        return Err(OutOfRange::new("controller.horizon", horizon, format!("in [1, {MAX_HORIZON}]")).into());
    }
    crate::error::require_positive("controller.v_max", v_max)?;
    let length = path.length();
    if v_max > length {
        return Err(OutOfRange::new(
            "controller.v_max",
            v_max,
            format!("at most the path length {} mm per sample", crate::error::show(length)),
        )
        .into());
    }
    contraction.validate(model.nx())?;
    Ok(())
}

/// Audits Theorem 1 for the controller's `model`, `path`, horizon N, v_max and the contraction
/// parameters, with Assumption 3's necessary condition at the start. The inputs are validated
/// first (an `Err` names the field); [`audit_controller`] adds the exact check of (20) at the
/// start, which needs the input bounds.
///
/// ```
/// use mpcc::{stability, ContractionSettings, Discretisation, PlantParams};
/// let path = mpcc::reference::reference_path();
/// let model = PlantParams::table_ii().model(Discretisation::Zoh);
/// let v_max = mpcc::reference::REFERENCE_V_MAX;
/// let report = stability::audit(&model, &path, 50, v_max, &ContractionSettings::paper())?;
/// assert!(report.pass); // §IV's parameters satisfy Theorem 1 on the reference contour
/// assert!((report.assumption4.g - 0.9215).abs() < 1e-4); // spec/s3b-stability.md
/// // a P of the wrong size is an error, not a verdict
/// let p6 = ContractionSettings::paper().with_p_diag(&[1e-5; 6]);
/// assert!(stability::audit(&model, &path, 50, v_max, &p6).is_err());
/// # Ok::<(), mpcc::error::SetupError>(())
/// ```
pub fn audit(
    model: &Model,
    path: &dyn Path,
    horizon: usize,
    v_max: f64,
    contraction: &ContractionSettings,
) -> Result<AuditReport, SetupError> {
    validate_audit(model, path, horizon, v_max, contraction)?;
    let xd0 = model.at_rest(path, 0.0);
    let residual = model.equilibrium_residual(path);
    let assumption1 = Assumption1Check { equilibrium_residual: residual, pass: residual <= 1e-9 * (1.0 + xd0.norm()) };
    let g = g_assumption4(model, path);
    let assumption4 = Assumption4Check { g, pass: g.is_finite() };
    let theorem1 = theorem1(g, horizon, v_max, contraction);
    let necessary = assumption3::necessary_at_start(path.theta_start(), horizon, v_max, contraction);
    let mut report = AuditReport {
        horizon,
        v_max,
        contraction: contraction.clone(),
        sigma_max: contraction.sigma_max(),
        assumption1,
        assumption3: Assumption3Report { necessary, at_start: None, along_run: None },
        assumption4,
        theorem1,
        path_fit: path.fit_report().cloned(),
        pass: false,
        verdict: String::new(),
    };
    report.conclude();
    Ok(report)
}

/// [`audit`] of a controller's settings (their contraction constraint, which must be on), with
/// the exact check of (20) at the start state under the settings' bounds (10).
pub fn audit_controller(
    model: &Model,
    path: &dyn Path,
    settings: &ControllerSettings,
) -> Result<AuditReport, SetupError> {
    let contraction = settings.contraction.as_ref().ok_or_else(|| {
        OutOfRange::new("controller.contraction", "missing", "a contraction constraint: nothing to audit")
    })?;
    settings.validate(model.nx(), model.nu())?;
    let mut report = audit(model, path, settings.horizon, settings.v_max, contraction)?;
    report.assumption3.at_start = assumption3::start_check(model, path, settings);
    report.conclude();
    Ok(report)
}
