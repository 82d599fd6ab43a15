//! What a closed loop simulates: the plant, disturbances and measurement noise, when the run
//! stops, and the XY-table scenarios of §IV and spec/robustness.md.

use crate::error::{require_finite, require_nonnegative, require_positive, OutOfRange};
use crate::model::xy_table::{Discretisation, PlantParams};
use crate::model::{LinearModel, Matrix, Model};
use serde::{Deserialize, Serialize};

/// The simulated plant: a linear model (1), possibly other than the controller's, and the input
/// matrix of a disturbance.
#[derive(Debug, Clone, PartialEq)]
pub struct Plant {
    /// The plant's own (1).
    pub dynamics: LinearModel,
    /// Columns by which a disturbance enters the state (n × n_d), if any.
    pub disturbance_input: Option<Matrix>,
}

impl Plant {
    /// The nominal plant: the controller's model itself, no disturbance input.
    pub fn nominal(model: &Model) -> Self {
        Plant { dynamics: model.dynamics().clone(), disturbance_input: None }
    }
}

/// A step disturbance on the plant from step `start` on: ξ_{k+1} += B_d d.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InputDisturbance {
    /// First step at which it acts.
    pub start: usize,
    /// d (one entry per column of the plant's disturbance input).
    pub value: Vec<f64>,
}

/// Zero-mean Gaussian noise on the measured positions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasurementNoise {
    /// Standard deviation, mm.
    pub std: f64,
    /// Seed of the generator (xorshift64* with Box–Muller), so runs repeat exactly.
    pub seed: u64,
}

/// How a closed loop runs and when it stops.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOptions {
    /// δ: the path counts as traversed at the first k with θ_k ≥ −δ (mm).
    pub end_tolerance: f64,
    /// Step cap; reaching it ends the run with [`RunStatus::MaxSteps`](super::RunStatus::MaxSteps).
    /// None: [`crate::limits::default_max_steps`] of the path length and v_max.
    pub max_steps: Option<usize>,
    /// |θ_k − θ_r| above which the path counts as lost (mm).
    pub lost_threshold: f64,
    /// A disturbance (not known to the controller).
    pub disturbance: Option<InputDisturbance>,
    /// Measurement noise on x, y (the plant itself is not perturbed).
    pub noise: Option<MeasurementNoise>,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions { end_tolerance: 1e-3, max_steps: None, lost_threshold: 1.0, disturbance: None, noise: None }
    }
}

impl RunOptions {
    /// δ and the lost threshold positive, at least one step, noise σ ≥ 0, finite disturbance.
    pub fn validate(&self) -> Result<(), OutOfRange> {
        require_positive("simulation.end_tolerance", self.end_tolerance)?;
        require_positive("simulation.lost_threshold", self.lost_threshold)?;
        if let Some(n) = self.max_steps.filter(|&n| n == 0 || n > crate::limits::MAX_STEPS) {
            return Err(OutOfRange::new("simulation.max_steps", n, format!("in [1, {}]", crate::limits::MAX_STEPS)));
        }
        if let Some(d) = &self.disturbance {
            for (i, t) in d.value.iter().enumerate() {
                require_finite(&format!("simulation.disturbance[{i}]"), *t)?;
            }
        }
        if let Some(n) = &self.noise {
            require_nonnegative("simulation.noise.std", n.std)?;
        }
        Ok(())
    }
}

/// A step disturbance torque on the XY table's loads from step `start` on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Disturbance {
    /// First step at which the torque acts.
    pub start: usize,
    /// Torque on the x and y loads, N m.
    pub torque: [f64; 2],
}

/// A simulation of the XY table of §IV: the controller's model and the plant, each from Table II
/// parameters and a discretisation, and how the run goes (spec/robustness.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSettings {
    /// The controller's model parameters (Table II).
    pub model: PlantParams,
    /// The controller's discretisation.
    pub model_discretisation: Discretisation,
    /// The simulated plant's parameters (equal to `model` unless studying mismatch).
    pub plant: PlantParams,
    /// The simulated plant's discretisation.
    pub plant_discretisation: Discretisation,
    /// δ: the path counts as traversed at the first k with θ_k ≥ −δ (mm).
    pub end_tolerance: f64,
    /// Step cap; None derives it from the path length and v_max (see [`RunOptions::max_steps`]).
    #[serde(default)]
    pub max_steps: Option<usize>,
    /// |θ_k − θ_r| above which the path counts as lost (mm).
    pub lost_threshold: f64,
    /// A step disturbance torque on the loads (not known to the controller).
    #[serde(default)]
    pub disturbance: Option<Disturbance>,
    /// Gaussian measurement noise on the measured x, y (the plant itself is not perturbed).
    #[serde(default)]
    pub noise: Option<MeasurementNoise>,
}

impl SimulationSettings {
    /// Nominal simulation: plant = model = Table II with the given discretisation.
    pub fn nominal(method: Discretisation) -> Self {
        SimulationSettings {
            model: PlantParams::table_ii(),
            model_discretisation: method,
            plant: PlantParams::table_ii(),
            plant_discretisation: method,
            end_tolerance: 1e-3,
            max_steps: None,
            lost_threshold: 1.0,
            disturbance: None,
            noise: None,
        }
    }

    /// Valid Table II parameters for both and valid run options.
    pub fn validate(&self) -> Result<(), OutOfRange> {
        self.model.validate()?;
        self.plant.validate()?;
        self.options().validate()
    }

    /// The controller's model.
    pub fn controller_model(&self) -> Model {
        self.model.model(self.model_discretisation)
    }

    /// The simulated plant, with the load torques as its disturbance input.
    pub fn plant_model(&self) -> Plant {
        Plant {
            dynamics: self.plant.discrete(self.plant_discretisation),
            disturbance_input: Some(self.plant.disturbance_input(self.plant_discretisation)),
        }
    }

    /// The run options.
    pub fn options(&self) -> RunOptions {
        RunOptions {
            end_tolerance: self.end_tolerance,
            max_steps: self.max_steps,
            lost_threshold: self.lost_threshold,
            disturbance: self.disturbance.map(|d| InputDisturbance { start: d.start, value: d.torque.to_vec() }),
            noise: self.noise,
        }
    }
}
