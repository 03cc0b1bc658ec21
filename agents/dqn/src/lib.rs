//! The paper's pipeline 2 (Sec. III-E, Table A.1): a deep Q-network over grid moves, as a bundled
//! WebAssembly agent and, behind the `train` feature, the native trainer that produces its weights.
//!
//! The pieces the agent and the trainer share live here so that both run the same code: the
//! state features ([`features`]), the reward of eq. 22 ([`reward`]), the action set
//! ([`ACTIONS`]), the Q-network on [`sds_nn::Mlp`] ([`QNet`]) and the checkpoint format
//! ([`Checkpoint`], safetensors with metadata).
//!
//! The agent loads the checkpoint from the asset `weights` and plays greedily. The trainer
//! (`train` feature, [`train::Trainer`]) steps `sds-core` episodes in-process: pure and
//! deterministic, with no IO and no clock.

mod agent;
mod checkpoint;
mod features;
mod qnet;
mod reward;
#[cfg(feature = "train")]
pub mod train;

pub use agent::{DqnAgent, grid_move};
pub use checkpoint::{CHECKPOINT_FORMAT, CHECKPOINT_VERSION, Checkpoint, CheckpointMeta, DqnError};
pub use features::{FEATURE_VERSION, FeatureKind, FeatureSpec, features};
pub use qnet::{ACTIONS, Action4, PAPER_HIDDEN, QNet, argmax};
pub use reward::{RewardCase, RewardConfig, move_reward, reward};

sds_sdk::export_agent!(DqnAgent);
