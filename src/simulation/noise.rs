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

#[cfg(test)]
mod tests {
    use super::Gaussian;

    /// The first draws of seed 7 against xorshift64* and Box–Muller computed independently (in
    /// Python, with its own integers and libm): the uniforms bit for bit, the normals to 4 ulp
    /// (ln and cos of two libms may differ in the last bits).
    #[test]
    fn seed_7_draws_the_reference_sequence() {
        let mut g = Gaussian::new(7);
        let u: Vec<f64> = (0..4).map(|_| g.uniform()).collect();
        assert_eq!(u, [0.4028146038562343, 0.40584125598796356, 0.5910434835296532, 0.06387438652601135]);
        let mut g = Gaussian::new(7);
        for expected in [-1.1193414664238044, 0.9440506457890084] {
            let x = g.sample();
            assert!((x - expected).abs() <= 4.0 * f64::EPSILON * expected.abs(), "{x} vs {expected}");
        }
    }
}
