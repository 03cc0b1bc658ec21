//! What the simulator and its guest agents both need, written once: the angle wrap, the eq. 6
//! unicycle tick, the guests' plane vector, the seeded generators, the goal vocabulary and the three-rooms world's numbers.
//!
//! The core and every guest (compiled to `wasm32-wasip2`) link this crate, so a guest that
//! predicts where someone will be uses the very arithmetic the simulator moves them with. It
//! has no dependencies beyond `libm` (the same transcendental functions on every target) and,
//! behind a feature, `serde`.

pub mod goal;
pub mod rng;
pub mod unicycle;
pub mod vec2;
pub mod world;

pub use goal::{GemColor, GoalKind, GoalRules};
pub use rng::{SplitMix64, Xoshiro256, derive_seed, hash_str, splitmix64};
pub use unicycle::{unicycle_step, wrap_degrees, wrap_degrees_rounding};
pub use vec2::Vec2;
