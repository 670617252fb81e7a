//! The integration tests' deterministic PRNG (xorshift64; the unit tests' is
//! src/model/testutil_rod.rs, which integration tests cannot reach).

pub struct Rng(pub u64);

impl Rng {
    /// Uniform in [−1, 1).
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}
