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

/// Runs `scenario` with seed `seed`, every agent a bundled (or hostile) component in `host`.
fn run_sandboxed(host: &Host, scenario: &sds_core::scenario::Scenario, seed: u64) -> EpisodeResult {
    let episode = Episode::new(scenario, &[], seed).expect("agents spawn");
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

fn run(host: &Host) -> EpisodeResult {
    run_sandboxed(host, &crate::support::scenario(SCENARIO, "sandbox.toml"), 11)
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

/// The bundled walkers on a map of many walls (121 pillars, 40 px apart), inside wasm with the
/// default act budget: they replan their route every tick, which ran out of fuel on the first
/// tick before the visibility graph was prepared once per map (docs/BENCHMARKS.md, "Fuel per
/// act"). Four seconds of two `orca` and two `social-force` walkers crossing it: no faults.
#[test]
fn walkers_route_a_map_of_many_walls_within_their_budget() {
    let walls: Vec<String> = (0..121)
        .map(|k| format!("{{ x = {}, y = {}, w = 10, h = 10 }}", 45 + (k % 11) * 50, 45 + (k / 11) * 50))
        .collect();
    let mut toml = format!(
        "name = \"forest\"\ntime_limit = 4.0\n\n[map]\nname = \"forest\"\nwidth = 600\nheight = 600\nwalls = [{}]\n",
        walls.join(", ")
    );
    for (i, (kind, at, to)) in [
        ("orca", [20, 20], [580, 580]),
        ("orca", [580, 20], [20, 580]),
        ("social-force", [580, 580], [20, 20]),
        ("social-force", [20, 580], [580, 20]),
    ]
    .iter()
    .enumerate()
    {
        toml.push_str(&format!(
            "\n[[agents]]\nname = \"w{i}\"\nkind = \"{kind}\"\ngoal = \"point\"\ntarget = [{}, {}]\nspawn = {{ at = [{}, {}] }}\n",
            to[0], to[1], at[0], at[1]
        ));
    }
    let scenario = crate::support::scenario(&toml, "forest.toml");
    let result = run_sandboxed(&Host::new(HostConfig::default()).expect("engine"), &scenario, 3);
    let faults: Vec<&Event> = result.events.iter().filter(|e| matches!(e, Event::Fault { .. })).collect();
    assert!(faults.is_empty(), "{faults:?}");
    let moved = result.metrics.iter().all(|m| m.path_length > 50.0);
    assert!(moved, "{:?}", result.metrics.iter().map(|m| m.path_length).collect::<Vec<_>>());
}
