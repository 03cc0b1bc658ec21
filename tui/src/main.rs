//! The `sds` binary: parses the command line (`cli.rs`) and calls the library crates.

mod cli;

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Parser;
use cli::{AgentCommand, Cli, Command, EvalCommand, ImportCommand, RoomsCommand, TrainCommand};
use sds_core::episode::Setup;
use sds_game::{bench, session, term};
use sds_run::agents::{Agents, apply_overrides};
use sds_run::{catalog, run, seed, store};

type Overrides = std::collections::BTreeMap<String, PathBuf>;

/// Most episodes one `sds run` plays (each row stays in memory for the summary).
const MAX_RUN_EPISODES: u64 = 1_000_000;

/// Prints an error as one line (`error: context: cause: ...`), never a backtrace.
fn main() -> std::process::ExitCode {
    match dispatch() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", sds_run::error_line(e.as_ref()));
            std::process::ExitCode::FAILURE
        }
    }
}

/// Loads a scenario with the `--agent` overrides applied.
fn load(scenario: &str, overrides: &Overrides) -> Result<catalog::Loaded> {
    let mut loaded = catalog::load(scenario)?;
    apply_overrides(&mut loaded.scenario, overrides);
    Ok(loaded)
}

fn write(path: &Path, text: &str) -> Result<()> {
    store::write_atomic(path, text.as_bytes()).with_context(|| format!("writing {}", path.display()))
}

fn play(store: &store::Store, scenario: &str, opts: session::PlayOptions, overrides: &Overrides) -> Result<()> {
    let loaded = load(scenario, overrides)?;
    let agents = Agents::new(loaded.base.clone(), overrides.clone())?;
    Ok(session::play(store, &loaded, &opts, &|s: &Setup| agents.controller(s))?)
}

fn dispatch() -> Result<()> {
    let cli = Cli::parse();
    let overrides = sds_run::agents::parse_overrides(&cli.agents)?;
    let store = store::Store::new(cli.data_dir.clone().unwrap_or_else(store::default_data_dir));
    let agents = |base| Agents::new(base, overrides.clone());
    match cli.command {
        None => play(&store, "three_rooms", session::PlayOptions::default(), &overrides)?,
        Some(Command::Play { scenario, room, goal, seed }) => {
            play(&store, &scenario, session::PlayOptions { room, goal, seed }, &overrides)?;
        }
        Some(Command::Watch { scenario, room, seed }) => {
            let loaded = load(&scenario, &overrides)?;
            session::watch(&store, &loaded, room, seed, agents(loaded.base.clone())?)?;
        }
        Some(Command::Replay { target, log, log_episode }) => {
            let mut app = session::replay_with_log(&store, &target, log.as_deref(), log_episode)?;
            term::run(&mut app, &mut |_| None)?;
        }
        Some(Command::Serve(args)) => match args.command {
            Some(cli::ServeCommand::Bench(b)) => sds_serve::bench::main(&b.into())?,
            None => sds_serve::main(args.into(), &store, &overrides)?,
        },
        Some(Command::Tournament(args)) => match args.command {
            Some(cli::TournamentCommand::Merge { dirs, out }) => sds_lab::tournament::merge_main(&dirs, &out)?,
            None => {
                let agents = agents(None)?.with_thread_log();
                sds_lab::tournament::main(args.into(), &store, &|s: &Setup| agents.controller(s))?;
            }
        },
        Some(Command::Agent { command: AgentCommand::Check { file, ticks } }) => {
            let (text, passed) = sds_run::agents::check(&file, ticks)?;
            print!("{text}");
            if !passed {
                std::process::exit(1);
            }
        }
        Some(Command::Agent { command: AgentCommand::New { path, lang, sdk } }) => {
            print!("{}", sds_run::agent_new::create(&path, lang, sdk.as_deref())?.next_steps());
        }
        Some(Command::Agent { command: AgentCommand::List }) => {
            for name in sds_bundled::names() {
                println!("{name}");
            }
        }
        Some(Command::Rooms { command: RoomsCommand::List }) => print!("{}", store.list_rooms()?),
        Some(Command::Rooms {
            command: RoomsCommand::Generate { room, players, scenario, agent, seed, clear_of_start },
        }) => {
            let loaded = load(&scenario, &overrides)?;
            let agents = agents(loaded.base.clone())?;
            let factory = |s: &Setup| agents.controller(s);
            let saved = if clear_of_start {
                seed::seed_room_clear_of_start(&store, &room, &loaded, (&agent, players), seed, &factory)?
            } else {
                seed::generate_room(&store, &room, &loaded, &agent, players, seed, &factory)?.len()
            };
            println!("added {saved} runs to room {room} in {}", store.root().display());
        }
        Some(Command::Run { scenario, episodes, seed, json, room, no_ghosts, log }) => {
            sds_core::limits::check_count("--episodes", episodes, 1, MAX_RUN_EPISODES).map_err(anyhow::Error::msg)?;
            let loaded = load(&scenario, &overrides)?;
            let room = if no_ghosts { None } else { room.or_else(|| loaded.scenario.ghosts.clone()) };
            let opts = run::RunOptions { episodes, seed, room, log, json };
            run::headless(&scenario, &loaded, &store, agents(loaded.base.clone())?, opts)?;
        }
        Some(Command::Train { command: TrainCommand::Dqn(args) }) => {
            let agents = agents(None)?;
            sds_lab::train_dqn::main(&(*args).into(), &store, &|s: &Setup| agents.controller(s))?;
        }
        Some(Command::Train { command: TrainCommand::Predictor(args) }) => {
            sds_lab::train_predictor::train_main(&args.into(), store.root())?;
        }
        Some(Command::Train { command: TrainCommand::Ethucy(args) }) => sds_lab::ethucy::train_main(&args.into())?,
        Some(Command::Eval { command: EvalCommand::Predictor(args) }) => {
            sds_lab::eval_predictor::eval_main(&args.into(), store.root())?;
        }
        Some(Command::Eval { command: EvalCommand::Ethucy(args) }) => sds_lab::ethucy::eval_main(&args.into())?,
        Some(Command::Import { command: ImportCommand::Ethucy(args) }) => {
            sds_lab::ethucy::import_main(&args.into(), &store)?;
        }
        Some(Command::Bench { seconds, json }) => {
            let (text, figures) = bench::report(seconds)?;
            print!("{text}");
            if let Some(path) = json {
                write(&path, &(serde_json::to_string_pretty(&figures)? + "\n"))?;
            }
        }
    }
    Ok(())
}
