//! Setting up sessions: `sds play`, `sds watch`, `sds replay`, and rooms seeded with social players.

use std::path::Path;
use std::sync::Arc;

use anyhow::{Context, Result};
use sds_core::dynamics::Kinematics;
use sds_core::episode::Episode;
use sds_core::goal::GoalKind;
use sds_core::recording::Recording;
use sds_core::scenario::{AgentSpec, GoalSpec, Scenario, Spawn};

use crate::app::{App, Mode};
use crate::catalog::Loaded;
use crate::run::{Factory, fill_assets};
use crate::store::{Store, read_recording};

/// How many social players a never-played room starts with.
pub const SEED_PLAYERS: usize = 8;

/// The spawn rule for a player who may meet others at their start: a fixed start becomes a free
/// spot in the room of that start (rooms and regions stay as they are).
pub fn free_spawn(scenario: &Scenario, spawn: &Spawn) -> Spawn {
    match spawn {
        Spawn::At(p) => scenario.map.room_at(p.position()).map_or(spawn.clone(), |r| Spawn::Region {
            area: r.area,
            heading: None,
            room: Some(r.name.clone()),
        }),
        other => other.clone(),
    }
}

/// The scenario as one player sees it: the human's entry becomes `kind` (for seeding rooms).
pub fn single_player(scenario: &Scenario, kind: &str) -> Scenario {
    let spec = scenario.agents.iter().find(|a| a.human).or(scenario.agents.first()).cloned().map(|a| {
        // Players come one after another, so a fixed start would sit on the previous player's
        // ghost: each draws a free spot in the room of that start instead.
        let spawn = free_spawn(scenario, &a.spawn);
        // Seeded players are pedestrians: a grid-moving start (the dqn agent's 10 px moves) is
        // that agent's formulation, not the crowd's, so a player of another kind walks.
        let kinematics = if a.kind == kind { a.kinematics } else { Kinematics::Unicycle };
        AgentSpec {
            kind: kind.into(),
            kinematics,
            human: false,
            goal: GoalSpec::Random,
            name: format!("{kind}-player"),
            spawn,
            ..a
        }
    });
    Scenario { agents: spec.into_iter().collect(), ..scenario.clone() }
}

/// Plays `n` players one after another in `room`, each among the ghosts of the earlier ones,
/// exactly like the paper's data collection, saving each run. Returns the saved paths.
pub fn generate_room(
    store: &Store,
    room: &str,
    loaded: &Loaded,
    kind: &str,
    n: usize,
    seed: u64,
    factory: &Factory<'_>,
) -> Result<Vec<std::path::PathBuf>> {
    let player = Loaded { scenario: single_player(&loaded.scenario, kind), base: loaded.base.clone() };
    let mut ghosts: Vec<Arc<Recording>> = store.load_room(room)?.recordings;
    let mut saved = Vec::new();
    for i in 0..n {
        let s = crate::run::episode_seed(seed, ghosts.len() as u64 + i as u64);
        let result = crate::run::run_one(&player, &ghosts, s, factory)?;
        for rec in result.recordings {
            saved.push(store.save(room, &rec)?);
            ghosts.push(Arc::new(rec));
        }
    }
    Ok(saved)
}

/// Options for `sds play`.
#[derive(Debug, Clone, Default)]
pub struct PlayOptions {
    /// Room to play in; defaults to the scenario's ghost room, else its name.
    pub room: Option<String>,
    /// Force the human's goal.
    pub goal: Option<GoalKind>,
    /// Episode seed; random when absent.
    pub seed: Option<u64>,
}

/// The room a scenario plays in by default.
pub fn default_room(scenario: &Scenario) -> String {
    scenario.ghosts.clone().unwrap_or_else(|| scenario.name.clone())
}

/// Builds a play session: loads (or seeds) the room, spawns the episode, makes the controllers.
pub fn play_session(
    store: &Store,
    loaded: &Loaded,
    opts: &PlayOptions,
    factory: &Factory<'_>,
) -> Result<(App, String)> {
    let room = opts.room.clone().unwrap_or_else(|| default_room(&loaded.scenario));
    let mut notices = Vec::new();
    if store.recording_files(&room)?.is_empty() {
        let seeded = generate_room(store, &room, loaded, "social", SEED_PLAYERS, 0, factory)
            .with_context(|| format!("seeding room `{room}` with social players"))?;
        notices.push(format!("new room: {} social players joined first", seeded.len()));
    }
    let loaded_room = store.load_room(&room)?;
    for s in &loaded_room.skipped {
        notices
            .push(format!("skipped damaged {}", s.path.file_name().map(|n| n.to_string_lossy()).unwrap_or_default()));
        eprintln!("warning: skipping damaged recording {}: {}", s.path.display(), s.reason);
    }
    let mut scenario = loaded.scenario.clone();
    if !scenario.agents.iter().any(|a| a.human) {
        anyhow::bail!("scenario `{}` has no agent with `human = true` to play", scenario.name);
    }
    if let Some(goal) = opts.goal {
        for a in scenario.agents.iter_mut().filter(|a| a.human) {
            a.goal = GoalSpec::Fixed(goal, None);
        }
    }
    let seed = opts.seed.unwrap_or_else(clock_seed);
    let mut episode = Episode::new(&scenario, &loaded_room.recordings, seed)
        .with_context(|| format!("scenario `{}`: spawning", scenario.name))?;
    fill_assets(loaded, &mut episode)?;
    let controllers = episode.setups.iter().map(factory).collect::<Result<Vec<_>>>()?;
    let title = format!("sds · {} · room {room} · {} ghosts", scenario.name, loaded_room.recordings.len());
    let mut app = App::new(Mode::Play, title, episode, controllers);
    app.notices = notices;
    Ok((app, room))
}

/// A seed from the wall clock, for games nobody asked to reproduce.
pub fn clock_seed() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
}

/// Builds a watch session: the scenario's agents play, ghosts from `room` if given.
pub fn watch_session(
    store: &Store,
    loaded: &Loaded,
    room: Option<&str>,
    seed: u64,
    factory: &Factory<'_>,
) -> Result<App> {
    let ghosts = match room {
        Some(r) => store.load_room(r)?.recordings,
        None => Vec::new(),
    };
    let mut scenario = loaded.scenario.clone();
    for a in scenario.agents.iter_mut() {
        a.human = false;
    }
    let mut episode = Episode::new(&scenario, &ghosts, seed)?;
    fill_assets(loaded, &mut episode)?;
    let controllers = episode.setups.iter().map(factory).collect::<Result<Vec<_>>>()?;
    let title = format!("sds watch · {} · seed {seed}", scenario.name);
    Ok(App::new(Mode::Watch, title, episode, controllers))
}

/// The log a tournament wrote beside the replay `target` (a recording file or a room of
/// `DIR/replays`): `DIR/logs/<episode>.log`, if there is one.
pub fn tournament_log(store: &Store, target: &str) -> Option<std::path::PathBuf> {
    let path = Path::new(target);
    let episode_dir = if std::fs::symlink_metadata(path).is_ok() || target.ends_with(".json") {
        path.parent()?.to_path_buf()
    } else {
        store.room_dir(target).ok()?
    };
    // Absolute, so that `rooms/<episode>/x.json` given from inside `DIR/replays` finds `DIR`.
    let episode_dir = std::fs::canonicalize(episode_dir).ok()?;
    let episode = episode_dir.file_name()?.to_str()?.to_owned();
    let rooms = episode_dir.parent()?;
    let log = rooms.parent()?.parent()?.join("logs").join(format!("{episode}.log"));
    (rooms.file_name()? == "rooms" && crate::bounded::is_regular_file(&log)).then_some(log)
}

/// Builds a replay session from a recording file or a room name.
pub fn replay_session(store: &Store, target: &str) -> Result<App> {
    let path = Path::new(target);
    // Anything that exists under that name is read as a file, so a FIFO or a device is refused
    // as such instead of being taken for a room name.
    let is_file = std::fs::symlink_metadata(path).is_ok() || target.ends_with(".json");
    let (recordings, label) = if is_file {
        (vec![Arc::new(read_recording(path)?)], path.display().to_string())
    } else {
        let room = store.load_room(target)?;
        for s in &room.skipped {
            eprintln!("warning: skipping damaged recording {}: {}", s.path.display(), s.reason);
        }
        if room.recordings.is_empty() {
            anyhow::bail!(
                "`{target}` is neither a recording file nor a room with recordings in {}",
                store.root().display()
            );
        }
        (room.recordings, format!("room {target}"))
    };
    let scenario_name = recordings[0].scenario.clone();
    // Only a bundled name is looked up: a recording's text must not make sds open other files.
    let bundled = crate::catalog::SCENARIOS.iter().any(|(n, _)| *n == scenario_name);
    let base = bundled.then(|| crate::catalog::load(&scenario_name)).and_then(Result::ok).map(|l| l.scenario);
    let base = base.unwrap_or_else(|| {
        // A recording from an unknown scenario still replays, on the default map.
        crate::catalog::load("three_rooms").map(|l| l.scenario).expect("the bundled three_rooms scenario parses")
    });
    let end = recordings.iter().map(|r| r.end_tick()).max().unwrap_or(0);
    let scenario = Scenario { agents: Vec::new(), time_limit: end + 1, ..base };
    let episode = Episode::new(&scenario, &recordings, 0)?;
    Ok(App::new(Mode::Replay, format!("sds replay · {label} · {} runs", recordings.len()), episode, Vec::new()))
}
