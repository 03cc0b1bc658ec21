//! The `sds` application: scenario catalogue, room store, headless runs and benchmarks.
//!
//! The binary (`main.rs`) only parses arguments and calls into these modules.

pub mod agents;
pub mod bench;
pub mod catalog;
pub mod run;
pub mod store;
