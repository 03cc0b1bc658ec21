//! An example custom agent: turn towards the goal target and walk there, slowing down near it.

use sds_sdk::{Action, Agent, AgentInfo, Config, LogLevel, Observation, clamp_action, log};

/// Walks towards its goal target; stands still for goals without one.
pub struct Walker {
    /// Top speed in px/tick, from the scenario parameter `speed` (default 1.5).
    speed: f64,
}

impl Agent for Walker {
    fn init(config: Config) -> Result<Self, String> {
        // A misspelt parameter is an error naming it, not a default silently kept.
        config.refuse_unknown_params(&["speed"])?;
        let speed = match config.param("speed") {
            Some(s) => s.parse().map_err(|_| format!("speed {s:?} is not a number"))?,
            None => 1.5,
        };
        log(LogLevel::Info, &format!("{} walks at {speed} px/tick", config.name));
        Ok(Walker { speed })
    }

    fn info(&self) -> AgentInfo {
        AgentInfo::new("example", env!("CARGO_PKG_VERSION"), "walks straight to its goal")
    }

    fn act(&mut self, obs: &Observation) -> Action {
        let Some(target) = obs.goal.target else {
            return Action::stop();
        };
        let turn = obs.pose.bearing_to(target);
        let distance = obs.pose.position().distance(target);
        // Walk only when roughly facing the target; turn at most 2 degrees per tick.
        let v_p = if turn.abs() < 45.0 { (distance / 10.0).min(self.speed) } else { 0.0 };
        Action::unicycle(clamp_action(v_p), clamp_action(turn))
    }
}

sds_sdk::export_agent!(Walker);

#[cfg(test)]
mod tests {
    #[test]
    fn the_readme_shows_this_file() {
        let readme = include_str!("../../README.md");
        let source = include_str!("lib.rs");
        let example = source.split("\n#[cfg(test)]").next().unwrap_or(source);
        assert!(readme.contains(example), "agents/README.md must show agents/example/src/lib.rs");
    }
}
