//! Tournament files: entrants, scenarios, seeds and budgets in TOML, with errors naming file, line and field.
//!
//! The syntax is documented in `docs/TOURNAMENTS.md`. Parsing loads the scenarios it names (through
//! the catalogue), so a slot that does not exist is an error here, before any episode runs.

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use toml::Spanned;

use sds_run::catalog::{self, Loaded};

/// A tournament file error: where in which file, and what is wrong.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{file}:{line}:{column}: {message}")]
pub struct TournamentError {
    /// File name as given.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// What is wrong, starting with the field's path.
    pub message: String,
}

/// A position in the tournament file, kept so later checks (an unknown agent kind) can point at it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Pos {
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
}

fn pos_of(src: &str, span: Option<Range<usize>>) -> Pos {
    let (line, column) = sds_core::scenario::line_column(src, span);
    Pos { line, column }
}

/// Sandbox budgets; `None` keeps the scenario's (or the host's) default.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Budgets {
    /// Fuel for `init`.
    pub init_fuel: Option<u64>,
    /// Fuel per `act` call.
    pub act_fuel: Option<u64>,
    /// Memory cap in MiB.
    pub memory_mib: Option<u32>,
}

impl Budgets {
    /// `self` where set, else `fallback`.
    pub fn or(self, fallback: Budgets) -> Budgets {
        Budgets {
            init_fuel: self.init_fuel.or(fallback.init_fuel),
            act_fuel: self.act_fuel.or(fallback.act_fuel),
            memory_mib: self.memory_mib.or(fallback.memory_mib),
        }
    }
}

/// One competitor: an agent kind with its parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Entrant {
    /// Unique label used in tables, ids and file names.
    pub label: String,
    /// A bundled agent name, or a path to a `.wasm` component relative to the tournament file.
    pub kind: String,
    /// Parameters passed to the agent, sorted by key.
    pub params: Vec<(String, String)>,
    /// Named assets: (name, path relative to the tournament file).
    pub assets: Vec<(String, String)>,
    /// Budgets, the tournament's `[budgets]` filled in.
    pub budgets: Budgets,
}

/// How entrants meet a scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Each entrant runs its own copy of every episode, in the one entrant slot.
    Solo,
    /// All entrants share each episode, their slots rotated from one episode to the next.
    Shared,
}

/// One scenario of the tournament.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioEntry {
    /// Unique label (default: the scenario's name); it enters the episode seeds.
    pub label: String,
    /// The scenario as named in the file: a bundled name or a path.
    pub scenario: String,
    /// Room of ghosts replayed in every episode, if any.
    pub room: Option<String>,
    /// Names of the scenario agents whose place entrants take.
    pub slots: Vec<String>,
    /// Solo or shared episodes.
    pub mode: Mode,
    /// Episodes per entrant.
    pub episodes: u64,
}

/// Which recordings of an episode are kept under `replays/`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Replays {
    /// Only the entrants' runs.
    Entrants,
    /// Every live agent's run.
    All,
    /// None.
    None,
}

/// A parsed tournament: plain data, persisted in `tournament.json` so shards can be checked and merged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tournament {
    /// Name.
    pub name: String,
    /// One line.
    pub description: String,
    /// Master seed: every episode seed derives from it.
    pub seed: u64,
    /// Bootstrap resamples per interval.
    pub bootstrap: u32,
    /// Episode indices that get a trajectory plot.
    pub plot_episodes: Vec<u64>,
    /// Which recordings are kept.
    pub replays: Replays,
    /// Competitors, in file order.
    pub entrants: Vec<Entrant>,
    /// Scenarios, in file order.
    pub scenarios: Vec<ScenarioEntry>,
}

/// A tournament with its scenarios loaded and positions of fields that later checks report.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// File name, for messages.
    pub file: String,
    /// Directory of the file: `.wasm` kinds and assets resolve against it.
    pub dir: PathBuf,
    /// The plan.
    pub plan: Tournament,
    /// One loaded scenario per entry of `plan.scenarios`.
    pub loaded: Vec<Loaded>,
    /// Where each entrant's `kind` sits in the file.
    pub kind_pos: Vec<Pos>,
}

impl Prepared {
    /// An entrant's kind as the agent factory needs it: `.wasm` paths made relative to the
    /// tournament file's directory. The plan keeps the kind as written, so shards on machines with
    /// different checkouts still agree.
    pub fn resolved_kind(&self, e: &Entrant) -> String {
        if is_wasm_path(&e.kind) { self.dir.join(&e.kind).display().to_string() } else { e.kind.clone() }
    }

    /// An entrant's assets with paths resolved against the tournament file's directory.
    pub fn resolved_assets(&self, e: &Entrant) -> Vec<(String, String)> {
        e.assets.iter().map(|(k, v)| (k.clone(), self.dir.join(v).display().to_string())).collect()
    }

    /// An error about entrant `i` as a whole (its parameters, as its agent judged them), at its
    /// `kind` field's position.
    pub fn entrant_error(&self, i: usize, message: String) -> TournamentError {
        self.at_kind(i, format!("entrants[{i}]: {message}"))
    }

    /// An error pointing at entrant `i`'s `kind`.
    pub fn kind_error(&self, i: usize, message: String) -> TournamentError {
        self.at_kind(i, format!("entrants[{i}].kind: {message}"))
    }

    fn at_kind(&self, i: usize, message: String) -> TournamentError {
        let p = self.kind_pos.get(i).copied().unwrap_or_default();
        TournamentError { file: self.file.clone(), line: p.line, column: p.column, message }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEntrant {
    kind: Spanned<String>,
    label: Option<Spanned<String>>,
    #[serde(default)]
    params: BTreeMap<String, toml::Value>,
    #[serde(default)]
    assets: BTreeMap<String, String>,
    init_fuel: Option<u64>,
    act_fuel: Option<u64>,
    memory_mib: Option<u32>,
}

/// Checks budgets with the scenario's ranges: fuel at least 1, memory 1 to 4096 MiB.
fn check_budgets(b: &Budgets) -> Result<(), String> {
    for (name, v) in [("init_fuel", b.init_fuel), ("act_fuel", b.act_fuel)] {
        if v == Some(0) {
            return Err(format!("{name}: must be at least 1, got 0"));
        }
    }
    if let Some(m) = b.memory_mib {
        sds_core::limits::check_count("memory_mib", u64::from(m), 1, u64::from(sds_core::limits::MAX_MEMORY_MIB))?;
    }
    Ok(())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    scenario: Spanned<String>,
    label: Option<Spanned<String>>,
    room: Option<String>,
    slots: Option<Spanned<Vec<String>>>,
    mode: Option<Mode>,
    episodes: Option<Spanned<u64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTournament {
    name: String,
    #[serde(default)]
    description: String,
    seed: u64,
    episodes: Spanned<u64>,
    bootstrap: Option<Spanned<u32>>,
    #[serde(default = "default_plot_episodes")]
    plot_episodes: Spanned<Vec<u64>>,
    #[serde(default = "default_replays")]
    replays: Replays,
    #[serde(default)]
    budgets: Budgets,
    entrants: Spanned<Vec<Spanned<RawEntrant>>>,
    scenarios: Spanned<Vec<Spanned<RawScenario>>>,
}

fn default_plot_episodes() -> Spanned<Vec<u64>> {
    Spanned::new(0..0, vec![0])
}

fn default_replays() -> Replays {
    Replays::Entrants
}

/// Default bootstrap resamples: enough for stable 2.5% and 97.5% quantiles.
pub const DEFAULT_BOOTSTRAP: u32 = 2000;
/// Upper bound on episodes per scenario, against typing an extra zero.
const MAX_EPISODES: u64 = 10_000_000;
/// Upper bound on bootstrap resamples: each interval keeps one mean per resample in memory.
pub const MAX_BOOTSTRAP: u32 = 100_000;
/// Most episodes that get a trajectory plot.
pub const MAX_PLOT_EPISODES: usize = 100;
/// Most entrants and most scenarios in one tournament.
pub const MAX_ENTRIES: usize = 1_000;

/// Makes a label safe for file names: letters, digits, `-`, `_`, `.`; anything else becomes `_`.
pub fn slug(label: &str) -> String {
    label.chars().map(|c| if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') { c } else { '_' }).collect()
}

fn is_wasm_path(kind: &str) -> bool {
    kind.ends_with(".wasm") || kind.contains('/')
}

/// Parses a tournament file's text; `dir` resolves relative paths, `file` names it in errors.
pub fn parse(src: &str, file: &str, dir: &Path) -> Result<Prepared, TournamentError> {
    let err = |span: Option<Range<usize>>, message: String| {
        let p = pos_of(src, span);
        TournamentError { file: file.to_string(), line: p.line, column: p.column, message }
    };
    let raw: RawTournament = toml::from_str(src).map_err(|e| err(e.span(), e.message().trim().to_string()))?;
    let episodes = *raw.episodes.get_ref();
    if episodes == 0 || episodes > MAX_EPISODES {
        return Err(err(Some(raw.episodes.span()), format!("episodes: must be between 1 and {MAX_EPISODES}")));
    }
    let bootstrap = raw.bootstrap.as_ref().map_or(DEFAULT_BOOTSTRAP, |b| *b.get_ref());
    if !(100..=MAX_BOOTSTRAP).contains(&bootstrap) {
        let span = raw.bootstrap.as_ref().map(Spanned::span);
        return Err(err(span, format!("bootstrap: between 100 and {MAX_BOOTSTRAP} resamples, got {bootstrap}")));
    }
    if raw.plot_episodes.get_ref().len() > MAX_PLOT_EPISODES {
        return Err(err(
            Some(raw.plot_episodes.span()),
            format!("plot_episodes: at most {MAX_PLOT_EPISODES} episodes, got {}", raw.plot_episodes.get_ref().len()),
        ));
    }
    if raw.entrants.get_ref().len() > MAX_ENTRIES || raw.scenarios.get_ref().len() > MAX_ENTRIES {
        return Err(err(None, format!("at most {MAX_ENTRIES} entrants and {MAX_ENTRIES} scenarios")));
    }
    check_budgets(&raw.budgets).map_err(|m| err(None, format!("budgets.{m}")))?;
    if raw.entrants.get_ref().is_empty() {
        return Err(err(Some(raw.entrants.span()), "entrants: at least one entrant".into()));
    }
    if raw.scenarios.get_ref().is_empty() {
        return Err(err(Some(raw.scenarios.span()), "scenarios: at least one scenario".into()));
    }
    let mut entrants: Vec<Entrant> = Vec::new();
    let mut kind_pos = Vec::new();
    for (i, e) in raw.entrants.get_ref().iter().enumerate() {
        let e = e.get_ref();
        let kind_text = e.kind.get_ref().trim().to_string();
        if kind_text.is_empty() {
            return Err(err(Some(e.kind.span()), format!("entrants[{i}].kind: must not be empty")));
        }
        let kind = kind_text.clone();
        let default_label = if is_wasm_path(&kind_text) {
            Path::new(&kind_text).file_stem().map_or(kind_text.clone(), |s| s.to_string_lossy().into_owned())
        } else {
            kind_text.clone()
        };
        let (label, label_span) = match &e.label {
            Some(l) => (l.get_ref().trim().to_string(), l.span()),
            None => (default_label, e.kind.span()),
        };
        if label.is_empty() {
            return Err(err(Some(label_span), format!("entrants[{i}].label: must not be empty")));
        }
        if let Some(j) = entrants.iter().position(|o| o.label == label || slug(&o.label) == slug(&label)) {
            return Err(err(
                Some(label_span),
                format!(
                    "entrants[{i}].label: `{label}` is already used by entrants[{j}]; give each a distinct `label`"
                ),
            ));
        }
        let params = e
            .params
            .iter()
            .map(|(k, v)| {
                let v = match v {
                    toml::Value::String(s) => s.clone(),
                    other => other.to_string(),
                };
                (k.clone(), v)
            })
            .collect();
        let assets = e.assets.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
        let own = Budgets { init_fuel: e.init_fuel, act_fuel: e.act_fuel, memory_mib: e.memory_mib };
        check_budgets(&own).map_err(|m| err(Some(e.kind.span()), format!("entrants[{i}].{m}")))?;
        entrants.push(Entrant { label, kind, params, assets, budgets: own.or(raw.budgets) });
        kind_pos.push(pos_of(src, Some(e.kind.span())));
    }
    let mut scenarios: Vec<ScenarioEntry> = Vec::new();
    let mut loaded = Vec::new();
    for (i, s) in raw.scenarios.get_ref().iter().enumerate() {
        let s = s.get_ref();
        let field = |f: &str| format!("scenarios[{i}].{f}");
        let name = s.scenario.get_ref().trim();
        let target = if name.ends_with(".toml") || name.contains('/') {
            dir.join(name).display().to_string()
        } else {
            name.to_string()
        };
        let l = catalog::load(&target)
            .map_err(|e| err(Some(s.scenario.span()), format!("{}: {}", field("scenario"), sds_run::error_line(&e))))?;
        let (label, label_span) = match &s.label {
            Some(l) => (l.get_ref().trim().to_string(), l.span()),
            None => (l.scenario.name.clone(), s.scenario.span()),
        };
        if let Some(j) = scenarios.iter().position(|o| o.label == label || slug(&o.label) == slug(&label)) {
            return Err(err(
                Some(label_span),
                format!(
                    "{}: `{label}` is already used by scenarios[{j}]; give each a distinct `label`",
                    field("label")
                ),
            ));
        }
        let mode = s.mode.unwrap_or(Mode::Solo);
        let agents: Vec<&str> = l.scenario.agents.iter().map(|a| a.name.as_str()).collect();
        let slots_span = s.slots.as_ref().map_or(s.scenario.span(), Spanned::span);
        let slots: Vec<String> = match (&s.slots, mode) {
            (Some(v), _) => v.get_ref().clone(),
            (None, Mode::Solo) => agents.iter().take(1).map(|a| a.to_string()).collect(),
            (None, Mode::Shared) => agents.iter().take(entrants.len()).map(|a| a.to_string()).collect(),
        };
        for (k, slot) in slots.iter().enumerate() {
            if !agents.contains(&slot.as_str()) {
                return Err(err(
                    Some(slots_span.clone()),
                    format!(
                        "{}: scenario `{}` has no agent `{slot}` (agents: {})",
                        field(&format!("slots[{k}]")),
                        l.scenario.name,
                        agents.join(", ")
                    ),
                ));
            }
            if slots[..k].contains(slot) {
                return Err(err(Some(slots_span.clone()), format!("{}: `{slot}` listed twice", field("slots"))));
            }
        }
        match mode {
            Mode::Solo if slots.len() != 1 => {
                return Err(err(
                    Some(slots_span),
                    format!("{}: solo mode takes exactly one slot, got {}", field("slots"), slots.len()),
                ));
            }
            Mode::Shared if slots.len() < entrants.len() => {
                return Err(err(
                    Some(slots_span),
                    format!(
                        "{}: shared mode needs a slot per entrant: {} entrants, {} slots",
                        field("slots"),
                        entrants.len(),
                        slots.len()
                    ),
                ));
            }
            _ => {}
        }
        let n = s.episodes.as_ref().map_or(episodes, |e| *e.get_ref());
        if n == 0 || n > MAX_EPISODES {
            let span = s.episodes.as_ref().map(Spanned::span);
            return Err(err(span, format!("{}: must be between 1 and {MAX_EPISODES}", field("episodes"))));
        }
        let room = match &s.room {
            Some(r) if r.is_empty() => None,
            Some(r) => Some(r.clone()),
            None => l.scenario.ghosts.clone(),
        };
        scenarios.push(ScenarioEntry { label, scenario: name.to_string(), room, slots, mode, episodes: n });
        loaded.push(l);
    }
    // An episode index no scenario reaches would be silently ignored, so it is refused.
    let most = scenarios.iter().map(|s| s.episodes).max().unwrap_or(0);
    if let Some(&bad) = raw.plot_episodes.get_ref().iter().find(|&&k| k >= most) {
        return Err(err(
            Some(raw.plot_episodes.span()),
            format!("plot_episodes: episode {bad} does not exist (episodes are 0 to {})", most.saturating_sub(1)),
        ));
    }
    let plan = Tournament {
        name: raw.name,
        description: raw.description,
        seed: raw.seed,
        bootstrap,
        plot_episodes: raw.plot_episodes.into_inner(),
        replays: raw.replays,
        entrants,
        scenarios,
    };
    Ok(Prepared { file: file.to_string(), dir: dir.to_path_buf(), plan, loaded, kind_pos })
}

/// Reads and parses a tournament file.
pub fn load(path: &Path) -> crate::error::Result<Prepared> {
    use crate::error::Context as _;
    let text = sds_run::bounded::read_text(path, sds_run::bounded::Kind::Config)
        .with_context(|| format!("reading tournament {}", path.display()))?;
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    // Absolute, because assets resolve against it after the scenario's own directory is joined.
    let dir: PathBuf = std::fs::canonicalize(parent).unwrap_or_else(|_| parent.to_path_buf());
    Ok(parse(&text, &path.display().to_string(), &dir)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_error(src: &str, want: &str) {
        let got = parse(src, "t.toml", Path::new(".")).map(|_| ()).unwrap_err().to_string();
        assert_eq!(got, want);
    }

    const HEAD: &str = "name = \"t\"\nseed = 1\nepisodes = 2\n";

    #[test]
    fn defaults_fill_in() {
        let src = format!(
            "{HEAD}[budgets]\nact_fuel = 7\n[[entrants]]\nkind = \"greedy\"\n[[entrants]]\nkind = \"greedy\"\nlabel = \"g2\"\nparams = {{ speed = 1.5 }}\nact_fuel = 9\n[[scenarios]]\nscenario = \"paper_fig3\"\n"
        );
        let p = parse(&src, "t.toml", Path::new(".")).unwrap();
        let e = &p.plan.entrants;
        assert_eq!((e[0].label.as_str(), e[0].budgets.act_fuel), ("greedy", Some(7)));
        assert_eq!((e[1].label.as_str(), e[1].budgets.act_fuel), ("g2", Some(9)));
        assert_eq!(e[1].params, vec![("speed".to_string(), "1.5".to_string())]);
        let s = &p.plan.scenarios[0];
        assert_eq!(
            (s.label.as_str(), s.slots.clone(), s.mode, s.episodes),
            ("paper_fig3", vec!["robot".into()], Mode::Solo, 2)
        );
        assert_eq!(s.room.as_deref(), Some("paper_fig3"));
        assert_eq!(p.kind_pos[1], Pos { line: 9, column: 8 });
    }

    #[test]
    fn errors_name_line_and_field() {
        let ent = "[[entrants]]\nkind = \"greedy\"\n";
        check_error(
            &format!("{HEAD}{ent}[[scenarios]]\nscenario = \"paper_fig3\"\nslots = [\"nobody\"]\n"),
            "t.toml:8:9: scenarios[0].slots[0]: scenario `paper_fig3` has no agent `nobody` (agents: robot, crowd-1, crowd-2, crowd-3, crowd-4)",
        );
        check_error(
            &format!("{HEAD}{ent}{ent}[[scenarios]]\nscenario = \"paper_fig3\"\n"),
            "t.toml:7:8: entrants[1].label: `greedy` is already used by entrants[0]; give each a distinct `label`",
        );
        check_error(
            &format!(
                "{HEAD}{ent}[[scenarios]]\nscenario = \"paper_fig3\"\nmode = \"shared\"\nslots = [\"robot\", \"robot\"]\n"
            ),
            "t.toml:9:9: scenarios[0].slots: `robot` listed twice",
        );
        check_error(
            &format!("{HEAD}{ent}[[scenarios]]\nscenario = \"paper_fig3\"\nepisode = 3\n"),
            "t.toml:8:1: unknown field `episode`, expected one of `scenario`, `label`, `room`, `slots`, `mode`, `episodes`",
        );
        check_error(
            "name = \"t\"\nseed = 1\nepisodes = 0\n[[entrants]]\nkind = \"x\"\n[[scenarios]]\nscenario = \"paper_fig3\"\n",
            "t.toml:3:12: episodes: must be between 1 and 10000000",
        );
    }
}
