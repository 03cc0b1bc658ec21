//! The researcher's bench: tournaments with statistics and plots, the trainers (DQN, GRU
//! predictor), the predictor evaluations and the ETH/UCY import and benchmark.
//!
//! Everything here runs headless and writes files atomically; it builds on `sds-run` and never on
//! the game or the server.

pub mod error;
pub mod ethucy;
pub mod eval_predictor;
pub mod plot;
pub mod tournament;
pub mod train_dqn;
pub mod train_predictor;
