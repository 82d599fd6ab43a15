//! Error types. Bad input is an `Err` naming the field, the value and the allowed range;
//! solver outcomes are not errors (see [`crate::qp::QpStatus`]).

use thiserror::Error;

/// Invalid input: a configuration field, an API argument or a data file.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ConfigError {
    /// A scalar or matrix field outside its allowed range.
    #[error("invalid `{field}` = {value}: must be {allowed}")]
    OutOfRange {
        /// Dotted name of the field, e.g. `weights.q_c`.
        field: String,
        /// The offending value, formatted.
        value: String,
        /// The allowed range in words, e.g. `> 0` or `in (0, 1)`.
        allowed: String,
    },
    /// A file that could not be read or parsed.
    #[error("{file}: {message}")]
    File {
        /// Path of the file.
        file: String,
        /// What was wrong, with line and column where known.
        message: String,
    },
}

impl ConfigError {
    /// Shorthand for [`ConfigError::OutOfRange`].
    pub fn out_of_range(field: impl Into<String>, value: impl ToString, allowed: impl Into<String>) -> Self {
        ConfigError::OutOfRange { field: field.into(), value: value.to_string(), allowed: allowed.into() }
    }
}

/// Checks that `value` is finite and strictly positive.
pub fn require_positive(field: &str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::out_of_range(field, value, "finite and > 0"))
    }
}

/// Checks that `value` is finite and `>= 0`.
pub fn require_nonnegative(field: &str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError::out_of_range(field, value, "finite and >= 0"))
    }
}

/// Checks that `value` is finite.
pub fn require_finite(field: &str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::out_of_range(field, value, "a finite number"))
    }
}
