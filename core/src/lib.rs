//! `sds-core`: the deterministic, IO-free simulator behind the Social Distancing Simulator.
//!
//! The core takes text and bytes and returns values: it never touches files, clocks, threads
//! or terminals. Same seed and inputs give bit-identical results.

pub mod agent;
pub mod dynamics;
pub mod goal;
pub mod map;
