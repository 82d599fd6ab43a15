//! Input sequences over the horizon: u_k … u_{k+N−1} of (1) and v_k … v_{k+N−1} of (4), the decision
//! of (9)-(10) and (14), and the trajectory approximation û*, v̂* of §III-A-2.
//!
//! ```
//! use mpcc::plan::Plan;
//! let a = Plan::zeros(50, 2); // N = 50, two inputs
//! let mut b = a.clone();
//! b.v[3] = 0.1;
//! assert_eq!(a.distance(&b), (0.0, 0.1)); // (‖Δu‖, ‖Δv‖) of Procedure 1 step 5
//! ```

use crate::model::Vector;

/// Input sequences over the horizon: `u[i]`, `v[i]` at time k+i.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Plan {
    /// u_k..u_{k+N−1} (n_u each).
    pub u: Vec<Vector>,
    /// v_k..v_{k+N−1}, mm per sample.
    pub v: Vec<f64>,
}

impl Plan {
    /// The all-zero plan of Procedure 1 step 1, for `nu` inputs over `n` steps.
    pub fn zeros(n: usize, nu: usize) -> Self {
        Plan { u: vec![Vector::zeros(nu); n], v: vec![0.0; n] }
    }

    /// Horizon length.
    pub fn len(&self) -> usize {
        self.v.len()
    }

    /// True if the plan is empty.
    pub fn is_empty(&self) -> bool {
        self.v.is_empty()
    }

    /// Euclidean norms (‖u − other.u‖, ‖v − other.v‖) over the whole horizon (Procedure 1 step 5).
    pub fn distance(&self, other: &Plan) -> (f64, f64) {
        let du: f64 = self.u.iter().zip(&other.u).map(|(a, b)| (a - b).norm_squared()).sum();
        let dv: f64 = self.v.iter().zip(&other.v).map(|(a, b)| (a - b).powi(2)).sum();
        (du.sqrt(), dv.sqrt())
    }

    /// Copies `other` into this plan, reusing its buffers (no allocation when the sizes agree).
    pub fn copy_from(&mut self, other: &Plan) {
        self.u.truncate(other.len());
        for (a, b) in self.u.iter_mut().zip(&other.u) {
            assign(a, b);
        }
        for b in &other.u[self.u.len()..] {
            self.u.push(b.clone());
        }
        self.v.clear();
        self.v.extend_from_slice(&other.v);
    }
}

/// `*a = b`, in place when the lengths agree (nalgebra's `clone_from` allocates).
#[inline]
pub(crate) fn assign(a: &mut Vector, b: &Vector) {
    if a.len() == b.len() {
        a.copy_from(b);
    } else {
        *a = b.clone();
    }
}
