//! The paper's learned predictor of other agents (Sec. III-C): features (eq. 9-11), the GRU model
//! of Table A.2 with its normalisation in one safetensors file, and the planner's [`RnnPredictor`].
//!
//! The library does no IO, reads no clock and starts no threads: bytes and values in, values
//! out, the same on native and `wasm32-wasip2`. With the `train` feature it also builds
//! datasets from room recordings ([`dataset`]), trains deterministically ([`train`]) and
//! evaluates against constant velocity ([`eval`]), on the simulator's rooms and on the ETH/UCY
//! benchmark ([`ethucy`]).

pub mod features;
pub mod model;
pub mod rnn;

#[cfg(feature = "train")]
pub mod dataset;
#[cfg(feature = "train")]
pub mod ethucy;
#[cfg(feature = "train")]
pub mod eval;
#[cfg(feature = "train")]
pub mod train;

pub use features::{FEATURE_VERSION, FeatureConfig, Normalizer, TrackPoint};
pub use model::{GoalScope, ModelError, ModelMeta, PredictorModel};
pub use rnn::{ModelSet, ModelSetError, RnnPredictor};
pub use sds_planning::GoalKind;
