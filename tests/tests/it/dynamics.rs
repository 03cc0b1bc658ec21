//! Property tests of the motion model through the real `step`: finite, bounded, speed-limited, never in a wall.

use std::sync::Arc;

use proptest::prelude::*;
use sds_core::agent::ActOutput;
use sds_core::dynamics::{ACTION_LIMIT, Action, Kinematics, Pose};
use sds_core::goal::{Goal, GoalKind, GoalRules};
use sds_core::map::{Map, Rect};
use sds_core::world::{Body, LiveAgent, LiveStats, Role, StepConfig, World, step};

fn live(pose: Pose) -> (LiveAgent, Body) {
    let agent = LiveAgent {
        id: 0,
        name: "p".into(),
        kind: "test".into(),
        human: false,
        kinematics: Kinematics::Unicycle,
        outcome: None,
        end_tick: None,
        tracker: Default::default(),
        fault: None,
        contacts: vec![],
        wall_blocked: false,
        stats: LiveStats::default(),
        frames: vec![],
        fuel: vec![],
        debug: vec![],
        grid_move: None,
        held_keys: vec![],
    };
    let goal = Goal { kind: GoalKind::Isolate, target: None };
    (agent, Body { id: 0, role: Role::Live { slot: 0 }, pose, radius: 10.0, goal, last_action: None, present: true })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]
    #[test]
    fn motion_stays_finite_bounded_and_out_of_walls(
        walls in prop::collection::vec((0f64..560.0, 0f64..560.0, 2f64..150.0, 2f64..150.0), 0..5),
        starts in prop::collection::vec((15f64..585.0, 15f64..585.0, -180f64..180.0), 1..5),
        actions in prop::collection::vec((-2f64..=2.0, -2f64..=2.0), 200),
    ) {
        let map = Map::new(600.0, 600.0, walls.iter().map(|&(x, y, w, h)| Rect::from_xywh(x, y, w, h)).collect(), vec![], vec![]);
        let poses: Vec<Pose> = starts.iter().map(|&(x, y, t)| Pose::new(x, y, t)).filter(|p| map.disc_is_free(p.position(), 10.0)).collect();
        prop_assume!(!poses.is_empty());
        let mut world = World::new(Arc::new(map.clone()), poses.iter().map(|&p| live(p)).collect(), vec![]);
        let cfg = StepConfig { rules: GoalRules { isolate_hold: u32::MAX, ..GoalRules::default() }, end_on_collision: false, time_limit: 10_000, goals_visible: false, observe_limit: 32 };
        for (k, &(v_p, v_r)) in actions.iter().enumerate() {
            let before: Vec<Pose> = world.bodies().iter().map(|b| b.pose).collect();
            // Each agent gets a different rotation of the action sequence.
            let answers: Vec<_> = (0..poses.len()).map(|i| {
                let (p, r) = actions[(k + 37 * i) % actions.len()];
                let a = if i == 0 { Action::Unicycle { v_p, v_r } } else { Action::Unicycle { v_p: p, v_r: r } };
                Some(Ok(ActOutput::action(a)))
            }).collect();
            step(&mut world, &answers, &cfg);
            for (b, old) in world.bodies().iter().zip(&before) {
                let p = b.pose;
                prop_assert!(p.is_finite());
                prop_assert!((-180.0..180.0).contains(&p.theta), "heading {}", p.theta);
                prop_assert!(p.x >= 10.0 - 1e-9 && p.x <= 590.0 + 1e-9 && p.y >= 10.0 - 1e-9 && p.y <= 590.0 + 1e-9, "out of bounds {p:?}");
                prop_assert!(p.position().distance(old.position()) <= ACTION_LIMIT + 1e-9, "moved too far");
                prop_assert!(map.disc_is_free(p.position(), b.radius), "inside a wall at {p:?}");
            }
        }
    }
}
