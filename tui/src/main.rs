//! The `sds` binary: argument parsing and glue over the `sds` library and the simulator crates.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use sds::{bench, catalog, run, store};
use sds_core::recording::Recording;

/// The Social Distancing Simulator.
#[derive(Parser)]
#[command(name = "sds", version, about)]
struct Cli {
    /// Where rooms of recorded runs live (default: the platform data directory, e.g. ~/.local/share/sds).
    #[arg(long, global = true)]
    data_dir: Option<PathBuf>,
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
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

fn load_ghosts(store: &store::Store, room: Option<&str>) -> Result<Vec<Arc<Recording>>> {
    let Some(room) = room else { return Ok(Vec::new()) };
    let loaded = store.load_room(room)?;
    for s in &loaded.skipped {
        eprintln!("warning: skipping damaged recording {}: {}", s.path.display(), s.reason);
    }
    Ok(loaded.recordings)
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    let store = store::Store::new(cli.data_dir.clone().unwrap_or_else(store::default_data_dir));
    match cli.command {
        None => {
            // The terminal game arrives with the TUI; until then the default job is a headless run.
            let loaded = catalog::load("three_rooms")?;
            let report = run::run_many(&loaded, &[], None, 0, 1, &sds::agents::factory()?)?;
            print!("{}", run::table(&report));
        }
        Some(Command::Run { scenario, episodes, seed, json, room, no_ghosts }) => {
            let loaded = catalog::load(&scenario)?;
            let room = if no_ghosts { None } else { room.or_else(|| loaded.scenario.ghosts.clone()) };
            let ghosts = load_ghosts(&store, room.as_deref())?;
            let factory = sds::agents::factory()?;
            let report = run::run_many(&loaded, &ghosts, room, seed, episodes, &factory)?;
            print!("{}", run::table(&report));
            if let Some(path) = json {
                let text = serde_json::to_string_pretty(&report)? + "\n";
                store::write_atomic(&path, text.as_bytes()).with_context(|| format!("writing {}", path.display()))?;
            }
        }
        Some(Command::Bench { seconds, json }) => {
            let rows = bench::run(seconds)?;
            print!("{}", bench::table(&rows));
            if let Some(path) = json {
                let text = serde_json::to_string_pretty(&rows)? + "\n";
                store::write_atomic(&path, text.as_bytes()).with_context(|| format!("writing {}", path.display()))?;
            }
        }
    }
    Ok(())
}
