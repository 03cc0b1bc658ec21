//! The scenario catalogue: bundled scenarios and maps compiled into the binary, or files on disk.

use std::cell::RefCell;
use std::path::{Path, PathBuf};

use crate::error::{Context, Error, Result};
use sds_core::scenario::{Scenario, parse_scenario};

use crate::bounded;

/// Scenario files shipped in `scenarios/`, embedded so `sds` works from any directory.
pub const SCENARIOS: &[(&str, &str)] = &[
    ("three_rooms", include_str!("../../../scenarios/three_rooms.toml")),
    ("crowded", include_str!("../../../scenarios/crowded.toml")),
    ("mixed_rooms", include_str!("../../../scenarios/mixed_rooms.toml")),
    ("paper_fig3", include_str!("../../../scenarios/paper_fig3.toml")),
    ("paper_fig5", include_str!("../../../scenarios/paper_fig5.toml")),
    ("paper_fig6", include_str!("../../../scenarios/paper_fig6.toml")),
    ("ethucy_crossing", include_str!("../../../scenarios/ethucy_crossing.toml")),
];

/// Map files shipped in `scenarios/maps/`.
pub const MAPS: &[(&str, &str)] = &[
    ("three_rooms", include_str!("../../../scenarios/maps/three_rooms.toml")),
    ("open", include_str!("../../../scenarios/maps/open.toml")),
];

/// Asset files shipped in `scenarios/` (trained weights), embedded so bundled scenarios that name
/// them work from any directory; keyed by their path relative to `scenarios/`.
pub const ASSETS: &[(&str, &[u8])] = &[
    ("weights/dqn_fig5.safetensors", include_bytes!("../../../scenarios/weights/dqn_fig5.safetensors")),
    ("weights/dqn_fig6.safetensors", include_bytes!("../../../scenarios/weights/dqn_fig6.safetensors")),
];

/// A loaded scenario and the directory its relative paths (assets, wasm files) resolve against.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The parsed scenario.
    pub scenario: Scenario,
    /// Base directory for relative paths; `None` for bundled scenarios (the current directory).
    pub base: Option<PathBuf>,
}

/// Resolves a named map: `maps/<name>.toml` next to the scenario file first, then the bundled maps.
///
/// A map file that exists but cannot be read (binary, too large, a FIFO) is not silently replaced
/// by a bundled map: its error is kept in `failure` and reported instead of "no map named".
fn map_loader<'a>(
    base: Option<PathBuf>,
    failure: &'a RefCell<Option<bounded::ReadError>>,
) -> impl Fn(&str) -> Option<(String, String)> + 'a {
    move |name: &str| {
        if let Some(dir) = &base {
            let path = dir.join("maps").join(format!("{name}.toml"));
            match bounded::read_text(&path, bounded::Kind::Config) {
                Ok(text) => return Some((path.display().to_string(), text)),
                Err(e) if e.is_not_found() => {}
                Err(e) => {
                    *failure.borrow_mut() = Some(e);
                    return None;
                }
            }
        }
        MAPS.iter().find(|(n, _)| *n == name).map(|(n, t)| (format!("<bundled>/maps/{n}.toml"), t.to_string()))
    }
}

/// Parses scenario text as the file `file`, named maps resolved against `base`; a map file's read
/// error is reported in place of "no map named".
pub fn parse_text(text: &str, file: &str, base: Option<PathBuf>) -> Result<Scenario> {
    let failure = RefCell::new(None);
    let parsed = parse_scenario(text, file, &map_loader(base, &failure));
    match (parsed, failure.into_inner()) {
        (Ok(s), _) => Ok(s),
        (Err(e), Some(read)) => Err(read).context(format!("{file}:{}:{}: map", e.line, e.column)),
        (Err(e), None) => Err(e.into()),
    }
}

/// Loads a scenario by bundled name (`three_rooms`) or by path (`my/scenario.toml`).
pub fn load(name_or_path: &str) -> Result<Loaded> {
    let path = Path::new(name_or_path);
    let looks_like_path = name_or_path.ends_with(".toml") || name_or_path.contains('/') || path.exists();
    if !looks_like_path {
        if let Some((n, text)) = SCENARIOS.iter().find(|(n, _)| *n == name_or_path) {
            let scenario = parse_text(text, &format!("<bundled>/{n}.toml"), None)?;
            return Ok(Loaded { scenario, base: None });
        }
        let known: Vec<&str> = SCENARIOS.iter().map(|(n, _)| *n).collect();
        crate::bail!(
            "no bundled scenario `{name_or_path}` (bundled: {}); give a path to a .toml file",
            known.join(", ")
        );
    }
    let text = bounded::read_text(path, bounded::Kind::Config)
        .with_context(|| format!("reading scenario {}", path.display()))?;
    let base = path.parent().map(Path::to_path_buf);
    let scenario = parse_text(&text, &path.display().to_string(), base.clone())?;
    Ok(Loaded { scenario, base })
}
