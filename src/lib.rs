//! # mpcc — Model Predictive Contouring Control
//!
//! A verification-focused reference implementation of Lam, Manzie and Good, *Model Predictive
//! Contouring Control*, IEEE CDC 2010. Every numbered item of the paper maps to one item here;
//! `spec/` holds the map from equation numbers to code and tests.
//!
//! The plant (1) `ξ_{k+1} = A ξ_k + B u_k` is steered along the arc-length path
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
//! Modules follow the paper's order: [`plant`] (1), (33); [`path`] (2); [`contour`] (3), (5),
//! (6); [`cost`] (7), (8); [`ltv`] (11)-(13); [`qp`] (14); [`warm_start`] §III-A-2 and
//! Procedure 1; [`contraction`] (15)-(21); [`stability`] Lemma 1 and Theorem 1;
//! [`closed_loop`] Control Algorithm 1; [`reference`](mod@reference) the Table III setup; [`golden`] the
//! golden trajectory format.
#![deny(missing_docs)]
// Library code reports bad input as `Err` and solver trouble as a status, never by panicking.
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

pub mod closed_loop;
pub mod config;
pub mod contour;
pub mod contraction;
pub mod cost;
pub mod error;
pub mod golden;
pub mod ltv;
pub mod path;
pub mod plant;
pub mod plot;
pub mod qp;
pub mod reference;
pub mod stability;
pub mod warm_start;

pub use error::ConfigError;
