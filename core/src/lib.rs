//! `sds-core`: the deterministic, IO-free simulator behind the Social Distancing Simulator.
//!
//! The core takes text and bytes and returns values: it never touches files, clocks, threads
//! or terminals. Same seed and inputs give bit-identical results.

pub mod agent;
pub mod broadphase;
pub mod dynamics;
pub mod episode;
pub mod ethucy;
pub mod goal;
pub mod limits;
pub mod map;
pub mod metrics;
pub mod oracle;
pub mod recording;
pub mod rng;
pub mod scenario;
pub mod stats;
#[cfg(any(test, feature = "testing"))]
pub mod testing;
pub mod world;
