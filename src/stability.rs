//! Lemma 1's bounds and Theorem 1's conditions (with Remarks 3-5), and the audit built on them.

use crate::contraction::{hess_xi_d, ContractionSettings};
use crate::path::Path;
use crate::plant::PlantParams;
use serde::{Deserialize, Serialize};

/// G of Assumption 4: max over θ of ‖½∇²ξ_d(θ)‖ (Euclidean), including the η_d components.
///
/// Estimated by sampling every piece between breakpoints at `per_piece` points and at both ends
/// (the splines are piecewise polynomial, so this converges from below as `per_piece` grows;
/// the tests check it against the exact value for lines and arcs and against a finer sampling).
pub fn g_assumption4(plant: &PlantParams, path: &dyn Path, per_piece: usize) -> f64 {
    let bps = path.breakpoints();
    let mut g: f64 = 0.0;
    for w in bps.windows(2) {
        for j in 0..=per_piece {
            let th = w[0] + (w[1] - w[0]) * j as f64 / per_piece as f64;
            g = g.max(0.5 * hess_xi_d(plant, path, th).norm());
        }
    }
    g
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

    /// (25) before the last step of the proof: √σmax G N v_max min{N v_max, |θ_{lN}|}.
    pub fn bound_25(&self, c: &ContractionSettings, horizon: usize, v_max: f64, theta_ln: f64) -> f64 {
        let nv = horizon as f64 * v_max;
        c.sigma_max().sqrt() * self.g * nv * nv.min(theta_ln.abs())
    }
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
    /// Remark 5: the smallest p for which some α ∈ (0, 1) satisfies (32) with the chosen α:
    /// p > √σmax G N v_max / (1 − α).
    pub p_min_for_alpha: f64,
    /// True when conditions 1 and 2 hold.
    pub stable: bool,
}

/// Checks Theorem 1's conditions 1)-2) (equivalently (32) and (28)).
pub fn theorem1(g: f64, horizon: usize, v_max: f64, c: &ContractionSettings) -> Theorem1Report {
    let l = lemma1(g, horizon, v_max, c);
    let condition1 = less("Theorem 1, condition 1 / (32)", "alpha + lambda1 < 1", c.alpha + l.lambda1, 1.0);
    let condition1_as_printed =
        less("Theorem 1, condition 1 as printed", "alpha - lambda1 < 1", c.alpha - l.lambda1, 1.0);
    let condition2 = greater("Theorem 1, condition 2 / (28)", "alpha_tilde > lambda2", c.alpha_tilde, l.lambda2);
    let remark3 = less("Remark 3", "lambda1 < 1", l.lambda1, 1.0);
    let p_min = c.sigma_max().sqrt() * g * horizon as f64 * v_max / (1.0 - c.alpha);
    let stable = condition1.pass && condition2.pass && c.alpha > 0.0;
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
