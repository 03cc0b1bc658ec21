//! A seeded xoshiro256** generator for weight initialisation and sampling.

use sds_kernel::Xoshiro256;

/// xoshiro256** from the shared kernel, with the samplers training needs; the same seed gives
/// the same stream everywhere.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rng(Xoshiro256);

impl Rng {
    /// A generator seeded with `seed` (any value, zero included).
    #[must_use]
    pub fn new(seed: u64) -> Self {
        Self(Xoshiro256::new(seed))
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }

    /// Uniform in `[0, 1)` with 24 random bits.
    pub fn next_f32(&mut self) -> f32 {
        self.0.next_f32()
    }

    /// Uniform in `[0, 1)` with 53 random bits.
    pub fn next_f64(&mut self) -> f64 {
        self.0.next_f64()
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.next_f32()
    }

    /// Uniform integer in `0..n` (`0` when `n == 0`), by multiply-shift on the top 32 bits.
    ///
    /// Not the kernel's 128-bit `below`: the two draw a different index about once in 2^32 / n
    /// calls, and every shipped model's training run (replay sampling, shuffles) drew with this
    /// one, so its figures reproduce only with it.
    pub fn below(&mut self, n: usize) -> usize {
        let n64 = n as u64;
        if n64 <= u64::from(u32::MAX) {
            usize::try_from(((self.next_u64() >> 32) * n64) >> 32).unwrap_or(0)
        } else {
            usize::try_from(self.next_u64() % n64).unwrap_or(0)
        }
    }

    /// A standard normal sample (Box–Muller with `libm`, so identical on every target).
    pub fn normal(&mut self) -> f32 {
        let u1 = 1.0 - self.next_f64(); // (0, 1]
        let u2 = self.next_f64();
        #[expect(clippy::cast_possible_truncation, reason = "the sample is wanted in f32")]
        let v = (libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(std::f64::consts::TAU * u2)) as f32;
        v
    }
}
