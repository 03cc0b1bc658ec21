//! Native test doubles for the observe/act interface (feature `testing`); the product's agents are WASM.

use crate::agent::{ActOutput, AgentConfig, AgentFault, AgentInfo, Controller, FaultKind, Observation};
use crate::dynamics::{Action, Vec2, wrap_degrees};
use crate::goal::GoalKind;
use crate::rng::Rng;

fn info(name: &str) -> AgentInfo {
    AgentInfo { name: name.into(), version: "test".into(), description: "native test double".into() }
}

/// Plays a fixed list of actions, then stands still.
#[derive(Debug, Clone, Default)]
pub struct Scripted {
    /// The actions, one per tick.
    pub actions: Vec<Action>,
    next: usize,
}

impl Scripted {
    /// A double that plays `actions`.
    pub fn new(actions: Vec<Action>) -> Self {
        Self { actions, next: 0 }
    }
}

impl Controller for Scripted {
    fn init(&mut self, _: &AgentConfig) -> Result<AgentInfo, AgentFault> {
        Ok(info("scripted"))
    }
    fn act(&mut self, _: &Observation) -> Result<ActOutput, AgentFault> {
        let a = self.actions.get(self.next).copied().unwrap_or(Action::STOP);
        self.next += 1;
        Ok(ActOutput::action(a))
    }
}

/// Steers toward its target (or away from / toward the nearest agent for isolate / socialize).
#[derive(Debug, Clone, Default)]
pub struct Seek;

/// Turn rate and speed that steer a unicycle at `pose` toward `aim`.
pub fn steer(obs: &Observation, aim: Vec2, speed: f64) -> Action {
    let p = obs.pose.position();
    let d = aim - p;
    let want = libm::atan2(d.y, d.x).to_degrees();
    let err = wrap_degrees(want - obs.pose.theta);
    let v_r = err.clamp(-2.0, 2.0);
    // Slow down while facing away, so turns happen in place rather than in wide loops.
    let v_p = if err.abs() > 60.0 { 0.2 } else { speed * (1.0 - err.abs() / 90.0) };
    Action::Unicycle { v_p: v_p.clamp(-2.0, 2.0), v_r }
}

impl Controller for Seek {
    fn init(&mut self, _: &AgentConfig) -> Result<AgentInfo, AgentFault> {
        Ok(info("seek"))
    }
    fn act(&mut self, obs: &Observation) -> Result<ActOutput, AgentFault> {
        let p = obs.pose.position();
        let nearest =
            obs.others.iter().min_by(|a, b| a.pose.position().distance(p).total_cmp(&b.pose.position().distance(p)));
        let action = match (obs.goal.kind, obs.goal.target, nearest) {
            (GoalKind::Isolate, _, Some(n)) => steer(obs, p + (p - n.pose.position()), 2.0),
            (GoalKind::Socialize, _, Some(n)) if n.pose.position().distance(p) > 35.0 => {
                steer(obs, n.pose.position(), 2.0)
            }
            (_, Some(t), _) => steer(obs, t, 2.0),
            _ => Action::STOP,
        };
        Ok(ActOutput::action(action))
    }
}

/// Walks at a steady speed and changes heading at random: cheap, deterministic traffic.
#[derive(Debug, Clone)]
pub struct Wander {
    rng: Rng,
    turn: f64,
}

impl Default for Wander {
    fn default() -> Self {
        Self { rng: Rng::new(0), turn: 0.0 }
    }
}

impl Controller for Wander {
    fn init(&mut self, cfg: &AgentConfig) -> Result<AgentInfo, AgentFault> {
        self.rng = Rng::new(cfg.seed);
        Ok(info("wander"))
    }
    fn act(&mut self, _: &Observation) -> Result<ActOutput, AgentFault> {
        if self.rng.below(30) == 0 {
            self.turn = self.rng.range(-2.0, 2.0);
        }
        Ok(ActOutput::action(Action::Unicycle { v_p: 1.5, v_r: self.turn }))
    }
}

/// Misbehaves on purpose at a given tick.
#[derive(Debug, Clone)]
pub struct Faulty {
    /// Tick at which it misbehaves.
    pub at: u64,
    /// Answer a NaN action instead of an error.
    pub nan: bool,
}

impl Controller for Faulty {
    fn init(&mut self, _: &AgentConfig) -> Result<AgentInfo, AgentFault> {
        Ok(info("faulty"))
    }
    fn act(&mut self, obs: &Observation) -> Result<ActOutput, AgentFault> {
        match (obs.tick >= self.at, self.nan) {
            (false, _) => Ok(ActOutput::action(Action::Unicycle { v_p: 1.0, v_r: 0.0 })),
            (true, true) => Ok(ActOutput::action(Action::Unicycle { v_p: f64::NAN, v_r: 0.0 })),
            (true, false) => Err(AgentFault::new(FaultKind::Trap, "test double trapped on purpose")),
        }
    }
}
