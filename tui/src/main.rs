//! The `sds` binary: argument parsing and glue over the `sds` library and the simulator crates.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use sds::{app, bench, catalog, play, run, store, term};
use sds_core::recording::Recording;

/// The Social Distancing Simulator.
#[derive(Parser)]
#[command(name = "sds", version, about)]
struct Cli {
    /// Where rooms of recorded runs live (default: the platform data directory, e.g. ~/.local/share/sds).
    #[arg(long, global = true)]
    data_dir: Option<PathBuf>,
    /// Replace an agent (by name or kind) with a component file or a bundled agent: `NAME=FILE.wasm` or `NAME=KIND` (repeatable).
    #[arg(long = "agent", global = true, value_name = "NAME=FILE.wasm")]
    agents: Vec<String>,
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Play as the keyboard agent among the ghosts of everyone who played the room before you.
    Play {
        /// A bundled scenario name or a path to a .toml file.
        #[arg(default_value = "three_rooms")]
        scenario: String,
        /// Room to play in (default: the scenario's ghost room).
        #[arg(long)]
        room: Option<String>,
        /// Your goal (default: drawn at random, as in the paper's game).
        #[arg(long)]
        goal: Option<String>,
        /// Seed for spawns and goals (default: from the clock).
        #[arg(long)]
        seed: Option<u64>,
    },
    /// Watch agents play a scenario, with no human.
    Watch {
        /// A bundled scenario name or a path to a .toml file.
        scenario: String,
        /// Replay this room's ghosts among them (default: the scenario's ghost room, if it exists).
        #[arg(long)]
        room: Option<String>,
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Replay a recording file or a whole room.
    Replay {
        /// A recording (.json) or a room name.
        target: String,
        /// Show the agents' log lines from FILE (`sds run --log` output or a tournament episode
        /// log; a tournament replay finds its own `logs/<episode>.log`).
        #[arg(long, value_name = "FILE")]
        log: Option<PathBuf>,
        /// The episode of a multi-episode `--log` file to show (default: the first).
        #[arg(long, value_name = "N", requires = "log")]
        log_episode: Option<u64>,
    },
    /// Run a tournament of agents over scenarios and seeds (docs/TOURNAMENTS.md).
    Tournament(sds::tournament::Args),
    /// Serve the game over SSH: solo games in a shared room and a live room (docs/SERVE.md).
    Serve(sds::serve::Args),
    /// Work with agent components.
    Agent {
        #[command(subcommand)]
        command: AgentCommand,
    },
    /// Manage rooms of recorded runs.
    Rooms {
        #[command(subcommand)]
        command: RoomsCommand,
    },
    /// Run episodes headless and print a per-agent metrics table.
    Run {
        /// A bundled scenario name (three_rooms, crowded, ...) or a path to a .toml file.
        scenario: String,
        /// Number of episodes.
        #[arg(long, default_value_t = 1)]
        episodes: u64,
        /// Master seed; episode seeds derive from it.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Also write the numbers as JSON (format in docs/FORMATS.md).
        #[arg(long)]
        json: Option<PathBuf>,
        /// Replay this room's ghosts instead of the scenario's `ghosts` room.
        #[arg(long)]
        room: Option<String>,
        /// Replay no ghosts at all.
        #[arg(long)]
        no_ghosts: bool,
        /// Write every WASM agent's log lines and faults, per episode and tick, to FILE (`-`: standard output).
        #[arg(long, value_name = "FILE|-")]
        log: Option<PathBuf>,
    },
    /// Train learning agents natively, in-process.
    Train {
        #[command(subcommand)]
        command: TrainCommand,
    },
    /// Evaluate trained models.
    Eval {
        #[command(subcommand)]
        command: EvalCommand,
    },
    /// Import recorded real-world trajectories as a room of ghosts.
    Import {
        #[command(subcommand)]
        command: ImportCommand,
    },
    /// Measure simulator throughput (ticks per second) in three_rooms, single thread.
    Bench {
        /// Simulated seconds per measured episode.
        #[arg(long, default_value_t = 60.0)]
        seconds: f64,
        /// Also write the figures as JSON.
        #[arg(long)]
        json: Option<PathBuf>,
    },
}

#[derive(Subcommand)]
enum TrainCommand {
    /// Train the DQN agent (the paper's pipeline 2) on a scenario.
    Dqn(Box<sds::train_dqn::DqnArgs>),
    /// Train the GRU social predictor on recorded rooms (eq. 9-11, Table A.2).
    Predictor(sds::train_predictor::TrainPredictorArgs),
    /// Train the goal-free GRU on the early part of every ETH/UCY scene, for the planner among real people.
    Ethucy(sds::ethucy::TrainEthArgs),
}

#[derive(Subcommand)]
enum ImportCommand {
    /// An ETH/UCY scene file (`frame ped x y` in metres, 2.5 Hz) as recordings at 60 ticks per second.
    Ethucy(sds::ethucy::ImportArgs),
}

#[derive(Subcommand)]
enum EvalCommand {
    /// Action error, ADE and FDE of predictor models against constant velocity on test rooms.
    Predictor(sds::eval_predictor::EvalPredictorArgs),
    /// The ETH/UCY benchmark (observe 8, predict 12, leave one scene out): constant velocity and the GRU, ADE/FDE in metres.
    Ethucy(sds::ethucy::EvalArgs),
}

#[derive(Subcommand)]
enum AgentCommand {
    /// Load a component, print its info and interface version, run it a few ticks, report faults.
    Check {
        /// The .wasm component.
        file: PathBuf,
        /// Ticks to run.
        #[arg(long, default_value_t = 120)]
        ticks: u64,
    },
    /// List the bundled agents.
    List,
    /// Write a new agent project that builds with one command and passes `sds agent check`.
    New {
        /// Folder to create; its name is the agent's name.
        path: PathBuf,
        /// Language of the project.
        #[arg(long, value_enum, default_value_t = sds::agent_new::Lang::Rust)]
        lang: sds::agent_new::Lang,
        /// The agents/sdk folder a Rust project depends on by path (default: the checkout sds was built from).
        #[arg(long, value_name = "DIR")]
        sdk: Option<PathBuf>,
    },
}

#[derive(Subcommand)]
enum RoomsCommand {
    /// List rooms and how many runs each holds.
    List,
    /// Add players one after another, each meeting the ghosts of the earlier ones.
    Generate {
        /// Room name.
        #[arg(long)]
        room: String,
        /// Number of players to add.
        #[arg(long, default_value_t = 10)]
        players: usize,
        /// Scenario whose map and rules the room uses.
        #[arg(long, default_value = "three_rooms")]
        scenario: String,
        /// Agent kind that plays (a bundled name or a .wasm path).
        #[arg(long = "player", default_value = "social")]
        agent: String,
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Replay with the next seed any player who comes within personal space of the
        /// scenario's fixed starts in the first second (the rooms `sds train dqn` seeds).
        #[arg(long)]
        clear_of_start: bool,
    },
}

fn play(store: &store::Store, scenario: &str, opts: play::PlayOptions, overrides: &Overrides) -> Result<()> {
    let loaded = load(scenario, overrides)?;
    let agents = sds::agents::Agents::new(loaded.base.clone(), overrides.clone())?;
    let factory = |s: &sds_core::episode::Setup| agents.controller(s);
    loop {
        let (mut app, room) = play::play_session(store, &loaded, &opts, &factory)?;
        let mut save = |app: &app::App| -> Option<String> {
            let rec = app.human_recording()?;
            Some(match store.save(&room, &rec) {
                Ok(path) => {
                    format!("saved: you are now a ghost in room {room} ({})", path.file_name()?.to_string_lossy())
                }
                Err(e) => format!("could not save your run: {e}"),
            })
        };
        match term::run(&mut app, &mut save)? {
            app::Exit::Again => continue,
            _ => return Ok(()),
        }
    }
}

type Overrides = std::collections::BTreeMap<String, PathBuf>;

/// Most episodes one `sds run` plays (each row stays in memory for the summary).
const MAX_RUN_EPISODES: u64 = 1_000_000;

/// Loads a scenario with the `--agent` overrides applied.
fn load(scenario: &str, overrides: &Overrides) -> Result<catalog::Loaded> {
    let mut loaded = catalog::load(scenario)?;
    sds::agents::apply_overrides(&mut loaded.scenario, overrides);
    Ok(loaded)
}

fn check_agent(file: &std::path::Path, ticks: u64) -> Result<bool> {
    let options = sds_host::CheckOptions { ticks, ..sds_host::CheckOptions::default() };
    // The host's error names the file already; the compile cache serves checks as it serves runs.
    let host = sds::agents::cached_host()?;
    sds::agents::note_compile(&host, file);
    let report = sds_host::check_agent_with(&host, file, &options)?;
    println!("agent      {}", report.agent);
    println!("sha256     {}", report.hash);
    println!(
        "interface  {} (this host speaks {})",
        report.interface_version.as_deref().unwrap_or("unknown"),
        report.host_interface_version
    );
    if let Some(info) = &report.info {
        println!("info       {} {} — {}", info.name, info.version, info.description);
    }
    println!("init fuel  {}", report.init_fuel.map_or("-".into(), |f| f.to_string()));
    println!(
        "ticks run  {} (act fuel: mean {:.0}, max {})",
        report.ticks_run, report.mean_act_fuel, report.max_act_fuel
    );
    println!("final pose ({:.1}, {:.1}, {:.1}°)", report.final_pose.x, report.final_pose.y, report.final_pose.theta);
    for line in &report.log {
        println!("log        [{:?}] {}", line.level, line.message);
    }
    match &report.fault {
        None => println!("result     ok"),
        Some((tick, f)) => println!(
            "result     fault at tick {}: {:?}: {}",
            tick.map_or("init".into(), |t| t.to_string()),
            f.kind,
            f.message
        ),
    }
    Ok(report.passed())
}

fn load_ghosts(store: &store::Store, room: Option<&str>) -> Result<Vec<Arc<Recording>>> {
    let Some(room) = room else { return Ok(Vec::new()) };
    let loaded = store.load_room(room)?;
    for s in &loaded.skipped {
        eprintln!("warning: skipping damaged recording {}: {}", s.path.display(), s.reason);
    }
    Ok(loaded.recordings)
}

/// Prints an error as one line (`error: context: cause: ...`), never a backtrace.
fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", sds::error_line(e.as_ref()));
            std::process::ExitCode::FAILURE
        }
    }
}

fn run() -> Result<()> {
    let cli = Cli::parse();
    let overrides = sds::agents::parse_overrides(&cli.agents)?;
    let store = store::Store::new(cli.data_dir.clone().unwrap_or_else(store::default_data_dir));
    match cli.command {
        None => play(&store, "three_rooms", play::PlayOptions::default(), &overrides)?,
        Some(Command::Play { scenario, room, goal, seed }) => {
            let goal = goal
                .map(|g| {
                    sds_core::goal::GoalKind::from_name(&g).ok_or_else(|| {
                        anyhow::anyhow!("unknown goal `{g}`: use blue-gem, green-gem, red-gem, isolate or socialize")
                    })
                })
                .transpose()?;
            play(&store, &scenario, play::PlayOptions { room, goal, seed }, &overrides)?;
        }
        Some(Command::Watch { scenario, room, seed }) => {
            let loaded = load(&scenario, &overrides)?;
            let room = room.or_else(|| loaded.scenario.ghosts.clone());
            let room = room.filter(|r| store.recording_files(r).is_ok_and(|f| !f.is_empty()));
            let sink = sds::agentlog::LogSink::default();
            let agents = sds::agents::Agents::new(loaded.base.clone(), overrides.clone())?.with_log(Arc::clone(&sink));
            let factory = |s: &sds_core::episode::Setup| agents.controller(s);
            let app = play::watch_session(&store, &loaded, room.as_deref(), seed, &factory)?;
            let mut app = app.with_log(sds::agentlog::LogPane::live(sink));
            term::run(&mut app, &mut |_| None)?;
        }
        Some(Command::Replay { target, log, log_episode }) => {
            let mut app = play::replay_session(&store, &target)?;
            if let Some(path) = log.or_else(|| play::tournament_log(&store, &target)) {
                let names: Vec<String> = app.episode.world.ghosts.iter().map(|g| g.agent.name.clone()).collect();
                let names: Vec<&str> = names.iter().map(String::as_str).collect();
                let file = sds::agentlog::read_log_file(&path, &names, log_episode)
                    .with_context(|| format!("reading the log {}", path.display()))?;
                app.notices.extend(file.notes);
                app = app.with_log(sds::agentlog::LogPane::fixed(file.lines));
            }
            term::run(&mut app, &mut |_| None)?;
        }
        Some(Command::Serve(args)) => sds::serve::main(args, &store, &overrides)?,
        Some(Command::Tournament(args)) => {
            let agents = sds::agents::Agents::new(None, overrides.clone())?.with_thread_log();
            sds::tournament::main(args, &store, &|s: &sds_core::episode::Setup| agents.controller(s))?;
        }
        Some(Command::Agent { command: AgentCommand::Check { file, ticks } }) => {
            if !check_agent(&file, ticks)? {
                std::process::exit(1);
            }
        }
        Some(Command::Agent { command: AgentCommand::New { path, lang, sdk } }) => {
            print!("{}", sds::agent_new::create(&path, lang, sdk.as_deref())?.next_steps());
        }
        Some(Command::Agent { command: AgentCommand::List }) => {
            for name in sds_bundled::names() {
                println!("{name}");
            }
        }
        Some(Command::Rooms { command: RoomsCommand::List }) => {
            // Only playable runs count: every file is read and checked as a replay would.
            for room in store.rooms()? {
                let loaded = store.load_room(&room)?;
                let skipped = if loaded.skipped.is_empty() {
                    String::new()
                } else {
                    format!("  ({} skipped)", loaded.skipped.len())
                };
                println!("{room:<24} {:>5} runs{skipped}", loaded.recordings.len());
                for s in &loaded.skipped {
                    eprintln!("warning: room {room}: skipping {}", s.reason);
                }
            }
        }
        Some(Command::Rooms {
            command: RoomsCommand::Generate { room, players, scenario, agent, seed, clear_of_start },
        }) => {
            let loaded = load(&scenario, &overrides)?;
            let agents = sds::agents::Agents::new(loaded.base.clone(), overrides.clone())?;
            let factory = |s: &sds_core::episode::Setup| agents.controller(s);
            let saved = if clear_of_start {
                sds::train_dqn::seed_room_clear_of_start(&store, &room, &loaded, (&agent, players), seed, &factory)?
            } else {
                play::generate_room(&store, &room, &loaded, &agent, players, seed, &factory)?.len()
            };
            println!("added {saved} runs to room {room} in {}", store.root().display());
        }
        Some(Command::Run { scenario, episodes, seed, json, room, no_ghosts, log }) => {
            sds_core::limits::check_count("--episodes", episodes, 1, MAX_RUN_EPISODES).map_err(anyhow::Error::msg)?;
            let loaded = load(&scenario, &overrides)?;
            let room = if no_ghosts { None } else { room.or_else(|| loaded.scenario.ghosts.clone()) };
            let ghosts = load_ghosts(&store, room.as_deref())?;
            let sink = sds::agentlog::LogSink::default();
            let mut agents = sds::agents::Agents::new(loaded.base.clone(), overrides.clone())?;
            if log.is_some() {
                agents = agents.with_log(Arc::clone(&sink));
            }
            let factory = |s: &sds_core::episode::Setup| agents.controller(s);
            let to_stdout = log.as_deref() == Some(std::path::Path::new("-"));
            let mut text = String::new();
            let mut after = |episode: u64| -> Result<()> {
                for line in sds::agentlog::drain(&sink) {
                    let line = format!("episode {episode} {}\n", line.text());
                    if to_stdout {
                        print!("{line}");
                    } else {
                        text.push_str(&line);
                    }
                }
                Ok(())
            };
            // Names the scenario file in errors about its agents (an unknown kind, a missing asset).
            let report = run::run_many_with(&loaded, &ghosts, room, seed, episodes, &factory, &mut after)
                .with_context(|| format!("running {scenario}"))?;
            if let Some(path) = log.filter(|_| !to_stdout) {
                store::write_atomic(&path, text.as_bytes()).with_context(|| format!("writing {}", path.display()))?;
            }
            print!("{}", run::table(&report));
            if let Some(path) = json {
                let text = serde_json::to_string_pretty(&report)? + "\n";
                store::write_atomic(&path, text.as_bytes()).with_context(|| format!("writing {}", path.display()))?;
            }
        }
        Some(Command::Train { command: TrainCommand::Dqn(args) }) => {
            let agents = sds::agents::Agents::new(None, overrides.clone())?;
            sds::train_dqn::main(&args, &store, &|s: &sds_core::episode::Setup| agents.controller(s))?;
        }
        Some(Command::Train { command: TrainCommand::Predictor(args) }) => {
            sds::train_predictor::train_main(&args, store.root())?;
        }
        Some(Command::Eval { command: EvalCommand::Predictor(args) }) => {
            sds::eval_predictor::eval_main(&args, store.root())?;
        }
        Some(Command::Eval { command: EvalCommand::Ethucy(args) }) => {
            sds::ethucy::eval_main(&args)?;
        }
        Some(Command::Train { command: TrainCommand::Ethucy(args) }) => {
            sds::ethucy::train_main(&args)?;
        }
        Some(Command::Import { command: ImportCommand::Ethucy(args) }) => {
            sds::ethucy::import_main(&args, &store)?;
        }
        Some(Command::Bench { seconds, json }) => {
            let rows = bench::run(seconds)?;
            print!("{}", bench::table(&rows));
            let f = bench::frames(200, 60, 600)?;
            println!(
                "\nscreen {}x{} with {} agents: build+diff median {:.0} us, p99 {:.0} us, {:.0} bytes/frame over {} frames",
                f.width, f.height, f.agents, f.median_us, f.p99_us, f.bytes_per_frame, f.frames
            );
            if let Some(path) = json {
                let text = serde_json::to_string_pretty(&serde_json::json!({ "sim": rows, "screen": f }))? + "\n";
                store::write_atomic(&path, text.as_bytes()).with_context(|| format!("writing {}", path.display()))?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use clap::CommandFactory;

    #[test]
    fn every_subcommand_has_consistent_arguments() {
        super::Cli::command().debug_assert();
    }
}
