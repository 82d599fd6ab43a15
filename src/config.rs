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
    /// An arc-length quintic spline through waypoints (ref. \[9\]).
    Spline {
        /// Waypoints, mm.
        waypoints: Vec<[f64; 2]>,
        /// Re-fit options.
        #[serde(default)]
        options: SplineOptions,
    },
    /// The same, with the waypoints read from a CSV file of `x,y` rows (mm; `#` comments and
    /// one header line `x,y` allowed), relative to the configuration file's folder.
    SplineFile {
        /// The CSV file.
        file: String,
        /// Re-fit options.
        #[serde(default)]
        options: SplineOptions,
    },
}

/// Reads `x,y` waypoints from CSV text; errors name the file, line and column.
pub fn read_waypoints(text: &str, file: &str) -> Result<Vec<[f64; 2]>, ConfigError> {
    let mut pts = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') || (pts.is_empty() && l.replace(' ', "") == "x,y") {
            continue;
        }
        let cells: Vec<&str> = l.split(',').collect();
        if cells.len() != 2 {
            return Err(ConfigError::File {
                file: file.into(),
                message: format!("line {}, column 1: expected `x,y`, found {} fields", i + 1, cells.len()),
            });
        }
        let mut xy = [0.0; 2];
        let mut col = 1;
        for (j, c) in cells.iter().enumerate() {
            xy[j] = c.trim().parse::<f64>().map_err(|_| ConfigError::File {
                file: file.into(),
                message: format!("line {}, column {col}: `{}` is not a number", i + 1, c.trim()),
            })?;
            col += c.len() + 1;
        }
        pts.push(xy);
    }
    if pts.is_empty() {
        return Err(ConfigError::File { file: file.into(), message: "no waypoints: empty file".into() });
    }
    Ok(pts)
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
            PathConfig::SplineFile { file, options } => {
                let text = std::fs::read_to_string(file)
                    .map_err(|e| ConfigError::File { file: file.clone(), message: e.to_string() })?;
                Box::new(QuinticSpline::through(&read_waypoints(&text, file)?, *options)?)
            }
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

    /// Reads and parses a TOML file; a `spline_file` path is taken relative to its folder.
    pub fn read(path: &std::path::Path) -> Result<Self, ConfigError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| ConfigError::File { file: name.clone(), message: e.to_string() })?;
        let mut c = Self::from_toml(&text, &name)?;
        if let (PathConfig::SplineFile { file, .. }, Some(dir)) = (&mut c.path, path.parent()) {
            *file = dir.join(&*file).display().to_string();
        }
        Ok(c)
    }

    /// The header of the trajectory file `mpcc simulate` writes for this configuration, read from
    /// the file `name` (spec/golden-format.md).
    pub fn golden_header(&self, name: &str) -> std::collections::BTreeMap<String, String> {
        let mut header = std::collections::BTreeMap::new();
        header.insert("crate".to_string(), format!("mpcc {}", env!("CARGO_PKG_VERSION")));
        header.insert("config".to_string(), name.to_string());
        header.insert("discretisation".to_string(), self.discretisation.to_string());
        header.insert("controller".to_string(), serde_json::to_string(&self.controller).unwrap_or_default());
        header
    }

    /// The nominal simulation of this configuration.
    pub fn simulation(&self) -> SimulationSettings {
        SimulationSettings { model: self.plant, plant: self.plant, ..SimulationSettings::nominal(self.discretisation) }
    }
}
