//! Median cost of one `act` call through the sandbox against the same logic called natively.
//!
//! Run with `cargo bench -p sds-host --bench act`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use sds_core::agent::{AgentConfig, Controller, Observation, OtherView};
use sds_core::dynamics::{Action, DT, Kinematics, Pose, Vec2};
use sds_core::goal::{Goal, GoalKind, GoalRules};
use sds_core::map::{Gem, GemColor, Map, Rect, Room};
use sds_host::{Host, HostConfig, Limits};
use sds_sdk::Agent;

const OTHERS: u32 = 12;
const GEM: Vec2 = Vec2::new(500.0, 300.0);

fn map() -> Map {
    Map::new(
        600.0,
        400.0,
        vec![Rect::from_xywh(280.0, 0.0, 40.0, 150.0)],
        vec![Gem { color: GemColor::Blue, position: GEM, radius: 10.0 }],
        vec![
            Room { name: "west".into(), area: Rect::from_xywh(0.0, 0.0, 280.0, 400.0) },
            Room { name: "east".into(), area: Rect::from_xywh(320.0, 0.0, 280.0, 400.0) },
        ],
    )
}

fn core_config() -> AgentConfig {
    AgentConfig {
        id: 0,
        name: "bench".into(),
        kinematics: Kinematics::Unicycle,
        radius: 10.0,
        goal: Goal { kind: GoalKind::BlueGem, target: Some(GEM) },
        map: map(),
        rules: GoalRules::default(),
        params: Vec::new(),
        seed: 5,
        assets: Vec::new(),
        dt: DT,
        time_limit: 3600,
    }
}

fn position(i: u32) -> (f64, f64) {
    (60.0 + 40.0 * f64::from(i % 6), 200.0 + 45.0 * f64::from(i / 6))
}

fn core_observation() -> Observation {
    Observation {
        tick: 10,
        pose: Pose::new(100.0, 100.0, 30.0),
        last_action: Some(Action::Unicycle { v_p: 1.0, v_r: 0.5 }),
        goal: Goal { kind: GoalKind::BlueGem, target: Some(GEM) },
        goal_progress: 0.1,
        others: (1..=OTHERS)
            .map(|id| {
                let (x, y) = position(id);
                OtherView {
                    id,
                    pose: Pose::new(x, y, 90.0),
                    last_action: Some(Action::Unicycle { v_p: 1.0, v_r: 0.0 }),
                    radius: 10.0,
                    ghost: false,
                    goal: None,
                }
            })
            .collect(),
        keys: Vec::new(),
    }
}

fn sdk_rect(x: f64, y: f64, w: f64, h: f64) -> sds_sdk::Rect {
    sds_sdk::Rect { min: sds_sdk::Vec2::new(x, y), max: sds_sdk::Vec2::new(x + w, y + h) }
}

fn sdk_config() -> sds_sdk::Config {
    let rules = GoalRules::default();
    sds_sdk::Config {
        id: 0,
        name: "bench".into(),
        kinematics: sds_sdk::Kinematics::Unicycle,
        radius: 10.0,
        goal: sds_sdk::Goal { kind: sds_sdk::GoalKind::BlueGem, target: Some(sds_sdk::Vec2::new(GEM.x, GEM.y)) },
        map: sds_sdk::StaticMap {
            width: 600.0,
            height: 400.0,
            walls: vec![sdk_rect(280.0, 0.0, 40.0, 150.0)],
            gems: vec![sds_sdk::Gem {
                color: sds_sdk::GemColor::Blue,
                position: sds_sdk::Vec2::new(GEM.x, GEM.y),
                radius: 10.0,
            }],
            rooms: vec![
                sds_sdk::Room { name: "west".into(), area: sdk_rect(0.0, 0.0, 280.0, 400.0) },
                sds_sdk::Room { name: "east".into(), area: sdk_rect(320.0, 0.0, 280.0, 400.0) },
            ],
        },
        rules: sds_sdk::GoalRules {
            reach_distance: rules.reach_distance,
            isolate_distance: rules.isolate_distance,
            isolate_hold: rules.isolate_hold,
            socialize_distance: rules.socialize_distance,
            socialize_hold: rules.socialize_hold,
            personal_space: rules.personal_space,
        },
        params: Vec::new(),
        seed: 5,
        assets: Vec::new(),
        dt: DT,
        time_limit: 3600,
    }
}

fn sdk_observation() -> sds_sdk::Observation {
    let unicycle = |v_p, v_r| sds_sdk::Motion::Unicycle(sds_sdk::UnicycleAction { v_p, v_r });
    sds_sdk::Observation {
        tick: 10,
        pose: sds_sdk::Pose { x: 100.0, y: 100.0, theta: 30.0 },
        last_action: Some(unicycle(1.0, 0.5)),
        goal: sds_sdk::Goal { kind: sds_sdk::GoalKind::BlueGem, target: Some(sds_sdk::Vec2::new(GEM.x, GEM.y)) },
        goal_progress: 0.1,
        others: (1..=OTHERS)
            .map(|id| {
                let (x, y) = position(id);
                sds_sdk::Other {
                    id,
                    pose: sds_sdk::Pose { x, y, theta: 90.0 },
                    last_action: Some(unicycle(1.0, 0.0)),
                    radius: 10.0,
                    ghost: false,
                    goal: None,
                }
            })
            .collect(),
        keys: Vec::new(),
    }
}

fn bench_wasm(c: &mut Criterion, host: &Host, name: &str) {
    let Some(bytes) = sds_bundled::bundled(name) else { return };
    let plugin = host.load(name, bytes).expect("bundled agent loads");
    // The planner's first ticks run RRT* batches that need more than the default budget.
    let limits =
        if name == "rrt-mpc" { Limits { act_fuel: 2_000_000_000, ..Limits::default() } } else { Limits::default() };
    let mut controller = plugin.controller(limits);
    controller.init(&core_config()).expect("init succeeds");
    let obs = core_observation();
    c.bench_function(&format!("act/wasm/{name}"), |b| b.iter(|| controller.act(black_box(&obs)).expect("no fault")));
}

fn bench_native<A: Agent>(c: &mut Criterion, name: &str) {
    let mut agent = A::init(sdk_config()).expect("init succeeds");
    let obs = sdk_observation();
    c.bench_function(&format!("act/native/{name}"), |b| b.iter(|| agent.act(black_box(&obs))));
}

fn act(c: &mut Criterion) {
    let host = Host::new(HostConfig::default()).expect("engine builds");
    for name in ["greedy", "example", "social", "rrt-mpc", "orca", "social-force"] {
        bench_wasm(c, &host, name);
    }
    bench_native::<sds_greedy::Greedy>(c, "greedy");
    bench_native::<sds_example::Walker>(c, "example");
    bench_native::<sds_social::Social>(c, "social");
    bench_native::<sds_rrt_mpc::RrtMpc>(c, "rrt-mpc");
    bench_native::<sds_orca::Orca>(c, "orca");
    bench_native::<sds_social_force::SocialForce>(c, "social-force");
}

criterion_group!(benches, act);
criterion_main!(benches);
