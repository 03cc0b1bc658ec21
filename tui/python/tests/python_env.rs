//! The `sds_env` package as a user gets it: built with the pinned maturin into a venv under the
//! cargo target dir, then checked from Python (`check_env.py`: Gymnasium's `check_env`,
//! PettingZoo's `parallel_api_test`, determinism against `sds run`, bad arguments) against a
//! reference this test computes with sds-core and `sds run`'s own code.
#![expect(clippy::unwrap_used, reason = "test helpers fail loudly on unexpected errors")]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Arc;
use std::time::Instant;

use sds_core::agent::Controller;
use sds_core::episode::{Episode, Setup};
use sds_core::recording::Recording;
use sds_run::agents::Agents;

// The observation encoder of the extension itself, so the reference is encoded the same way.
#[path = "../src/features.rs"]
mod features;

/// The scenario, learner and seed of the determinism check.
const SCENARIO: &str = "mixed_rooms";
const LEARNER: &str = "seeker";
const SEED: u64 = 5;
/// Others listed in an observation (the package's default).
const K: usize = 8;

/// The workspace's target dir (`target/tmp` → `target`).
fn target_dir() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).parent().unwrap().to_owned()
}

fn here() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

fn ok(cmd: &mut Command) -> Output {
    let o = cmd.output().unwrap_or_else(|e| panic!("{cmd:?}: {e}"));
    assert!(o.status.success(), "{cmd:?} failed:\n{}", text(&o));
    o
}

/// The venv with the pinned requirements, made once and reused while the pins stay the same.
fn venv() -> PathBuf {
    let venv = target_dir().join("sds-env-venv");
    let pins = std::fs::read_to_string(here().join("requirements.txt")).unwrap();
    let stamp = venv.join("requirements.stamp");
    if std::fs::read_to_string(&stamp).ok().as_deref() != Some(pins.as_str()) {
        let start = Instant::now();
        ok(Command::new("python3").args(["-m", "venv", "--clear"]).arg(&venv));
        ok(Command::new(venv.join("bin/pip"))
            .args(["install", "--quiet", "--disable-pip-version-check", "-r"])
            .arg(here().join("requirements.txt")));
        std::fs::write(&stamp, &pins).unwrap();
        eprintln!(
            "venv with {}: {:.1} s",
            pins.lines().filter(|l| l.contains("==")).count(),
            start.elapsed().as_secs_f64()
        );
    }
    venv
}

/// Builds the extension into `venv` with maturin in the workspace's own target dir (inherited
/// as it is: `sds-bundled`'s build script reruns when `CARGO_TARGET_DIR` changes, even from
/// unset to the same folder, and with it every crate above it), with the
/// settings of the profile this test was built in, so that every crate but the extension (and
/// pyo3, which builds differently for an extension module) is already built.
fn develop(venv: &Path) {
    let start = Instant::now();
    let mut cmd = Command::new(venv.join("bin/maturin"));
    cmd.args(["develop", "--manifest-path"]).arg(here().join("Cargo.toml"));
    if cfg!(debug_assertions) {
        // `--profile test` would build the library as a test harness; `dev` at the test
        // profile's opt-level (root Cargo.toml) has the same settings, so cargo reuses the
        // crates `cargo test` built.
        cmd.args(["--profile", "dev"]).env("CARGO_PROFILE_DEV_OPT_LEVEL", "1");
    } else {
        cmd.arg("--release");
    }
    let o = ok(cmd
        .env("VIRTUAL_ENV", venv)
        .env("PATH", format!("{}:{}", venv.join("bin").display(), std::env::var("PATH").unwrap_or_default())));
    eprintln!("maturin develop: {:.1} s", start.elapsed().as_secs_f64());
    // maturin builds this package alone, so cargo resolves features for its graph only; the
    // manifest's build-sharing dependencies make that graph the workspace's. Should they drift,
    // this build compiles wasmtime and the rest a second time: minutes of every cold CI.
    let built = compiled(&String::from_utf8_lossy(&o.stderr));
    let again: Vec<&String> = built.iter().filter(|c| !shared_build_may_compile(c)).collect();
    assert!(
        again.is_empty(),
        "maturin compiled {again:?} again beside the test build: give tui/python/Cargo.toml's \
         build-sharing dependencies the features the workspace turns on"
    );
}

/// The crates a cargo build's output says it compiled.
fn compiled(cargo_output: &str) -> Vec<String> {
    cargo_output
        .lines()
        .filter_map(|l| l.trim_start().strip_prefix("Compiling "))
        .filter_map(|rest| rest.split_whitespace().next())
        .map(str::to_owned)
        .collect()
}

/// What the extension's own build compiles even when it shares the test build: the extension,
/// and pyo3, which maturin configures for an extension module.
fn shared_build_may_compile(krate: &str) -> bool {
    krate == "sds-python" || krate.starts_with("pyo3")
}

#[test]
fn compiled_reads_the_crates_from_cargo_output() {
    let out = "   Compiling pyo3 v0.30.1\n   Compiling wasmtime v48.0.11\n    Finished `release` profile";
    assert_eq!(compiled(out), ["pyo3", "wasmtime"]);
    assert!(!shared_build_may_compile("wasmtime") && shared_build_may_compile("pyo3-ffi"));
}

/// The reference of the determinism check: the learner's observation at each decision, from
/// sds-core with the scenario's own agents, and `sds run`'s metrics rows for the same episode.
fn reference(ghosts: &[Arc<Recording>]) -> serde_json::Value {
    let loaded = sds_run::catalog::load(SCENARIO).unwrap();
    let agents = Agents::new(None, Default::default()).unwrap();
    let factory = |s: &Setup| agents.controller(s);
    let report = sds_run::run::run_many(&loaded, ghosts, Some("ref".into()), SEED, 1, &factory).unwrap();
    let seed = sds_run::run::episode_seed(SEED, 0);
    let mut episode = Episode::new(&loaded.scenario, ghosts, seed).unwrap();
    sds_run::run::fill_assets(&loaded, &mut episode).unwrap();
    let slot = loaded.scenario.agents.iter().position(|a| a.name == LEARNER).unwrap();
    let mut controllers: Vec<Box<dyn Controller>> =
        episode.setups.iter().map(factory).collect::<Result<_, _>>().unwrap();
    episode.init(&mut controllers);
    let mut observations = Vec::new();
    let mut buf = Vec::new();
    while !episode.is_done() && episode.world.is_running(slot) {
        if episode.world.awaits_decision(slot) {
            let obs = episode.world.observe(slot, &episode.config, Vec::new());
            features::encode(&obs, episode.world.map(), episode.config.time_limit, K, &mut buf);
            observations.push(buf.clone());
        }
        episode.tick(&mut controllers, &mut |_| Vec::new());
    }
    serde_json::json!({
        "scenario": SCENARIO,
        "agent": LEARNER,
        "kind": loaded.scenario.agents[slot].kind,
        "seed": SEED,
        "episode_seed": seed,
        "observations": observations,
        "metrics": report.runs[0].agents,
    })
}

#[test]
fn the_python_package_passes_gymnasium_and_pettingzoo_checks_and_replays_sds_run() {
    let start = Instant::now();
    let venv = venv();
    develop(&venv);
    let scratch = tempfile::tempdir().unwrap();
    let data = scratch.path().join("data");
    // A room of social players, as `sds rooms generate` fills one, for ghosts in every check.
    let store = sds_run::store::Store::new(&data);
    let agents = Agents::new(None, Default::default()).unwrap();
    let three = sds_run::catalog::load("three_rooms").unwrap();
    sds_run::seed::generate_room(&store, "ref", &three, "social", 3, 1, &|s: &Setup| agents.controller(s)).unwrap();
    let ghosts = store.load_room("ref").unwrap().recordings;
    let reference = reference(&ghosts);
    let decisions = reference["observations"].as_array().unwrap().len();
    assert!(decisions > 100, "the learner's run is long enough to tell ({decisions} decisions)");
    let file = scratch.path().join("reference.json");
    std::fs::write(&file, serde_json::to_string(&reference).unwrap()).unwrap();
    let o = Command::new(venv.join("bin/python"))
        .arg(here().join("tests/check_env.py"))
        .arg(&data)
        .arg(&file)
        // The package finds rooms under the data dir it is given; the compile cache is shared.
        .env_remove("VIRTUAL_ENV")
        .output()
        .unwrap();
    eprintln!("{}", text(&o));
    assert!(o.status.success(), "check_env.py failed");
    eprintln!("python env test: {:.1} s in all", start.elapsed().as_secs_f64());
}
