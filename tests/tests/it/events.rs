//! Golden event logs for small fixtures: contact onsets, wall contacts, goal rules, faults, timeouts.

use sds_core::agent::Controller;
use sds_core::dynamics::Action;
use sds_core::episode::{Episode, run_episode};
use sds_core::testing::{Faulty, Scripted, Seek};
use sds_core::world::Event;

const OPEN: &str = r#"
[map]
width = 600
height = 600
walls = [{ x = 400, y = 0, w = 20, h = 600 }]
gems = [{ color = "red", at = [300, 300] }]
[rules]
isolate_hold = 0.5
socialize_hold = 0.5
"#;

fn forward(n: usize) -> Box<dyn Controller> {
    Box::new(Scripted::new(vec![Action::Unicycle { v_p: 2.0, v_r: 0.0 }; n]))
}

fn still() -> Box<dyn Controller> {
    Box::new(Scripted::new(vec![]))
}

/// Runs `agents` (TOML `[[agents]]` tables) in the open fixture and renders the event log.
fn check(agents: &str, extra: &str, controllers: Vec<Box<dyn Controller>>) -> String {
    let text = format!("name = \"fixture\"\ntime_limit = 2.0\n{extra}\n{OPEN}\n{agents}");
    let s = sds_tests::parse(&text, "fixture.toml").unwrap();
    let mut c = controllers;
    let r = run_episode(Episode::new(&s, &[], 0).unwrap(), &mut c);
    let mut log: Vec<String> = r.events.iter().map(render).collect();
    log.push(format!("ended at tick {}", r.ticks));
    log.join("\n")
}

fn render(e: &Event) -> String {
    match e {
        Event::Contact { tick, agent, other, ghost } => {
            format!("{tick:>4} contact  agent {agent} touches {} {other}", if *ghost { "ghost" } else { "agent" })
        }
        Event::WallContact { tick, agent } => format!("{tick:>4} wall     agent {agent}"),
        Event::Finished { tick, agent, outcome } => format!("{tick:>4} finished agent {agent}: {outcome:?}"),
        Event::Fault { tick, agent, kind, message } => format!("{tick:>4} fault    agent {agent}: {kind:?}: {message}"),
    }
}

const HEAD_ON: &str = r#"
[[agents]]
kind = "t"
goal = "isolate"
spawn = { at = [100, 100], heading = 0 }
[[agents]]
kind = "t"
goal = "isolate"
spawn = { at = [200, 100], heading = 180 }
"#;

#[test]
fn head_on_contact_counts_one_onset_each() {
    insta::assert_snapshot!(check(HEAD_ON, "", vec![forward(40), forward(40)]));
}

#[test]
fn end_on_collision_ends_both_runs() {
    insta::assert_snapshot!(check(HEAD_ON, "end_on_collision = true", vec![forward(40), forward(40)]));
}

#[test]
fn pushing_into_a_wall_is_one_wall_contact() {
    let agents = r#"
[[agents]]
kind = "t"
goal = "socialize"
spawn = { at = [350, 300], heading = 0 }
"#;
    insta::assert_snapshot!(check(agents, "", vec![forward(60)]));
}

#[test]
fn isolate_alone_succeeds_after_the_hold() {
    let agents = r#"
[[agents]]
kind = "t"
goal = "isolate"
spawn = { at = [100, 100] }
"#;
    insta::assert_snapshot!(check(agents, "", vec![still()]));
}

#[test]
fn socialize_pair_succeeds_without_contact() {
    let agents = r#"
[[agents]]
kind = "t"
goal = "socialize"
spawn = { at = [100, 100] }
[[agents]]
kind = "t"
goal = "socialize"
spawn = { at = [140, 100] }
[[agents]]
kind = "t"
goal = "socialize"
spawn = { at = [300, 500] }
"#;
    insta::assert_snapshot!(check(agents, "", vec![still(), still(), still()]));
}

#[test]
fn faults_stop_one_agent_and_the_others_carry_on() {
    let agents = r#"
[[agents]]
kind = "t"
goal = "red-gem"
spawn = { at = [100, 300], heading = 0 }
[[agents]]
kind = "t"
goal = "isolate"
spawn = { at = [100, 500] }
[[agents]]
kind = "t"
goal = "isolate"
spawn = { at = [100, 100] }
"#;
    let c: Vec<Box<dyn Controller>> =
        vec![Box::new(Seek), Box::new(Faulty { at: 10, nan: false }), Box::new(Faulty { at: 20, nan: true })];
    insta::assert_snapshot!(check(agents, "", c));
}
