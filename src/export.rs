//! The QP (14) of one step of a closed loop, as data for any QP solver (`mpcc export-qp`, the JSON
//! format of spec/config.md).
//!
//! ```
//! use mpcc::simulation::{ClosedLoop, Plant, RunOptions};
//! use mpcc::path::Path;
//! use mpcc::{Controller, ControllerSettings, Discretisation, PlantParams};
//! let path = mpcc::path::Line::new([0.0, 0.0], [20.0, 10.0])?;
//! let model = PlantParams::table_ii().model(Discretisation::Zoh);
//! let controller = Controller::new(&path, model.clone(), ControllerSettings::paper(10.0, 10.0, 0.22))?;
//! let run = ClosedLoop::new(controller, Plant::nominal(&model), RunOptions::default(), model.at_rest(&path, path.theta_start()), path.theta_start())?;
//! let export = mpcc::export::qp_at_step(run, 3)?;
//! assert_eq!(export.qp.q.len(), 50 * 12); // N stages of [u (2), v, ξ (8), θ]
//! assert!(export.solution.status.is_usable());
//! let json = mpcc::export::to_json(&export, "example");
//! assert_eq!(json["step"], 3);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::qp::{ClarabelBackend, Cone, MpcProblem, QpBackend, QpSolution, SparseQp, Triplets};
use crate::simulation::ClosedLoop;
use thiserror::Error;

/// A step that the closed loop does not reach.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("invalid `--step` = {step}: the closed loop ends at k = {last} ({status}); must be <= {last}")]
pub struct StepBeyondRun {
    /// The step asked for.
    pub step: usize,
    /// The last step at which the controller ran a QP.
    pub last: usize,
    /// How the run ended.
    pub status: String,
}

/// The QP of one step with Clarabel's solution.
#[derive(Debug, Clone)]
pub struct QpExport {
    /// k.
    pub step: usize,
    /// The staged data of (14).
    pub problem: MpcProblem,
    /// Its sparse conic form.
    pub qp: SparseQp,
    /// Clarabel's solution.
    pub solution: QpSolution,
}

/// Runs `run` to step `step` and returns that step's QP (14) (linearised about the warm start the
/// controller holds there) with Clarabel's solution; an error if the run ends first.
pub fn qp_at_step(mut run: ClosedLoop<'_>, step: usize) -> Result<QpExport, StepBeyondRun> {
    let beyond = |run: &ClosedLoop<'_>| StepBeyondRun {
        step,
        last: run.k().saturating_sub(1),
        status: run.status().map_or("completed or capped".to_string(), |s| s.to_string()),
    };
    for _ in 0..step {
        if !run.has_next_step() {
            return Err(beyond(&run));
        }
        run.advance();
    }
    if !run.has_next_step() {
        return Err(beyond(&run));
    }
    let (xi, theta) = run.state();
    let c = run.controller();
    // a state the loop goes on from is finite, of the model's size and on the path
    let problem = c.problem(xi, theta, c.warm_start()).map_err(|e| StepBeyondRun {
        step,
        last: run.k().saturating_sub(1),
        status: e.to_string(),
    })?;
    let qp = problem.to_sparse();
    let solution = ClarabelBackend::new(c.settings().solver).solve(&problem);
    Ok(QpExport { step, problem, qp, solution })
}

fn triplets(t: &Triplets) -> serde_json::Value {
    serde_json::json!({
        "rows": t.rows, "cols": t.cols,
        "i": t.entries.iter().map(|e| e.0).collect::<Vec<_>>(),
        "j": t.entries.iter().map(|e| e.1).collect::<Vec<_>>(),
        "v": t.entries.iter().map(|e| e.2).collect::<Vec<_>>(),
    })
}

/// The JSON document of spec/config.md ("export-qp JSON"); `config` names the source.
pub fn to_json(e: &QpExport, config: &str) -> serde_json::Value {
    let cones: Vec<serde_json::Value> =
        e.qp.cones
            .iter()
            .map(|c| match c {
                Cone::Zero(n) => serde_json::json!({"zero": n}),
                Cone::Nonneg(n) => serde_json::json!({"nonneg": n}),
                Cone::Soc(n) => serde_json::json!({"soc": n}),
            })
            .collect();
    let (nx, nu) = (e.problem.model.nx(), e.problem.model.nu());
    serde_json::json!({
        "format": "mpcc qp 1: minimise 1/2 x'Px + q'x + constant s.t. Ax + s = b, s in cones (in row order); P upper triangle, triplets summed",
        "config": config,
        "step": e.step,
        "variables": format!("stage i = 0..N-1: [u_i ({nu}), v_i, xi_{{i+1}} ({nx}), theta_{{i+1}}]"),
        "P": triplets(&e.qp.p), "q": e.qp.q, "constant": e.qp.constant, "A": triplets(&e.qp.a), "b": e.qp.b, "cones": cones,
        "solution": { "status": e.solution.status.to_string(), "x": e.solution.x, "z": e.solution.z, "objective": e.solution.objective },
    })
}
