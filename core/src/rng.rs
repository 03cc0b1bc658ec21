//! The simulator's seeded generator and seed derivation, from `sds-kernel` where guests share
//! them; their streams are pinned there.

pub use sds_kernel::rng::{derive_seed, hash_str, splitmix64};

/// xoshiro256**, the generator behind every seeded spawn and goal draw.
pub type Rng = sds_kernel::Xoshiro256;
