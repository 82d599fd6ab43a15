//! 𝒰 of (10): the input bounds, symmetric as in §IV or per input.

use crate::error::{show, OutOfRange};
use crate::limits::MAX_INPUT;
use crate::model::Vector;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The input set 𝒰 of (10). In a configuration, `u_max = 1.0` (symmetric) or
/// `u_max = { lower = [-1.0, -0.5], upper = [1.0, 2.0] }` (per input).
#[derive(Debug, Clone, PartialEq)]
pub enum InputBounds {
    /// |u_j| ≤ u_max for every input (§IV: 1 A).
    Symmetric(f64),
    /// lower_j ≤ u_j ≤ upper_j: amplifiers of different ratings, or a limit that differs by
    /// direction.
    PerInput {
        /// Lower bounds, one per input.
        lower: Vec<f64>,
        /// Upper bounds, one per input.
        upper: Vec<f64>,
    },
}

impl InputBounds {
    /// The lower bounds of `nu` inputs.
    pub fn lower(&self, nu: usize) -> Vector {
        match self {
            InputBounds::Symmetric(u) => Vector::from_element(nu, -u),
            InputBounds::PerInput { lower, .. } => Vector::from_column_slice(lower),
        }
    }

    /// The upper bounds of `nu` inputs.
    pub fn upper(&self, nu: usize) -> Vector {
        match self {
            InputBounds::Symmetric(u) => Vector::from_element(nu, *u),
            InputBounds::PerInput { upper, .. } => Vector::from_column_slice(upper),
        }
    }

    /// Checks the bounds for `nu` inputs: finite within ±[`MAX_INPUT`], lower < upper, and
    /// 0 ∈ 𝒰 (the shifted plan's appended input of §III-A-2 and the fallback's are zero, so
    /// they must be admissible).
    pub fn validate(&self, nu: usize) -> Result<(), OutOfRange> {
        match self {
            InputBounds::Symmetric(u) => crate::error::require_positive_at_most("controller.u_max", *u, MAX_INPUT),
            InputBounds::PerInput { lower, upper } => {
                if lower.len() != nu || upper.len() != nu {
                    return Err(OutOfRange::new(
                        "controller.u_max",
                        format!("{} lower and {} upper bounds", lower.len(), upper.len()),
                        format!("{nu} of each (one per input)"),
                    ));
                }
                for j in 0..nu {
                    let (lo, hi) = (lower[j], upper[j]);
                    let finite = lo.is_finite() && hi.is_finite() && lo.abs() <= MAX_INPUT && hi.abs() <= MAX_INPUT;
                    if !(finite && lo <= 0.0 && 0.0 <= hi && lo < hi) {
                        return Err(OutOfRange::new(
                            format!("controller.u_max[{j}]"),
                            crate::error::show_point([lo, hi]),
                            format!(
                                "finite within ±{} with lower <= 0 <= upper and lower < upper (zero is the input the shifted plan appends)",
                                show(MAX_INPUT)
                            ),
                        ));
                    }
                }
                Ok(())
            }
        }
    }

    /// The largest |u_j| the bounds admit for input j.
    pub fn magnitude(&self, j: usize) -> f64 {
        match self {
            InputBounds::Symmetric(u) => *u,
            InputBounds::PerInput { lower, upper } => lower[j].abs().max(upper[j].abs()),
        }
    }
}

impl From<f64> for InputBounds {
    fn from(u_max: f64) -> Self {
        InputBounds::Symmetric(u_max)
    }
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PerInputRepr {
    lower: Vec<f64>,
    upper: Vec<f64>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum Repr {
    Symmetric(f64),
    PerInput(PerInputRepr),
}

impl Serialize for InputBounds {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            InputBounds::Symmetric(u) => s.serialize_f64(*u),
            InputBounds::PerInput { lower, upper } => {
                PerInputRepr { lower: lower.clone(), upper: upper.clone() }.serialize(s)
            }
        }
    }
}

impl<'de> Deserialize<'de> for InputBounds {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        match Repr::deserialize(d) {
            Ok(Repr::Symmetric(u)) => Ok(InputBounds::Symmetric(u)),
            Ok(Repr::PerInput(p)) => Ok(InputBounds::PerInput { lower: p.lower, upper: p.upper }),
            Err(_) => Err(serde::de::Error::custom(
                "u_max must be a number (|u_j| <= u_max) or a table { lower = [...], upper = [...] } with one bound per input",
            )),
        }
    }
}
