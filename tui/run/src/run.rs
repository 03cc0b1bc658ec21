//! Headless runs (`sds run`): episodes without a terminal, a metrics table, and a JSON report.

use std::fmt::Write as _;
use std::path::Path;
use std::sync::Arc;

use crate::error::{Context, Result};
use sds_core::agent::{Asset, Controller};
use sds_core::episode::{Episode, EpisodeResult, Setup, run_episode};
use sds_core::metrics::{AgentMetrics, AgentSummary, summarize};
use sds_core::recording::Recording;
use sds_core::rng::derive_seed;
use sds_core::stats::Estimate;
use serde::Serialize;

use crate::catalog::Loaded;

/// Builds the controller for one live agent of an episode.
pub type Factory<'a> = dyn Fn(&Setup) -> Result<Box<dyn Controller>> + 'a;

/// Format name of the JSON report.
pub const RUN_FORMAT: &str = "sds-run";
/// Version of the JSON report.
pub const RUN_VERSION: u32 = 1;

/// One episode's row in the report.
#[derive(Debug, Clone, Serialize)]
pub struct EpisodeRow {
    /// Episode index.
    pub episode: u64,
    /// Episode seed.
    pub seed: u64,
    /// Ticks simulated.
    pub ticks: u64,
    /// Metrics per live agent.
    pub agents: Vec<AgentMetrics>,
}

/// The JSON report of `sds run --json` (documented in docs/FORMATS.md).
#[derive(Debug, Clone, Serialize)]
pub struct RunReport {
    /// Always [`RUN_FORMAT`].
    pub format: &'static str,
    /// [`RUN_VERSION`].
    pub version: u32,
    /// Scenario name.
    pub scenario: String,
    /// Master seed.
    pub seed: u64,
    /// Number of episodes.
    pub episodes: u64,
    /// Room whose ghosts were replayed.
    pub ghost_room: Option<String>,
    /// Number of ghosts replayed.
    pub ghosts: usize,
    /// Per-episode rows.
    pub runs: Vec<EpisodeRow>,
    /// Aggregates per agent.
    pub summary: Vec<AgentSummary>,
}

/// Seed of episode `index` under master seed `seed`.
pub fn episode_seed(seed: u64, index: u64) -> u64 {
    derive_seed(seed, &[index])
}

/// Reads the assets a scenario names for each agent into its config.
pub fn fill_assets(loaded: &Loaded, episode: &mut Episode) -> Result<()> {
    for (slot, spec) in loaded.scenario.agents.iter().enumerate() {
        for (name, rel) in &spec.assets {
            // Bundled scenarios (no base directory) find their shipped assets in the binary.
            let embedded =
                loaded.base.is_none().then(|| crate::catalog::ASSETS.iter().find(|(p, _)| p == rel)).flatten();
            if let Some((_, bytes)) = embedded {
                episode.setups[slot].config.assets.push(Asset { name: name.clone(), data: bytes.to_vec() });
                continue;
            }
            let path = loaded.base.as_deref().unwrap_or(Path::new(".")).join(rel);
            let data = crate::bounded::read(&path, crate::bounded::Kind::Asset).with_context(|| {
                format!(
                    "scenario `{}`, agent `{}`: reading asset `{name}` from {}",
                    loaded.scenario.name,
                    spec.name,
                    path.display()
                )
            })?;
            episode.setups[slot].config.assets.push(Asset { name: name.clone(), data });
        }
        // The analysis-only oracle predictor reads this episode's ghosts, which only the host knows.
        let setup = &mut episode.setups[slot];
        if setup.config.params.iter().any(|(k, v)| k == "predictor" && v == "oracle") {
            let data = sds_core::oracle::encode(episode.world.ghosts());
            setup.config.assets.push(Asset { name: sds_core::oracle::ORACLE_ASSET.to_string(), data });
        }
    }
    Ok(())
}

/// Runs one episode with controllers from `factory`.
pub fn run_one(loaded: &Loaded, ghosts: &[Arc<Recording>], seed: u64, factory: &Factory<'_>) -> Result<EpisodeResult> {
    let mut episode = Episode::new(&loaded.scenario, ghosts, seed)
        .with_context(|| format!("scenario `{}`: spawning", loaded.scenario.name))?;
    fill_assets(loaded, &mut episode)?;
    let mut controllers = episode.setups.iter().map(factory).collect::<Result<Vec<_>>>()?;
    Ok(run_episode(episode, &mut controllers))
}

/// Runs `episodes` episodes and builds the report.
pub fn run_many(
    loaded: &Loaded,
    ghosts: &[Arc<Recording>],
    ghost_room: Option<String>,
    seed: u64,
    episodes: u64,
    factory: &Factory<'_>,
) -> Result<RunReport> {
    run_many_with(loaded, ghosts, ghost_room, seed, episodes, factory, &mut |_| Ok(()))
}

/// [`run_many`], calling `after(index)` when episode `index` is over (to write its agents' logs).
pub fn run_many_with(
    loaded: &Loaded,
    ghosts: &[Arc<Recording>],
    ghost_room: Option<String>,
    seed: u64,
    episodes: u64,
    factory: &Factory<'_>,
    after: &mut dyn FnMut(u64) -> Result<()>,
) -> Result<RunReport> {
    let mut runs = Vec::new();
    for index in 0..episodes {
        let s = episode_seed(seed, index);
        let r = run_one(loaded, ghosts, s, factory)?;
        after(index)?;
        runs.push(EpisodeRow { episode: index, seed: s, ticks: r.ticks, agents: r.metrics });
    }
    let all: Vec<Vec<AgentMetrics>> = runs.iter().map(|r| r.agents.clone()).collect();
    Ok(RunReport {
        format: RUN_FORMAT,
        version: RUN_VERSION,
        scenario: loaded.scenario.name.clone(),
        seed,
        episodes,
        ghost_room,
        ghosts: ghosts.len(),
        runs,
        summary: summarize(&all),
    })
}

fn pct(e: &Estimate) -> String {
    if e.mean.is_nan() {
        "-".into()
    } else {
        format!("{:.0}% [{:.0}-{:.0}]", 100.0 * e.mean, 100.0 * e.lo, 100.0 * e.hi)
    }
}

fn num(e: &Estimate, digits: usize) -> String {
    match (e.mean.is_nan(), e.n) {
        (true, _) => "-".into(),
        (false, 1) => format!("{:.*}", digits, e.mean),
        (false, _) => format!("{:.*} ±{:.*}", digits, e.mean, digits, (e.hi - e.lo) / 2.0),
    }
}

/// The per-agent metrics table printed by `sds run`.
pub fn table(report: &RunReport) -> String {
    let headers = [
        "agent",
        "kind",
        "success",
        "collided",
        "contact began",
        "at fault",
        "timeout",
        "fault",
        "time to goal s",
        "path px",
        "contacts",
        "min dist px",
        "in personal space s",
        "min ttc s",
        "jerk px/s3",
    ];
    let rows: Vec<Vec<String>> = report
        .summary
        .iter()
        .map(|s| {
            vec![
                s.agent.clone(),
                s.kind.clone(),
                pct(&s.success_rate),
                pct(&s.any_collision_rate),
                pct(&s.started_contact_rate),
                pct(&s.at_fault_rate),
                pct(&s.timeout_rate),
                pct(&s.fault_rate),
                num(&s.time_to_goal, 1),
                num(&s.path_length, 0),
                num(&s.collisions, 2),
                num(&s.min_distance, 1),
                num(&s.personal_space_time, 1),
                num(&s.min_ttc, 2),
                num(&s.mean_jerk, 0),
            ]
        })
        .collect();
    let mut out = grid(&headers, &rows);
    let _ = writeln!(
        out,
        "\n{} episode(s) of `{}`, seed {}, {} ghost(s); rates with 95% Wilson intervals, means ± 95% t half-width",
        report.episodes, report.scenario, report.seed, report.ghosts
    );
    out
}

/// Options of `sds run` beyond the scenario.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Episodes to play.
    pub episodes: u64,
    /// Master seed; episode seeds derive from it.
    pub seed: u64,
    /// The room whose ghosts replay (none: no ghosts).
    pub room: Option<String>,
    /// Where to write every WASM agent's log lines, per episode and tick (`-`: standard output).
    pub log: Option<std::path::PathBuf>,
    /// Where to write the report as JSON.
    pub json: Option<std::path::PathBuf>,
}

/// `sds run`: plays `opts.episodes` episodes of `loaded` among the room's ghosts, prints the
/// metrics table and writes the log and JSON files asked for. `scenario` names the scenario in
/// errors about its agents (an unknown kind, a missing asset).
pub fn headless(
    scenario: &str,
    loaded: &Loaded,
    store: &crate::store::Store,
    mut agents: crate::agents::Agents,
    opts: RunOptions,
) -> Result<()> {
    let ghosts = store.load_ghosts(opts.room.as_deref())?;
    let sink = crate::agentlog::LogSink::default();
    if opts.log.is_some() {
        agents = agents.with_log(Arc::clone(&sink));
    }
    let factory = |s: &Setup| agents.controller(s);
    let to_stdout = opts.log.as_deref() == Some(Path::new("-"));
    let mut text = String::new();
    let mut after = |episode: u64| -> Result<()> {
        for line in crate::agentlog::drain(&sink) {
            let line = format!("episode {episode} {}\n", line.text());
            if to_stdout {
                print!("{line}");
            } else {
                text.push_str(&line);
            }
        }
        Ok(())
    };
    let report = run_many_with(loaded, &ghosts, opts.room, opts.seed, opts.episodes, &factory, &mut after)
        .with_context(|| format!("running {scenario}"))?;
    let write = |path: &Path, text: &str| {
        crate::store::write_atomic(path, text.as_bytes()).with_context(|| format!("writing {}", path.display()))
    };
    if let Some(path) = opts.log.filter(|_| !to_stdout) {
        write(&path, &text)?;
    }
    print!("{}", table(&report));
    // Why agents faulted, on stderr: the table says only how often, and an agent that refuses
    // its configuration (a misspelt parameter, a goal it cannot reach) faults every episode.
    eprint!("{}", faults(&report));
    if let Some(path) = opts.json {
        write(&path, &(serde_json::to_string_pretty(&report)? + "\n"))?;
    }
    Ok(())
}

/// One line per agent and distinct fault message: how many episodes, where it first happened,
/// and the agent's own reason. Empty when nothing faulted.
pub fn faults(report: &RunReport) -> String {
    /// One agent's one reason, in order of first appearance.
    struct Seen<'a> {
        agent: &'a str,
        kind: &'a str,
        message: &'a str,
        episodes: u64,
        first: (u64, u64),
    }
    let mut seen: Vec<Seen<'_>> = Vec::new();
    for run in &report.runs {
        for m in &run.agents {
            let Some(f) = &m.fault else { continue };
            match seen.iter_mut().find(|s| s.agent == m.agent && s.kind == m.kind && s.message == f.message) {
                Some(s) => s.episodes += 1,
                None => seen.push(Seen {
                    agent: &m.agent,
                    kind: &m.kind,
                    message: &f.message,
                    episodes: 1,
                    first: (run.episode, f.tick),
                }),
            }
        }
    }
    let mut out = String::new();
    for s in seen {
        let _ = writeln!(
            out,
            "fault: agent {} ({}) in {} of {} episode(s), first in episode {} at tick {}: {}",
            s.agent, s.kind, s.episodes, report.episodes, s.first.0, s.first.1, s.message
        );
    }
    out
}

/// Left-aligned columns separated by two spaces, sized to their widest cell.
pub fn grid(headers: &[&str], rows: &[Vec<String>]) -> String {
    let mut widths: Vec<usize> = headers.iter().map(|h| h.chars().count()).collect();
    for r in rows {
        for (w, c) in widths.iter_mut().zip(r) {
            *w = (*w).max(c.chars().count());
        }
    }
    let mut out = String::new();
    let mut line = |cells: Vec<&str>| {
        let parts: Vec<String> = cells.iter().zip(&widths).map(|(c, w)| format!("{c:<w$}")).collect();
        let _ = writeln!(out, "{}", parts.join("  ").trim_end());
    };
    line(headers.to_vec());
    for r in rows {
        line(r.iter().map(String::as_str).collect());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use sds_core::testing::{Seek, Wander};

    fn native(setup: &Setup) -> Result<Box<dyn Controller>> {
        Ok(if setup.kind == "social" { Box::new(Wander::default()) } else { Box::new(Seek) })
    }

    #[test]
    fn the_same_run_twice_gives_byte_identical_json() {
        let loaded = crate::catalog::load("three_rooms").unwrap();
        let a = run_many(&loaded, &[], None, 9, 3, &native).unwrap();
        let b = run_many(&loaded, &[], None, 9, 3, &native).unwrap();
        let (ja, jb) = (serde_json::to_string_pretty(&a).unwrap(), serde_json::to_string_pretty(&b).unwrap());
        assert_eq!(ja, jb);
        assert_eq!(a.summary.len(), loaded.scenario.agents.len());
        assert!(table(&a).contains("success"));
    }
}
