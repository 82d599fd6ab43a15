//! TOML run configurations: plant, path, controller and simulation settings, with unknown fields
//! rejected and every value validated.
//!
//! ```
//! use mpcc::config::RunConfig;
//! let text = r#"
//! [path]
//! kind = "line"
//! start = [0.0, 0.0]
//! end = [10.0, 5.0]
//! [controller]
//! horizon = 20
//! u_max = 1.0
//! v_max = 0.2
//! [controller.weights]
//! q_c = 10.0
//! q_l = 1000.0
//! q_theta = 10.0
//! r = [[5.0, 0.0, 0.0], [0.0, 5.0, 0.0], [0.0, 0.0, 2000.0]]
//! "#;
//! let cfg = RunConfig::from_toml(text, "inline.toml")?;
//! assert_eq!(cfg.controller.horizon, 20);
//! let bad = text.replace("horizon = 20", "horizon = 0");
//! assert!(RunConfig::from_toml(&bad, "inline.toml").unwrap_err().to_string().contains("controller.horizon"));
//! # Ok::<(), mpcc::error::ConfigError>(())
//! ```

use crate::controller::{Controller, ControllerSettings};
use crate::error::{ConfigError, FormatError, ModelError};
use crate::model::xy_table::{Discretisation, PlantParams};
use crate::model::{LinearEquilibrium, LinearModel, Matrix, Model};
use crate::path::{Path, QuinticSpline, SplineOptions};
use crate::simulation::{ClosedLoop, Plant, RunOptions, SimulationSettings};
use serde::{Deserialize, Serialize};

/// The path of a configuration: `kind` names it. A line or an arc is a [`crate::path::Segment`],
/// written with its fields; the derived (de)serialisers (`remote = "Self"`) handle the other kinds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PathConfig {
    /// The Table III reference contour (`reference::REFERENCE_CONTOUR`).
    Reference,
    /// An arc-length quintic spline through waypoints (ref. \[9\]).
    Spline {
        /// Waypoints, mm.
        waypoints: Vec<[f64; 2]>,
        /// Re-fit options.
        #[serde(default)]
        options: SplineOptions,
    },
    /// A contour of lines and arcs, sampled every `spacing` mm or less and interpolated by the
    /// spline ([`crate::path::sample_segments`]).
    Segments {
        /// The segments in order, each starting where the previous one ends.
        segments: Vec<crate::path::Segment>,
        /// Largest step between samples, mm.
        spacing: f64,
        /// Re-fit options.
        #[serde(default)]
        options: SplineOptions,
    },
    /// The same as `spline`, with the waypoints read from a CSV file of `x,y` rows (mm; `#` comments and
    /// one header line `x,y` allowed), relative to the configuration file's folder.
    SplineFile {
        /// The CSV file.
        file: String,
        /// Re-fit options.
        #[serde(default)]
        options: SplineOptions,
    },
    /// One line or arc (`kind = "line"` or `"arc"`, the fields of [`crate::path::Segment`]).
    #[serde(skip)]
    Segment(crate::path::Segment),
}

/// Every `kind` of [`PathConfig`].
const PATH_KINDS: [&str; 6] = ["reference", "line", "arc", "spline", "segments", "spline_file"];

impl Serialize for PathConfig {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            PathConfig::Segment(segment) => segment.serialize(serializer),
            other => PathConfig::serialize(other, serializer),
        }
    }
}

impl<'de> Deserialize<'de> for PathConfig {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let table = toml::Table::deserialize(deserializer)?;
        let kind = match table.get("kind") {
            None => return Err(D::Error::missing_field("kind")),
            Some(toml::Value::String(k)) => k.clone(),
            Some(other) => {
                return Err(D::Error::custom(format!("`kind` must be a string, found {}", other.type_str())))
            }
        };
        let value = toml::Value::Table(table);
        match kind.as_str() {
            "line" | "arc" => crate::path::Segment::deserialize(value).map(PathConfig::Segment),
            k if PATH_KINDS.contains(&k) => PathConfig::deserialize(value),
            k => return Err(D::Error::unknown_variant(k, &PATH_KINDS)),
        }
        .map_err(D::Error::custom)
    }
}

/// Reads `x,y` waypoints from CSV text; errors name the file, line and column (counted on the
/// line as written, 1-based, in characters). A UTF-8 byte-order mark is skipped.
pub fn read_waypoints(text: &str, file: &str) -> Result<Vec<[f64; 2]>, FormatError> {
    Ok(read_waypoints_with_lines(text, file)?.0)
}

/// [`read_waypoints`] with the line number of each waypoint.
fn read_waypoints_with_lines(text: &str, file: &str) -> Result<(Vec<[f64; 2]>, Vec<usize>), FormatError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut pts = Vec::new();
    let mut lines = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') || (pts.is_empty() && l.replace(' ', "") == "x,y") {
            continue;
        }
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != 2 {
            return Err(FormatError::new(
                file,
                format!("line {}, column 1: expected `x,y`, found {} fields", i + 1, cells.len()),
            ));
        }
        let mut xy = [0.0; 2];
        let mut start = 0; // character offset of the cell in the line
        for (j, c) in cells.iter().enumerate() {
            let lead = c.chars().take_while(|ch| ch.is_whitespace()).count();
            let col = start + lead + 1;
            xy[j] = c.trim().parse::<f64>().map_err(|_| {
                FormatError::new(file, format!("line {}, column {col}: `{}` is not a number", i + 1, c.trim()))
            })?;
            start += c.chars().count() + 1;
        }
        pts.push(xy);
        lines.push(i + 1);
    }
    if pts.is_empty() {
        return Err(FormatError::new(file, "no waypoints: empty file"));
    }
    Ok((pts, lines))
}

/// A path error about `path.waypoints[i]` (or `[i..=j]`) restated at the CSV file's line.
fn at_line(e: crate::error::PathError, file: &str, lines: &[usize]) -> ConfigError {
    let crate::error::PathError::Parameter(o) = &e;
    let index = o
        .field
        .strip_prefix("path.waypoints[")
        .and_then(|r| r.split(|c: char| !c.is_ascii_digit()).next().and_then(|d| d.parse::<usize>().ok()));
    match index.and_then(|i| lines.get(i).map(|l| (i, l))) {
        Some((i, line)) => FormatError::new(file, format!("line {line} (waypoint {i}): {e}")).into(),
        None => e.into(),
    }
}

impl PathConfig {
    /// A one-line description for trajectory headers.
    pub fn describe(&self) -> String {
        match self {
            PathConfig::Reference => crate::reference::REFERENCE_PATH_NAME.to_string(),
            PathConfig::Segment(crate::path::Segment::Line { start, end }) => format!("line {start:?} to {end:?}"),
            PathConfig::Segment(crate::path::Segment::Arc { centre, radius, start_angle, sweep }) => {
                format!("arc about {centre:?}, radius {radius:?}, from {start_angle:?} rad, sweep {sweep:?} rad")
            }
            PathConfig::Spline { waypoints, .. } => format!("spline through {} waypoints", waypoints.len()),
            PathConfig::Segments { segments, spacing, .. } => {
                format!("spline through {} segments sampled every {spacing:?} mm", segments.len())
            }
            PathConfig::SplineFile { file, .. } => format!("spline through the waypoints of {file}"),
        }
    }

    /// Builds the path.
    pub fn build(&self) -> Result<Box<dyn Path>, ConfigError> {
        Ok(match self {
            PathConfig::Reference => Box::new(crate::reference::reference_path()),
            PathConfig::Segment(segment) => segment.build()?,
            PathConfig::Spline { waypoints, options } => Box::new(QuinticSpline::through(waypoints, *options)?),
            PathConfig::Segments { segments, spacing, options } => {
                Box::new(QuinticSpline::through(&crate::path::sample_segments(segments, *spacing)?, *options)?)
            }
            PathConfig::SplineFile { file, options } => {
                let text = crate::io::read_text(std::path::Path::new(file), crate::io::MAX_CONFIG_BYTES)?;
                let (pts, lines) = read_waypoints_with_lines(&text, file)?;
                Box::new(QuinticSpline::through(&pts, *options).map_err(|e| at_line(e, file, &lines))?)
            }
        })
    }
}

/// `line` cut to `limit` characters, with a note of how many there were.
fn cut_line(line: &str, limit: usize) -> String {
    let n = line.chars().count();
    if n <= limit {
        return line.to_string();
    }
    format!("{}… ({n} characters)", line.chars().take(limit).collect::<String>())
}

/// The first key or array element of `input` that `read` (the configuration written back) does
/// not have: (its field path, what is extra).
fn unread(input: &toml::Value, read: &toml::Value, at: &str) -> Option<(String, String)> {
    let name = |k: &str| if at.is_empty() { k.to_string() } else { format!("{at}.{k}") };
    match (input, read) {
        (toml::Value::Table(i), toml::Value::Table(r)) => i.iter().find_map(|(k, v)| match r.get(k) {
            Some(rv) => unread(v, rv, &name(k)),
            None => Some((name(k), "a key that nothing reads".to_string())),
        }),
        (toml::Value::Array(i), toml::Value::Array(r)) if i.len() > r.len() => {
            Some((at.to_string(), format!("{} entries, of which {} are read", i.len(), r.len())))
        }
        (toml::Value::Array(i), toml::Value::Array(r)) => {
            i.iter().zip(r).enumerate().find_map(|(j, (iv, rv))| unread(iv, rv, &format!("{at}[{j}]")))
        }
        _ => None,
    }
}

/// A linear model (1) of one's own instead of the XY table (spec/config.md, `[model]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// A, n rows of n.
    pub a: Vec<Vec<f64>>,
    /// B, n rows of n_u.
    pub b: Vec<Vec<f64>>,
    /// The rows of ξ that hold x and y.
    pub position: [usize; 2],
    /// ξ_d = M (x_d, y_d): M as n rows of 2 (default: at rest, x_d and y_d in the position rows and
    /// 0 elsewhere).
    #[serde(default)]
    pub equilibrium: Option<Vec<Vec<f64>>>,
    /// The sample period T_s, s (for the log's time column).
    pub ts: f64,
}

/// The first point of `[path]` (`start`, `end`, `centre`, a waypoint, or one of a segment's) that
/// is not two numbers.
fn misshapen_point(config: &toml::Table) -> Option<crate::error::OutOfRange> {
    let is_point = |v: &toml::Value| {
        v.as_array().is_some_and(|a| a.len() == 2 && a.iter().all(|x| x.is_float() || x.is_integer()))
    };
    let bad = |field: String, v: &toml::Value| {
        let shown = match v.as_array() {
            Some(a) if a.len() == 1 => "1 entry".to_string(),
            Some(a) => format!("{} entries", a.len()),
            None => v.type_str().to_string(),
        };
        crate::error::OutOfRange::new(field, shown, "a point [x, y] of two numbers (mm)")
    };
    let points_of = |table: &toml::Table, prefix: &str| {
        for key in ["start", "end", "centre"] {
            if let Some(v) = table.get(key).filter(|v| !is_point(v)) {
                return Some(bad(format!("{prefix}.{key}"), v));
            }
        }
        None
    };
    let path = config.get("path")?.as_table()?;
    if let Some(e) = points_of(path, "path") {
        return Some(e);
    }
    if let Some(w) = path.get("waypoints").and_then(toml::Value::as_array) {
        if let Some((i, v)) = w.iter().enumerate().find(|(_, v)| !is_point(v)) {
            return Some(bad(format!("path.waypoints[{i}]"), v));
        }
    }
    let segments = path.get("segments").and_then(toml::Value::as_array)?;
    segments.iter().enumerate().find_map(|(i, s)| points_of(s.as_table()?, &format!("path.segments[{i}]")))
}

fn matrix(name: &'static str, rows: &[Vec<f64>]) -> Result<Matrix, ModelError> {
    let (r, c) = (rows.len(), rows.first().map_or(0, Vec::len));
    if let Some(row) = rows.iter().position(|row| row.len() != c) {
        return Err(ModelError::Ragged { matrix: name, row, len: rows[row].len(), first: c });
    }
    Ok(Matrix::from_fn(r, c, |i, j| rows[i][j]))
}

impl ModelConfig {
    /// The model.
    pub fn model(&self) -> Result<Model, ModelError> {
        let dynamics = LinearModel::new(matrix("A", &self.a)?, matrix("B", &self.b)?, self.position, self.ts)?;
        let eq = match &self.equilibrium {
            Some(m) => LinearEquilibrium::new(&dynamics, matrix("equilibrium", m)?)?,
            None => LinearEquilibrium::at_rest(&dynamics),
        };
        Model::new(dynamics, eq)
    }
}

/// How a configured run goes (spec/config.md, `[simulation]`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSection {
    /// Step cap (default: ten times path length / v_max, plus 1000; at most
    /// [`crate::limits::MAX_STEPS`]).
    #[serde(default)]
    pub max_steps: Option<usize>,
}

/// A complete run configuration (spec/config.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// Table II parameters of the XY table (default: Table II); not allowed with `model`.
    #[serde(default)]
    pub plant: Option<PlantParams>,
    /// Discretisation of the XY table's model and plant (default: zoh).
    #[serde(default)]
    pub discretisation: Discretisation,
    /// A linear model of one's own instead of the XY table.
    #[serde(default)]
    pub model: Option<ModelConfig>,
    /// The path.
    pub path: PathConfig,
    /// The controller.
    pub controller: ControllerSettings,
    /// The run.
    #[serde(default)]
    pub simulation: RunSection,
}

impl RunConfig {
    /// Parses TOML text; `file` names the source in errors (toml reports line and column).
    pub fn from_toml(text: &str, file: &str) -> Result<Self, ConfigError> {
        // toml echoes the offending line before the reason: each line is cut, so a long line
        // cannot push the reason out of the message
        let c: RunConfig = match toml::from_str(text) {
            Ok(c) => c,
            Err(e) => {
                // `[path]` is read through its `kind` tag, which loses the position of an error
                // inside it: a point of the wrong length is then reported at the table's header
                if let Some(point) = text.parse::<toml::Table>().ok().and_then(|t| misshapen_point(&t)) {
                    return Err(point.into());
                }
                let lines: Vec<String> = e.to_string().trim().lines().map(|l| cut_line(l, 160)).collect();
                return Err(FormatError::new(file, lines.join(" ")).into());
            }
        };
        c.check_everything_was_read(text, file)?;
        c.validate()?;
        Ok(c)
    }

    /// serde drops what it does not read in some shapes (a third element of a pair, a key beside
    /// a unit variant's `kind`), so the configuration is written back and every key and array of
    /// the input must be in it, with the same length; and `discretisation` is refused beside
    /// `[model]`, which it would not affect.
    fn check_everything_was_read(&self, text: &str, file: &str) -> Result<(), ConfigError> {
        let input: toml::Table = text.parse().map_err(|e: toml::de::Error| FormatError::new(file, e.to_string()))?;
        if self.model.is_some() && input.contains_key("discretisation") {
            return Err(crate::error::OutOfRange::new(
                "discretisation",
                "given with [model]",
                "absent: a [model] is already discrete (its A, B and ts), so the setting would be ignored",
            )
            .into());
        }
        let read = toml::Table::try_from(self).map_err(|e| FormatError::new(file, e.to_string()))?;
        unread(&toml::Value::Table(input), &toml::Value::Table(read), "").map_or(Ok(()), |(field, what)| {
            Err(crate::error::OutOfRange::new(field, what, "not in the format (spec/config.md)").into())
        })
    }

    /// Every rule of spec/robustness.md's input validation that the configuration alone decides:
    /// the model (or Table II), the controller against the model's sizes, the step cap. The path is
    /// checked when it is built ([`PathConfig::build`]), and the rules that need both when the
    /// controller is made.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.model.is_some() && self.plant.is_some() {
            return Err(crate::error::OutOfRange::new(
                "plant",
                "given with [model]",
                "either [plant] (the XY table) or [model]",
            )
            .into());
        }
        self.table().validate()?;
        let m = self.controller_model()?;
        self.controller.validate(m.nx(), m.nu())?;
        if let Some(n) = self.simulation.max_steps.filter(|&n| n == 0 || n > crate::limits::MAX_STEPS) {
            return Err(crate::error::OutOfRange::new(
                "simulation.max_steps",
                n,
                format!("in [1, {}]", crate::limits::MAX_STEPS),
            )
            .into());
        }
        Ok(())
    }

    /// Reads and parses a TOML file; a `spline_file` path is taken relative to its folder.
    pub fn read(path: &std::path::Path) -> Result<Self, ConfigError> {
        let name = path.display().to_string();
        let text = crate::io::read_text(path, crate::io::MAX_CONFIG_BYTES)?;
        let mut c = Self::from_toml(&text, &name)?;
        if let (PathConfig::SplineFile { file, .. }, Some(dir)) = (&mut c.path, path.parent()) {
            *file = dir.join(&*file).display().to_string();
        }
        Ok(c)
    }

    /// The files this configuration reads besides itself: a `spline_file`'s waypoints (resolved as
    /// [`RunConfig::read`] resolves it). A command that writes files checks them against these.
    pub fn input_files(&self) -> Vec<std::path::PathBuf> {
        match &self.path {
            PathConfig::SplineFile { file, .. } => vec![file.into()],
            _ => Vec::new(),
        }
    }

    /// The XY table's parameters (Table II unless given).
    pub fn table(&self) -> PlantParams {
        self.plant.unwrap_or_default()
    }

    /// The controller's model: `[model]`, or the XY table discretised as configured.
    pub fn controller_model(&self) -> Result<Model, ModelError> {
        match &self.model {
            Some(m) => m.model(),
            None => Ok(self.table().model(self.discretisation)),
        }
    }

    /// The sample period, s.
    pub fn ts(&self) -> f64 {
        self.model.as_ref().map_or(self.table().ts, |m| m.ts)
    }

    /// The nominal XY-table simulation of this configuration (None with a `[model]` of one's own).
    pub fn simulation(&self) -> Option<SimulationSettings> {
        self.model.is_none().then(|| SimulationSettings {
            model: self.table(),
            plant: self.table(),
            max_steps: self.simulation.max_steps,
            ..SimulationSettings::nominal(self.discretisation)
        })
    }

    /// The nominal closed loop of this configuration on `path` (plant = model), from rest at the
    /// path's start.
    pub fn closed_loop<'a>(&self, path: &'a dyn Path) -> Result<ClosedLoop<'a>, ConfigError> {
        let model = self.controller_model()?;
        let (xi0, theta0) = crate::simulation::rest_at_start(path, &model);
        let (plant, options) = match self.simulation() {
            Some(sim) => (sim.plant_model(), sim.options()),
            None => {
                (Plant::nominal(&model), RunOptions { max_steps: self.simulation.max_steps, ..RunOptions::default() })
            }
        };
        let controller = Controller::new(path, model, self.controller.clone())?;
        Ok(ClosedLoop::new(controller, plant, options, xi0, theta0)?)
    }

    /// How the trajectory file names ξ's states: the XY table's names, or `xi_0` … for a
    /// `[model]` of one's own (spec/golden-format.md).
    pub fn state_columns(&self) -> crate::golden::StateColumns {
        if self.model.is_some() {
            crate::golden::StateColumns::Indexed
        } else {
            crate::golden::StateColumns::XyTable
        }
    }

    /// The header of the trajectory file `mpcc simulate` writes for this configuration, read from
    /// the file `name` (spec/golden-format.md).
    pub fn golden_header(&self, name: &str) -> std::collections::BTreeMap<String, String> {
        let discretisation = match self.model {
            Some(_) => "own model ([model])".to_string(),
            None => self.discretisation.to_string(),
        };
        crate::golden::header(name, &self.path.describe(), &discretisation, self.ts(), &self.controller)
    }
}
