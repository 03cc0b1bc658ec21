//! Setting up sessions: `sds play`, `sds watch` and `sds replay`.

use std::path::Path;
use std::sync::Arc;

use sds_core::episode::Episode;
use sds_core::goal::GoalKind;
use sds_core::scenario::{GoalSpec, Scenario};
use sds_run::error::{Context, Error, Result};

use sds_core::episode::Setup;
use sds_run::agents::Agents;
use sds_run::catalog::Loaded;
use sds_run::run::{Factory, fill_assets};
use sds_run::seed::{SEED_PLAYERS, clock_seed, default_room, generate_room};
use sds_run::store::{Store, read_recording};

use crate::app::{App, Mode};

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
        sds_run::bail!("scenario `{}` has no agent with `human = true` to play", scenario.name);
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
    (rooms.file_name()? == "rooms" && sds_run::bounded::is_regular_file(&log)).then_some(log)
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
            sds_run::bail!(
                "`{target}` is neither a recording file nor a room with recordings in {}",
                store.root().display()
            );
        }
        (room.recordings, format!("room {target}"))
    };
    let scenario_name = recordings[0].scenario.clone();
    // Only a bundled name is looked up: a recording's text must not make sds open other files.
    let bundled = sds_run::catalog::SCENARIOS.iter().any(|(n, _)| *n == scenario_name);
    let base = bundled.then(|| sds_run::catalog::load(&scenario_name)).and_then(Result::ok).map(|l| l.scenario);
    let base = base.unwrap_or_else(|| {
        // A recording from an unknown scenario still replays, on the default map.
        sds_run::catalog::load("three_rooms").map(|l| l.scenario).expect("the bundled three_rooms scenario parses")
    });
    let end = recordings.iter().map(|r| r.end_tick()).max().unwrap_or(0);
    let scenario = Scenario { agents: Vec::new(), time_limit: end + 1, ..base };
    let episode = Episode::new(&scenario, &recordings, 0)?;
    Ok(App::new(Mode::Replay, format!("sds replay · {label} · {} runs", recordings.len()), episode, Vec::new()))
}

/// `sds replay`, with the agents' log lines from `log` (a `sds run --log` file, episode
/// `log_episode` of it) or, for a tournament replay, its own episode log.
pub fn replay_with_log(store: &Store, target: &str, log: Option<&Path>, log_episode: Option<u64>) -> Result<App> {
    let mut app = replay_session(store, target)?;
    if let Some(path) = log.map(Path::to_path_buf).or_else(|| tournament_log(store, target)) {
        let names: Vec<String> = app.episode.world.ghosts().iter().map(|g| g.agent.name.clone()).collect();
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        let file = sds_run::agentlog::read_log_file(&path, &names, log_episode)
            .with_context(|| format!("reading the log {}", path.display()))?;
        app.notices.extend(file.notes);
        app = app.with_log(sds_run::agentlog::LogPane::fixed(file.lines));
    }
    Ok(app)
}

/// `sds play`: game after game in the terminal until the player stops asking for another, each
/// finished run saved to the room as a ghost for the next.
pub fn play(store: &Store, loaded: &Loaded, opts: &PlayOptions, factory: &Factory<'_>) -> Result<()> {
    loop {
        let (mut app, room) = play_session(store, loaded, opts, factory)?;
        let mut save = |app: &App| -> Option<String> {
            let rec = app.human_recording()?;
            Some(match store.save(&room, &rec) {
                Ok(path) => {
                    format!("saved: you are now a ghost in room {room} ({})", path.file_name()?.to_string_lossy())
                }
                Err(e) => format!("could not save your run: {e}"),
            })
        };
        if crate::term::run(&mut app, &mut save)? != crate::app::Exit::Again {
            return Ok(());
        }
    }
}

/// `sds watch`: the scenario's agents play in the terminal, among the ghosts of `room` (default:
/// the scenario's ghost room, if it holds runs), with the agents' log lines in a pane.
pub fn watch(store: &Store, loaded: &Loaded, room: Option<String>, seed: u64, agents: Agents) -> Result<()> {
    let room = room.or_else(|| loaded.scenario.ghosts.clone());
    let room = room.filter(|r| store.recording_files(r).is_ok_and(|f| !f.is_empty()));
    let sink = sds_run::agentlog::LogSink::default();
    let agents = agents.with_log(Arc::clone(&sink));
    let app = watch_session(store, loaded, room.as_deref(), seed, &|s: &Setup| agents.controller(s))?;
    crate::term::run(&mut app.with_log(sds_run::agentlog::LogPane::live(sink)), &mut |_| None)?;
    Ok(())
}
