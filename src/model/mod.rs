//! The linear model (1), `ξ_{k+1} = A ξ_k + B u_k`, of any state and input size, with the rows of ξ
//! that hold the positions x, y, and the desired state ξ_d(θ) = (x_d, y_d, η_d)(θ) of (15) with η_d
//! of Assumption 1. The XY table of (33) is one such model ([`xy_table`]).
//!
//! ```
//! use mpcc::model::{LinearEquilibrium, LinearModel, Model};
//! use nalgebra::{dmatrix, DVector};
//! // a double integrator per axis: ξ = [x, y, ẋ, ẏ] (mm, mm/s), u = accelerations (mm/s²), Ts = 1 ms
//! let ts = 1e-3;
//! let a = dmatrix![1.0, 0.0, ts, 0.0; 0.0, 1.0, 0.0, ts; 0.0, 0.0, 1.0, 0.0; 0.0, 0.0, 0.0, 1.0];
//! let b = dmatrix![0.5 * ts * ts, 0.0; 0.0, 0.5 * ts * ts; ts, 0.0; 0.0, ts];
//! let dynamics = LinearModel::new(a, b, [0, 1], ts)?;
//! // at rest on the path: ξ_d = [x_d, y_d, 0, 0], linear in the position
//! let eq = LinearEquilibrium::at_rest(&dynamics);
//! let model = Model::new(dynamics, eq)?;
//! let next = model.dynamics().step(&DVector::from_vec(vec![1.0, 2.0, 10.0, 0.0]), &DVector::from_vec(vec![0.0, 0.0]))?;
//! assert!((next[0] - 1.01).abs() < 1e-12);
//! # Ok::<(), mpcc::error::ModelError>(())
//! ```

pub mod xy_table;

use crate::error::{ModelError, OutOfRange};
use crate::path::{Path, PathPoint};
use nalgebra::{DMatrix, DVector, Matrix2};
use std::sync::Arc;

/// A state or input vector.
pub type Vector = DVector<f64>;
/// A matrix.
pub type Matrix = DMatrix<f64>;

/// The discrete linear model (1): `ξ_{k+1} = A ξ_k + B u_k`, with the rows of ξ that are x and y.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel {
    a: Matrix,
    b: Matrix,
    position: [usize; 2],
    ts: f64,
}

impl LinearModel {
    /// A model with A (n×n), B (n×n_u), the indices of x and y in ξ, and the sample period T_s
    /// (s) at which A and B were discretised; every entry finite, T_s in
    /// [`crate::limits::SAMPLE_PERIOD`]. A closed loop's times are k T_s.
    pub fn new(a: Matrix, b: Matrix, position: [usize; 2], ts: f64) -> Result<Self, ModelError> {
        let n = a.nrows();
        if n < 2 || a.ncols() != n {
            return Err(ModelError::Shape {
                matrix: "A",
                rows: a.nrows(),
                cols: a.ncols(),
                expected: format!("square, n × n with n ≥ 2 (here {} rows)", a.nrows()),
            });
        }
        if b.nrows() != n || b.ncols() == 0 {
            return Err(ModelError::Shape {
                matrix: "B",
                rows: b.nrows(),
                cols: b.ncols(),
                expected: format!("n = {n} rows (A is {n}×{n}) and at least one column"),
            });
        }
        let (lo, hi) = crate::limits::SAMPLE_PERIOD;
        crate::error::require_in("model.ts", ts, lo, hi)?;
        use crate::limits::{MAX_INPUTS, MAX_STATES};
        if n > MAX_STATES {
            return Err(ModelError::Parameter(OutOfRange::new(
                "model.a",
                format!("{n} states"),
                format!("at most {MAX_STATES} states (crate::limits::MAX_STATES)"),
            )));
        }
        if b.ncols() > MAX_INPUTS {
            return Err(ModelError::Parameter(OutOfRange::new(
                "model.b",
                format!("{} inputs", b.ncols()),
                format!("at most {MAX_INPUTS} inputs (crate::limits::MAX_INPUTS)"),
            )));
        }
        for (name, m) in [("A", &a), ("B", &b)] {
            if let Some((i, v)) = m.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(ModelError::NonFinite { matrix: name, row: i % m.nrows(), col: i / m.nrows(), value: *v });
            }
        }
        if position[0] >= n || position[1] >= n || position[0] == position[1] {
            return Err(ModelError::Position { position, nx: n });
        }
        Ok(LinearModel { a, b, position, ts })
    }

    /// A 0×0 placeholder (no allocation), for buffers swapped out while they are filled.
    pub(crate) fn empty() -> Self {
        LinearModel { a: Matrix::zeros(0, 0), b: Matrix::zeros(0, 0), position: [0, 1], ts: 1e-3 }
    }

    /// A of (1).
    pub fn a(&self) -> &Matrix {
        &self.a
    }

    /// B of (1).
    pub fn b(&self) -> &Matrix {
        &self.b
    }

    /// The indices of x and y in ξ.
    pub fn position(&self) -> [usize; 2] {
        self.position
    }

    /// T_s, s: the sample period of (1).
    pub fn ts(&self) -> f64 {
        self.ts
    }

    /// n: the state dimension.
    pub fn nx(&self) -> usize {
        self.a.nrows()
    }

    /// n_u: the input dimension.
    pub fn nu(&self) -> usize {
        self.b.ncols()
    }

    /// One step of (1). ξ must have n entries and u n_u; else an `Err` names which.
    pub fn step(&self, xi: &Vector, u: &Vector) -> Result<Vector, ModelError> {
        for (name, len, expected) in [("xi", xi.len(), self.nx()), ("u", u.len(), self.nu())] {
            if len != expected {
                return Err(ModelError::Parameter(OutOfRange::new(
                    name,
                    format!("{len} entries"),
                    format!("{expected} entries (the model's {})", if name == "xi" { "n" } else { "n_u" }),
                )));
            }
        }
        let mut out = Vector::zeros(self.nx());
        self.step_into(xi, u, &mut out);
        Ok(out)
    }

    /// One step of (1) into `out` (which must not be `xi`), without allocating. For 8 states (the
    /// XY table's, on every stage of every step's rollout) in fixed-size columns, with `gemv`'s
    /// roundings (the same to the bit; tested) and 10 k instructions per controller step fewer.
    /// Sizes that do not fit the model (ξ, `out` of n, u of n_u) fill `out` with NaN instead of
    /// panicking; [`LinearModel::step`] reports them as an error.
    #[inline]
    pub fn step_into(&self, xi: &Vector, u: &Vector, out: &mut Vector) {
        let n = self.a.nrows();
        if xi.len() != n || out.len() != n || u.len() != self.b.ncols() {
            out.fill(f64::NAN);
            return;
        }
        match <&mut [f64; 8]>::try_from(out.as_mut_slice()) {
            Ok(y) if n == 8 => gemv_columns(y, self.a.as_slice(), xi.as_slice(), self.b.as_slice(), u.as_slice()),
            _ => {
                out.gemv(1.0, &self.a, xi, 0.0);
                out.gemv(1.0, &self.b, u, 1.0);
            }
        }
    }

    /// Largest eigenvalue modulus of A (spectral radius).
    pub fn spectral_radius(&self) -> f64 {
        self.a.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max)
    }
}

/// `y = A ξ + B u` (A, B column-major with N rows) column by column, each entry with the roundings
/// of nalgebra's `gemv`.
#[inline]
fn gemv_columns<const N: usize>(y: &mut [f64; N], a: &[f64], xi: &[f64], b: &[f64], u: &[f64]) {
    let mut acc = [0.0; N];
    for (j, (col, &xj)) in a.chunks_exact(N).zip(xi).enumerate() {
        let Ok(col) = <&[f64; N]>::try_from(col) else { continue };
        if j == 0 {
            for r in 0..N {
                acc[r] = col[r] * xj;
            }
        } else {
            for r in 0..N {
                acc[r] += col[r] * xj;
            }
        }
    }
    for (col, &uj) in b.chunks_exact(N).zip(u) {
        let Ok(col) = <&[f64; N]>::try_from(col) else { continue };
        for r in 0..N {
            acc[r] += col[r] * uj;
        }
    }
    *y = acc;
}

/// ξ_d(θ) of (15) along a path: [x_d, y_d] in the position rows and η_d of Assumption 1 in the
/// others, with its first and second derivatives in θ (for (21) and G of Assumption 4).
pub trait Equilibrium: Send + Sync + std::fmt::Debug {
    /// The state dimension n.
    fn nx(&self) -> usize;
    /// ξ_d (`order` 0), ∇ξ_d (1) or ∇²ξ_d (2) at the path point `p`, into `out` (length n).
    fn eval(&self, p: &PathPoint, order: usize, out: &mut Vector);
    /// A certified upper bound of sup over θ of ‖∇²ξ_d(θ)‖ on `path` (= 2G), or `f64::INFINITY`
    /// when it cannot be bounded (the default: Theorem 1 then fails rather than passes).
    fn second_derivative_bound(&self, path: &dyn Path) -> f64 {
        let _ = path;
        f64::INFINITY
    }
}

/// ξ_d = M (x_d, y_d): η_d linear in the path position (the XY table's equilibria, a model at rest
/// on the path). M is n×2 with the identity in the position rows.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearEquilibrium {
    map: Matrix,
}

impl LinearEquilibrium {
    /// ξ_d = M p_d; M must be n×2, finite, with x_d and y_d themselves in the position rows of
    /// `model` (`M[position[j], j] = 1`, `M[position[j], 1 − j] = 0`).
    pub fn new(model: &LinearModel, map: Matrix) -> Result<Self, ModelError> {
        let n = model.nx();
        if map.nrows() != n || map.ncols() != 2 {
            return Err(ModelError::Shape {
                matrix: "M",
                rows: map.nrows(),
                cols: map.ncols(),
                expected: format!("{n}×2 (n = {n} rows, as A)"),
            });
        }
        if let Some((i, v)) = map.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(ModelError::NonFinite { matrix: "M", row: i % n, col: i / n, value: *v });
        }
        let p = model.position();
        for j in 0..2 {
            if map[(p[j], j)] != 1.0 || map[(p[j], 1 - j)] != 0.0 {
                return Err(ModelError::EquilibriumPosition { row: p[j] });
            }
        }
        Ok(LinearEquilibrium { map })
    }

    /// At rest on the path: x_d, y_d in the position rows and 0 elsewhere.
    pub fn at_rest(model: &LinearModel) -> Self {
        let mut map = Matrix::zeros(model.nx(), 2);
        let p = model.position();
        map[(p[0], 0)] = 1.0;
        map[(p[1], 1)] = 1.0;
        LinearEquilibrium { map }
    }

    /// M.
    pub fn map(&self) -> &Matrix {
        &self.map
    }
}

impl Equilibrium for LinearEquilibrium {
    fn nx(&self) -> usize {
        self.map.nrows()
    }

    #[inline]
    fn eval(&self, p: &PathPoint, order: usize, out: &mut Vector) {
        let v = match order {
            0 => p.pos,
            1 => p.d1,
            _ => p.d2,
        };
        for r in 0..self.map.nrows() {
            out[r] = self.map[(r, 0)] * v.x + self.map[(r, 1)] * v.y;
        }
    }

    /// ‖∇²ξ_d‖² = ∇²pᵀ (MᵀM) ∇²p, bounded by the path ([`Path::second_derivative_bound`]).
    fn second_derivative_bound(&self, path: &dyn Path) -> f64 {
        let (c0, c1) = (self.map.column(0), self.map.column(1));
        let gram = Matrix2::new(c0.dot(&c0), c0.dot(&c1), c1.dot(&c0), c1.dot(&c1));
        let b = path.second_derivative_bound(&gram);
        if b.is_nan() {
            f64::INFINITY
        } else {
            b
        }
    }
}

/// What the controller predicts with: the linear model (1) and the desired state ξ_d(θ).
#[derive(Debug, Clone)]
pub struct Model {
    dynamics: LinearModel,
    equilibrium: Arc<dyn Equilibrium>,
}

impl Model {
    /// The model (1) with ξ_d of (15); the dimensions must agree.
    pub fn new(dynamics: LinearModel, equilibrium: impl Equilibrium + 'static) -> Result<Self, ModelError> {
        if equilibrium.nx() != dynamics.nx() {
            return Err(ModelError::Shape {
                matrix: "equilibrium",
                rows: equilibrium.nx(),
                cols: 1,
                expected: format!("n = {} rows (the state dimension of A)", dynamics.nx()),
            });
        }
        Ok(Model { dynamics, equilibrium: Arc::new(equilibrium) })
    }

    /// The linear model (1).
    pub fn dynamics(&self) -> &LinearModel {
        &self.dynamics
    }

    /// ξ_d(θ) and its derivatives.
    pub fn equilibrium(&self) -> &dyn Equilibrium {
        self.equilibrium.as_ref()
    }

    /// n.
    pub fn nx(&self) -> usize {
        self.dynamics.nx()
    }

    /// n_u.
    pub fn nu(&self) -> usize {
        self.dynamics.nu()
    }

    /// ξ_d (order 0), ∇ξ_d (1) or ∇²ξ_d (2) at θ on `path`.
    pub fn desired(&self, path: &dyn Path, theta: f64, order: usize) -> Vector {
        let mut out = Vector::zeros(self.nx());
        self.equilibrium.eval(&path.point(theta), order, &mut out);
        out
    }

    /// The state at rest at the path point θ: ξ_d(θ) (the initial condition of §IV's runs at θs).
    pub fn at_rest(&self, path: &dyn Path, theta: f64) -> Vector {
        self.desired(path, theta, 0)
    }

    /// Assumption 1 at θ = 0: ‖A ξ_d(0) − ξ_d(0)‖ with u = 0 (zero when ξ_d(0) is an equilibrium).
    pub fn equilibrium_residual(&self, path: &dyn Path) -> f64 {
        let xd = self.at_rest(path, 0.0);
        let mut next = Vector::zeros(self.nx());
        self.dynamics.step_into(&xd, &Vector::zeros(self.nu()), &mut next);
        (next - &xd).norm()
    }
}
