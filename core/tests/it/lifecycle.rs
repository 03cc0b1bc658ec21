//! How runs end and worlds move outside a step: `Episode::end_run` (a player who quits or leaves
//! ends like any run, with a `Finished` event, gone from the others' observations at once),
//! `World::seek` (a replay moved to any tick is the world stepping there would have left, ghosts'
//! poses, presence and last actions included; a world with live agents is not moved) and
//! `World::resume` (a world rebuilt round runs under way keeps them as they were, renumbered).

use std::sync::Arc;

use proptest::prelude::*;
use sds_core::agent::{ActOutput, Outcome};
use sds_core::dynamics::Action;
use sds_core::episode::Episode;
use sds_core::recording::Recording;
use sds_core::scenario::{Scenario, parse_scenario};
use sds_core::world::{Answer, Event};

const SCENARIO: &str = r#"
name = "lifecycle"
time_limit = 100.0
[map]
name = "m"
width = 600
height = 600
walls = []
[[agents]]
name = "a"
kind = "walker"
goal = "point"
target = [590, 300]
spawn = { at = [100, 300] }
[[agents]]
name = "b"
kind = "walker"
goal = "point"
target = [300, 590]
spawn = { at = [300, 100] }
"#;

fn scenario() -> Scenario {
    parse_scenario(SCENARIO, "lifecycle.toml", &|_| None).expect("the test scenario parses")
}

/// Two walkers' recordings: `a` walks and turns for 200 ticks, `b` stops after 120.
fn recordings() -> Vec<Arc<Recording>> {
    let mut ep = Episode::new(&scenario(), &[], 3).expect("both walkers spawn");
    for t in 0..200u32 {
        let a = Action::Unicycle { v_p: 1.5, v_r: if t % 50 < 25 { 1.0 } else { -1.0 } };
        let b = (t < 120).then(|| Ok(ActOutput::action(Action::Unicycle { v_p: 1.0, v_r: 0.5 })));
        ep.step_with(&[Some(Ok(ActOutput::action(a))), b]);
    }
    ep.result().recordings.into_iter().map(Arc::new).collect()
}

/// A replay world: no live agents, the recordings as ghosts.
fn replay(recs: &[Arc<Recording>]) -> Episode {
    let s = Scenario { agents: Vec::new(), time_limit: 400, ..scenario() };
    Episode::new(&s, recs, 0).expect("a replay has nobody to spawn")
}

/// What anyone can see of the bodies: an absent body's pose is nobody's business.
fn state(ep: &Episode) -> Vec<String> {
    ep.world
        .bodies()
        .iter()
        .map(|b| match b.present {
            true => format!("{} at {:?} after {:?}", b.id, b.pose, b.last_action),
            false => format!("{} absent", b.id),
        })
        .collect()
}

proptest! {
    #[test]
    fn seeking_is_stepping(target in 0u64..260, from in 0u64..260) {
        let recs = recordings();
        let mut stepped = replay(&recs);
        for _ in 0..target {
            stepped.step_with(&[]);
        }
        let mut sought = replay(&recs);
        for _ in 0..from {
            sought.step_with(&[]);
        }
        let rules = sought.config.rules;
        prop_assert!(sought.world.seek(target, &rules));
        prop_assert_eq!(sought.world.tick(), target);
        prop_assert_eq!(state(&sought), state(&stepped));
    }
}

#[test]
fn a_world_with_live_agents_is_not_sought() {
    let mut ep = Episode::new(&scenario(), &recordings(), 1).expect("both walkers spawn");
    let before = state(&ep);
    let rules = ep.config.rules;
    assert!(!ep.world.seek(50, &rules));
    assert_eq!((ep.world.tick(), state(&ep)), (0, before));
}

#[test]
fn a_resumed_world_keeps_its_runs_and_places_its_ghosts() {
    let recs = recordings();
    // Two walkers 60 ticks into their runs among the recordings' ghosts.
    let mut ep = Episode::new(&scenario(), &recs, 5).expect("both walkers spawn");
    let go = || Some(Ok(ActOutput::action(Action::Unicycle { v_p: 1.0, v_r: 0.2 })));
    for _ in 0..60 {
        ep.step_with(&[go(), go()]);
    }
    // The room keeps the second walker only, and the ghosts change to the first recording alone.
    let carried = vec![(ep.world.live()[1].clone(), ep.world.bodies()[1].clone())];
    let rules = ep.config.rules;
    let world =
        sds_core::world::World::resume(Arc::clone(ep.world.map()), carried, vec![Arc::clone(&recs[0])], 60, &rules);
    assert_eq!(world.tick(), 60);
    let (agent, body) = (&world.live()[0], &world.bodies()[0]);
    assert_eq!((agent.id, body.id), (0, 0));
    assert_eq!(agent.name, ep.world.live()[1].name);
    assert_eq!(agent.frames, ep.world.live()[1].frames, "the run so far is kept");
    assert_eq!(agent.stats.ticks, ep.world.live()[1].stats.ticks);
    assert_eq!(body.pose, ep.world.bodies()[1].pose);
    // The ghost stands where the same recording's ghost stands in the old world, last action too.
    let old_ghost =
        ep.world.bodies().iter().find(|b| matches!(b.role, sds_core::world::Role::Ghost { track: 0 })).unwrap();
    let new_ghost = &world.bodies()[1];
    assert_eq!(
        (new_ghost.pose, new_ghost.present, new_ghost.last_action),
        (old_ghost.pose, old_ghost.present, old_ghost.last_action)
    );
    // Observations come through the rebuilt grid: the walker sees exactly that ghost.
    let seen = world.observe(0, &ep.config, Vec::new());
    assert_eq!(seen.others.iter().map(|o| o.id).collect::<Vec<_>>(), vec![1]);
    assert_eq!(seen.others[0].pose, old_ghost.pose);
}

fn forward() -> Answer {
    Some(Ok(ActOutput::action(Action::Unicycle { v_p: 1.0, v_r: 0.0 })))
}

#[test]
fn a_run_ended_between_ticks_finishes_like_any_other() {
    let mut ep = Episode::new(&scenario(), &[], 7).expect("both walkers spawn");
    for _ in 0..30 {
        ep.step_with(&[forward(), forward()]);
    }
    let tick = ep.world.tick();
    let seen_before = ep.world.observe(1, &ep.config, Vec::new()).others.len();
    assert_eq!(seen_before, 1, "b sees a before a leaves");

    assert!(ep.end_run(0, Outcome::Timeout));
    let a = &ep.world.live()[0];
    assert_eq!((a.outcome, a.end_tick), (Some(Outcome::Timeout), Some(tick)));
    assert!(!ep.world.bodies()[a.id as usize].present);
    assert!(matches!(
        ep.events.last(),
        Some(Event::Finished { tick: t, agent: 0, outcome: Outcome::Timeout }) if *t == tick
    ));
    // The others' very next observation no longer has it: the grid was rebuilt.
    assert!(ep.world.observe(1, &ep.config, Vec::new()).others.is_empty());

    // Ending it again, or a slot that does not exist, changes nothing.
    let events = ep.events.len();
    assert!(!ep.end_run(0, Outcome::Success));
    assert!(!ep.end_run(9, Outcome::Timeout));
    assert_eq!(ep.events.len(), events);
    assert_eq!(ep.world.live()[0].outcome, Some(Outcome::Timeout));

    // The world goes on for the others, and the ended run is recorded as it stood.
    ep.step_with(&[None, forward()]);
    assert_eq!(ep.world.tick(), tick + 1);
    assert!(ep.world.live()[1].outcome.is_none());
    let rec = &ep.result().recordings[0];
    assert_eq!(rec.outcome, Outcome::Timeout);
    assert_eq!(rec.frames.len() as u64, tick + 1);
}
