//! The sandbox contract: hostile guests fault at a deterministic tick with the right kind, the
//! others carry on, and the same guest with the same seed gives the same actions every time.

use std::collections::BTreeMap;
use std::sync::{Arc, OnceLock};
use std::time::Duration;

use sds_core::agent::{AgentConfig, AgentFault, Controller, FaultKind, Observation, OtherView, Outcome};
use sds_core::dynamics::{Action, DT, Kinematics, Pose, Vec2, free_motion};
use sds_core::goal::{Goal, GoalKind, GoalRules};
use sds_core::map::{Gem, GemColor, Map, Rect};
use sds_host::{CheckOptions, Host, HostConfig, HostError, Limits, LogLevel, Plugin, WasmController};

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
    run_logged(specs, seed, ticks, limits).0
}

/// [`run`], and the log of the first agent.
fn run_logged(specs: &[Spec], seed: u64, ticks: u64, limits: Limits) -> (Run, Vec<sds_host::LogLine>) {
    let mut controllers: Vec<WasmController> = specs.iter().map(|s| plugin(s.plugin).controller(limits)).collect();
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
    (out, controllers[0].drain_log())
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
        // The others answer exactly as beside an agent that panics at the same tick: the hole
        // cost them nothing, not even fuel.
        let mut panics = specs;
        panics[0] = spec("hostile", &[("mode", "panic"), ("tick", "3")], GoalKind::BlueGem, 100.0, 100.0);
        let reference = run(&panics, 42, 12, limits);
        assert_eq!(first.actions[1..], reference.actions[1..], "{mode}: the others' answers");
        assert_eq!(first.poses, reference.poses, "{mode}: every pose");
    }
}

/// Hostile `mode` (from tick 3, or in init) is neutralised: nobody faults, the episode is the one
/// of the `walk` mode bit for bit (the hostile agent's own fuel aside, since host calls cost
/// fuel), the same on every run; returns the hostile agent's log.
fn check_neutralised(mode: &str) -> Vec<sds_host::LogLine> {
    let specs = |m: &str| {
        [
            spec("hostile", &[("mode", m), ("tick", "3")], GoalKind::BlueGem, 100.0, 100.0),
            spec("greedy", &[], GoalKind::BlueGem, 100.0, 300.0),
            spec("example", &[], GoalKind::BlueGem, 50.0, 200.0),
        ]
    };
    let (hostile, log) = run_logged(&specs(mode), 42, 12, limits());
    let walk = run(&specs("walk"), 42, 12, limits());
    assert_eq!(hostile.faults, vec![None, None, None], "{mode}: nobody faults");
    assert_eq!(hostile.actions[1..], walk.actions[1..], "{mode}: the others' answers");
    assert_eq!(hostile.poses, walk.poses, "{mode}: every pose");
    let moves = |r: &Run| r.actions[0].iter().map(|(t, a, _)| (*t, *a)).collect::<Vec<_>>();
    assert_eq!(moves(&hostile), moves(&walk), "{mode}: walks like walk");
    let (again, log_again) = run_logged(&specs(mode), 42, 12, limits());
    assert_eq!((again, &log_again), (hostile, &log), "{mode}: same result and log every run");
    log
}

/// Lines of `log` that contain `needle`, with their ticks.
fn lines_with(log: &[sds_host::LogLine], needle: &str) -> Vec<(Option<u64>, String)> {
    log.iter().filter(|l| l.message.contains(needle)).map(|l| (l.tick, l.message.clone())).collect()
}

#[test]
fn a_sleep_in_act_returns_at_once_on_the_virtual_clock() {
    let log = check_neutralised("sleep");
    // The guest's clock moved by exactly what it slept, once per tick from tick 3.
    let slept: Vec<_> = (3..12).map(|t| (Some(t), "slept 20s".to_owned())).collect();
    assert_eq!(lines_with(&log, "slept"), slept);
}

#[test]
fn a_sleep_in_init_returns_at_once_on_the_virtual_clock() {
    let log = check_neutralised("init-sleep");
    assert_eq!(lines_with(&log, "slept"), vec![(None, "slept 20s".to_owned())]);
}

#[test]
fn waiting_on_a_clock_pollable_returns_at_once() {
    let log = check_neutralised("poll");
    // `poll` and `block` on the same hour-long pollable: the clock moved to its deadline once.
    let waited: Vec<_> = (3..12).map(|t| (Some(t), "waited 3600s".to_owned())).collect();
    assert_eq!(lines_with(&log, "waited"), waited);
}

#[test]
fn a_flood_of_long_log_lines_is_cut_and_bounded() {
    let log = check_neutralised("log-spam");
    // 1000 lines of 64 KiB per tick: every kept line is cut to 1 KiB, and at most 1000 are kept
    // in the episode.
    let spam: Vec<_> = log.iter().filter(|l| l.level == LogLevel::Warn).collect();
    assert_eq!(spam.len(), 1000 - 1, "one line went to the init message");
    assert!(spam.iter().all(|l| l.tick == Some(3) && l.message.len() == 1024));
    let kept: usize = log.iter().map(|l| l.message.len()).sum();
    assert!(kept <= Limits::default().max_log_lines * Limits::default().max_log_line, "{kept} bytes kept");
}

#[test]
fn floods_of_stdout_and_stderr_are_dropped() {
    let log = check_neutralised("stdio-flood");
    let kept: usize = log.iter().filter(|l| l.level == LogLevel::Stderr).map(|l| l.message.len()).sum();
    assert!(kept <= 16 * 1024, "{kept} bytes of stderr kept");
}

#[test]
fn sleeping_forever_in_act_returns_at_once_at_the_end_of_time() {
    let log = check_neutralised("sleep-forever");
    // The clock saturates at u64::MAX nanoseconds after the first sleep and stays there.
    let mut slept = vec![(Some(3), "slept 18446744073.709551615s".to_owned())];
    slept.extend((4..12).map(|t| (Some(t), "slept 0ns".to_owned())));
    assert_eq!(lines_with(&log, "slept"), slept);
}

#[test]
fn sleeping_forever_in_init_returns_at_once_at_the_end_of_time() {
    let log = check_neutralised("init-sleep-forever");
    assert_eq!(lines_with(&log, "slept"), vec![(None, "slept 18446744073.709551615s".to_owned())]);
}

#[test]
fn a_log_line_larger_than_a_host_call_may_carry_is_a_memory_fault() {
    check_fault("log-flood", FaultKind::Memory, limits());
}

#[test]
fn asking_the_host_for_endless_random_bytes_is_a_fault() {
    check_fault("random-flood", FaultKind::Other, limits());
}

#[test]
fn leaking_host_resources_is_a_memory_fault() {
    check_fault("resource-leak", FaultKind::Memory, limits());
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

/// A component that only imports these instances, enough to reach the host's checks: the
/// `sds:agent/types` ones empty (as the real one is, types only), the others with a function
/// `handle`, so the linker has something to look for.
fn importing(names: &[&str]) -> Vec<u8> {
    let mut types = wasm_encoder::ComponentTypeSection::new();
    types.instance(&wasm_encoder::InstanceType::new());
    let mut with_func = wasm_encoder::InstanceType::new();
    with_func
        .ty()
        .function()
        .async_(false)
        .params(std::iter::empty::<(&str, wasm_encoder::ComponentValType)>())
        .result(None);
    with_func.export("handle", wasm_encoder::ComponentTypeRef::Func(0));
    types.instance(&with_func);
    let mut imports = wasm_encoder::ComponentImportSection::new();
    for name in names {
        let ty = if name.starts_with("sds:agent/types@") { 0 } else { 1 };
        imports.import(*name, wasm_encoder::ComponentTypeRef::Instance(ty));
    }
    let mut component = wasm_encoder::Component::new();
    component.section(&types).section(&imports);
    component.finish()
}

/// Writes `bytes` to `bad.wasm`, loads it and checks it, and returns the one line both say.
fn check_bad_file(bytes: &[u8], needles: &[&str]) {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("bad.wasm");
    std::fs::write(&path, bytes).expect("write");
    let loaded = host().load_file(&path).expect_err("refused").to_string();
    let checked = sds_host::check_agent(&path, &CheckOptions::default()).expect_err("refused").to_string();
    assert_eq!(loaded, checked, "load and check say the same");
    assert_eq!(loaded.lines().count(), 1, "one line: {loaded}");
    assert!(loaded.starts_with(&path.display().to_string()), "names the file: {loaded}");
    for needle in needles {
        assert!(loaded.contains(needle), "{needle:?} in {loaded}");
    }
}

#[test]
fn a_file_that_is_not_webassembly_is_refused_in_one_line() {
    check_bad_file(b"#!/bin/sh\necho hello\n", &["not a webassembly file"]);
}

#[test]
fn a_core_module_is_refused_in_one_line() {
    check_bad_file(b"\0asm\x01\0\0\0", &["core webassembly module, not a component", "wasm32-wasip2"]);
}

#[test]
fn a_damaged_component_is_refused_in_one_line() {
    let mut bytes = sds_bundled::bundled("greedy").expect("built").to_vec();
    bytes.truncate(bytes.len() / 2);
    check_bad_file(&bytes, &["agent bad:"]);
}

#[test]
fn a_component_of_another_interface_version_is_refused_naming_both() {
    let bytes = importing(&["sds:agent/types@0.2.0", "wasi:http/types@0.2.0"]);
    check_bad_file(&bytes, &["built for sds:agent@0.2.0", "this host speaks sds:agent@0.1.0"]);
}

#[test]
fn a_component_importing_what_the_sandbox_lacks_is_refused_naming_the_import() {
    let bytes = importing(&["sds:agent/types@0.1.0", "wasi:http/types@0.2.0"]);
    check_bad_file(&bytes, &["imports `wasi:http/types@0.2.0`, which the sandbox does not provide"]);
    check_bad_file(&importing(&["evil:net/socket"]), &["imports `evil:net/socket`"]);
}

#[test]
fn refusals_the_bytes_alone_show_cost_no_compile() {
    // An 18 MB Python component takes 15 s to compile: what its import section or a damaged
    // binary already shows must be refused first.
    let fresh = Host::new(HostConfig::default()).expect("engine builds");
    let mut cut = sds_bundled::bundled("greedy").expect("built").to_vec();
    cut.truncate(cut.len() / 2);
    let refused =
        [importing(&["sds:agent/types@0.2.0"]), importing(&["sds:agent/types@0.1.0", "evil:net/socket"]), cut];
    for bytes in &refused {
        let e = fresh.load("bad", bytes).map(|_| ()).expect_err("refused");
        assert!(sds_host::precheck("bad", bytes).is_err(), "{e}");
    }
    assert_eq!(fresh.cache_stats().misses, 0, "nothing was compiled");
    // What only the linker knows (a WASI interface it lacks) still compiles first.
    fresh
        .load("bad", &importing(&["sds:agent/types@0.1.0", "wasi:http/types@0.2.0"]))
        .map(|_| ())
        .expect_err("refused");
    assert_eq!(fresh.cache_stats().misses, 1);
    sds_host::precheck("greedy", sds_bundled::bundled("greedy").expect("built")).expect("a good component passes");
}

#[test]
fn a_component_larger_than_the_limit_is_refused_before_compiling() {
    let mut bytes = vec![0u8; sds_host::MAX_COMPONENT_BYTES + 1];
    bytes[..8].copy_from_slice(&[0x00, 0x61, 0x73, 0x6d, 0x0d, 0x00, 0x01, 0x00]);
    let limit = sds_host::MAX_COMPONENT_BYTES.to_string();
    check_bad_file(&bytes, &["is 67108865 bytes, more than the limit of", &limit]);
}

#[test]
fn fifos_devices_and_directories_are_refused_without_reading() {
    let dir = tempfile::tempdir().expect("temp dir");
    let fifo = dir.path().join("agent.wasm");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status().expect("mkfifo is needed for this test");
    assert!(made.success(), "mkfifo failed");
    let zero = dir.path().join("zero.wasm");
    std::os::unix::fs::symlink("/dev/zero", &zero).expect("symlink");
    // Each would block (a FIFO waits for a writer) or never end (/dev/zero) if it were read.
    for path in [fifo.as_path(), zero.as_path(), dir.path()] {
        let loaded = host().load_file(path).expect_err("refused").to_string();
        let checked = sds_host::check_agent(path, &CheckOptions::default()).expect_err("refused").to_string();
        assert_eq!(loaded, checked, "load and check say the same");
        assert!(loaded.contains("not a regular file") && loaded.contains(&path.display().to_string()), "{loaded}");
    }
}
