//! The agent's deterministic random source, so it never reads std randomness.

/// SplitMix64 from the shared kernel: one u64 of state, good enough for personal variation and
/// noise.
pub type Rng = sds_sdk::kernel::SplitMix64;
