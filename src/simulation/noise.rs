//! A seeded standard-normal generator for measurement noise, so runs repeat exactly.

/// xorshift64* with Box–Muller.
#[derive(Debug, Clone)]
pub(crate) struct Gaussian {
    state: u64,
}

impl Gaussian {
    pub(crate) fn new(seed: u64) -> Self {
        Gaussian { state: seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1 }
    }

    fn uniform(&mut self) -> f64 {
        self.state ^= self.state >> 12;
        self.state ^= self.state << 25;
        self.state ^= self.state >> 27;
        let v = self.state.wrapping_mul(0x2545_F491_4F6C_DD1D);
        ((v >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// One standard-normal sample.
    pub(crate) fn sample(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}
