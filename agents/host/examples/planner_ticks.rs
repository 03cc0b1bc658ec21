//! Per-tick cost of the `rrt-mpc` planner inside the sandbox and natively, in the same closed loop:
//! the planner crosses the three rooms while 11 others circle in the north room.
//!
//! `cargo run --release -p sds-host --example planner_ticks -- [ticks] [predictor] [MODEL.safetensors ...]`
//!
//! The others' goals are visible (cycling through the five social goals), so with `rnn` and
//! models given as assets every one of them is predicted by the network.
//!
//! The first ticks, while RRT* is still growing its tree, are left out: they time the global
//! planner, which has its own benchmark; every later tick is one prediction plus one MPC solve.
//!
//! Beside the wall-clock times it prints the wasm fuel per tick (one unit per instruction the
//! sandbox meters): unlike the times it does not move with what else runs on the machine, so it
//! compares variants on a loaded one. `TICKS_CSV=FILE` also writes every timed wasm tick, to see
//! which ticks make the tail. `REPEAT=N` runs each loop N times (the same work every time, which
//! it checks) and also prints the fastest of each tick's N timings: the planner's own cost, with
//! the host's interruptions taken out.

#![expect(clippy::unwrap_used, reason = "a measurement program fails loudly")]

use std::time::Instant;

use sds_core::agent::{AgentConfig, Asset, Controller, Observation, OtherView};
use sds_core::dynamics::{Action, DT, Kinematics, Pose, Vec2};
use sds_core::goal::{Goal, GoalKind, GoalRules};
use sds_core::map::{Gem, GemColor, Map, Rect};
use sds_host::{Host, HostConfig, Limits};
use sds_sdk::Agent;

use sds_sdk::kernel::world::WALLS;
const GEM: (f64, f64) = (150.0, 500.0);
const WARMUP: usize = 60;
const GOALS: [GoalKind; 5] =
    [GoalKind::BlueGem, GoalKind::GreenGem, GoalKind::RedGem, GoalKind::Isolate, GoalKind::Socialize];
const SDK_GOALS: [sds_sdk::GoalKind; 5] = [
    sds_sdk::GoalKind::BlueGem,
    sds_sdk::GoalKind::GreenGem,
    sds_sdk::GoalKind::RedGem,
    sds_sdk::GoalKind::Isolate,
    sds_sdk::GoalKind::Socialize,
];

/// Another agent: pose (x, y, θ) and the action it holds (v_p, v_r).
type Walker = ((f64, f64, f64), (f64, f64));

/// The scene every tick: the planner's pose and action, and the others'.
#[derive(Clone)]
struct Scene {
    me: (f64, f64, f64),
    last: (f64, f64),
    others: Vec<Walker>,
}

impl Scene {
    fn new() -> Self {
        let others = (0..11)
            .map(|i| {
                let f = f64::from(i);
                ((80.0 + 42.0 * f, 420.0 + 60.0 * (f * 1.3).sin(), 33.0 * f - 180.0), (1.2, 0.6 - 0.12 * f))
            })
            .collect();
        Self { me: (100.0, 150.0, 90.0), last: (0.0, 0.0), others }
    }

    fn advance(&mut self, (v, w): (f64, f64)) {
        let tick = |(x, y, t): (f64, f64, f64), v: f64, w: f64| {
            let ((dx, dy), _) = sds_sdk::kernel::unicycle_step(t, v, w);
            (x + dx, y + dy, sds_sdk::kernel::wrap_degrees_rounding(t + w))
        };
        self.me = tick(self.me, v, w);
        self.last = (v, w);
        for (p, a) in &mut self.others {
            let n = tick(*p, a.0, a.1);
            *p = (n.0.clamp(20.0, 580.0), n.1.clamp(330.0, 580.0), n.2);
        }
    }

    fn core(&self, tick: u64) -> Observation {
        Observation {
            tick,
            pose: Pose::new(self.me.0, self.me.1, self.me.2),
            last_action: Some(Action::Unicycle { v_p: self.last.0, v_r: self.last.1 }),
            goal: Goal { kind: GoalKind::GreenGem, target: Some(Vec2::new(GEM.0, GEM.1)) },
            goal_progress: 0.0,
            others: self
                .others
                .iter()
                .zip(1..)
                .map(|(&((x, y, t), (v_p, v_r)), id)| OtherView {
                    id,
                    pose: Pose::new(x, y, t),
                    last_action: Some(Action::Unicycle { v_p, v_r }),
                    radius: 10.0,
                    ghost: true,
                    goal: Some(GOALS[id as usize % 5]),
                })
                .collect(),
            keys: Vec::new(),
        }
    }

    fn sdk(&self, tick: u64) -> sds_sdk::Observation {
        let motion = |v_p, v_r| sds_sdk::Motion::Unicycle(sds_sdk::UnicycleAction { v_p, v_r });
        sds_sdk::Observation {
            tick,
            pose: sds_sdk::Pose { x: self.me.0, y: self.me.1, theta: self.me.2 },
            last_action: Some(motion(self.last.0, self.last.1)),
            goal: sds_sdk::Goal { kind: sds_sdk::GoalKind::GreenGem, target: Some(sds_sdk::Vec2::new(GEM.0, GEM.1)) },
            goal_progress: 0.0,
            others: self
                .others
                .iter()
                .zip(1..)
                .map(|(&((x, y, theta), (v_p, v_r)), id)| sds_sdk::Other {
                    id,
                    pose: sds_sdk::Pose { x, y, theta },
                    last_action: Some(motion(v_p, v_r)),
                    radius: 10.0,
                    ghost: true,
                    goal: Some(SDK_GOALS[id as usize % 5]),
                })
                .collect(),
            keys: Vec::new(),
        }
    }
}

fn core_config(params: &[(String, String)], assets: &[(String, Vec<u8>)]) -> AgentConfig {
    AgentConfig {
        id: 0,
        name: "robot".into(),
        kinematics: Kinematics::Unicycle,
        radius: 10.0,
        goal: Goal { kind: GoalKind::GreenGem, target: Some(Vec2::new(GEM.0, GEM.1)) },
        map: Map::new(
            600.0,
            600.0,
            WALLS.iter().map(|&[x, y, w, h]| Rect::from_xywh(x, y, w, h)).collect(),
            vec![Gem { color: GemColor::Green, position: Vec2::new(GEM.0, GEM.1), radius: 8.0 }],
            Vec::new(),
        ),
        rules: GoalRules::default(),
        params: params.to_vec(),
        seed: 5,
        assets: assets.iter().map(|(name, data)| Asset { name: name.clone(), data: data.clone() }).collect(),
        dt: DT,
        time_limit: 3600,
    }
}

fn sdk_config(params: &[(String, String)], assets: &[(String, Vec<u8>)]) -> sds_sdk::Config {
    let rules = GoalRules::default();
    let rect = |&[x, y, w, h]: &[f64; 4]| sds_sdk::Rect {
        min: sds_sdk::Vec2::new(x, y),
        max: sds_sdk::Vec2::new(x + w, y + h),
    };
    sds_sdk::Config {
        id: 0,
        name: "robot".into(),
        kinematics: sds_sdk::Kinematics::Unicycle,
        radius: 10.0,
        goal: sds_sdk::Goal { kind: sds_sdk::GoalKind::GreenGem, target: Some(sds_sdk::Vec2::new(GEM.0, GEM.1)) },
        map: sds_sdk::StaticMap {
            width: 600.0,
            height: 600.0,
            walls: WALLS.iter().map(rect).collect(),
            gems: vec![sds_sdk::Gem {
                color: sds_sdk::GemColor::Green,
                position: sds_sdk::Vec2::new(GEM.0, GEM.1),
                radius: 8.0,
            }],
            rooms: Vec::new(),
        },
        rules: sds_sdk::GoalRules {
            reach_distance: rules.reach_distance,
            isolate_distance: rules.isolate_distance,
            isolate_hold: rules.isolate_hold,
            socialize_distance: rules.socialize_distance,
            socialize_hold: rules.socialize_hold,
            personal_space: rules.personal_space,
        },
        params: params.to_vec(),
        seed: 5,
        assets: assets.iter().map(|(name, data)| sds_sdk::Asset { name: name.clone(), data: data.clone() }).collect(),
        dt: DT,
        time_limit: 3600,
    }
}

/// A fingerprint of every action's bits (FNV-1a), to check that a change moved no action.
struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    fn add(&mut self, x: f64) {
        for b in x.to_bits().to_le_bytes() {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
    }
}

fn summary(label: &str, mut times: Vec<f64>) -> f64 {
    times.sort_by(f64::total_cmp);
    let q = |f: f64| times[((times.len() - 1) as f64 * f).round() as usize];
    println!("  {label}: {} ticks, median {:.0} us, p99 {:.0} us, max {:.0} us", times.len(), q(0.5), q(0.99), q(1.0));
    q(0.5)
}

fn main() {
    let ticks: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(900);
    let predictor = std::env::args().nth(2).unwrap_or_else(|| "cv".into());
    // `PRESET=faithful` times the paper's MPC; the default is rrt-mpc's own (`social`).
    let preset = std::env::var("PRESET").unwrap_or_else(|_| "social".into());
    let mut params = vec![("predictor".to_owned(), predictor.clone()), ("preset".to_owned(), preset)];
    // `PARAMS="rrt_per_tick=150,horizon=8"` sets any other rrt-mpc parameter (docs/DESIGN.md).
    for pair in std::env::var("PARAMS").unwrap_or_default().split(',').filter(|p| !p.is_empty()) {
        let (k, v) = pair.split_once('=').expect("PARAMS is key=value,key=value");
        params.push((k.trim().to_owned(), v.trim().to_owned()));
    }
    let assets: Vec<(String, Vec<u8>)> =
        std::env::args().skip(3).map(|path| (path.clone(), std::fs::read(&path).unwrap())).collect();
    println!("rrt-mpc ({predictor}), 11 others, {ticks} ticks after a {WARMUP}-tick warm-up");

    // `REPEAT=N` runs each closed loop N times from a fresh agent. The loop is deterministic, so
    // every run does the same work tick for tick (checked: the same fuel and the same actions);
    // the fastest of a tick's N timings is its cost with what else the host ran taken out.
    let repeat: usize = std::env::var("REPEAT").ok().map_or(1, |r| r.parse().expect("REPEAT is a count"));
    assert!(repeat >= 1, "REPEAT is at least 1");

    let host = Host::new(HostConfig::default()).unwrap();
    let plugin = host.load("rrt-mpc", sds_bundled::bundled("rrt-mpc").unwrap()).unwrap();
    let mut runs: Vec<(Vec<f64>, Vec<f64>, u64)> = Vec::new();
    for _ in 0..repeat {
        let mut wasm = plugin.controller(Limits { act_fuel: 2_000_000_000, ..Limits::default() });
        wasm.init(&core_config(&params, &assets)).unwrap();
        let mut scene = Scene::new();
        let (mut times, mut fuel, mut actions) = (Vec::new(), Vec::new(), Fnv::default());
        for tick in 0..WARMUP + ticks {
            let obs = scene.core(tick as u64);
            let t0 = Instant::now();
            let out = wasm.act(&obs).unwrap();
            if tick >= WARMUP {
                times.push(t0.elapsed().as_secs_f64() * 1e6);
                fuel.push(out.fuel.unwrap_or(0) as f64 / 1e3);
            }
            let Action::Unicycle { v_p, v_r } = out.action else { panic!("unicycle action expected") };
            actions.add(v_p);
            actions.add(v_r);
            scene.advance((v_p, v_r));
        }
        if let Some(first) = runs.first() {
            assert!(first.1 == fuel && first.2 == actions.0, "a repeated closed loop did different work");
        }
        runs.push((times, fuel, actions.0));
    }
    let (times, fuel, actions) = runs[0].clone();
    // `TICKS_CSV=FILE` writes every timed wasm tick (tick, microseconds, kilo-fuel), to see which
    // ticks make the tail; with `REPEAT`, the fastest timing of each tick.
    let best = |runs: &[Vec<f64>]| -> Vec<f64> {
        (0..runs[0].len()).map(|i| runs.iter().map(|r| r[i]).fold(f64::INFINITY, f64::min)).collect()
    };
    let wasm_best = best(&runs.iter().map(|r| r.0.clone()).collect::<Vec<_>>());
    if let Ok(path) = std::env::var("TICKS_CSV") {
        let rows: String = wasm_best
            .iter()
            .zip(&fuel)
            .enumerate()
            .map(|(i, (us, k))| format!("{},{us:.0},{k:.0}\n", i + WARMUP))
            .collect();
        std::fs::write(&path, format!("tick,us,kfuel\n{rows}")).unwrap();
    }
    let wasm_median = summary("wasm", times);
    for (i, r) in runs.iter().enumerate().skip(1) {
        summary(&format!("wasm, run {}", i + 1), r.0.clone());
    }
    if repeat > 1 {
        summary(&format!("wasm, fastest of {repeat}"), wasm_best);
    }
    let mut fuel = fuel;
    fuel.sort_by(f64::total_cmp);
    let q = |f: f64| fuel[((fuel.len() - 1) as f64 * f).round() as usize];
    println!("  fuel: median {:.0} k, p99 {:.0} k, max {:.0} k per tick", q(0.5), q(0.99), q(1.0));
    println!("  actions: {actions:016x}");

    let mut native_runs: Vec<Vec<f64>> = Vec::new();
    let mut native_fp = None;
    for _ in 0..repeat {
        let mut native = sds_rrt_mpc::RrtMpc::init(sdk_config(&params, &assets)).unwrap();
        let mut scene = Scene::new();
        let mut times = Vec::new();
        let mut native_actions = Fnv::default();
        for tick in 0..WARMUP + ticks {
            let obs = scene.sdk(tick as u64);
            let t0 = Instant::now();
            let out = native.act(&obs);
            if tick >= WARMUP {
                times.push(t0.elapsed().as_secs_f64() * 1e6);
            }
            let sds_sdk::Motion::Unicycle(a) = out.motion else { panic!("unicycle action expected") };
            native_actions.add(a.v_p);
            native_actions.add(a.v_r);
            scene.advance((a.v_p, a.v_r));
        }
        assert!(native_fp.is_none_or(|f| f == native_actions.0), "a repeated native loop did different work");
        native_fp = Some(native_actions.0);
        native_runs.push(times);
    }
    let native_median = summary("native", native_runs[0].clone());
    for (i, r) in native_runs.iter().enumerate().skip(1) {
        summary(&format!("native, run {}", i + 1), r.clone());
    }
    if repeat > 1 {
        summary(&format!("native, fastest of {repeat}"), best(&native_runs));
    }
    // The two fingerprints differ from each other (the sandbox's libm is not the system's), but
    // a speed-up that claims to change no action must leave each as it was.
    println!("  actions: {:016x}", native_fp.unwrap_or_default());
    println!("wasm / native median: {:.2}", wasm_median / native_median);
}
