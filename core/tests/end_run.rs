//! `Episode::end_run`: a run ended between ticks (a player who quits or leaves) ends as the world
//! ends runs itself, with a `Finished` event, the body gone from the world and from the others'
//! observations at once, and a recording that replays as a ghost.

use sds_core::agent::{ActOutput, Outcome};
use sds_core::dynamics::Action;
use sds_core::episode::Episode;
use sds_core::scenario::parse_scenario;
use sds_core::world::{Answer, Event};

fn two_walkers() -> Episode {
    let text = r#"
name = "end_run"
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
target = [590, 320]
spawn = { at = [140, 300] }
"#;
    let s = parse_scenario(text, "end_run.toml", &|_| None).expect("the test scenario parses");
    Episode::new(&s, &[], 7).expect("both walkers spawn")
}

fn forward() -> Answer {
    Some(Ok(ActOutput::action(Action::Unicycle { v_p: 1.0, v_r: 0.0 })))
}

#[test]
fn a_run_ended_between_ticks_finishes_like_any_other() {
    let mut ep = two_walkers();
    for _ in 0..30 {
        ep.step_with(&[forward(), forward()]);
    }
    let tick = ep.world.tick;
    let seen_before = ep.world.observe(1, &ep.config, Vec::new()).others.len();
    assert_eq!(seen_before, 1, "b sees a before a leaves");

    assert!(ep.end_run(0, Outcome::Timeout));
    let a = &ep.world.live[0];
    assert_eq!((a.outcome, a.end_tick), (Some(Outcome::Timeout), Some(tick)));
    assert!(!ep.world.bodies[a.id as usize].present);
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
    assert_eq!(ep.world.live[0].outcome, Some(Outcome::Timeout));

    // The world goes on for the others, and the ended run is recorded as it stood.
    ep.step_with(&[None, forward()]);
    assert_eq!(ep.world.tick, tick + 1);
    assert!(ep.world.live[1].outcome.is_none());
    let rec = &ep.result().recordings[0];
    assert_eq!(rec.outcome, Outcome::Timeout);
    assert_eq!(rec.frames.len() as u64, tick + 1);
}
