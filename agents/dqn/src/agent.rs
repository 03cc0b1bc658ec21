//! The bundled `dqn` agent: loads a checkpoint from the asset `weights` and plays greedily.

use sds_sdk::{Action, Agent, AgentInfo, Config, GridMove, Kinematics, Observation};

use crate::checkpoint::Checkpoint;
use crate::features::{FeatureSpec, features};
use crate::qnet::{ACTIONS, Action4, QNet};

/// The greedy DQN player's state for one episode.
#[derive(Debug, Clone)]
pub struct DqnAgent {
    net: QNet,
    spec: FeatureSpec,
    moves: u64,
    variant: String,
}

/// The SDK move for an output index.
#[must_use]
pub fn grid_move(index: usize) -> GridMove {
    match ACTIONS.get(index) {
        Some(Action4::Up) | None => GridMove::Up,
        Some(Action4::Down) => GridMove::Down,
        Some(Action4::Left) => GridMove::Left,
        Some(Action4::Right) => GridMove::Right,
    }
}

impl DqnAgent {
    /// The features of an observation after `moves` moves (what the network sees).
    #[must_use]
    pub fn observe(spec: &FeatureSpec, obs: &Observation, moves: u64) -> Vec<f32> {
        let others: Vec<(u32, [f64; 2])> = obs.others.iter().map(|o| (o.id, [o.pose.x, o.pose.y])).collect();
        features(spec, [obs.pose.x, obs.pose.y], moves, &others)
    }

    /// The network the agent plays with.
    #[must_use]
    pub fn net(&self) -> &QNet {
        &self.net
    }
}

impl Agent for DqnAgent {
    fn init(config: Config) -> Result<Self, String> {
        config.refuse_unknown_params(&[])?;
        let bytes = config.asset("weights").ok_or_else(|| {
            "the dqn agent needs an asset `weights` (a checkpoint from `sds train dqn`); add `assets = { weights = \"FILE.safetensors\" }` to the agent".to_string()
        })?;
        let ck = Checkpoint::from_bytes(bytes).map_err(|e| format!("asset `weights`: {e}"))?;
        match config.kinematics {
            Kinematics::Grid(step) if (step - ck.meta.grid_step).abs() < 1e-9 => {}
            Kinematics::Grid(step) => {
                return Err(format!(
                    "asset `weights`: trained with grid_step {} but the scenario moves {step} px per tick",
                    ck.meta.grid_step
                ));
            }
            Kinematics::Unicycle => return Err("the dqn agent needs `kinematics = \"grid\"`".into()),
        }
        Ok(Self { net: ck.net, spec: ck.meta.features, moves: 0, variant: ck.meta.variant })
    }

    fn info(&self) -> AgentInfo {
        AgentInfo::new("dqn", env!("CARGO_PKG_VERSION"), &format!("greedy deep Q-network ({})", self.variant))
    }

    fn act(&mut self, obs: &Observation) -> Action {
        let f = Self::observe(&self.spec, obs, self.moves);
        self.moves += 1;
        Action::grid(grid_move(self.net.greedy(&f)))
    }
}
