//! The binary as a user runs it: headless runs, custom agents dropped in, agent checks, bad input.

#![expect(clippy::unwrap_used, reason = "test helpers fail loudly on unexpected errors")]

use std::path::Path;
use std::process::{Command, Output};

fn sds(data: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sds")).arg("--data-dir").arg(data).args(args).output().unwrap()
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

#[test]
fn run_twice_writes_byte_identical_json() {
    let d = tempfile::tempdir().unwrap();
    let (a, b) = (d.path().join("a.json"), d.path().join("b.json"));
    for f in [&a, &b] {
        let o = sds(d.path(), &["run", "mixed_rooms", "--episodes", "2", "--seed", "5", "--json", f.to_str().unwrap()]);
        assert!(o.status.success(), "{}", text(&o));
        assert!(text(&o).contains("talker-1"), "{}", text(&o));
    }
    let ja = std::fs::read(&a).unwrap();
    assert_eq!(ja, std::fs::read(&b).unwrap());
    let report: serde_json::Value = serde_json::from_slice(&ja).unwrap();
    assert_eq!(report["format"], "sds-run");
    assert_eq!(report["runs"].as_array().unwrap().len(), 2);
}

#[test]
fn a_custom_agent_built_from_the_sdk_runs_through_sds_run() {
    let d = tempfile::tempdir().unwrap();
    let wasm = d.path().join("my_agent.wasm");
    std::fs::write(&wasm, sds_bundled::bundled("example").unwrap()).unwrap();
    let spec = format!("seeker={}", wasm.display());
    let o = sds(
        d.path(),
        &["run", "mixed_rooms", "--seed", "2", "--agent", &spec, "--json", d.path().join("r.json").to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", text(&o));
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(d.path().join("r.json")).unwrap()).unwrap();
    let seeker = &report["runs"][0]["agents"][0];
    assert_eq!(seeker["agent"], "seeker");
    assert_eq!(seeker["faults"], 0, "{seeker}");
    assert!(
        seeker["kind"].as_str().unwrap().ends_with("my_agent.wasm"),
        "metrics name the agent that played: {seeker}"
    );
    assert!(seeker["path_length"].as_f64().unwrap() > 10.0, "the custom agent moved: {seeker}");

    let swapped = sds(
        d.path(),
        &["run", "mixed_rooms", "--agent", "seeker=social", "--json", d.path().join("s.json").to_str().unwrap()],
    );
    assert!(swapped.status.success(), "{}", text(&swapped));
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(d.path().join("s.json")).unwrap()).unwrap();
    assert_eq!(report["runs"][0]["agents"][0]["kind"], "social");

    let check = sds(d.path(), &["agent", "check", wasm.to_str().unwrap()]);
    assert!(check.status.success(), "{}", text(&check));
    assert!(text(&check).contains("sds:agent@0.1.0"), "{}", text(&check));
}

#[test]
fn bad_inputs_get_clear_errors_and_no_panic() {
    let d = tempfile::tempdir().unwrap();
    let junk = d.path().join("junk.wasm");
    std::fs::write(&junk, b"not wasm at all").unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["run".into(), "no_such_scenario".into()], "no bundled scenario `no_such_scenario`"),
        (vec!["agent".into(), "check".into(), junk.display().to_string()], "not a webassembly file"),
        (
            vec!["run".into(), "mixed_rooms".into(), "--agent".into(), format!("seeker={}", junk.display())],
            "not a webassembly file",
        ),
        (vec!["run".into(), "mixed_rooms".into(), "--agent".into(), "oops".into()], "expected NAME=FILE.wasm"),
        (vec!["replay".into(), "empty_room".into()], "neither a recording file nor a room"),
    ];
    for (args, want) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = sds(d.path(), &args);
        assert!(!o.status.success(), "{args:?} should fail");
        let t = text(&o);
        assert!(t.contains(want), "{args:?}: want {want:?} in:\n{t}");
        assert!(!t.contains("panicked"), "{args:?} panicked:\n{t}");
    }
}

#[test]
fn a_bad_component_gets_one_line_naming_the_file_from_check_run_and_tournament() {
    let d = tempfile::tempdir().unwrap();
    let core = d.path().join("core.wasm");
    std::fs::write(&core, b"\0asm\x01\0\0\0").unwrap();
    let tournament = d.path().join("t.toml");
    let body = format!(
        "name = \"t\"\nseed = 1\nepisodes = 1\n[[entrants]]\nkind = \"{}\"\n[[scenarios]]\nscenario = \"three_rooms\"\n",
        core.display()
    );
    std::fs::write(&tournament, body).unwrap();
    let path = core.display().to_string();
    let spec = format!("seeker={path}");
    let runs: [Vec<&str>; 3] = [
        vec!["agent", "check", &path],
        vec!["run", "mixed_rooms", "--agent", &spec],
        vec!["tournament", tournament.to_str().unwrap(), "--quiet"],
    ];
    for args in runs {
        let o = sds(d.path(), &args);
        assert!(!o.status.success(), "{args:?} should fail");
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(err.lines().count(), 1, "{args:?}: one line:\n{err}");
        assert!(err.starts_with("error: "), "{args:?}: {err}");
        assert!(err.contains(&format!("{path}: agent core: is a core webassembly module")), "{args:?}: {err}");
    }
}

#[test]
fn run_log_shows_every_line_and_fault_and_is_deterministic() {
    let d = tempfile::tempdir().unwrap();
    let wasm = d.path().join("hostile.wasm");
    std::fs::write(&wasm, sds_bundled::hostile("hostile").unwrap()).unwrap();
    let scenario = d.path().join("probe.toml");
    let body = format!(
        "name = \"probe\"\nmap = \"three_rooms\"\ntime_limit = 1.0\n\
         [[agents]]\nname = \"probe\"\nkind = \"{}\"\ngoal = \"blue-gem\"\nspawn = {{ room = \"west\" }}\n\
         params = {{ mode = \"panic\", tick = \"7\" }}\n\
         [[agents]]\nname = \"walker\"\nkind = \"example\"\ngoal = \"blue-gem\"\nspawn = {{ room = \"west\" }}\n",
        wasm.display()
    );
    std::fs::write(&scenario, body).unwrap();
    let (a, b) = (d.path().join("a.log"), d.path().join("b.log"));
    for f in [&a, &b] {
        let args = ["run", scenario.to_str().unwrap(), "--episodes", "2", "--log", f.to_str().unwrap()];
        let o = sds(d.path(), &args);
        assert!(o.status.success(), "{}", text(&o));
    }
    let log = std::fs::read_to_string(&a).unwrap();
    assert_eq!(log, std::fs::read_to_string(&b).unwrap(), "same log every run");
    for episode in 0..2 {
        for want in [
            format!("episode {episode} init probe info: hostile mode panic from tick 7"),
            format!("episode {episode} init walker info: walker walks at 1.5 px/tick"),
            format!("episode {episode} tick 7 probe fault: trap: agent hostile trapped during act at tick 7"),
            format!("episode {episode} init probe stderr: "),
        ] {
            assert!(log.contains(&want), "{want:?} in:\n{log}");
        }
    }
    let stdout = sds(d.path(), &["run", scenario.to_str().unwrap(), "--episodes", "2", "--log", "-"]);
    assert!(String::from_utf8_lossy(&stdout.stdout).starts_with(&log), "`-` prints the same lines first");
}

#[test]
fn generated_rooms_replay_as_ghosts() {
    let d = tempfile::tempdir().unwrap();
    let o = sds(d.path(), &["rooms", "generate", "--room", "lab", "--players", "3"]);
    assert!(o.status.success(), "{}", text(&o));
    let list = sds(d.path(), &["rooms", "list"]);
    assert!(text(&list).contains("lab") && text(&list).contains("3 runs"), "{}", text(&list));
    let o =
        sds(d.path(), &["run", "three_rooms", "--room", "lab", "--json", d.path().join("g.json").to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(d.path().join("g.json")).unwrap()).unwrap();
    assert_eq!(report["ghosts"], 3);
}

#[test]
fn rrt_mpc_alone_on_paper_fig3_reaches_the_gem_for_fifty_seeds_without_touching_a_wall() {
    // The real simulator and the real wasm planner: paper_fig3 with its crowd and ghosts removed.
    let d = tempfile::tempdir().unwrap();
    let fig3 = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/paper_fig3.toml")).unwrap();
    let alone = fig3.split("\n[[agents]]\nname = \"crowd\"").next().unwrap().replace("ghosts = \"paper_fig3\"\n", "");
    assert!(!alone.contains("crowd") && alone.contains("rrt-mpc"), "{alone}");
    let scenario = d.path().join("fig3_alone.toml");
    std::fs::write(&scenario, alone).unwrap();
    let json = d.path().join("alone.json");
    let o = sds(
        d.path(),
        &["run", scenario.to_str().unwrap(), "--episodes", "50", "--seed", "3", "--json", json.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", text(&o));
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let runs = report["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 50);
    let seeds: std::collections::BTreeSet<u64> = runs.iter().map(|r| r["seed"].as_u64().unwrap()).collect();
    assert_eq!(seeds.len(), 50, "fifty different seeds");
    for r in runs {
        let robot = &r["agents"][0];
        assert_eq!(robot["agent"], "robot");
        assert_eq!(robot["outcome"], "success", "seed {}: {robot}", r["seed"]);
        assert_eq!(robot["collisions"]["wall"], 0, "seed {}: {robot}", r["seed"]);
        assert_eq!(robot["faults"], 0, "seed {}: {robot}", r["seed"]);
    }
}

fn repo(path: &str) -> String {
    format!("{}/../{path}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn an_ethucy_scene_imports_as_ghosts_that_the_planner_crosses() {
    let d = tempfile::tempdir().unwrap();
    let fixture = repo("tests/data/ethucy/fixture.txt");
    let o = sds(d.path(), &["import", "ethucy", &fixture, "--room", "fix", "--scale", "40"]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("imported 3 pedestrians"), "{t}");
    assert!(t.contains("fixture.txt:17: skipped: frame `oops`"), "bad rows are named by line: {t}");
    assert!(t.contains("fixture.txt:16: same frame and pedestrian as line 5"), "{t}");
    // A second import never mixes into (or overwrites) a room that holds runs.
    let again = sds(d.path(), &["import", "ethucy", &fixture, "--room", "fix"]);
    assert!(!again.status.success() && text(&again).contains("already holds 3 recordings"), "{}", text(&again));
    assert_eq!(std::fs::read_dir(d.path().join("rooms/fix")).unwrap().count(), 3);
    // A real scene segment: the planner crosses among its people.
    let zara = repo("scenarios/data/ethucy/crowds_zara01.txt");
    let o = sds(
        d.path(),
        &["import", "ethucy", &zara, "--room", "z", "--scale", "25", "--from", "288", "--duration", "30"],
    );
    assert!(o.status.success() && text(&o).contains("imported 15 pedestrians"), "{}", text(&o));
    let scenario = repo("scenarios/ethucy_crossing.toml");
    let o = sds(d.path(), &["run", &scenario, "--room", "z", "--seed", "3"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("15 ghost(s)"), "{}", text(&o));
    // Bad placement and missing files are errors that name the file.
    let o = sds(d.path(), &["import", "ethucy", &zara, "--room", "big", "--scale", "100"]);
    assert!(
        !o.status.success() && text(&o).contains("crowds_zara01.txt") && text(&o).contains("--scale"),
        "{}",
        text(&o)
    );
    let o = sds(d.path(), &["import", "ethucy", "/no/such.txt", "--room", "x"]);
    assert!(!o.status.success() && text(&o).contains("/no/such.txt"), "{}", text(&o));
}

#[test]
fn eval_ethucy_reproduces_the_constant_velocity_anchor() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("eval");
    let o = sds(d.path(), &["eval", "ethucy", "--cv-only", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("| **average** | | 0.52 / 1.14 |"), "{}", text(&o));
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert!(csv.starts_with("split,samples,cv_ade") && csv.lines().count() == 6, "{csv}");
}

#[test]
fn eval_ethucy_trains_and_scores_both_models_on_a_split() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("eval");
    let args = [
        "eval",
        "ethucy",
        "--splits",
        "hotel",
        "--epochs",
        "1",
        "--max-samples",
        "200",
        "--out",
        out.to_str().unwrap(),
    ];
    let o = sds(d.path(), &args);
    assert!(o.status.success(), "{}", text(&o));
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    let row = &json["rows"][0];
    // Hotel's constant-velocity ADE is 0.32 m (docs/RESULTS.md); each model predicts a residual
    // over it, so even one epoch must land near it: a model that ignores its input (standing
    // still, or a lost residual) scores several times worse.
    let cv = row["cv"][0].as_f64().unwrap();
    assert!((0.31..0.33).contains(&cv), "{row}");
    for k in ["gru", "oracle"] {
        let ade = row[k][0].as_f64().unwrap();
        assert!((0.5 * cv..1.5 * cv).contains(&ade), "{k}: {row}");
    }
    for m in ["any", "conditioned"] {
        let bytes = std::fs::read(out.join("hotel").join(format!("{m}.safetensors"))).unwrap();
        let model = sds_predictor::PredictorModel::from_bytes(&bytes).unwrap();
        assert!(model.features().relative && model.features().residual && model.features().history == 8);
    }
}

/// The closest any of a room's runs comes to `p` in its first `ticks` frames (recording files).
fn closest_early_approach(room: &Path, p: (f64, f64), ticks: usize) -> f64 {
    let mut closest = f64::INFINITY;
    for entry in std::fs::read_dir(room).unwrap() {
        let rec: serde_json::Value = serde_json::from_slice(&std::fs::read(entry.unwrap().path()).unwrap()).unwrap();
        let start = rec["start_tick"].as_u64().unwrap() as usize;
        for f in rec["frames"].as_array().unwrap().iter().take(ticks.saturating_sub(start)) {
            let (x, y) = (f[0].as_f64().unwrap(), f[1].as_f64().unwrap());
            closest = closest.min(((x - p.0).powi(2) + (y - p.1).powi(2)).sqrt());
        }
    }
    closest
}

#[test]
fn rooms_generated_clear_of_start_keep_out_of_the_start_for_the_first_second() {
    // paper_fig5 starts its agent at (400, 100); a walker there at tick 0 would touch it before
    // its first move. Two radii plus personal space: 10 + 10 + 40 px.
    let d = tempfile::tempdir().unwrap();
    let args = ["rooms", "generate", "--scenario", "paper_fig5", "--players", "8", "--seed", "0"];
    let o = sds(d.path(), &[&args[..], &["--room", "plain"]].concat());
    assert!(o.status.success(), "{}", text(&o));
    let o = sds(d.path(), &[&args[..], &["--room", "clear", "--clear-of-start"]].concat());
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("added 8 runs"), "{}", text(&o));
    let rooms = d.path().join("rooms");
    // Without the flag, this seed puts a walker inside the start's personal space early on.
    assert!(closest_early_approach(&rooms.join("plain"), (400.0, 100.0), 60) < 60.0);
    assert!(closest_early_approach(&rooms.join("clear"), (400.0, 100.0), 60) >= 60.0);
}

/// What clap parses reaches the libraries' checks unchanged: every refused flag names itself
/// (these were unit tests on the parsers before clap moved into the binary).
#[test]
fn flags_are_parsed_into_the_library_checks_and_refused_by_name() {
    let d = tempfile::tempdir().unwrap();
    let cases: [(&[&str], &str); 20] = [
        (&["serve", "--max-sessions", "0"], "--max-sessions: must be between 1 and 10000, got 0"),
        (&["serve", "--idle-timeout", "0"], "--idle-timeout: must be a finite number in [1, 86400], got 0"),
        (&["serve", "--fps", "0"], "--fps: must be a finite number in [1, 120], got 0"),
        (&["serve", "--input-rate", "0"], "--input-rate: must be a finite number in [1, 10000], got 0"),
        (&["serve", "--idle-timeout", "nan"], "--idle-timeout: must be a finite number in [1, 86400], got NaN"),
        (&["serve", "--max-per-address", "100"], "--max-per-address: must be between 1 and 64, got 100"),
        (&["serve", "--login-grace-time", "0"], "--login-grace-time: must be a finite number in [1, 600], got 0"),
        (&["serve", "--max-unauthenticated", "0"], "--max-unauthenticated: must be between 1 and 10000, got 0"),
        (&["tournament"], "required"),
        (&["tournament", "x.toml", "--shard", "3/3"], "--shard"),
        (&["tournament", "merge"], "required"),
        (&["train", "dqn", "paper_fig5", "--lr=0"], "--lr must be a positive number"),
        (&["train", "dqn", "paper_fig5", "--lr-decay=1.5"], "--lr-decay must lie in (0, 1]"),
        (&["train", "dqn", "paper_fig5", "--gamma=2"], "--gamma must lie in [0, 1]"),
        (&["train", "dqn", "paper_fig5", "--epsilon-decay=0"], "--epsilon-decay must lie in (0, 1]"),
        (&["train", "dqn", "paper_fig5", "--contact-penalty=NaN"], "--contact-penalty must be a number"),
        (&["train", "dqn", "paper_fig5", "--loss=l1"], "--loss must be `mse` or `huber`"),
        (
            &["train", "dqn", "paper_fig5", "--variant", "fast"],
            "unknown variant `fast`: use faithful, improved or rich",
        ),
        (&["agent", "new", "x", "--lang", "go"], "unknown language `go`: use rust or python"),
        (&["play", "--goal", "gold"], "unknown goal `gold`"),
    ];
    for (args, want) in cases {
        let o = sds(d.path(), args);
        assert!(!o.status.success(), "{args:?} should fail");
        let t = text(&o);
        assert!(t.contains(want), "{args:?}: want {want:?} in:\n{t}");
        assert!(!t.contains("panicked"), "{args:?} panicked:\n{t}");
    }
    // Nothing was trained or written on the way to those errors.
    assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 0);
}

#[test]
fn every_bundled_agent_refuses_a_parameter_it_does_not_read_by_name() {
    // A misspelt parameter used to be ignored by the agents that read none (and by some that
    // read a few), so the run went on with a default the author did not mean. Every bundled
    // kind, as `sds agent list` names them, so a new one is covered too.
    let d = tempfile::tempdir().unwrap();
    let list = sds(d.path(), &["agent", "list"]);
    assert!(list.status.success(), "{}", text(&list));
    let kinds: Vec<String> = String::from_utf8_lossy(&list.stdout).lines().map(|l| l.trim().to_string()).collect();
    assert!(kinds.len() >= 8, "{kinds:?}");
    for kind in &kinds {
        let grid = if kind == "dqn" { "kinematics = \"grid\"\n" } else { "" };
        let scenario = d.path().join(format!("{kind}.toml"));
        let body = format!(
            "name = \"probe\"\nmap = \"three_rooms\"\ntime_limit = 1.0\n\
             [[agents]]\nname = \"probe\"\nkind = \"{kind}\"\n{grid}goal = \"green-gem\"\nspawn = {{ room = \"west\" }}\n\
             params = {{ no_such_knob = \"1\" }}\n"
        );
        std::fs::write(&scenario, body).unwrap();
        let o = sds(d.path(), &["run", scenario.to_str().unwrap()]);
        // The agent refuses to play (a fault in every episode, as any refusal), and `sds run`
        // says why on stderr, naming the agent and the parameter.
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("fault: agent probe (")
                && err.contains("in 1 of 1 episode(s)")
                && err.contains("params.no_such_knob: unknown parameter"),
            "{kind} accepted an unknown parameter, or did not say so:\n{}",
            text(&o)
        );
    }
}

#[test]
fn serve_defaults_in_the_help_are_the_servers_default_limits() {
    // The flags' defaults live in the binary's clap structs, the limits' in sds-serve; this ties
    // the two through what a user reads: `sds serve --help`.
    let d = tempfile::tempdir().unwrap();
    let help = sds(d.path(), &["serve", "--help"]);
    assert!(help.status.success(), "{}", text(&help));
    let help = String::from_utf8_lossy(&help.stdout).into_owned();
    let mut defaults = std::collections::BTreeMap::new();
    let mut flag: Option<String> = None;
    for line in help.lines() {
        let t = line.trim_start();
        if let Some(rest) = t.strip_prefix("--") {
            flag = Some(rest.split([' ', '<']).next().unwrap_or_default().to_string());
        }
        if let (Some(f), Some(at)) = (&flag, line.find("[default: ")) {
            let v = &line[at + "[default: ".len()..];
            defaults.insert(f.clone(), v[..v.find(']').unwrap()].to_string());
        }
    }
    let get = |name: &str| defaults.get(name).unwrap_or_else(|| panic!("--{name} has no default in:\n{help}")).clone();
    let n = |name: &str| get(name).parse::<usize>().unwrap();
    let x = |name: &str| get(name).parse::<f64>().unwrap();
    let args = sds_serve::Args {
        listen: get("listen"),
        authorized_keys: None,
        open: false,
        scenario: get("scenario"),
        room: None,
        host_key: None,
        max_sessions: n("max-sessions"),
        max_per_address: n("max-per-address"),
        idle_timeout: x("idle-timeout"),
        input_rate: x("input-rate"),
        fps: x("fps"),
        max_pending_output: n("max-pending-output"),
        min_ghost_seconds: x("min-ghost-seconds"),
        max_live_players: n("max-live-players"),
        live_ghosts: n("live-ghosts"),
        login_grace_time: x("login-grace-time"),
        max_unauthenticated: n("max-unauthenticated"),
        max_unauthenticated_per_address: n("max-unauthenticated-per-address"),
    };
    assert_eq!(args.limits().unwrap(), sds_serve::config::Limits::default());
    assert_eq!((args.listen.as_str(), args.scenario.as_str()), ("127.0.0.1:2222", "three_rooms"));
    assert_eq!(defaults.len(), 14, "every defaulted flag is read: {defaults:?}");
}
