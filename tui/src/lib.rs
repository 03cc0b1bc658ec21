//! The `sds` application: the terminal game, scenario catalogue, room store, headless runs, benchmarks.
//!
//! The binary (`main.rs`) only parses arguments and calls into these modules.

pub mod agent_new;
pub mod agentlog;
pub mod agents;
pub mod app;
pub mod bench;
pub mod bounded;
pub mod catalog;
pub mod ethucy;
pub mod eval_predictor;
pub mod input;
pub mod play;
pub mod run;
pub mod serve;
pub mod store;
pub mod term;
pub mod tournament;
pub mod train_dqn;
pub mod train_predictor;
pub mod view;
