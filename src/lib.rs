//! # mpcc — Model Predictive Contouring Control
//!
//! A verification-focused reference implementation of Lam, Manzie and Good, *Model Predictive
//! Contouring Control*, IEEE CDC 2010. Every numbered item of the paper maps to one item here;
//! `spec/` holds the map from equation numbers to code and tests.
//!
//! A linear plant (1) `ξ_{k+1} = A ξ_k + B u_k` is steered along the arc-length path
//! (x_d(θ), y_d(θ)), θ ∈ [θs, 0] of (2), with the path parameter driven by the virtual input
//! of (4), `θ_{k+1} = θ_k + v_k`, `v_k ∈ [0, v_max]`. At every step the controller solves
//!
//! ```text
//! minimise   J_k = Σ_{i=1..N} [ε̂c ε̂l] Q [ε̂c ε̂l]ᵀ − q_θ θ_{k+i} + [Δu Δv] R [Δu Δv]ᵀ     (7)
//! subject to (10): the dynamics (1) and (4), u ∈ 𝒰, v ∈ [0, v_max], ξ ∈ 𝒳, θ ∈ [θs, 0]
//! ```
//!
//! in its linear time-varying form (14), with the errors linearised by (11)-(12) about the
//! rollout of the shifted previous plan, and optionally the contraction constraint (20).
//!
//! ## Stepping the loop by hand
//!
//! A path, a model of one's own plant (here the XY table of §IV), a controller, and the loop:
//!
//! ```
//! use mpcc::{Controller, ControllerSettings, ContractionSettings, Discretisation, PlantParams};
//! use mpcc::path::{Path, QuinticSpline, SplineOptions};
//!
//! let path = QuinticSpline::through(&[[0.0, 0.0], [10.0, 0.0], [20.0, 5.0]], SplineOptions::default())?;
//! let table = PlantParams::table_ii();
//! let model = table.model(Discretisation::Zoh); // (1) from (33), with η_d of Assumption 1
//! let plant = table.discrete(Discretisation::Zoh); // the "real" plant the loop drives
//! let mut settings = ControllerSettings::paper(1000.0, 0.1, 0.22); // N = 50, Table III's accurate weights
//! settings.contraction = Some(ContractionSettings::paper()); // (20) with §IV's P, p, α, α̃
//! let mut controller = Controller::new(&path, model.clone(), settings)?;
//!
//! let (mut xi, mut theta) = (model.at_rest(&path, path.theta_start()), path.theta_start());
//! controller.initialise(&xi, theta)?; // Control Algorithm 1, step 1 (Procedure 1)
//! while theta < -1e-3 && controller.k() < 2000 {
//!     let out = controller.step(&xi, theta)?; // steps 2-7
//!     assert!(out.status.is_usable(), "{:?}", out.status);
//!     xi = plant.step(&xi, &out.u)?;
//!     theta += out.v;
//! }
//! assert!(theta >= -1e-3, "the path was traversed in {} steps", controller.k());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! [`simulation::ClosedLoop`] writes that loop once, with the step log and the metrics of §IV.
//!
//! ## Modules, in the paper's order
//! [`model`] (1), (33) · [`path`] (2) · [`contour`] (3), (5), (6) · [`cost`] (7), (8) · [`plan`] ·
//! [`ltv`] (11)-(13) · [`qp`] (14), (20) and its backends · [`warm_start`] §III-A-2, Procedure 1 ·
//! [`contraction`] (15)-(21) · [`stability`] Lemma 1, Theorem 1 · [`controller`] Control
//! Algorithm 1 · [`simulation`] the closed loop and its metrics · [`reference`](mod@reference) the
//! Table III setup. The tooling sits behind features, all on by default (`cli`): `golden` the
//! trajectory format and its comparison, `conformance` the per-equation vectors, `tools` the
//! sweeps and robustness (`study`), the QP as JSON (`export`) and timing statistics (`bench`);
//! `cli` also `config` (TOML) and `plot` (SVG). spec/README.md, "Layout" and "The library's API",
//! describes the layout and lists the API without default features.
#![deny(missing_docs, missing_debug_implementations)]
// Library code reports bad input as `Err` and solver trouble as a status, never by panicking.
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

#[cfg(feature = "tools")]
pub mod bench;
#[cfg(feature = "cli")]
pub mod config;
#[cfg(feature = "conformance")]
pub mod conformance;
pub mod contour;
pub mod contraction;
pub mod controller;
pub mod cost;
pub mod error;
#[cfg(feature = "tools")]
pub mod export;
#[cfg(feature = "golden")]
pub mod golden;
#[cfg(any(feature = "golden", feature = "conformance"))]
pub mod io;
pub mod limits;
pub mod ltv;
pub mod model;
pub mod path;
pub mod plan;
#[cfg(feature = "cli")]
pub mod plot;
pub mod qp;
pub mod reference;
#[cfg(all(test, feature = "cli"))]
mod safeguard_tests;
pub mod simulation;
pub mod stability;
#[cfg(feature = "tools")]
pub mod study;
pub mod warm_start;

pub use contraction::ContractionSettings;
pub use controller::{ContractionOutcome, Controller, ControllerSettings, InputBounds, StepOutput};
pub use cost::Weights;
pub use error::{FormatError, ModelError, OutOfRange, PathError, SetupError};
pub use model::xy_table::{Discretisation, PlantParams};
pub use model::{Equilibrium, LinearEquilibrium, LinearModel, Matrix, Model, Vector};
// `path::Path` and `path::Arc` are not re-exported here: they would shadow `std::path::Path`
// and `std::sync::Arc` in a `use mpcc::*`
pub use path::{Line, PathRef, QuinticSpline, SplineOptions, SplineReport};
pub use plan::Plan;
pub use qp::{
    BackendKind, ClarabelBackend, MpcProblem, QpBackend, QpSolution, QpStatus, RiccatiBackend, SolverSettings,
};
pub use simulation::{ClosedLoop, Plant, RunOptions, RunResult, RunStatus, SimulationSettings, Summary};
pub use stability::{audit, AuditReport};
