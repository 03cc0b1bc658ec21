//! The seeded generators, written once: SplitMix64 and xoshiro256**, whose streams are fixed
//! forever.
//!
//! We do not use `rand`: its range-sampling algorithms may change between versions, and
//! recordings must replay bit-exactly years later. Every stream here is pinned by a test.

/// SplitMix64 step, used to expand seeds and derive sub-seeds.
pub fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Derives a seed from a master seed and a path of integers, e.g. (episode, agent slot).
///
/// Different paths give independent-looking seeds; the same path always gives the same seed.
pub fn derive_seed(master: u64, path: &[u64]) -> u64 {
    let mut state = master;
    let mut out = splitmix64(&mut state);
    for &p in path {
        state ^= p.wrapping_mul(0xD6E8_FEB8_6659_FD93).wrapping_add(out);
        out = splitmix64(&mut state);
    }
    out
}

/// Hashes a string into a seed component (FNV-1a), for deriving seeds from names.
pub fn hash_str(s: &str) -> u64 {
    s.bytes().fold(0xCBF2_9CE4_8422_2325, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01B3))
}

/// 53 random bits as a float in [0, 1).
fn unit_f64(bits: u64) -> f64 {
    #[expect(clippy::cast_precision_loss, reason = "53 bits fit an f64 mantissa exactly")]
    let v = (bits >> 11) as f64;
    v * (1.0 / 9_007_199_254_740_992.0)
}

/// SplitMix64 as a generator: one u64 of state, cheap, good enough for sampling and noise.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator whose state starts at `seed` (any value, zero included).
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        splitmix64(&mut self.state)
    }

    /// Uniform in [0, 1), 53 random bits.
    pub fn unit(&mut self) -> f64 {
        unit_f64(self.next_u64())
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform in [-1, 1).
    pub fn signed(&mut self) -> f64 {
        self.range(-1.0, 1.0)
    }

    /// A fair coin.
    pub fn coin(&mut self) -> bool {
        self.next_u64() >> 63 == 1
    }
}

/// xoshiro256**, seeded through SplitMix64.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Xoshiro256 {
    s: [u64; 4],
}

impl Xoshiro256 {
    /// A generator seeded with `seed` (any value, zero included).
    pub fn new(seed: u64) -> Self {
        let mut st = seed;
        Self { s: [splitmix64(&mut st), splitmix64(&mut st), splitmix64(&mut st), splitmix64(&mut st)] }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let result = self.s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1), 53 random bits.
    pub fn next_f64(&mut self) -> f64 {
        unit_f64(self.next_u64())
    }

    /// Uniform in [0, 1), 24 random bits.
    pub fn next_f32(&mut self) -> f32 {
        #[expect(clippy::cast_precision_loss, reason = "24 bits fit an f32 mantissa exactly")]
        let v = (self.next_u64() >> 40) as f32;
        v * (1.0 / 16_777_216.0)
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }

    /// Uniform integer in [0, n), `n = 0` read as 1, by a 128-bit multiply-shift (bias below
    /// n / 2^64, irrelevant at our sizes).
    pub fn below(&mut self, n: u64) -> u64 {
        ((u128::from(self.next_u64()) * u128::from(n.max(1))) >> 64) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix_and_fnv_match_their_published_vectors() {
        // Vigna's SplitMix64 from state 0, and the FNV-1a 64-bit test vectors.
        assert_eq!(splitmix64(&mut 0), 0xE220_A839_7B1D_CDAF);
        assert_eq!(
            [hash_str(""), hash_str("a"), hash_str("foobar")],
            [0xCBF2_9CE4_8422_2325, 0xAF63_DC4C_8601_EC8C, 0x8594_4171_F739_67E8]
        );
    }

    // xoshiro256** reference: state {1, 2, 3, 4} gives 11520, 0, 1509978240, 1215971899390074240.
    #[test]
    fn xoshiro_matches_the_reference_implementation() {
        let mut r = Xoshiro256 { s: [1, 2, 3, 4] };
        let got: Vec<u64> = (0..4).map(|_| r.next_u64()).collect();
        assert_eq!(got, [11_520, 0, 1_509_978_240, 1_215_971_899_390_074_240]);
    }

    #[test]
    fn streams_are_frozen() {
        // Recordings and every seeded figure depend on these; a change must fail here first.
        let mut x = Xoshiro256::new(42);
        let mut m = SplitMix64::new(42);
        let xs: Vec<u64> = (0..2).map(|_| x.next_u64()).collect();
        let ms: Vec<u64> = (0..2).map(|_| m.next_u64()).collect();
        assert_eq!(xs, [1_546_998_764_402_558_742, 6_990_951_692_964_543_102]);
        assert_eq!(ms, [13_679_457_532_755_275_413, 2_949_826_092_126_892_291]);
        let seeds = [derive_seed(1, &[2, 3]), derive_seed(1, &[3, 2]), derive_seed(1, &[2]), derive_seed(1, &[])];
        assert_eq!(
            seeds,
            [35_541_017_812_290_143, 3_857_191_199_132_580_114, 3_086_763_086_928_833_874, 10_451_216_379_200_822_465]
        );
    }

    #[test]
    fn below_hits_every_value_evenly_and_reads_zero_as_one() {
        let mut r = Xoshiro256::new(7);
        let mut counts = [0u32; 5];
        for _ in 0..50_000 {
            counts[usize::try_from(r.below(5)).unwrap()] += 1;
        }
        assert!(counts.iter().all(|&c| (9_000..11_000).contains(&c)), "{counts:?}");
        assert_eq!(r.below(0), 0);
    }

    #[test]
    fn floats_stay_in_range() {
        let mut x = Xoshiro256::new(3);
        let mut m = SplitMix64::new(3);
        for _ in 0..10_000 {
            assert!((0.0..1.0).contains(&x.next_f64()));
            assert!((0.0..1.0).contains(&x.next_f32()));
            assert!((0.0..1.0).contains(&m.unit()));
            assert!((-1.0..1.0).contains(&m.signed()));
        }
    }
}
