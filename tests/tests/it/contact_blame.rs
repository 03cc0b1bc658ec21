//! Golden social metrics for fixed two-agent encounters: who closed in at each contact onset,
//! the smallest time to collision, personal-space compliance, path irregularity and jerk.

use std::sync::Arc;

use sds_core::agent::Controller;
use sds_core::dynamics::Action;
use sds_core::episode::{Episode, EpisodeResult, run_episode};
use sds_core::metrics::AgentMetrics;
use sds_core::recording::Recording;
use sds_core::testing::Scripted;

const OPEN: &str = r#"
name = "encounter"
time_limit = 2.0
[map]
width = 600
height = 600
walls = []
[rules]
personal_space = 40
"#;

fn walk(v_p: f64, n: usize) -> Box<dyn Controller> {
    Box::new(Scripted::new(vec![Action::Unicycle { v_p, v_r: 0.0 }; n]))
}

fn agent(x: f64, y: f64, heading: f64) -> String {
    format!("[[agents]]\nkind = \"t\"\ngoal = \"isolate\"\nspawn = {{ at = [{x}, {y}], heading = {heading} }}\n")
}

fn episode(agents: &[String], ghosts: &[Arc<Recording>], controllers: Vec<Box<dyn Controller>>) -> EpisodeResult {
    let text = format!("{OPEN}\n{}", agents.concat());
    let s = sds_tests::parse(&text, "encounter.toml").unwrap();
    let mut c = controllers;
    run_episode(Episode::new(&s, ghosts, 0).unwrap(), &mut c)
}

fn render(m: &AgentMetrics) -> String {
    let b = m.contact_blame;
    format!(
        "{}: onsets {} (closed in {}, other {}, standing {}, at spawn {}), min ttc {}, compliance {:.3}, irregularity {:.2}, jerk {}",
        m.agent,
        m.collisions.with_people(),
        b.agent,
        b.other,
        b.standing,
        b.at_spawn,
        m.min_ttc.map_or("-".into(), |t| format!("{t:.3} s")),
        m.personal_space_compliance,
        m.path_irregularity,
        m.mean_jerk.map_or("-".into(), |j| format!("{j:.0}")),
    )
}

fn check(r: &EpisodeResult) -> String {
    r.metrics.iter().map(render).collect::<Vec<_>>().join("\n")
}

#[test]
fn head_on_both_closed_in() {
    // Equal shares of the closing speed: a tie counts against each agent.
    let r = episode(&[agent(100.0, 300.0, 0.0), agent(200.0, 300.0, 180.0)], &[], vec![walk(2.0, 40), walk(2.0, 40)]);
    insta::assert_snapshot!(check(&r));
}

#[test]
fn crossing_the_one_who_runs_into_the_side_is_at_fault() {
    // The first walks east into the second, who crosses its path slowly northwards.
    let r = episode(&[agent(100.0, 300.0, 0.0), agent(160.0, 280.0, 90.0)], &[], vec![walk(2.0, 60), walk(0.5, 60)]);
    insta::assert_snapshot!(check(&r));
}

#[test]
fn overtaking_the_faster_one_behind_is_at_fault() {
    let r = episode(&[agent(100.0, 300.0, 0.0), agent(140.0, 300.0, 0.0)], &[], vec![walk(2.0, 60), walk(1.0, 60)]);
    insta::assert_snapshot!(check(&r));
}

#[test]
fn a_ghost_walking_into_a_standing_agent_is_not_its_fault() {
    // Record a walker heading west, then replay it at an agent that stands in its way.
    let first = episode(&[agent(250.0, 300.0, 180.0)], &[], vec![walk(2.0, 100)]);
    let ghost: Vec<Arc<Recording>> = first.recordings.into_iter().map(Arc::new).collect();
    let r = episode(&[agent(150.0, 300.0, 90.0)], &ghost, vec![walk(0.0, 120)]);
    insta::assert_snapshot!(check(&r));
}

#[test]
fn a_fixed_start_on_a_ghost_is_nobodys_closing_in_but_a_later_return_is() {
    // The ghost walks east from under the agent's fixed start, stops 40 px on, and walks back.
    let mut script = vec![Action::Unicycle { v_p: 1.0, v_r: 0.0 }; 40];
    script.extend(vec![Action::Unicycle { v_p: 0.0, v_r: 0.0 }; 10]);
    script.extend(vec![Action::Unicycle { v_p: -1.0, v_r: 0.0 }; 40]);
    let first = episode(&[agent(155.0, 300.0, 0.0)], &[], vec![Box::new(Scripted::new(script))]);
    let ghost: Vec<Arc<Recording>> = first.recordings.into_iter().map(Arc::new).collect();
    let r = episode(&[agent(150.0, 300.0, 90.0)], &ghost, vec![walk(0.0, 120)]);
    insta::assert_snapshot!(check(&r));
}

#[test]
fn walkers_who_never_meet_have_no_time_to_collision_and_full_compliance() {
    let r = episode(&[agent(100.0, 100.0, 0.0), agent(100.0, 500.0, 0.0)], &[], vec![walk(2.0, 60), walk(2.0, 60)]);
    insta::assert_snapshot!(check(&r));
}

#[test]
fn time_to_collision_of_discs_at_constant_velocity() {
    use sds_core::dynamics::Vec2;
    use sds_core::world::time_to_collision;
    let o = Vec2::new(0.0, 0.0);
    // Head-on at 4 px/tick closing: (100 − 20) / 4 ticks.
    assert_eq!(time_to_collision(o, Vec2::new(2.0, 0.0), Vec2::new(100.0, 0.0), Vec2::new(-2.0, 0.0), 20.0), 20.0);
    // Already touching, walking apart, side by side, and passing 30 px apart.
    assert_eq!(time_to_collision(o, Vec2::new(1.0, 0.0), Vec2::new(10.0, 0.0), Vec2::new(0.0, 0.0), 20.0), 0.0);
    assert!(time_to_collision(o, Vec2::new(-1.0, 0.0), Vec2::new(50.0, 0.0), Vec2::new(1.0, 0.0), 20.0).is_infinite());
    assert!(time_to_collision(o, Vec2::new(1.0, 0.0), Vec2::new(0.0, 50.0), Vec2::new(1.0, 0.0), 20.0).is_infinite());
    assert!(
        time_to_collision(o, Vec2::new(2.0, 0.0), Vec2::new(100.0, 30.0), Vec2::new(-2.0, 0.0), 20.0).is_infinite()
    );
}

#[test]
fn a_contact_present_at_spawn_touches_but_begins_none_and_a_return_begins_one() {
    // A ghost walks east from under the agent's fixed start, where the agent stands; in the first
    // recording it walks on, in the second it stops 40 px on and walks back into the agent.
    let ghost = |back: bool| -> Vec<Arc<Recording>> {
        let mut script = vec![Action::Unicycle { v_p: 1.0, v_r: 0.0 }; 40];
        script.extend(vec![Action::Unicycle { v_p: 0.0, v_r: 0.0 }; 10]);
        script.extend(vec![Action::Unicycle { v_p: if back { -1.0 } else { 1.0 }, v_r: 0.0 }; 40]);
        let first = episode(&[agent(155.0, 300.0, 0.0)], &[], vec![Box::new(Scripted::new(script))]);
        first.recordings.into_iter().map(Arc::new).collect()
    };
    let leaves = episode(&[agent(150.0, 300.0, 90.0)], &ghost(false), vec![walk(0.0, 120)]);
    let returns = episode(&[agent(150.0, 300.0, 90.0)], &ghost(true), vec![walk(0.0, 120)]);
    let (a, b) = (&leaves.metrics[0], &returns.metrics[0]);
    assert_eq!((a.contact_blame.at_spawn, a.contact_blame.started()), (1, 0), "{}", render(a));
    assert_eq!((b.contact_blame.at_spawn, b.contact_blame.started()), (1, 1), "{}", render(b));
    let s = &sds_core::metrics::summarize(&[leaves.metrics.clone(), returns.metrics.clone()])[0];
    assert_eq!((s.any_collision_rate.mean, s.started_contact_rate.mean), (1.0, 0.5));
}
