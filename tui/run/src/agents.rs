//! Turning a scenario's agent kinds into controllers: bundled agents and `.wasm` files, through the host.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use crate::error::{Context, Result};
use sds_core::agent::Controller;
use sds_core::episode::Setup;
use sds_host::{Host, HostConfig, Limits, Plugin};

use crate::agentlog::{LogSink, Logged};

/// Where compiled components are cached between runs.
pub fn cache_dir() -> Option<PathBuf> {
    if let Some(d) = std::env::var_os("XDG_CACHE_HOME").filter(|d| !d.is_empty()) {
        return Some(PathBuf::from(d).join("sds").join("components"));
    }
    dirs::cache_dir().map(|d| d.join("sds").join("components"))
}

/// Resolves agent kinds to loaded plugins, loading each at most once.
pub struct Agents {
    host: Host,
    /// Scenario directory, for `.wasm` paths relative to it.
    base: Option<PathBuf>,
    /// `--agent NAME=FILE.wasm` overrides: a kind (or an agent's name) replaced by a file.
    overrides: BTreeMap<String, PathBuf>,
    plugins: Mutex<BTreeMap<String, Plugin>>,
    /// Where WASM agents' log lines and faults go, when someone reads them.
    log: Option<LogTo>,
}

/// Which sink a controller's lines go to.
enum LogTo {
    /// One sink for every controller.
    Shared(LogSink),
    /// The sink of the thread that builds the controller ([`crate::agentlog::thread_sink`]).
    Thread,
}

/// True when a kind names a file rather than a bundled agent.
pub fn is_path(kind: &str) -> bool {
    kind.ends_with(".wasm") || kind.contains('/')
}

impl Agents {
    /// A resolver with the on-disk compile cache.
    pub fn new(base: Option<PathBuf>, overrides: BTreeMap<String, PathBuf>) -> Result<Self> {
        let host = Host::new(HostConfig { cache_dir: cache_dir(), ..HostConfig::default() })?;
        Ok(Self { host, base, overrides, plugins: Mutex::new(BTreeMap::new()), log: None })
    }

    /// Sends every controller's log lines and faults to `sink` from now on.
    pub fn with_log(mut self, sink: LogSink) -> Self {
        self.log = Some(LogTo::Shared(sink));
        self
    }

    /// Sends each controller's log lines and faults to the sink of the thread that builds it.
    pub fn with_thread_log(mut self) -> Self {
        self.log = Some(LogTo::Thread);
        self
    }

    fn plugin(&self, setup: &Setup) -> Result<Plugin> {
        let name = &setup.config.name;
        let chosen = self.overrides.get(name).or_else(|| self.overrides.get(&setup.kind));
        // An override may name another bundled agent instead of a file.
        let kind = match chosen {
            Some(o) if !is_path(&o.to_string_lossy()) => o.to_string_lossy().into_owned(),
            _ => setup.kind.clone(),
        };
        let file = chosen
            .filter(|o| is_path(&o.to_string_lossy()))
            .cloned()
            .or_else(|| is_path(&kind).then(|| self.base.as_deref().unwrap_or(Path::new(".")).join(&kind)));
        let key = file.as_ref().map_or_else(|| kind.clone(), |f| f.display().to_string());
        let mut plugins =
            self.plugins.lock().map_err(|_| crate::error::Error::Invalid("agent cache poisoned".into()))?;
        if let Some(p) = plugins.get(&key) {
            return Ok(p.clone());
        }
        let plugin = match file {
            Some(path) => {
                // Read here rather than by the host, so the file is bounded like every other read.
                let context = || format!("agent `{name}`: loading {}", path.display());
                let bytes = crate::bounded::read(&path, crate::bounded::Kind::Asset).with_context(context)?;
                let stem = stem(&path);
                // Under the lock, so parallel episodes wait for the one compile and it says so once.
                note_compile_bytes(&self.host, &stem, &bytes);
                self.host.load(&stem, &bytes).with_context(context)?
            }
            None => {
                let bytes = sds_bundled::bundled(&kind).ok_or_else(|| {
                    crate::error::Error::Invalid(format!(
                        "agent `{name}`: unknown kind `{kind}` (bundled: {}; or give a path to a .wasm file)",
                        sds_bundled::names().join(", ")
                    ))
                })?;
                self.host.load(&kind, bytes)?
            }
        };
        plugins.insert(key, plugin.clone());
        Ok(plugin)
    }

    /// The controller for one agent of an episode.
    pub fn controller(&self, setup: &Setup) -> Result<Box<dyn Controller>> {
        let plugin = self.plugin(setup)?;
        let limits = Limits::from_scenario(&setup.limits);
        let controller = plugin.controller(limits);
        let sink = match &self.log {
            Some(LogTo::Shared(sink)) => Arc::clone(sink),
            Some(LogTo::Thread) => crate::agentlog::thread_sink(),
            None => return Ok(Box::new(controller)),
        };
        Ok(Box::new(Logged::new(controller, &setup.config.name, sink)))
    }
}

/// Components from this size on take seconds to compile, so their first load says so.
const NOTE_COMPILE_BYTES: usize = 1 << 20;

/// An agent file's name as the host names it: the file name without `.wasm`.
fn stem(path: &Path) -> String {
    path.file_stem().map_or_else(|| path.display().to_string(), |s| s.to_string_lossy().into_owned())
}

/// Prints "compiling NAME (18 MB, first time only)" before a large component's first compile.
pub fn note_compile(host: &Host, path: &Path) {
    // Files the host refuses unread need no note, and a read error here is reported by the load
    // that follows.
    let size_ok = std::fs::metadata(path)
        .is_ok_and(|m| m.len() >= NOTE_COMPILE_BYTES as u64 && m.len() <= sds_host::MAX_COMPONENT_BYTES as u64);
    if let Some(bytes) = size_ok.then(|| crate::bounded::read(path, crate::bounded::Kind::Asset).ok()).flatten() {
        note_compile_bytes(host, &stem(path), &bytes);
    }
}

/// [`note_compile`] for bytes already read; silent for what the host refuses before compiling
/// (not a component, too large), so a refusal stays one line.
fn note_compile_bytes(host: &Host, name: &str, bytes: &[u8]) {
    if let Some(line) = compile_note(name, bytes, |b| host.is_cached(b)) {
        eprintln!("{line}");
    }
}

/// The note for a component the host will compile, if it is large enough to take a while: not
/// for one it refuses from the bytes alone (too large, not a component, unparsable, another
/// interface version, an import it never offers), so a refusal stays one line.
fn compile_note(name: &str, bytes: &[u8], cached: impl FnOnce(&[u8]) -> bool) -> Option<String> {
    let compiles = bytes.len() >= NOTE_COMPILE_BYTES && sds_host::precheck(name, bytes).is_ok() && !cached(bytes);
    compiles.then(|| format!("compiling {name} ({:.0} MB, first time only)", bytes.len() as f64 / 1e6))
}

/// A host with the on-disk compile cache, for `sds agent check`.
pub fn cached_host() -> Result<Host> {
    Ok(Host::new(HostConfig { cache_dir: cache_dir(), ..HostConfig::default() })?)
}

/// Parses `NAME=FILE.wasm` (or `NAME=KIND`, a bundled agent) pairs given with `--agent`.
pub fn parse_overrides(pairs: &[String]) -> Result<BTreeMap<String, PathBuf>> {
    pairs
        .iter()
        .map(|p| {
            let (k, v) = p
                .split_once('=')
                .ok_or_else(|| crate::error::Error::Invalid(format!("--agent {p}: expected NAME=FILE.wasm")))?;
            Ok((k.to_string(), PathBuf::from(v)))
        })
        .collect()
}

/// Rewrites the kinds of the agents an override names (by agent name or by kind), so that
/// recordings and metrics say which agent really played. File paths become absolute, because
/// they were given relative to the working directory, not to the scenario.
///
/// An agent replaced by another bundled kind loses the scenario's parameters: they were written
/// for the kind it replaces (`--agent robot=greedy` in a slot that gives rrt-mpc its predictor),
/// and every bundled agent refuses parameters it does not read. A file keeps them, as a
/// rebuilt or modified agent of the same kind reads the same ones. Assets are kept either way.
pub fn apply_overrides(scenario: &mut sds_core::scenario::Scenario, overrides: &BTreeMap<String, PathBuf>) {
    for spec in scenario.agents.iter_mut() {
        let hit = overrides.get(&spec.name).or_else(|| overrides.get(&spec.kind));
        if let Some(o) = hit {
            let text = o.to_string_lossy();
            if is_path(&text) {
                spec.kind = std::path::absolute(o).unwrap_or_else(|_| o.clone()).display().to_string();
            } else {
                play_as(spec, &text);
            }
        }
    }
}

/// Makes `spec` an agent of the bundled `kind`: the parameters of another kind are dropped (they
/// were written for the agent replaced, and every bundled agent refuses parameters it does not
/// read); the same kind keeps them. Overrides and room seeding both go through here.
pub fn play_as(spec: &mut sds_core::scenario::AgentSpec, kind: &str) {
    if spec.kind != kind {
        spec.kind = kind.to_string();
        spec.params.clear();
    }
}

/// `sds agent check`: loads the component through the compile cache (as runs do), runs it a few
/// ticks, and returns the report as text and whether it passed.
pub fn check(file: &Path, ticks: u64) -> Result<(String, bool)> {
    use std::fmt::Write as _;
    let options = sds_host::CheckOptions { ticks, ..sds_host::CheckOptions::default() };
    // The host's error names the file already.
    let host = cached_host()?;
    note_compile(&host, file);
    let report = sds_host::check_agent_with(&host, file, &options)?;
    let mut out = String::new();
    let _ = writeln!(out, "agent      {}", report.agent);
    let _ = writeln!(out, "sha256     {}", report.hash);
    let interface = report.interface_version.as_deref().unwrap_or("unknown");
    let _ = writeln!(out, "interface  {interface} (this host speaks {})", report.host_interface_version);
    if let Some(info) = &report.info {
        let _ = writeln!(out, "info       {} {} — {}", info.name, info.version, info.description);
    }
    let _ = writeln!(out, "init fuel  {}", report.init_fuel.map_or("-".into(), |f| f.to_string()));
    let _ = writeln!(
        out,
        "ticks run  {} (act fuel: mean {:.0}, max {})",
        report.ticks_run, report.mean_act_fuel, report.max_act_fuel
    );
    let p = &report.final_pose;
    let _ = writeln!(out, "final pose ({:.1}, {:.1}, {:.1}°)", p.x, p.y, p.theta);
    for line in &report.log {
        let _ = writeln!(out, "log        [{:?}] {}", line.level, line.message);
    }
    match &report.fault {
        None => out.push_str("result     ok\n"),
        Some((tick, f)) => {
            let at = tick.map_or("init".into(), |t| t.to_string());
            let _ = writeln!(out, "result     fault at tick {at}: {:?}: {}", f.kind, f.message);
        }
    }
    Ok((out, report.passed()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_agent_replaced_by_another_kind_loses_the_parameters_of_the_old_one() {
        let src = "name = \"o\"\ntime_limit = 1.0\n[map]\nwidth = 100\nheight = 100\n\
                   [[agents]]\nname = \"robot\"\nkind = \"rrt-mpc\"\nparams = { predictor = \"cv\" }\n\
                   assets = { weights = \"w.safetensors\" }\ngoal = \"isolate\"\nspawn = { at = [50, 50] }\n";
        let load = |_: &str| None;
        let scenario = sds_core::scenario::parse_scenario(src, "o.toml", &load).unwrap();
        let run = |over: &[(&str, &str)]| {
            let mut s = scenario.clone();
            apply_overrides(&mut s, &over.iter().map(|(k, v)| (k.to_string(), PathBuf::from(v))).collect());
            s.agents.swap_remove(0)
        };
        let greedy = run(&[("robot", "greedy")]);
        assert_eq!((greedy.kind.as_str(), greedy.params.len(), greedy.assets.len()), ("greedy", 0, 1));
        let same = run(&[("rrt-mpc", "rrt-mpc")]);
        assert_eq!(same.params, [("predictor".to_string(), "cv".to_string())], "the same kind keeps them");
        let file = run(&[("robot", "./mine.wasm")]);
        assert!(file.kind.ends_with("mine.wasm") && file.params.len() == 1, "a file keeps them: {file:?}");
    }

    /// An empty component padded to `len` bytes by one custom section.
    fn padded_component(len: usize) -> Vec<u8> {
        let mut bytes = vec![0x00, 0x61, 0x73, 0x6d, 0x0d, 0x00, 0x01, 0x00, 0x00];
        let size = len - bytes.len() - 5;
        for i in 0..5 {
            // Five-byte LEB128, so the size's own length is fixed.
            bytes.push(((size >> (7 * i)) & 0x7f) as u8 | if i < 4 { 0x80 } else { 0 });
        }
        bytes.extend_from_slice(&[3, b'p', b'a', b'd']);
        bytes.resize(len, 0);
        bytes
    }

    #[test]
    fn only_a_large_component_that_is_not_cached_gets_the_compile_note() {
        let component = padded_component(18_400_000);
        assert_eq!(component.len(), 18_400_000);
        sds_host::precheck("pad", &component).expect("a well-formed component");
        let note = compile_note("py-walker", &component, |_| false);
        assert_eq!(note.as_deref(), Some("compiling py-walker (18 MB, first time only)"));
        assert_eq!(compile_note("py-walker", &component, |_| true), None, "the cache serves it");
        assert_eq!(compile_note("small", &padded_component(1000), |_| false), None);
        assert_eq!(compile_note("cut", &component[..1000], |_| false), None, "unparsable: refused before compiling");
        let mut core = component.clone();
        core[4] = 1;
        assert_eq!(compile_note("core", &core, |_| false), None, "refused before compiling");
        let huge = padded_component(sds_host::MAX_COMPONENT_BYTES + 1);
        assert_eq!(compile_note("huge", &huge, |_| false), None, "refused as too large");
    }
}
