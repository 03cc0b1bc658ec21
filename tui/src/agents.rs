//! Turning a scenario's agent kinds into controllers: bundled agents and `.wasm` files, through the host.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{Context, Result};
use sds_core::agent::Controller;
use sds_core::episode::Setup;
use sds_host::{Host, HostConfig, Limits, Plugin};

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
}

/// True when a kind names a file rather than a bundled agent.
pub fn is_path(kind: &str) -> bool {
    kind.ends_with(".wasm") || kind.contains('/')
}

impl Agents {
    /// A resolver with the on-disk compile cache.
    pub fn new(base: Option<PathBuf>, overrides: BTreeMap<String, PathBuf>) -> Result<Self> {
        let host = Host::new(HostConfig { cache_dir: cache_dir(), ..HostConfig::default() })?;
        Ok(Self { host, base, overrides, plugins: Mutex::new(BTreeMap::new()) })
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
        let mut plugins = self.plugins.lock().map_err(|_| anyhow::anyhow!("agent cache poisoned"))?;
        if let Some(p) = plugins.get(&key) {
            return Ok(p.clone());
        }
        let plugin = match file {
            Some(path) => {
                self.host.load_file(&path).with_context(|| format!("agent `{name}`: loading {}", path.display()))?
            }
            None => {
                let bytes = sds_bundled::bundled(&kind).ok_or_else(|| {
                    anyhow::anyhow!(
                        "agent `{name}`: unknown kind `{kind}` (bundled: {}; or give a path to a .wasm file)",
                        sds_bundled::names().join(", ")
                    )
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
        Ok(Box::new(plugin.controller(limits)))
    }
}

/// Parses `NAME=FILE.wasm` (or `NAME=KIND`, a bundled agent) pairs given with `--agent`.
pub fn parse_overrides(pairs: &[String]) -> Result<BTreeMap<String, PathBuf>> {
    pairs
        .iter()
        .map(|p| {
            let (k, v) = p.split_once('=').ok_or_else(|| anyhow::anyhow!("--agent {p}: expected NAME=FILE.wasm"))?;
            Ok((k.to_string(), PathBuf::from(v)))
        })
        .collect()
}

/// Rewrites the kinds of the agents an override names (by agent name or by kind), so that
/// recordings and metrics say which agent really played. File paths become absolute, because
/// they were given relative to the working directory, not to the scenario.
pub fn apply_overrides(scenario: &mut sds_core::scenario::Scenario, overrides: &BTreeMap<String, PathBuf>) {
    for spec in scenario.agents.iter_mut() {
        let hit = overrides.get(&spec.name).or_else(|| overrides.get(&spec.kind));
        if let Some(o) = hit {
            let text = o.to_string_lossy();
            spec.kind = if is_path(&text) {
                std::path::absolute(o).unwrap_or_else(|_| o.clone()).display().to_string()
            } else {
                text.into_owned()
            };
        }
    }
}
