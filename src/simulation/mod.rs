//! The closed loop around a [`Controller`]: the simulated plant, disturbances, measurement noise,
//! the step log and the metrics of §IV. [`ClosedLoop`] is the one driver every run uses (the
//! commands, the tests, the bench): step it by hand with [`ClosedLoop::advance`], or run it to the
//! end with [`ClosedLoop::run`].
//!
//! ```
//! use mpcc::simulation::{ClosedLoop, Plant, RunOptions};
//! use mpcc::path::Path;
//! use mpcc::{Controller, ControllerSettings, Discretisation, PlantParams};
//! let path = mpcc::path::Line::new([0.0, 0.0], [5.0, 0.0])?;
//! let model = PlantParams::table_ii().model(Discretisation::Zoh);
//! let controller = Controller::new(&path, model.clone(), ControllerSettings::paper(10.0, 10.0, 0.22))?;
//! let plant = Plant::nominal(&model);
//! let start = model.at_rest(&path, path.theta_start());
//! let mut run = ClosedLoop::new(controller, plant, RunOptions::default(), start, path.theta_start())?;
//! while let Some(step) = run.advance() {
//!     if let Some(out) = step.output {
//!         assert!(out.u.amax() <= 1.0); // |i| ≤ 1 A
//!     }
//! }
//! let result = run.finish();
//! assert_eq!(result.status, mpcc::simulation::RunStatus::Completed);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod metrics;
mod noise;
mod settings;

pub use metrics::{summarise, BlockRecord, RunResult, RunStatus, StepRecord, Summary};
pub use settings::{Disturbance, InputDisturbance, MeasurementNoise, Plant, RunOptions, SimulationSettings};

use crate::contour::{contour_errors, project};
use crate::controller::{ContractionOutcome, Controller, ControllerSettings, NonFinite, StepOutput};
use crate::error::{OutOfRange, SetupError};
use crate::model::{Model, Vector};
use crate::path::Path;
use crate::qp::QpStatus;
use crate::warm_start::Procedure1Report;
use noise::Gaussian;

/// One step of a [`ClosedLoop`], as [`ClosedLoop::advance`] reports it.
#[derive(Debug)]
pub struct Step<'s, 'a> {
    /// k.
    pub k: usize,
    /// The plant's state ξ_k at the step (before the input).
    pub xi: &'s Vector,
    /// θ_k.
    pub theta: f64,
    /// The controller's step at k; None on the final row (the path traversed or the cap reached).
    pub output: Option<&'s StepOutput>,
    /// The step's row of the log (None when the log is off).
    pub record: Option<&'s StepRecord>,
    /// The controller after the step (for its last solution, constraint, warm start).
    pub controller: &'s Controller<'a>,
    /// Fraction of the path traversed after the step, in [0, 1].
    pub progress: f64,
}

/// Control Algorithm 1 in closed loop with a plant: the driver of every run.
pub struct ClosedLoop<'a> {
    controller: Controller<'a>,
    plant: Plant,
    options: RunOptions,
    rng: Option<(Gaussian, f64)>,
    xi: Vector,
    xi_k: Vector,
    measured: Vector,
    theta: f64,
    theta_k: f64,
    theta0: f64,
    k: usize,
    procedure1: Procedure1Report,
    log: Vec<StepRecord>,
    blocks: Vec<BlockRecord>,
    recording: bool,
    max_steps: usize,
    status: Option<RunStatus>,
    last_output: bool,
}

impl std::fmt::Debug for ClosedLoop<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClosedLoop")
            .field("k", &self.k)
            .field("theta", &self.theta)
            .field("max_steps", &self.max_steps)
            .field("status", &self.status)
            .field("logged_steps", &self.log.len())
            .field("controller", &self.controller)
            .finish_non_exhaustive()
    }
}

impl<'a> ClosedLoop<'a> {
    /// A closed loop from (ξ_0, θ_0): Algorithm 1 step 1 (Procedure 1) runs here.
    pub fn new(
        mut controller: Controller<'a>,
        plant: Plant,
        options: RunOptions,
        xi0: Vector,
        theta0: f64,
    ) -> Result<Self, SetupError> {
        options.validate()?;
        let nx = controller.model().nx();
        let nu = controller.model().nu();
        if plant.dynamics.nx() != nx || plant.dynamics.nu() != nu {
            return Err(SetupError::Dimension {
                what: "the plant",
                actual: format!("{} states and {} inputs", plant.dynamics.nx(), plant.dynamics.nu()),
                expected: format!("the controller model's {nx} states and {nu} inputs"),
            });
        }
        if xi0.len() != nx {
            return Err(SetupError::Dimension {
                what: "the start state ξ_0",
                actual: format!("{} entries", xi0.len()),
                expected: format!("{nx} entries, one per state of the model"),
            });
        }
        // the log's times are k T_s: one sample period for the plant and the controller
        let (ts, model_ts) = (plant.dynamics.ts(), controller.model().dynamics().ts());
        if ts != model_ts {
            return Err(SetupError::Settings(OutOfRange::new(
                "plant.ts",
                ts,
                format!("the controller model's sample period T_s = {} s", crate::error::show(model_ts)),
            )));
        }
        // a start outside 𝒳 makes every QP infeasible from the first step, which would read as
        // ten solver failures rather than as the setting it is
        if let Some((lo, hi)) = &controller.settings().state_box {
            if let Some(i) = (0..nx).find(|&i| !(lo[i] <= xi0[i] && xi0[i] <= hi[i])) {
                return Err(SetupError::Settings(OutOfRange::new(
                    format!("controller.state_box[{i}]"),
                    crate::error::show_point([lo[i], hi[i]]),
                    format!(
                        "an interval holding the start state: ξ_0[{i}] = {} lies outside 𝒳",
                        crate::error::show(xi0[i])
                    ),
                )));
            }
        }
        if let (Some(d), Some(bd)) = (&options.disturbance, &plant.disturbance_input) {
            if bd.nrows() != nx || bd.ncols() != d.value.len() {
                return Err(SetupError::Settings(OutOfRange::new(
                    "simulation.disturbance",
                    format!("{} values for a {}×{} input", d.value.len(), bd.nrows(), bd.ncols()),
                    "one value per column of the disturbance input",
                )));
            }
        }
        // the step cap: as set, or derived from the path length and v_max (the controller has
        // checked that the path can be traversed within MAX_STEPS)
        let length = controller.path().length();
        let v_max = controller.settings().v_max;
        let mut options = options;
        let max_steps = options.max_steps.unwrap_or_else(|| crate::limits::default_max_steps(length, v_max));
        options.max_steps = Some(max_steps);
        let procedure1 = controller.initialise(&xi0, theta0)?;
        let horizon = controller.settings().horizon;
        let rng = options.noise.map(|n| (Gaussian::new(n.seed), n.std));
        Ok(ClosedLoop {
            controller,
            plant,
            rng,
            xi_k: xi0.clone(),
            measured: xi0.clone(),
            xi: xi0,
            theta: theta0,
            theta_k: theta0,
            theta0,
            k: 0,
            procedure1,
            log: Vec::with_capacity(max_steps.min(100_000) + 1),
            blocks: Vec::with_capacity((max_steps / horizon).min(100_000) + 1),
            max_steps,
            options,
            recording: true,
            status: None,
            last_output: false,
        })
    }

    /// Turns the step log off (no per-step allocation or projection: for timing the controller);
    /// [`ClosedLoop::finish`] then has an empty log and summary counts of zero.
    pub fn without_log(mut self) -> Self {
        self.recording = false;
        self
    }

    /// The controller.
    pub fn controller(&self) -> &Controller<'a> {
        &self.controller
    }

    /// The plant's current state and θ.
    pub fn state(&self) -> (&Vector, f64) {
        (&self.xi, self.theta)
    }

    /// Procedure 1's history.
    pub fn procedure1(&self) -> &Procedure1Report {
        &self.procedure1
    }

    /// k of the next step.
    pub fn k(&self) -> usize {
        self.k
    }

    /// Whether the next [`ClosedLoop::advance`] runs the controller (the run has not ended, the
    /// path is not traversed and the step cap not reached).
    pub fn has_next_step(&self) -> bool {
        self.status.is_none() && self.theta < -self.options.end_tolerance && self.k < self.max_steps
    }

    /// The step cap of this run (as set, or derived from the path length and v_max).
    pub fn max_steps(&self) -> usize {
        self.max_steps
    }

    /// The status once the run has ended.
    pub fn status(&self) -> Option<&RunStatus> {
        self.status.as_ref()
    }

    fn record(&self, k: usize) -> Option<StepRecord> {
        if !self.recording {
            return None;
        }
        let path = self.controller.path();
        let [ix, iy] = self.controller.model().dynamics().position();
        let (x, y, theta) = (self.xi[ix], self.xi[iy], self.theta);
        let e = contour_errors(path, x, y, theta);
        // ε^c of (3) is the distance to the whole path; θ_r is continued from the previous row,
        // so that a crossing or the joint of a closed contour does not make it jump
        let pr = project(path, x, y);
        let theta_r = match self.log.last() {
            Some(prev) => {
                let moved = (x - prev.position[0]).hypot(y - prev.position[1]);
                let window = self.options.lost_threshold + 10.0 * moved;
                let slack = self.options.lost_threshold;
                crate::contour::track_from(path, x, y, pr, prev.theta_r, window, slack).theta_r
            }
            None => pr.theta_r,
        };
        Some(StepRecord {
            k,
            t: k as f64 * self.plant.dynamics.ts(),
            xi: self.xi.iter().copied().collect(),
            theta,
            u: vec![0.0; self.controller.model().nu()],
            v: 0.0,
            ec_hat: e.ec,
            el_hat: e.el,
            ec_true: pr.ec,
            theta_r,
            position: [x, y],
            stepped: false,
            status: QpStatus::Solved,
            iterations: 0,
            fallback: false,
            contraction: ContractionOutcome::Off,
            qcqp_solver: None,
            qp_solver: None,
            solve_time: 0.0,
        })
    }

    /// One pass of the loop: at k, either the final row (the path traversed or the cap reached)
    /// or a controller step, the input applied to the plant and the step logged. None once the
    /// run has ended.
    pub fn advance(&mut self) -> Option<Step<'_, 'a>> {
        if self.status.is_some() {
            return None;
        }
        let k = self.k;
        let rec = self.record(k);
        let done = if self.theta >= -self.options.end_tolerance {
            Some(RunStatus::Completed)
        } else if k == self.max_steps {
            Some(RunStatus::MaxSteps)
        } else {
            None
        };
        if let Some(status) = done {
            self.log.extend(rec);
            self.status = Some(status);
            self.last_output = false;
            self.xi_k.copy_from(&self.xi);
            self.theta_k = self.theta;
            return Some(self.event(k));
        }
        // the controller sees the measured state: positions with noise, if configured
        self.measured.copy_from(&self.xi);
        if let Some((g, std)) = self.rng.as_mut() {
            for &i in &self.controller.model().dynamics().position() {
                self.measured[i] += *std * g.sample();
            }
        }
        let n = self.controller.settings().horizon;
        // ξ has the model's size and θ ∈ [θ_0, −δ) here by construction, so the step's checks pass;
        // were one to fail, the run stops there instead of applying anything
        let out = match self.controller.step(&self.measured, self.theta) {
            Ok(out) => out,
            Err(_) => {
                self.log.extend(rec);
                self.status = Some(RunStatus::Interrupted { k });
                self.last_output = false;
                return Some(self.event(k));
            }
        };
        if let (Some(b), 0) = (out.block, k % n) {
            self.blocks.push(BlockRecord {
                l: b.l,
                k,
                theta: self.theta,
                v_norm: b.v_norm,
                bound: b.bound,
                theta_hat_end: b.theta_hat_end,
            });
        }
        if let Some(mut r) = rec {
            r.u = out.u.iter().copied().collect();
            r.v = out.v;
            r.stepped = true;
            r.status = out.status;
            r.iterations = out.iterations;
            r.fallback = out.fallback;
            r.contraction = out.contraction;
            r.qcqp_solver = out.qcqp_solver;
            r.qp_solver = Some(out.qp_solver);
            r.solve_time = out.solve_time;
            self.log.push(r);
        }
        let non_finite = out.non_finite;
        self.last_output = true;
        self.xi_k.copy_from(&self.xi);
        self.theta_k = self.theta;
        if let Some(location) = non_finite {
            self.status = Some(RunStatus::NonFinite { location, k });
            return Some(self.event(k));
        }
        if self.controller.consecutive_failures() >= self.controller.settings().max_consecutive_failures {
            self.status = Some(RunStatus::SolverFailures { k });
            return Some(self.event(k));
        }
        // the plant: ξ_{k+1} = A ξ_k + B u_k (+ B_d d), θ_{k+1} = θ_k + v_k
        let out = self.controller.last_output();
        self.plant.dynamics.step_into(&self.xi_k, &out.u, &mut self.xi);
        if let (Some(d), Some(bd)) =
            (self.options.disturbance.as_ref().filter(|d| k >= d.start), &self.plant.disturbance_input)
        {
            for (c, value) in d.value.iter().enumerate() {
                for r in 0..bd.nrows() {
                    self.xi[r] += bd[(r, c)] * value;
                }
            }
        }
        self.theta += out.v;
        if !self.xi.iter().all(|v| v.is_finite()) || !self.theta.is_finite() {
            self.status = Some(RunStatus::NonFinite { location: NonFinite::PlantState, k });
        }
        self.k += 1;
        Some(self.event(k))
    }

    fn event(&self, k: usize) -> Step<'_, 'a> {
        let progress = if self.status == Some(RunStatus::Completed) {
            1.0 // θ ≥ −δ: the path is traversed, though θ may stop δ short of 0
        } else {
            ((self.theta - self.theta0) / (-self.theta0).max(1e-12)).clamp(0.0, 1.0)
        };
        Step {
            k,
            xi: &self.xi_k,
            theta: self.theta_k,
            output: None,
            record: self.log.last().filter(|r| r.k == k),
            controller: &self.controller,
            progress,
        }
        .with_output(self.last_output)
    }

    /// Runs to the end and returns the result.
    pub fn run(mut self) -> RunResult {
        while self.advance().is_some() {}
        self.finish()
    }

    /// Runs to the end, calling `observe` after every step (for progress bars: the run itself is
    /// unchanged).
    pub fn run_observed(mut self, observe: &mut dyn FnMut(&Step<'_, 'a>)) -> RunResult {
        while let Some(step) = self.advance() {
            observe(&step);
        }
        self.finish()
    }

    /// The result: the whole run once [`ClosedLoop::advance`] has returned None or
    /// [`ClosedLoop::has_next_step`] is false (the final row is recorded here if it was not yet),
    /// else the run so far with [`RunStatus::Interrupted`].
    pub fn finish(mut self) -> RunResult {
        // the final row (path traversed or step cap) needs no controller step: record it
        if self.status.is_none() && !self.has_next_step() {
            self.advance();
        }
        let status = self.status.clone().unwrap_or(RunStatus::Interrupted { k: self.k });
        let summary = summarise(
            self.controller.path(),
            &self.log,
            self.plant.dynamics.ts(),
            &status,
            self.options.lost_threshold,
        );
        RunResult { log: self.log, procedure1: self.procedure1, summary, status, blocks: self.blocks }
    }
}

impl<'s, 'a> Step<'s, 'a> {
    fn with_output(mut self, has: bool) -> Self {
        if has {
            self.output = Some(self.controller.last_output());
        }
        self
    }
}

/// The initial condition of §IV's runs: at rest at the path start, θ_0 = θs.
pub fn rest_at_start(path: &dyn Path, model: &Model) -> (Vector, f64) {
    let theta0 = path.theta_start();
    (model.at_rest(path, theta0), theta0)
}

/// Runs Control Algorithm 1 on the XY table of `sim` from rest at the path start until θ_k ≥ −δ,
/// the step cap, or a stop.
pub fn simulate(
    path: &dyn Path,
    sim: &SimulationSettings,
    settings: &ControllerSettings,
) -> Result<RunResult, SetupError> {
    sim.validate()?;
    let (xi0, theta0) = rest_at_start(path, &sim.plant.model(sim.plant_discretisation));
    simulate_from(path, sim, settings, xi0, theta0)
}

/// [`simulate`] from a given initial state (ξ_0, θ_0).
pub fn simulate_from(
    path: &dyn Path,
    sim: &SimulationSettings,
    settings: &ControllerSettings,
    xi0: Vector,
    theta0: f64,
) -> Result<RunResult, SetupError> {
    Ok(closed_loop(path, sim, settings, xi0, theta0)?.run())
}

/// The [`ClosedLoop`] of the XY table simulation `sim` from (ξ_0, θ_0).
pub fn closed_loop<'a>(
    path: &'a dyn Path,
    sim: &SimulationSettings,
    settings: &ControllerSettings,
    xi0: Vector,
    theta0: f64,
) -> Result<ClosedLoop<'a>, SetupError> {
    sim.validate()?;
    let controller = Controller::new(path, sim.controller_model(), settings.clone())?;
    ClosedLoop::new(controller, sim.plant_model(), sim.options(), xi0, theta0)
}
