//! Error types, one per concern. Bad input is an `Err` naming the field, the value and the allowed
//! range; solver outcomes are not errors (see [`crate::qp::QpStatus`]).
//!
//! | type | raised by |
//! |---|---|
//! | [`OutOfRange`] | every `validate()` of the settings |
//! | [`ModelError`] | [`crate::model`]: shapes and entries of A, B, the position rows, ξ_d |
//! | [`PathError`] | the paths of [`crate::path`] |
//! | [`SetupError`] | building a controller or a simulation: any of the three above, or sizes that disagree |
//! | [`FormatError`] | reading and writing files: trajectories, waypoints, configurations |
//! | [`ConfigError`] | a run configuration: any of the above |
//!
//! ```
//! use mpcc::ControllerSettings;
//! let mut s = ControllerSettings::paper(10.0, 10.0, 0.22);
//! s.v_max = -1.0;
//! let e = s.validate(8, 2).unwrap_err();
//! assert_eq!(e.to_string(), "invalid `controller.v_max` = -1: must be finite and > 0");
//! ```

use thiserror::Error;

/// A value outside its allowed range.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("invalid `{field}` = {value}: must be {allowed}")]
pub struct OutOfRange {
    /// Dotted name of the field, e.g. `weights.q_c`.
    pub field: String,
    /// The offending value, formatted.
    pub value: String,
    /// The allowed range in words, e.g. `> 0` or `in (0, 1)`.
    pub allowed: String,
}

impl OutOfRange {
    /// An error for `field` = `value`, which must be `allowed`. Numbers are shown compactly
    /// (1e300, not 301 digits) and long values are cut to 120 characters.
    pub fn new(field: impl Into<String>, value: impl ToString, allowed: impl Into<String>) -> Self {
        OutOfRange {
            field: cut(field.into(), 120),
            value: cut(compact(value.to_string()), 120),
            allowed: allowed.into(),
        }
    }
}

/// A number in the shorter of its decimal and exponent forms (both round-trip): `1e300`, not 301
/// digits.
pub fn show(v: f64) -> String {
    compact(v.to_string())
}

/// A point `[x, y]` with each coordinate as [`show`] writes it.
pub fn show_point(p: [f64; 2]) -> String {
    format!("[{}, {}]", show(p[0]), show(p[1]))
}

/// A number in the shorter of its decimal and exponent forms (both round-trip).
fn compact(text: String) -> String {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() => {
            let e = format!("{v:e}");
            if e.len() < text.len() {
                e
            } else {
                text
            }
        }
        _ => text,
    }
}

/// At most `limit` characters, with the length said when cut.
/// `text` with the characters a terminal does not show escaped (`\u{feff}`): control characters
/// (NUL, ESC, …; a newline too, so that a message stays one line) and the invisible format
/// characters (byte-order mark, zero-width spaces and joiners, direction marks), so that a name
/// that looks right but is not shows the difference.
pub fn escape_invisible(text: &str) -> String {
    let invisible = |c: char| {
        c.is_control()
            || matches!(c, '\u{200b}'..='\u{200f}' | '\u{2028}'..='\u{202e}' | '\u{2060}'..='\u{2064}' | '\u{feff}')
    };
    if !text.chars().any(invisible) {
        return text.to_string();
    }
    text.chars().map(|c| if invisible(c) { c.escape_unicode().to_string() } else { c.to_string() }).collect()
}

fn cut(text: String, limit: usize) -> String {
    let text = escape_invisible(&text);
    let n = text.chars().count();
    if n <= limit {
        return text;
    }
    let head: String = text.chars().take(limit.saturating_sub(20)).collect();
    format!("{head}… ({n} characters)")
}

/// Checks that `value` is finite and in [lo, hi].
pub fn require_in(field: &str, value: f64, lo: f64, hi: f64) -> Result<(), OutOfRange> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(OutOfRange::new(field, value, format!("finite and in [{lo:e}, {hi:e}]")))
    }
}

/// Checks that `value` is finite and in (0, hi].
pub fn require_positive_at_most(field: &str, value: f64, hi: f64) -> Result<(), OutOfRange> {
    if value.is_finite() && value > 0.0 && value <= hi {
        Ok(())
    } else {
        Err(OutOfRange::new(field, value, format!("finite and in (0, {hi:e}]")))
    }
}

/// A model (1) or desired state ξ_d that cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModelError {
    /// A matrix of the wrong shape.
    #[error("model: {matrix} is {rows}×{cols}: must be {expected}")]
    Shape {
        /// Which matrix.
        matrix: &'static str,
        /// Its rows.
        rows: usize,
        /// Its columns.
        cols: usize,
        /// The shape required.
        expected: String,
    },
    /// Rows of different lengths.
    #[error(
        "model: {matrix}[{row}] has {len} entries and {matrix}[0] has {first}: every row must have the same length"
    )]
    Ragged {
        /// Which matrix.
        matrix: &'static str,
        /// The first row whose length differs from row 0's.
        row: usize,
        /// Its length.
        len: usize,
        /// Row 0's length.
        first: usize,
    },
    /// A non-finite entry.
    #[error("model: {matrix}[{row}][{col}] = {value}: must be finite")]
    NonFinite {
        /// Which matrix.
        matrix: &'static str,
        /// Row.
        row: usize,
        /// Column.
        col: usize,
        /// The entry.
        value: f64,
    },
    /// Position rows outside ξ or equal.
    #[error("model: position rows {position:?} must be two different indices below n = {nx}")]
    Position {
        /// The rows given.
        position: [usize; 2],
        /// n.
        nx: usize,
    },
    /// A linear ξ_d whose position rows are not x_d, y_d themselves.
    #[error("model: row {row} of the equilibrium map is a position row: it must be the unit row of x_d or y_d")]
    EquilibriumPosition {
        /// The row.
        row: usize,
    },
    /// A parameter out of range (e.g. of Table II).
    #[error(transparent)]
    Parameter(#[from] OutOfRange),
}

/// A path of (2) that cannot be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PathError {
    /// A parameter out of range (waypoints, radius, knot spacing, …).
    #[error(transparent)]
    Parameter(#[from] OutOfRange),
}

/// Building a controller or a simulation.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SetupError {
    /// A setting out of range.
    #[error(transparent)]
    Settings(#[from] OutOfRange),
    /// The model.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The path.
    #[error(transparent)]
    Path(#[from] PathError),
    /// Parts of different sizes: a plant against the controller's model, a start state against
    /// either.
    #[error("{what} has {actual}: must have {expected}")]
    Dimension {
        /// Which part.
        what: &'static str,
        /// The sizes it has.
        actual: String,
        /// The sizes it must have.
        expected: String,
    },
}

/// Reading or writing a file: what is wrong, with the line and column where known.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{file}: {message}")]
pub struct FormatError {
    /// Path of the file.
    pub file: String,
    /// What was wrong.
    pub message: String,
}

impl FormatError {
    /// An error about `file` (the name cut to 300 characters, the message to 600: a parser may
    /// quote a huge value).
    pub fn new(file: impl Into<String>, message: impl Into<String>) -> Self {
        FormatError { file: cut(file.into(), 300), message: cut(message.into(), 600) }
    }
}

/// Checks that `value` is finite and strictly positive.
pub fn require_positive(field: &str, value: f64) -> Result<(), OutOfRange> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(OutOfRange::new(field, value, "finite and > 0"))
    }
}

/// Checks that `value` is finite and `>= 0`.
pub fn require_nonnegative(field: &str, value: f64) -> Result<(), OutOfRange> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(OutOfRange::new(field, value, "finite and >= 0"))
    }
}

/// Checks that `value` is finite.
pub fn require_finite(field: &str, value: f64) -> Result<(), OutOfRange> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(OutOfRange::new(field, value, "a finite number"))
    }
}

/// A run configuration (TOML) that cannot be used: its file, a setting, its path or its model.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ConfigError {
    /// The file could not be read or parsed (with line and column).
    #[error(transparent)]
    Format(#[from] FormatError),
    /// A setting out of range.
    #[error(transparent)]
    Settings(#[from] OutOfRange),
    /// The path.
    #[error(transparent)]
    Path(#[from] PathError),
    /// The model.
    #[error(transparent)]
    Model(#[from] ModelError),
}

impl From<SetupError> for ConfigError {
    fn from(e: SetupError) -> Self {
        match e {
            SetupError::Settings(e) => ConfigError::Settings(e),
            SetupError::Model(e) => ConfigError::Model(e),
            SetupError::Path(e) => ConfigError::Path(e),
            SetupError::Dimension { what, actual, expected } => {
                ConfigError::Settings(OutOfRange::new(what, actual, format!("sizes of {expected}")))
            }
        }
    }
}
