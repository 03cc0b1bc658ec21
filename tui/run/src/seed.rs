//! Seeding rooms: players added one after another, each among the ghosts of the earlier ones.

use std::sync::Arc;

use crate::error::{Context, Result};
use sds_core::dynamics::Kinematics;
use sds_core::recording::Recording;
use sds_core::scenario::{AgentSpec, GoalSpec, Scenario, Spawn};

use crate::catalog::Loaded;
use crate::run::{Factory, episode_seed, run_one};
use crate::store::Store;

/// How many social players a never-played room starts with.
pub const SEED_PLAYERS: usize = 8;

/// The spawn rule for a player who may meet others at their start: a fixed start becomes a free
/// spot in the room of that start (rooms and regions stay as they are).
pub fn free_spawn(scenario: &Scenario, spawn: &Spawn) -> Spawn {
    match spawn {
        Spawn::At(p) => scenario.map.room_at(p.position()).map_or(spawn.clone(), |r| Spawn::Region {
            area: r.area,
            heading: None,
            room: Some(r.name.clone()),
        }),
        other => other.clone(),
    }
}

/// The scenario as one player sees it: the human's entry becomes `kind` (for seeding rooms).
pub fn single_player(scenario: &Scenario, kind: &str) -> Scenario {
    let spec = scenario.agents.iter().find(|a| a.human).or(scenario.agents.first()).cloned().map(|a| {
        // Players come one after another, so a fixed start would sit on the previous player's
        // ghost: each draws a free spot in the room of that start instead.
        let spawn = free_spawn(scenario, &a.spawn);
        // Seeded players are pedestrians: a grid-moving start (the dqn agent's 10 px moves) is
        // that agent's formulation, not the crowd's, so a player of another kind walks.
        let kinematics = if a.kind == kind { a.kinematics } else { Kinematics::Unicycle };
        let mut player =
            AgentSpec { kinematics, human: false, goal: GoalSpec::Random, name: format!("{kind}-player"), spawn, ..a };
        crate::agents::play_as(&mut player, kind);
        player
    });
    Scenario { agents: spec.into_iter().collect(), ..scenario.clone() }
}

/// Plays `n` players one after another in `room`, each among the ghosts of the earlier ones,
/// exactly like the paper's data collection, saving each run. Returns the saved paths.
pub fn generate_room(
    store: &Store,
    room: &str,
    loaded: &Loaded,
    kind: &str,
    n: usize,
    seed: u64,
    factory: &Factory<'_>,
) -> Result<Vec<std::path::PathBuf>> {
    let player = Loaded { scenario: single_player(&loaded.scenario, kind), base: loaded.base.clone() };
    let mut ghosts: Vec<Arc<Recording>> = store.load_room(room)?.recordings;
    let mut saved = Vec::new();
    for i in 0..n {
        let s = episode_seed(seed, ghosts.len() as u64 + i as u64);
        let result = run_one(&player, &ghosts, s, factory)?;
        for rec in result.recordings {
            saved.push(store.save(room, &rec)?);
            ghosts.push(Arc::new(rec));
        }
    }
    Ok(saved)
}

/// The room a scenario plays in by default.
pub fn default_room(scenario: &Scenario) -> String {
    scenario.ghosts.clone().unwrap_or_else(|| scenario.name.clone())
}

/// A seed from the wall clock, for games nobody asked to reproduce.
pub fn clock_seed() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
}

/// How long (ticks) and how far (px beyond contact) a seeded player keeps off the scenario's
/// fixed start: one second, and the personal space (40 px) on top of touching.
const START_CLEAR_TICKS: u64 = 60;

/// Tries per seeded player before giving up on keeping the start clear.
const START_CLEAR_TRIES: u64 = 64;

/// The fixed starts of the scenario's agents with their radii.
fn fixed_starts(loaded: &Loaded) -> Vec<(sds_core::dynamics::Vec2, f64)> {
    loaded
        .scenario
        .agents
        .iter()
        .filter_map(|a| match &a.spawn {
            sds_core::scenario::Spawn::At(p) => Some((p.position(), a.radius)),
            _ => None,
        })
        .collect()
}

/// True when `rec` stays clear of every start during its first [`START_CLEAR_TICKS`] ticks.
fn keeps_clear(rec: &Recording, starts: &[(sds_core::dynamics::Vec2, f64)], personal_space: f64) -> bool {
    (0..START_CLEAR_TICKS)
        .filter_map(|t| rec.frame_at(t))
        .all(|f| starts.iter().all(|&(p, r)| f.pose.position().distance(p) >= r + rec.agent.radius + personal_space))
}

/// Seeds `room` with `n` players of `kind` one after another, each among the ghosts of the
/// earlier ones, like [`generate_room`], but a player who comes within the personal space of
/// the scenario's fixed start during the first second is played again with the next seed: the
/// trained agent stands there at tick 0 and cannot step out of a ghost that walks over it.
/// `sds rooms generate --clear-of-start` makes the same rooms.
pub fn seed_room_clear_of_start(
    store: &Store,
    room: &str,
    loaded: &Loaded,
    (kind, n): (&str, usize),
    seed: u64,
    factory: &Factory<'_>,
) -> Result<usize> {
    let starts = fixed_starts(loaded);
    let space = loaded.scenario.rules.personal_space;
    let player = Loaded { scenario: single_player(&loaded.scenario, kind), base: loaded.base.clone() };
    let mut ghosts: Vec<Arc<Recording>> = store.load_room(room)?.recordings;
    let mut saved = 0;
    for i in 0..n as u64 {
        let mut kept = None;
        for attempt in 0..START_CLEAR_TRIES {
            let s = episode_seed(seed, ghosts.len() as u64 + i + attempt * 1_000);
            let result = run_one(&player, &ghosts, s, factory)?;
            if result.recordings.iter().all(|r| keeps_clear(r, &starts, space)) {
                kept = Some(result.recordings);
                break;
            }
        }
        let recs =
            kept.with_context(|| format!("no seeded player kept clear of the start after {START_CLEAR_TRIES} tries"))?;
        for rec in recs {
            store.save(room, &rec)?;
            ghosts.push(Arc::new(rec));
            saved += 1;
        }
    }
    Ok(saved)
}

#[cfg(test)]
mod tests {
    use super::*;
    use sds_core::dynamics::Pose;

    /// A recording of one frame per tick at `at(tick)` (poses written over a grid run's).
    fn walker(at: impl Fn(u64) -> (f64, f64)) -> Recording {
        let loaded = crate::catalog::load("paper_fig5").unwrap();
        let mut ep = sds_core::episode::Episode::new(&loaded.scenario, &[], 0).unwrap();
        let idle =
            sds_core::agent::ActOutput::action(sds_core::dynamics::Action::Grid(sds_core::dynamics::GridMove::Up));
        for _ in 0..100 {
            ep.step_with(&[Some(Ok(idle.clone()))]);
        }
        let mut rec = ep.result().recordings.remove(0);
        for (t, f) in rec.frames.iter_mut().enumerate() {
            let (x, y) = at(t as u64);
            f.pose = Pose::new(x, y, 0.0);
        }
        rec
    }

    #[test]
    fn a_seeded_player_must_keep_off_the_start_for_the_first_second() {
        let loaded = crate::catalog::load("paper_fig5").unwrap();
        let starts = fixed_starts(&loaded);
        assert_eq!(starts, vec![(sds_core::dynamics::Vec2::new(400.0, 100.0), 10.0)]);
        // Contact (20 px) plus the personal space (40 px): 60 px from the start is clear.
        assert!(keeps_clear(&walker(|_| (460.0, 100.0)), &starts, 40.0));
        assert!(!keeps_clear(&walker(|_| (459.0, 100.0)), &starts, 40.0));
        // Walking over the start at tick 30 is refused, at tick 60 (after the first second) not.
        assert!(!keeps_clear(&walker(|t| (400.0, if t == 30 { 100.0 } else { 300.0 })), &starts, 40.0));
        assert!(keeps_clear(&walker(|t| (400.0, if t == 60 { 100.0 } else { 300.0 })), &starts, 40.0));
    }

    #[test]
    fn seeded_players_walk_unless_they_are_the_scenario_agent() {
        let fig5 = crate::catalog::load("paper_fig5").unwrap().scenario;
        assert_eq!(fig5.agents[0].kinematics, Kinematics::Grid { step: 10.0 });
        assert_eq!(single_player(&fig5, "social").agents[0].kinematics, Kinematics::Unicycle);
        assert_eq!(single_player(&fig5, "dqn").agents[0].kinematics, Kinematics::Grid { step: 10.0 });
    }
}
