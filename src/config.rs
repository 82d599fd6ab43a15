//! TOML run configurations: plant, path, controller and simulation settings, with unknown fields
//! rejected and every value validated.

use crate::closed_loop::{ControllerSettings, SimulationSettings};
use crate::error::ConfigError;
use crate::path::{Arc, Line, Path, QuinticSpline, SplineOptions};
use crate::plant::{Discretisation, PlantParams};
use serde::{Deserialize, Serialize};

/// The path of a configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PathConfig {
    /// The Table III reference contour (`reference::REFERENCE_WAYPOINTS`).
    Reference,
    /// A straight segment.
    Line {
        /// Start point, mm.
        start: [f64; 2],
        /// End point, mm.
        end: [f64; 2],
    },
    /// A circular arc.
    Arc {
        /// Centre, mm.
        centre: [f64; 2],
        /// Radius, mm.
        radius: f64,
        /// Angle of the start point seen from the centre, rad.
        start_angle: f64,
        /// Signed sweep, rad (positive counter-clockwise).
        sweep: f64,
    },
    /// An arc-length quintic spline through waypoints (ref. [9]).
    Spline {
        /// Waypoints, mm.
        waypoints: Vec<[f64; 2]>,
        /// Re-fit options.
        #[serde(default)]
        options: SplineOptions,
    },
}

impl PathConfig {
    /// Builds the path.
    pub fn build(&self) -> Result<Box<dyn Path>, ConfigError> {
        Ok(match self {
            PathConfig::Reference => Box::new(crate::reference::reference_path()),
            PathConfig::Line { start, end } => Box::new(Line::new(*start, *end)?),
            PathConfig::Arc { centre, radius, start_angle, sweep } => {
                Box::new(Arc::new(*centre, *radius, *start_angle, *sweep)?)
            }
            PathConfig::Spline { waypoints, options } => Box::new(QuinticSpline::through(waypoints, *options)?),
        })
    }
}

/// A complete run configuration (spec/config.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// Table II parameters (default: Table II).
    #[serde(default)]
    pub plant: PlantParams,
    /// Discretisation of model and plant (default: zoh).
    #[serde(default)]
    pub discretisation: Discretisation,
    /// The path.
    pub path: PathConfig,
    /// The controller.
    pub controller: ControllerSettings,
}

impl RunConfig {
    /// Parses TOML text; `file` names the source in errors (toml reports line and column).
    pub fn from_toml(text: &str, file: &str) -> Result<Self, ConfigError> {
        let c: RunConfig = toml::from_str(text)
            .map_err(|e| ConfigError::File { file: file.into(), message: e.to_string().trim().replace('\n', " ") })?;
        c.plant.validate()?;
        c.controller.validate()?;
        Ok(c)
    }

    /// Reads and parses a TOML file.
    pub fn read(path: &std::path::Path) -> Result<Self, ConfigError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| ConfigError::File { file: name.clone(), message: e.to_string() })?;
        Self::from_toml(&text, &name)
    }

    /// The nominal simulation of this configuration.
    pub fn simulation(&self) -> SimulationSettings {
        SimulationSettings { model: self.plant, plant: self.plant, ..SimulationSettings::nominal(self.discretisation) }
    }
}
