//! The GRU predictor: features, model files, training and the ETH/UCY benchmark.
//!
//! One test binary for the crate (each file a module), so the integration tests link once.

mod ethucy;
mod features;
mod model;
mod train;
