//! The XY table of §IV: eq. (1) in the form of eq. (33), parameters of Table II, as a
//! [`Model`].
//!
//! State ordering follows (33): `ξ = [x, y, ψx, ψ̇x, φ̇x, ψy, ψ̇y, φ̇y]` with x, y the load
//! positions in mm (x = τ φx), ψ the motor angles in rad, ψ̇ and φ̇ the motor and load angular
//! velocities in rad/s. Inputs `u = [ix, iy]` are motor currents in A.
//!
//! Two discretisations are offered: [`Discretisation::Euler`] is (33) term by term (forward
//! Euler), [`Discretisation::Zoh`] is the exact zero-order-hold discretisation of the same
//! continuous model. Forward Euler at Ts = 1 ms makes the lightly damped coupling mode
//! unstable (see `spec/errata.md`, E1b); ZOH keeps it stable.
//!
//! ```
//! use mpcc::{Discretisation, PlantParams};
//! let p = PlantParams::table_ii();
//! // errata E1b: (33) as printed is unstable at T_s = 1 ms, zero-order hold is not
//! assert!(p.discrete(Discretisation::Euler).spectral_radius() > 1.07);
//! assert!(p.discrete(Discretisation::Zoh).spectral_radius() <= 1.0 + 1e-9);
//! ```

use super::{LinearEquilibrium, LinearModel, Matrix, Model, Vector};
use crate::error::{require_positive, OutOfRange};
use nalgebra::SMatrix;
use serde::{Deserialize, Serialize};

/// Number of states n of (33).
pub const NX: usize = 8;
/// Number of inputs n_u of (33).
pub const NU: usize = 2;
/// The state matrix A of (33), fixed size.
pub type StateMatrix = SMatrix<f64, NX, NX>;
/// The input matrix B of (33), fixed size.
pub type InputMatrix = SMatrix<f64, NX, NU>;

/// Index of x (mm) in ξ.
pub const IX: usize = 0;
/// Index of y (mm) in ξ.
pub const IY: usize = 1;
/// Indices of (ψ, ψ̇, φ̇) for the x axis in ξ.
pub const AXIS_X: [usize; 3] = [2, 3, 4];
/// Indices of (ψ, ψ̇, φ̇) for the y axis in ξ.
pub const AXIS_Y: [usize; 3] = [5, 6, 7];

/// Table II: physical parameters of one axis (both axes are identical in the paper).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantParams {
    /// Motor inertia J_m, kg m² (Table II: 1.9e-5).
    pub j_m: f64,
    /// Load inertia J_l, kg m² (Table II: 1.93e-5).
    pub j_l: f64,
    /// Motor viscous friction b_m, N m s/rad (Table II: 1.37e-4).
    pub b_m: f64,
    /// Load viscous friction b_l, N m s/rad (Table II: 1.44e-5).
    pub b_l: f64,
    /// Motor torque constant K_t, N m/A (Table II: 0.5105).
    pub k_t: f64,
    /// Coupling stiffness k, N m/rad (Table II: 2.5450).
    pub k: f64,
    /// Coupling damping c, N m s/rad (Table II: 0.001).
    pub c: f64,
    /// Ball-screw pitch τ, mm/rad (Table II: 0.7958).
    pub tau: f64,
    /// Sample period T_s, s (Table II: 0.001).
    pub ts: f64,
}

impl Default for PlantParams {
    fn default() -> Self {
        Self::table_ii()
    }
}

/// How the continuous axis model is turned into (A, B) of (1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Discretisation {
    /// Forward Euler, exactly as (33) prints it.
    Euler,
    /// Exact zero-order hold: `[A B; 0 I] = exp([Ac Bc; 0 0] Ts)`.
    #[default]
    Zoh,
}

impl std::fmt::Display for Discretisation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Discretisation::Euler => "euler",
            Discretisation::Zoh => "zoh",
        })
    }
}

impl PlantParams {
    /// The values of Table II.
    pub fn table_ii() -> Self {
        PlantParams {
            j_m: 1.9e-5,
            j_l: 1.93e-5,
            b_m: 1.37e-4,
            b_l: 1.44e-5,
            k_t: 0.5105,
            k: 2.5450,
            c: 0.001,
            tau: 0.7958,
            ts: 0.001,
        }
    }

    /// Every parameter must be finite and > 0 (friction and damping may be 0), T_s within
    /// [`crate::limits::SAMPLE_PERIOD`], and both discretisations of (1) finite.
    pub fn validate(&self) -> Result<(), OutOfRange> {
        require_positive("plant.j_m", self.j_m)?;
        require_positive("plant.j_l", self.j_l)?;
        require_positive("plant.k_t", self.k_t)?;
        require_positive("plant.k", self.k)?;
        require_positive("plant.tau", self.tau)?;
        let (lo, hi) = crate::limits::SAMPLE_PERIOD;
        crate::error::require_in("plant.ts", self.ts, lo, hi)?;
        crate::error::require_nonnegative("plant.b_m", self.b_m)?;
        crate::error::require_nonnegative("plant.b_l", self.b_l)?;
        crate::error::require_nonnegative("plant.c", self.c)?;
        for method in [Discretisation::Zoh, Discretisation::Euler] {
            let (a, b) = match method {
                Discretisation::Euler => self.euler_as_printed(),
                Discretisation::Zoh => self.zoh(),
            };
            if !a.iter().chain(b.iter()).all(|v| v.is_finite()) {
                // the ZOH's matrix exponential is bounded by ‖[A_c B_c] T_s‖∞ ≤ EXP_NORM_MAX:
                // name T_s, with the largest that these parameters allow
                let (ac, bc) = self.continuous();
                let mut m = SMatrix::<f64, { NX + NU }, { NX + NU }>::zeros();
                m.fixed_view_mut::<NX, NX>(0, 0).copy_from(&ac);
                m.fixed_view_mut::<NX, NU>(0, NX).copy_from(&bc);
                let norm = exp_norm(&m);
                let ts_max = EXP_NORM_MAX / norm;
                if method == Discretisation::Zoh && ts_max.is_finite() && ts_max > 0.0 {
                    return Err(OutOfRange::new(
                        "plant.ts",
                        self.ts,
                        format!(
                            "at most {ts_max:.4e} s with these [plant] parameters: the zoh discretisation of (1) needs ‖[A_c B_c] T_s‖₁ ≤ {EXP_NORM_MAX} (here {:.4e}; A_c's largest column is set by k/J and b/J), or smaller k, b or larger J",
                            norm * self.ts
                        ),
                    ));
                }
                return Err(OutOfRange::new(
                    "plant",
                    format!("k/J_m = {:e}, b_m/J_m = {:e} per s²", self.k / self.j_m, self.b_m / self.j_m),
                    format!("parameters whose {method} discretisation (1) is finite: A_c overflows"),
                ));
            }
        }
        Ok(())
    }

    /// The continuous-time model `ξ̇ = Ac ξ + Bc u` that (33) discretises.
    pub fn continuous(&self) -> (StateMatrix, InputMatrix) {
        let mut ac = StateMatrix::zeros();
        let mut bc = InputMatrix::zeros();
        for (axis, pos, [psi, dpsi, dphi]) in [(0, IX, AXIS_X), (1, IY, AXIS_Y)] {
            let inv_tau = 1.0 / self.tau; // φ = x / τ
            ac[(pos, dphi)] = self.tau;
            ac[(psi, dpsi)] = 1.0;
            // motor: J_m ψ̈ = K_t i + k(φ − ψ) + c(φ̇ − ψ̇) − b_m ψ̇
            ac[(dpsi, pos)] = self.k * inv_tau / self.j_m;
            ac[(dpsi, psi)] = -self.k / self.j_m;
            ac[(dpsi, dphi)] = self.c / self.j_m;
            ac[(dpsi, dpsi)] = -(self.c + self.b_m) / self.j_m;
            bc[(dpsi, axis)] = self.k_t / self.j_m;
            // load: J_l φ̈ = k(ψ − φ) + c(ψ̇ − φ̇) − b_l φ̇
            ac[(dphi, psi)] = self.k / self.j_l;
            ac[(dphi, pos)] = -self.k * inv_tau / self.j_l;
            ac[(dphi, dpsi)] = self.c / self.j_l;
            ac[(dphi, dphi)] = -(self.c + self.b_l) / self.j_l;
        }
        (ac, bc)
    }

    /// Eq. (33) term by term (forward Euler), with the printed `k(ϕ − φ)` read as `k(ψ − φ)`
    /// (errata E1a).
    pub fn euler_as_printed(&self) -> (StateMatrix, InputMatrix) {
        let ts = self.ts;
        let mut a = StateMatrix::identity();
        let mut b = InputMatrix::zeros();
        for (axis, pos, [psi, dpsi, dphi]) in [(0, IX, AXIS_X), (1, IY, AXIS_Y)] {
            // x_{k+1} = τ φ_{k+1} = x_k + Ts τ φ̇_k
            a[(pos, dphi)] += ts * self.tau;
            // ψ_{k+1} = ψ_k + Ts ψ̇_k
            a[(psi, dpsi)] += ts;
            // φ̇_{k+1} = φ̇_k + Ts/J_l (k(ψ − φ) + c(ψ̇ − φ̇) − b_l φ̇), φ = x/τ
            let gl = ts / self.j_l;
            a[(dphi, psi)] += gl * self.k;
            a[(dphi, pos)] -= gl * self.k / self.tau;
            a[(dphi, dpsi)] += gl * self.c;
            a[(dphi, dphi)] -= gl * (self.c + self.b_l);
            // ψ̇_{k+1} = ψ̇_k + Ts/J_m (K_t i + k(φ − ψ) + c(φ̇ − ψ̇) − b_m ψ̇)
            let gm = ts / self.j_m;
            a[(dpsi, pos)] += gm * self.k / self.tau;
            a[(dpsi, psi)] -= gm * self.k;
            a[(dpsi, dphi)] += gm * self.c;
            a[(dpsi, dpsi)] -= gm * (self.c + self.b_m);
            b[(dpsi, axis)] = gm * self.k_t;
        }
        (a, b)
    }

    /// Exact zero-order-hold discretisation of [`PlantParams::continuous`].
    pub fn zoh(&self) -> (StateMatrix, InputMatrix) {
        let (ac, bc) = self.continuous();
        let mut m = SMatrix::<f64, { NX + NU }, { NX + NU }>::zeros();
        m.fixed_view_mut::<NX, NX>(0, 0).copy_from(&(ac * self.ts));
        m.fixed_view_mut::<NX, NU>(0, NX).copy_from(&(bc * self.ts));
        let e = exp_bounded(&m);
        (e.fixed_view::<NX, NX>(0, 0).into_owned(), e.fixed_view::<NX, NU>(0, NX).into_owned())
    }

    /// The discrete input matrix of a disturbance torque on each load (N m, columns x, y): the
    /// continuous input is e_{φ̇}/J_l, discretised like (A, B).
    pub fn disturbance_input(&self, method: Discretisation) -> Matrix {
        let (ac, _) = self.continuous();
        let mut bd = InputMatrix::zeros();
        bd[(AXIS_X[2], 0)] = 1.0 / self.j_l;
        bd[(AXIS_Y[2], 1)] = 1.0 / self.j_l;
        let d = match method {
            Discretisation::Euler => bd * self.ts,
            Discretisation::Zoh => {
                let mut m = SMatrix::<f64, { NX + NU }, { NX + NU }>::zeros();
                m.fixed_view_mut::<NX, NX>(0, 0).copy_from(&(ac * self.ts));
                m.fixed_view_mut::<NX, NU>(0, NX).copy_from(&(bd * self.ts));
                exp_bounded(&m).fixed_view::<NX, NU>(0, NX).into_owned()
            }
        };
        Matrix::from_column_slice(NX, NU, d.as_slice())
    }

    /// The discrete model (1) for the chosen discretisation, x and y in rows 0 and 1.
    pub fn discrete(&self, method: Discretisation) -> LinearModel {
        let (a, b) = match method {
            Discretisation::Euler => self.euler_as_printed(),
            Discretisation::Zoh => self.zoh(),
        };
        let (a, b) = (Matrix::from_column_slice(NX, NX, a.as_slice()), Matrix::from_column_slice(NX, NU, b.as_slice()));
        match LinearModel::new(a, b, [IX, IY], self.ts) {
            Ok(m) => m,
            // (33) is 8×8 by construction; a parameter set that makes it non-finite fails
            // `validate` first, so this holds the shape and carries the NaN through.
            Err(_) => LinearModel {
                a: Matrix::from_element(NX, NX, f64::NAN),
                b: Matrix::from_element(NX, NU, f64::NAN),
                position: [IX, IY],
                ts: self.ts,
            },
        }
    }

    /// ξ_d = M (x_d, y_d) of Assumption 1 for the XY table: motor angle = load angle = position/τ,
    /// all velocities 0 (an equilibrium of (1) with u = 0 for every θ).
    pub fn equilibrium_map(&self) -> LinearEquilibrium {
        let mut m = Matrix::zeros(NX, 2);
        m[(IX, 0)] = 1.0;
        m[(IY, 1)] = 1.0;
        m[(AXIS_X[0], 0)] = 1.0 / self.tau;
        m[(AXIS_Y[0], 1)] = 1.0 / self.tau;
        LinearEquilibrium { map: m }
    }

    /// The controller's model: (1) discretised by `method` with ξ_d of
    /// [`PlantParams::equilibrium_map`].
    pub fn model(&self, method: Discretisation) -> Model {
        Model { dynamics: self.discrete(method), equilibrium: std::sync::Arc::new(self.equilibrium_map()) }
    }

    /// The equilibrium of (1) at load position (x, y) with zero input: motor angle equals
    /// load angle x/τ, all velocities zero (η_d of Assumption 1).
    pub fn equilibrium(&self, x: f64, y: f64) -> Vector {
        let mut s = Vector::zeros(NX);
        s[IX] = x;
        s[IY] = y;
        s[AXIS_X[0]] = x / self.tau;
        s[AXIS_Y[0]] = y / self.tau;
        s
    }

    /// Rigid-body acceleration of the load per ampere, mm/s²: `K_t τ / (J_m + J_l)`.
    pub fn rigid_acceleration_per_amp(&self) -> f64 {
        self.k_t * self.tau / (self.j_m + self.j_l)
    }
}

/// The largest ‖[A_c B_c] T_s‖∞ whose matrix exponential [`exp_bounded`] computes: e^700 is near
/// f64's largest value.
const EXP_NORM_MAX: f64 = 700.0;

/// The norm [`exp_bounded`] bounds: ‖m‖₁, the largest column sum of |m|.
fn exp_norm(m: &SMatrix<f64, { NX + NU }, { NX + NU }>) -> f64 {
    m.abs().row_sum().max()
}

/// `exp(m)`, or NaN where it would overflow: nalgebra's scaling and squaring takes ~log₂‖m‖
/// squarings, so a norm of 1e300 (Table II values of 1e-300, say) would run for ever, and any norm
/// above ~700 overflows the result anyway. [`PlantParams::validate`] rejects such parameters.
fn exp_bounded(m: &SMatrix<f64, { NX + NU }, { NX + NU }>) -> SMatrix<f64, { NX + NU }, { NX + NU }> {
    let norm = exp_norm(m);
    if norm.is_finite() && norm <= EXP_NORM_MAX {
        m.exp()
    } else {
        SMatrix::from_element(f64::NAN)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn euler_equals_identity_plus_ts_times_continuous() {
        // Two independent constructions of (33): term by term and I + Ts Ac.
        let p = PlantParams::table_ii();
        let (a, b) = p.euler_as_printed();
        let (ac, bc) = p.continuous();
        let a2 = StateMatrix::identity() + ac * p.ts;
        // 1e-12 relative: both are sums of the same few floating-point terms.
        assert_relative_eq!(a, a2, max_relative = 1e-12, epsilon = 1e-12);
        assert_relative_eq!(b, bc * p.ts, max_relative = 1e-12);
    }
}
