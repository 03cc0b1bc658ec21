//! Sandboxed agents in a real episode (`sds_core::episode`): a faulting agent stops, the others
//! reach their goals, and the whole result replays identically.

use sds_core::agent::{Controller, FaultKind, Outcome};
use sds_core::episode::{Episode, EpisodeResult, run_episode};
use sds_core::world::Event;
use sds_host::{Host, HostConfig, Limits};

const SCENARIO: &str = r#"
name = "sandbox"
map = "open"
time_limit = 10.0

[[agents]]
name = "bad"
kind = "hostile"
goal = "isolate"
spawn = { at = [300, 300] }
params = { mode = "panic", tick = "30" }
memory_mib = 32

[[agents]]
name = "walker"
kind = "greedy"
goal = "blue-gem"
spawn = { at = [500, 500] }

[[agents]]
name = "example"
kind = "example"
goal = "red-gem"
spawn = { at = [100, 100] }
"#;

fn run(host: &Host) -> EpisodeResult {
    let scenario = crate::support::scenario(SCENARIO, "sandbox.toml");
    let episode = Episode::new(&scenario, &[], 11).expect("agents spawn");
    let mut controllers: Vec<Box<dyn Controller>> = episode
        .setups
        .iter()
        .zip(&scenario.agents)
        .map(|(setup, spec)| {
            let bytes =
                sds_bundled::bundled(&setup.kind).or_else(|| sds_bundled::hostile(&setup.kind)).expect("known kind");
            let plugin = host.load(&setup.kind, bytes).expect("loads");
            Box::new(plugin.controller(Limits::from_scenario(&spec.limits))) as Box<dyn Controller>
        })
        .collect();
    run_episode(episode, &mut controllers)
}

#[test]
fn a_faulting_agent_stops_and_the_others_reach_their_goals() {
    let host = Host::new(HostConfig::default()).expect("engine");
    let result = run(&host);
    let faults: Vec<(u64, FaultKind)> = result
        .events
        .iter()
        .filter_map(|e| match e {
            Event::Fault { tick, kind, .. } => Some((*tick, *kind)),
            _ => None,
        })
        .collect();
    assert_eq!(faults, vec![(30, FaultKind::Trap)]);
    let outcomes: Vec<(&str, Outcome)> = result.metrics.iter().map(|m| (m.agent.as_str(), m.outcome)).collect();
    assert_eq!(outcomes, vec![("bad", Outcome::Fault), ("walker", Outcome::Success), ("example", Outcome::Success)]);
    assert_eq!(run(&host), result, "the episode replays bit for bit");
}
