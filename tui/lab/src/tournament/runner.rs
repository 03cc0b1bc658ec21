//! Running a tournament: episodes on N worker threads, each owning its controllers; results
//! appended as episodes end, replays and trajectory plots saved, a progress line on stderr.
//!
//! An episode's outcome depends only on its seed, its ghosts and its controllers, never on which
//! thread ran it or when, so `--jobs`, `--shard` and `--resume` change nothing in the results.

use std::fs;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, mpsc};

use crate::error::{Context, Error, Result};
use sds_core::agent::Controller;
use sds_core::episode::{Episode, Setup, run_episode};
use sds_core::recording::Recording;
use sds_core::rng::hash_str;
use sds_run::bail;

use super::config::{Mode, Prepared, Replays, slug};
use super::report::{self, Summary};
use super::results::{
    self, Appender, EntrantResult, EpisodeLine, GhostInfo, LINE_FORMAT, MANIFEST_FORMAT, Manifest, VERSION,
};
use super::schedule::{Shard, Unit, scenario_for, schedule, unit_slug};
use sds_run::catalog::Loaded;
use sds_run::run::fill_assets;
use sds_run::store::{Store, write_atomic};

/// Builds the controller of one live agent; shared by the worker threads, hence `Sync`.
pub type SyncFactory<'a> = dyn Fn(&Setup) -> sds_run::Result<Box<dyn Controller>> + Sync + 'a;

/// How to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Output directory.
    pub out: PathBuf,
    /// Worker threads.
    pub jobs: usize,
    /// The slice of the schedule to run.
    pub shard: Shard,
    /// Continue a run whose directory already holds results.
    pub resume: bool,
    /// Stop after this many episodes (this invocation), as if interrupted.
    pub limit: Option<usize>,
    /// Draw the progress line on stderr.
    pub progress: bool,
}

/// What a run did.
#[derive(Debug)]
pub struct RunReport {
    /// Episodes run by this invocation.
    pub ran: usize,
    /// Episodes of this shard already in `results.jsonl` and skipped.
    pub skipped: usize,
    /// Episodes of this shard still missing (after `--limit`).
    pub missing: usize,
    /// The summary of everything in the directory.
    pub summary: Summary,
}

/// Ghosts of each scenario entry, loaded once and shared read-only by all workers.
/// Per scenario entry, its ghosts.
type Ghosts = Vec<Vec<Arc<Recording>>>;

fn load_ghosts(prep: &Prepared, store: &Store, warn: bool) -> Result<(Ghosts, Vec<GhostInfo>)> {
    let mut all = Vec::new();
    let mut info = Vec::new();
    for entry in &prep.plan.scenarios {
        let ghosts = match &entry.room {
            Some(room) => {
                let loaded = store.load_room(room)?;
                for s in &loaded.skipped {
                    eprintln!("warning: skipping damaged recording {}: {}", s.path.display(), s.reason);
                }
                if warn && loaded.recordings.is_empty() {
                    eprintln!(
                        "warning: room `{room}` has no recordings in {}; scenario `{}` runs without ghosts",
                        store.root().display(),
                        entry.label
                    );
                }
                loaded.recordings
            }
            None => Vec::new(),
        };
        let digest = hash_str(&ghosts.iter().map(|g| g.to_json()).collect::<Vec<_>>().join("\n"));
        info.push(GhostInfo {
            scenario: entry.label.clone(),
            room: entry.room.clone(),
            count: ghosts.len(),
            digest: format!("{digest:016x}"),
        });
        all.push(ghosts);
    }
    Ok((all, info))
}

/// Live-agent index (slot) of each entrant of a unit, by the scenario agent names.
fn entrant_slots(prep: &Prepared, unit: &Unit) -> Vec<(usize, usize)> {
    let entry = &prep.plan.scenarios[unit.scenario];
    let agents = &prep.loaded[unit.scenario].scenario.agents;
    unit.placement
        .iter()
        .filter_map(|&(ei, pos)| agents.iter().position(|a| a.name == entry.slots[pos]).map(|k| (ei, k)))
        .collect()
}

/// Builds and initialises every controller of each scenario entry's first episode, so an unknown
/// entrant, a missing `.wasm` file, or an agent refusing its parameters or goal is an error
/// naming it before hours of work start. An agent that traps or runs out of fuel in `init` is
/// left to the episodes, which record it as that entrant's fault.
fn preflight(prep: &Prepared, units: &[Unit], ghosts: &[Vec<Arc<Recording>>], factory: &SyncFactory<'_>) -> Result<()> {
    let mut checked = vec![false; prep.plan.entrants.len()];
    let mut scenario_checked = vec![false; prep.plan.scenarios.len()];
    for unit in units {
        let slots = entrant_slots(prep, unit);
        if scenario_checked[unit.scenario] && slots.iter().all(|&(ei, _)| checked[ei]) {
            continue;
        }
        let label = &prep.plan.scenarios[unit.scenario].label;
        let base = &prep.loaded[unit.scenario];
        let loaded = Loaded { scenario: scenario_for(prep, base, unit), base: base.base.clone() };
        let Ok(mut episode) = Episode::new(&loaded.scenario, &ghosts[unit.scenario], unit.seed) else { continue };
        fill_assets(&loaded, &mut episode)?;
        for (k, setup) in episode.setups.iter().enumerate() {
            let entrant = slots.iter().find(|&&(_, s)| s == k).map(|&(ei, _)| ei);
            let background = |message: String| {
                Error::Invalid(format!("scenario `{label}`: background agent `{}`: {message}", setup.config.name))
            };
            let mut controller = factory(setup).map_err(|e| match entrant {
                Some(ei) => prep.kind_error(ei, sds_run::error_line(&e)).into(),
                None => background(sds_run::error_line(&e)),
            })?;
            if let Err(fault) = controller.init(&setup.config)
                && sds_host::is_refusal(&fault)
            {
                return Err(match entrant {
                    Some(ei) => prep.entrant_error(ei, format!("in scenario `{label}`: {}", fault.message)).into(),
                    None => background(fault.message),
                });
            }
        }
        for (ei, _) in slots {
            checked[ei] = true;
        }
        scenario_checked[unit.scenario] = true;
    }
    Ok(())
}

/// Runs one unit to its results line, saving replays and trajectory plots on the way.
fn run_unit(
    prep: &Prepared,
    unit: &Unit,
    ghosts: &[Arc<Recording>],
    factory: &SyncFactory<'_>,
    out: &Path,
) -> Result<EpisodeLine> {
    let plan = &prep.plan;
    let entry = &plan.scenarios[unit.scenario];
    let base = &prep.loaded[unit.scenario];
    let loaded = Loaded { scenario: scenario_for(prep, base, unit), base: base.base.clone() };
    let mut line = EpisodeLine {
        format: LINE_FORMAT.into(),
        version: VERSION,
        id: unit.id.clone(),
        scenario: entry.label.clone(),
        episode: unit.index,
        seed: unit.seed,
        ghost_room: entry.room.clone(),
        ghosts: ghosts.len(),
        ticks: 0,
        spawn_error: None,
        entrants: Vec::new(),
    };
    let mut episode = match Episode::new(&loaded.scenario, ghosts, unit.seed) {
        Ok(e) => e,
        // The spawn depends on the seed only, so it fails alike for every entrant: the episode
        // counts for no one rather than stopping the tournament.
        Err(e) => {
            line.spawn_error = Some(e.to_string());
            return Ok(line);
        }
    };
    fill_assets(&loaded, &mut episode)?;
    // Agents built with `Agents::with_thread_log` log into this thread's sink; start it empty.
    let log = sds_run::agentlog::thread_sink();
    sds_run::agentlog::drain(&log);
    let mut controllers = episode
        .setups
        .iter()
        .map(|s| factory(s).with_context(|| format!("episode `{}`: agent `{}`", unit.id, s.config.name)))
        .collect::<Result<Vec<_>>>()?;
    let slots = entrant_slots(prep, unit);
    let entrant_names: Vec<String> = slots.iter().map(|&(_, k)| episode.setups[k].config.name.clone()).collect();
    let result = run_episode(episode, &mut controllers);
    line.ticks = result.ticks;
    let name = unit_slug(plan, unit);
    write_episode_log(out, &name, &sds_run::agentlog::drain(&log), &entrant_names)?;
    let room_rel = format!("replays/rooms/{name}");
    let keep = |k: usize| match plan.replays {
        Replays::All => true,
        Replays::Entrants => slots.iter().any(|&(_, s)| s == k),
        Replays::None => false,
    };
    let mut replay_of = vec![None; result.recordings.len()];
    for (k, rec) in result.recordings.iter().enumerate().filter(|(k, _)| keep(*k)) {
        let rel = format!("{room_rel}/{:06}-{}.json", k + 1, slug(&rec.agent.name));
        let path = out.join(&rel);
        if let Some(dir) = path.parent() {
            fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        write_atomic(&path, rec.to_json().as_bytes()).with_context(|| format!("writing {}", path.display()))?;
        replay_of[k] = Some(rel);
    }
    for &(ei, k) in &slots {
        let e = &plan.entrants[ei];
        let rec = &result.recordings[k];
        let fuel = (!rec.fuel.is_empty()).then(|| rec.fuel.iter().sum());
        let slot = &loaded.scenario.agents[k].name;
        line.entrants.push(EntrantResult::new(e, slot, &result.metrics[k], fuel, replay_of[k].clone()));
        if plan.plot_episodes.contains(&unit.index) {
            let others: Vec<&Recording> =
                result.recordings.iter().enumerate().filter(|(j, _)| *j != k).map(|(_, r)| r).collect();
            let title = format!(
                "{} · {} · episode {} · seed {} · {:?}",
                entry.label, e.label, unit.index, unit.seed, result.metrics[k].outcome
            );
            let svg = super::plot::trajectory(&super::plot::Trajectory {
                map: &loaded.scenario.map,
                title,
                ghosts,
                others,
                agent: rec,
                ticks: result.ticks,
            })?;
            let file = match entry.mode {
                Mode::Solo => format!("plots/trajectory-{name}.svg"),
                Mode::Shared => format!("plots/trajectory-{name}-{}.svg", slug(&e.label)),
            };
            let path = out.join(file);
            fs::create_dir_all(out.join("plots")).with_context(|| format!("creating {}/plots", out.display()))?;
            write_atomic(&path, svg.as_bytes()).with_context(|| format!("writing {}", path.display()))?;
        }
    }
    Ok(line)
}

/// Writes `logs/<episode>.log` when an entrant faulted or logged at warn or above.
fn write_episode_log(
    out: &Path,
    name: &str,
    lines: &[sds_run::agentlog::AgentLogLine],
    entrants: &[String],
) -> Result<()> {
    if !lines.iter().any(|l| l.kind.is_notable() && entrants.contains(&l.agent)) {
        return Ok(());
    }
    let path = out.join("logs").join(format!("{name}.log"));
    fs::create_dir_all(out.join("logs")).with_context(|| format!("creating {}/logs", out.display()))?;
    write_atomic(&path, sds_run::agentlog::episode_file(lines).as_bytes())
        .with_context(|| format!("writing {}", path.display()))
}

/// Runs (this shard of) a tournament into `opts.out` and summarises the directory.
pub fn run(prep: &Prepared, store: &Store, factory: &SyncFactory<'_>, opts: &RunOptions) -> Result<RunReport> {
    let out = &opts.out;
    let (ghosts, ghost_info) = load_ghosts(prep, store, opts.progress)?;
    let manifest = Manifest {
        format: MANIFEST_FORMAT.into(),
        version: VERSION,
        plan: prep.plan.clone(),
        ghosts: ghost_info,
        shard: Some(opts.shard),
    };
    // Checked before anything is written, so a tournament that fails its checks leaves no
    // `tournament.json` behind to refuse the corrected rerun into the same `--out`.
    let units: Vec<Unit> =
        schedule(&prep.plan).into_iter().enumerate().filter(|(k, _)| opts.shard.owns(*k)).map(|(_, u)| u).collect();
    preflight(prep, &units, &ghosts, factory)?;
    fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    // Two runs appending to one results.jsonl would each run the other's episodes again; the
    // lock is the operating system's, so a run killed with -9 leaves nothing to clean up.
    let lock_path = out.join(".lock");
    let lock = fs::File::create(&lock_path).with_context(|| format!("creating {}", lock_path.display()))?;
    match lock.try_lock() {
        Ok(()) => {}
        Err(fs::TryLockError::WouldBlock) => {
            bail!("{} is being written by another `sds tournament`; wait for it or choose another --out", out.display())
        }
        Err(fs::TryLockError::Error(e)) => {
            return Err(e).with_context(|| format!("locking {}", lock_path.display()));
        }
    }
    let results_path = out.join("results.jsonl");
    let existing = results::read(&results_path)?;
    let has_results = !existing.lines.is_empty() || existing.truncated;
    match Manifest::read(out)? {
        Some(m) if m != manifest => bail!(
            "{} holds another tournament, shard or room of ghosts (see its tournament.json); choose another --out",
            out.display()
        ),
        _ if has_results && !opts.resume => {
            bail!("{} already holds results; pass --resume to continue them or choose another --out", out.display())
        }
        None if has_results => {
            bail!("{} holds results.jsonl but no tournament.json; choose another --out", out.display())
        }
        _ => {}
    }
    // A line this plan (and shard) never schedules would be summed into the summary as if it
    // were one of its episodes: a results file edited or concatenated by hand is refused.
    let planned: std::collections::BTreeSet<&str> = units.iter().map(|u| u.id.as_str()).collect();
    if let Some((n, line)) = existing.lines.iter().enumerate().find(|(_, l)| !planned.contains(l.id.as_str())) {
        bail!(
            "{}: line {}: episode `{}` is not one this tournament{} schedules; choose another --out",
            results_path.display(),
            n + 1,
            line.id,
            if opts.shard.count > 1 { " shard" } else { "" }
        );
    }
    manifest.write(out)?;
    let done: std::collections::BTreeSet<&str> = existing.lines.iter().map(|l| l.id.as_str()).collect();
    let mut todo: Vec<&Unit> = units.iter().filter(|u| !done.contains(u.id.as_str())).collect();
    let skipped = units.len() - todo.len();
    if let Some(limit) = opts.limit {
        todo.truncate(limit);
    }
    let mut appender = Appender::open(&results_path, existing.good_len)?;
    let progress = sds_run::progress::bar(units.len() as u64, skipped as u64, "episodes", !opts.progress);
    let mut ran = 0;

    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let mut failure: Option<Error> = None;
    std::thread::scope(|scope| {
        let (tx, rx) = mpsc::channel::<Result<EpisodeLine>>();
        for _ in 0..opts.jobs.clamp(1, todo.len().max(1)) {
            let tx = tx.clone();
            let (todo, next, stop, ghosts) = (&todo, &next, &stop, &ghosts);
            scope.spawn(move || {
                while !stop.load(Ordering::Relaxed) {
                    let Some(unit) = todo.get(next.fetch_add(1, Ordering::Relaxed)) else { break };
                    let r =
                        catch_unwind(AssertUnwindSafe(|| run_unit(prep, unit, &ghosts[unit.scenario], factory, out)))
                            .unwrap_or_else(|panic| {
                                let msg = panic
                                    .downcast_ref::<String>()
                                    .map(String::as_str)
                                    .or_else(|| panic.downcast_ref::<&str>().copied())
                                    .unwrap_or("no message");
                                Err(crate::error::Error::Invalid(format!("episode `{}` panicked: {msg}", unit.id)))
                            });
                    if tx.send(r).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for r in rx {
            let pushed = r.and_then(|line| appender.push(&line).map_err(Error::from));
            match pushed {
                Ok(()) => {
                    ran += 1;
                    progress.inc(1);
                }
                Err(e) => {
                    stop.store(true, Ordering::Relaxed);
                    failure.get_or_insert(e);
                }
            }
        }
    });
    progress.abandon();
    appender.sync()?;
    if let Some(e) = failure {
        let what = format!("results so far are in {}; fix the cause and rerun with --resume", out.display());
        return Err(crate::error::Error::Context { what, source: Box::new(e) });
    }
    let all = results::read(&results_path)?;
    let summary = report::summarize(&prep.plan, &all.lines)?;
    report::write(out, &summary)?;
    Ok(RunReport { ran, skipped, missing: units.len() - skipped - ran, summary })
}
