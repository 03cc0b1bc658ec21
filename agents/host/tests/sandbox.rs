//! The sandbox contract: hostile guests fault at a deterministic tick with the right kind, the
//! others carry on, and the same guest with the same seed gives the same actions every time.

use std::collections::BTreeMap;
use std::sync::{Arc, OnceLock};
use std::time::Duration;

use sds_core::agent::{AgentConfig, AgentFault, Controller, FaultKind, Observation, OtherView, Outcome};
use sds_core::dynamics::{Action, DT, Kinematics, Pose, Vec2, free_motion};
use sds_core::goal::{Goal, GoalKind, GoalRules};
use sds_core::map::{Gem, GemColor, Map, Rect};
use sds_host::{CheckOptions, Host, HostConfig, HostError, Limits, LogLevel, Plugin};

/// One host for the whole test binary, so each component compiles once.
fn host() -> &'static Host {
    static HOST: OnceLock<Host> = OnceLock::new();
    HOST.get_or_init(|| Host::new(HostConfig::default()).expect("engine builds"))
}

/// The plugin for a bundled or hostile component, loaded once.
fn plugin(name: &str) -> Plugin {
    static PLUGINS: OnceLock<std::sync::Mutex<BTreeMap<String, Plugin>>> = OnceLock::new();
    let plugins = PLUGINS.get_or_init(Default::default);
    let mut plugins = plugins.lock().expect("no test panicked while loading");
    if let Some(p) = plugins.get(name) {
        return p.clone();
    }
    let bytes = sds_bundled::bundled(name)
        .or_else(|| sds_bundled::hostile(name))
        .unwrap_or_else(|| panic!("no component {name}"));
    let p = host().load(name, bytes).expect("bundled components load");
    plugins.insert(name.to_owned(), p.clone());
    p
}

fn params(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
    pairs.iter().map(|(k, v)| ((*k).to_owned(), (*v).to_owned())).collect()
}

/// One agent of a test episode.
struct Spec {
    plugin: &'static str,
    params: Vec<(String, String)>,
    goal: GoalKind,
    start: Pose,
}

fn spec(plugin: &'static str, pairs: &[(&str, &str)], goal: GoalKind, x: f64, y: f64) -> Spec {
    Spec { plugin, params: params(pairs), goal, start: Pose::new(x, y, 0.0) }
}

const GEM: Vec2 = Vec2::new(500.0, 300.0);

fn map() -> Map {
    Map::new(
        600.0,
        400.0,
        vec![Rect::from_xywh(280.0, 0.0, 40.0, 80.0)],
        vec![Gem { color: GemColor::Blue, position: GEM, radius: 10.0 }],
        Vec::new(),
    )
}

fn agent_config(id: u32, s: &Spec, seed: u64) -> AgentConfig {
    AgentConfig {
        id,
        name: format!("{}-{id}", s.plugin),
        kinematics: Kinematics::Unicycle,
        radius: 10.0,
        goal: goal(s.goal),
        map: map(),
        rules: GoalRules::default(),
        params: s.params.clone(),
        seed,
        assets: Vec::new(),
        dt: DT,
        time_limit: 1000,
    }
}

fn goal(kind: GoalKind) -> Goal {
    Goal { kind, target: (kind == GoalKind::BlueGem).then_some(GEM) }
}

/// What happened in a test episode: every answer (action and fuel) or fault, per agent.
#[derive(Debug, Clone, PartialEq)]
struct Run {
    /// Per agent: (tick, action, fuel) for every successful act.
    actions: Vec<Vec<(u64, Action, Option<u64>)>>,
    /// Per agent: the fault and the tick it happened at (`None` = init).
    faults: Vec<Option<(Option<u64>, AgentFault)>>,
    /// Final poses.
    poses: Vec<Pose>,
}

/// A small episode loop over the `Controller` trait: faulted agents stay where they are.
fn run(specs: &[Spec], seed: u64, ticks: u64, limits: Limits) -> Run {
    let mut controllers: Vec<Box<dyn Controller>> =
        specs.iter().map(|s| Box::new(plugin(s.plugin).controller(limits)) as Box<dyn Controller>).collect();
    let configs: Vec<AgentConfig> =
        specs.iter().enumerate().map(|(i, s)| agent_config(i as u32, s, seed + i as u64)).collect();
    let mut poses: Vec<Pose> = specs.iter().map(|s| s.start).collect();
    let mut last: Vec<Option<Action>> = vec![None; specs.len()];
    let mut out = Run { actions: vec![Vec::new(); specs.len()], faults: vec![None; specs.len()], poses: Vec::new() };
    for (i, c) in controllers.iter_mut().enumerate() {
        if let Err(f) = c.init(&configs[i]) {
            out.faults[i] = Some((None, f));
        }
    }
    for tick in 0..ticks {
        let mut moves = Vec::new();
        for (i, c) in controllers.iter_mut().enumerate() {
            if out.faults[i].is_some() {
                continue;
            }
            let others = (0..specs.len())
                .filter(|j| *j != i)
                .map(|j| OtherView {
                    id: j as u32,
                    pose: poses[j],
                    last_action: last[j],
                    radius: 10.0,
                    ghost: false,
                    goal: None,
                })
                .collect();
            let obs = Observation {
                tick,
                pose: poses[i],
                last_action: last[i],
                goal: goal(specs[i].goal),
                goal_progress: 0.0,
                others,
                keys: Vec::new(),
            };
            match c.act(&obs) {
                Ok(a) => {
                    out.actions[i].push((tick, a.action, a.fuel));
                    moves.push((i, a.action));
                }
                Err(f) => out.faults[i] = Some((Some(tick), f)),
            }
        }
        for (i, action) in moves {
            let (delta, theta) = free_motion(poses[i], action, Kinematics::Unicycle);
            let end = configs[i].map.move_disc(poses[i].position(), 10.0, delta).end;
            poses[i] = Pose::new(end.x, end.y, theta);
            last[i] = Some(action);
        }
    }
    for (i, c) in controllers.iter_mut().enumerate() {
        c.end_episode(if out.faults[i].is_some() { Outcome::Fault } else { Outcome::Timeout });
    }
    out.poses = poses;
    out
}

/// Hostile `mode` from tick 3 next to a greedy and an example agent, run twice: it faults at
/// tick 3 with `kind`, the others keep moving, and both runs agree bit for bit.
fn check_fault(mode: &str, kind: FaultKind, limits: Limits) {
    let specs = [
        spec("hostile", &[("mode", mode), ("tick", "3")], GoalKind::BlueGem, 100.0, 100.0),
        spec("greedy", &[], GoalKind::BlueGem, 100.0, 300.0),
        spec("example", &[], GoalKind::BlueGem, 50.0, 200.0),
    ];
    let first = run(&specs, 42, 12, limits);
    let (tick, fault) = first.faults[0].clone().expect("the hostile agent faults");
    assert_eq!((tick, fault.kind), (Some(3), kind), "{mode}: {}", fault.message);
    assert!(fault.message.contains("hostile"), "names the agent: {}", fault.message);
    assert_eq!(first.actions[0].len(), 3, "{mode}: acted on ticks 0..3 only");
    for (other, s) in specs.iter().enumerate().skip(1) {
        assert_eq!(first.faults[other], None, "{mode}: agent {other} carried on");
        assert_eq!(first.actions[other].len(), 12);
        let start = s.start.position();
        assert!(first.poses[other].position().distance(start) > 1.0, "agent {other} moved");
    }
    // The faulted agent stays where it stopped: three ticks at 0.5 px/tick.
    assert_eq!(first.poses[0].position(), Vec2::new(101.5, 100.0));
    if kind != FaultKind::Deadline {
        assert_eq!(run(&specs, 42, 12, limits), first, "{mode}: same result every run");
    }
}

fn limits() -> Limits {
    Limits::default()
}

#[test]
fn endless_loop_runs_out_of_fuel() {
    check_fault("loop", FaultKind::OutOfFuel, limits());
}

#[test]
fn memory_bomb_hits_the_cap() {
    check_fault("memory", FaultKind::Memory, Limits { act_fuel: 4_000_000_000, ..limits() });
}

#[test]
fn panic_is_a_trap() {
    check_fault("panic", FaultKind::Trap, limits());
}

#[test]
fn unreachable_is_a_trap() {
    check_fault("unreachable", FaultKind::Trap, limits());
}

#[test]
fn nan_action_is_invalid() {
    check_fault("nan", FaultKind::InvalidAction, limits());
}

#[test]
fn oversized_debug_drawing_is_refused() {
    check_fault("debug", FaultKind::OversizedDebug, limits());
}

#[test]
fn unbounded_recursion_overflows_the_stack() {
    check_fault("stack", FaultKind::StackOverflow, limits());
}

#[test]
fn endless_loop_with_unlimited_fuel_hits_the_deadline() {
    let limits = Limits { act_fuel: u64::MAX / 4, act_deadline: Duration::from_millis(50), ..limits() };
    check_fault("loop", FaultKind::Deadline, limits);
}

/// Hostile `mode` fails in init with `kind`; the others are unaffected.
fn check_init_fault(mode: &str, kind: FaultKind, needle: &str) {
    let specs = [
        spec("hostile", &[("mode", mode)], GoalKind::BlueGem, 100.0, 100.0),
        spec("greedy", &[], GoalKind::BlueGem, 100.0, 300.0),
    ];
    let run = run(&specs, 1, 5, limits());
    let (tick, fault) = run.faults[0].clone().expect("init fails");
    assert_eq!((tick, fault.kind), (None, kind));
    assert!(fault.message.contains(needle), "{}", fault.message);
    assert!(run.actions[0].is_empty());
    assert_eq!((run.faults[1].clone(), run.actions[1].len()), (None, 5));
}

#[test]
fn panic_in_init_is_an_init_fault_with_the_panic_message() {
    check_init_fault("init-panic", FaultKind::Init, "hostile agent panics in init");
}

#[test]
fn init_error_is_an_init_fault_with_the_reason() {
    check_init_fault("init-refuse", FaultKind::Init, "hostile agent refuses to play");
}

#[test]
fn a_faulted_agent_is_never_re_entered() {
    let mut c = plugin("hostile").controller(limits());
    let s = spec("hostile", &[("mode", "panic"), ("tick", "0")], GoalKind::BlueGem, 0.0, 0.0);
    c.init(&agent_config(0, &s, 1)).expect("init succeeds");
    let obs = |tick| Observation {
        tick,
        pose: s.start,
        last_action: None,
        goal: goal(GoalKind::BlueGem),
        goal_progress: 0.0,
        others: Vec::new(),
        keys: Vec::new(),
    };
    let first = c.act(&obs(0)).expect_err("panics");
    assert!(first.message.contains("panics at tick 0"), "{}", first.message);
    assert_eq!(c.act(&obs(1)), Err(first.clone()));
    assert_eq!(c.fault(), Some(&first));
    let log = c.drain_log();
    assert!(log.iter().any(|l| l.level == LogLevel::Stderr && l.message.contains("panics")));
}

/// The action stream of one well-behaved hostile `mode` with `seed`.
fn stream(mode: &str, seed: u64) -> Vec<(u64, Action, Option<u64>)> {
    let specs = [
        spec("hostile", &[("mode", mode)], GoalKind::Isolate, 100.0, 100.0),
        spec("greedy", &[], GoalKind::Socialize, 300.0, 200.0),
    ];
    let run = run(&specs, seed, 20, limits());
    assert_eq!(run.faults, vec![None, None]);
    run.actions[0].clone()
}

#[test]
fn hashmap_order_is_the_same_in_every_fresh_store() {
    let first = stream("hashmap", 7);
    assert_eq!(stream("hashmap", 7), first);
    assert_ne!(stream("hashmap", 8), first, "the seed reaches the guest's random source");
}

#[test]
fn random_state_is_seeded() {
    let first = stream("random", 7);
    assert_eq!(stream("random", 7), first);
    assert_ne!(stream("random", 9), first);
}

#[test]
fn same_seed_same_actions_on_several_threads() {
    let expected = Arc::new((stream("random", 3), stream("hashmap", 3)));
    let handles: Vec<_> = (0..4)
        .map(|_| {
            let expected = Arc::clone(&expected);
            std::thread::spawn(move || {
                for _ in 0..3 {
                    assert_eq!(stream("random", 3), expected.0);
                    assert_eq!(stream("hashmap", 3), expected.1);
                }
            })
        })
        .collect();
    for h in handles {
        h.join().expect("thread agrees");
    }
}

#[test]
fn greedy_reaches_the_gem_and_reports_fuel() {
    let specs = [spec("greedy", &[], GoalKind::BlueGem, 100.0, 100.0)];
    let run = run(&specs, 1, 600, limits());
    assert!(run.poses[0].position().distance(GEM) < 15.0, "{:?}", run.poses[0]);
    assert!(run.actions[0].iter().all(|(_, _, fuel)| fuel.is_some_and(|f| f > 0)));
}

#[test]
fn wrong_world_is_refused_naming_what_is_missing() {
    let bytes = sds_bundled::hostile("wrong-world").expect("built");
    let err = host().load("other", bytes).expect_err("refused");
    let text = err.to_string();
    assert!(matches!(err, HostError::WrongWorld { .. }), "{text}");
    for needle in ["agent other", "missing export `init`", "missing export `act`", "run"] {
        assert!(text.contains(needle), "{needle} in {text}");
    }
}

#[test]
fn non_components_are_refused() {
    let core_module = b"\0asm\x01\0\0\0";
    assert!(matches!(host().load("m", core_module), Err(HostError::CoreModule { .. })));
    assert!(matches!(host().load("t", b"hello world"), Err(HostError::NotWasm { .. })));
    let text = host().load("m", core_module).expect_err("refused").to_string();
    assert!(text.contains("wasm32-wasip2"), "{text}");
}

#[test]
fn second_load_hits_the_disk_cache() {
    let dir = tempfile::tempdir().expect("temp dir");
    let config = HostConfig { cache_dir: Some(dir.path().to_owned()), ..HostConfig::default() };
    let bytes = sds_bundled::bundled("greedy").expect("built");
    let first = Host::new(config.clone()).expect("engine");
    first.load("greedy", bytes).expect("loads");
    assert_eq!((first.cache_stats().hits, first.cache_stats().misses), (0, 1));
    let files: Vec<_> = std::fs::read_dir(dir.path()).expect("cache dir").collect();
    assert_eq!(files.len(), 1, "one artifact, no temp files left");
    // A new engine (a second start of the program) reads the artifact instead of compiling.
    let second = Host::new(config).expect("engine");
    let plugin = second.load("greedy", bytes).expect("loads from cache");
    assert_eq!((second.cache_stats().hits, second.cache_stats().misses), (1, 0));
    let mut c = plugin.controller(limits());
    let s = spec("greedy", &[], GoalKind::BlueGem, 100.0, 100.0);
    assert_eq!(c.init(&agent_config(0, &s, 1)).map(|i| i.name), Ok("greedy".to_owned()));
}

#[test]
fn log_lines_reach_the_host_and_are_bounded() {
    let mut c = plugin("example").controller(Limits { max_log_lines: 1, ..limits() });
    let s = spec("example", &[("speed", "1.0")], GoalKind::BlueGem, 0.0, 0.0);
    c.init(&agent_config(0, &s, 1)).expect("init succeeds");
    let log = c.drain_log();
    assert_eq!(log.len(), 1);
    assert_eq!((log[0].level, log[0].message.as_str()), (LogLevel::Info, "example-0 walks at 1 px/tick"));
    let bad = spec("example", &[("speed", "fast")], GoalKind::BlueGem, 0.0, 0.0);
    let fault = c.init(&agent_config(0, &bad, 1)).expect_err("refuses");
    assert_eq!(fault.kind, FaultKind::Init);
    assert!(fault.message.contains("speed \"fast\" is not a number"), "{}", fault.message);
}

#[test]
fn agent_check_reports_info_version_and_faults() {
    let dir = tempfile::tempdir().expect("temp dir");
    let example = dir.path().join("example.wasm");
    std::fs::write(&example, sds_bundled::bundled("example").expect("built")).expect("write");
    let report = sds_host::check_agent(&example, &CheckOptions::default()).expect("loads");
    assert!(report.passed(), "{report}");
    assert_eq!(report.ticks_run, 120);
    assert_eq!(report.interface_version.as_deref(), Some(sds_host::INTERFACE_VERSION));
    assert_eq!(report.info.as_ref().map(|i| i.name.as_str()), Some("example"));
    assert!(report.final_pose.position().distance(Pose::new(100.0, 100.0, 0.0).position()) > 10.0);
    assert!(report.to_string().contains("result:    ok"), "{report}");

    let hostile = dir.path().join("hostile.wasm");
    std::fs::write(&hostile, sds_bundled::hostile("hostile").expect("built")).expect("write");
    let options = CheckOptions { params: params(&[("mode", "nan")]), ..CheckOptions::default() };
    let report = sds_host::check_agent(&hostile, &options).expect("loads");
    let (tick, fault) = report.fault.clone().expect("faults");
    assert_eq!((tick, fault.kind, report.ticks_run), (Some(3), FaultKind::InvalidAction, 3));
    assert!(report.to_string().contains("fault at tick 3"), "{report}");
}

#[test]
fn social_agents_run_in_the_sandbox_without_faults() {
    let specs = [
        spec("social", &[], GoalKind::BlueGem, 100.0, 100.0),
        spec("social", &[], GoalKind::Socialize, 200.0, 150.0),
        spec("social", &[], GoalKind::Isolate, 150.0, 300.0),
    ];
    let run = run(&specs, 5, 60, limits());
    assert_eq!(run.faults, vec![None, None, None]);
    assert!(run.actions.iter().all(|a| a.len() == 60));
}
