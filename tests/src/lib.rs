//! Shared helpers for the cross-crate integration tests: repo paths, scenario loading, native controllers.

use std::path::{Path, PathBuf};

use sds_core::agent::Controller;
use sds_core::scenario::{Scenario, ScenarioError, parse_scenario};
use sds_core::testing::{Seek, Wander};

/// The repository root.
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().map(Path::to_path_buf).unwrap_or_default()
}

/// Resolves a named map from `scenarios/maps/`.
pub fn load_map(name: &str) -> Option<(String, String)> {
    let file = format!("scenarios/maps/{name}.toml");
    std::fs::read_to_string(repo_root().join(&file)).ok().map(|t| (file, t))
}

/// Parses scenario text as if it were the file `file`.
pub fn parse(text: &str, file: &str) -> Result<Scenario, ScenarioError> {
    parse_scenario(text, file, &load_map)
}

/// Loads `scenarios/<name>.toml`.
pub fn scenario(name: &str) -> Scenario {
    let file = format!("scenarios/{name}.toml");
    let text = std::fs::read_to_string(repo_root().join(&file)).unwrap_or_else(|e| panic!("{file}: {e}"));
    parse(&text, &file).unwrap_or_else(|e| panic!("{e}"))
}

/// Native stand-ins for the bundled agents: `wander` for social traffic, `seek` for everything else.
pub fn native_controllers(scenario: &Scenario) -> Vec<Box<dyn Controller>> {
    scenario
        .agents
        .iter()
        .map(|a| -> Box<dyn Controller> {
            match a.kind.as_str() {
                "social" | "wander" => Box::new(Wander::default()),
                _ => Box::new(Seek),
            }
        })
        .collect()
}
