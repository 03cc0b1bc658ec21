//! Headless tournaments (`sds tournament`): entrants × scenarios × seeded episodes, run in
//! parallel, resumable and shardable, reported with bootstrap intervals and paired tests.
//!
//! One file per step: [`config`] reads the tournament file, [`schedule`] lists episodes and seeds,
//! [`runner`] plays them, [`results`] persists them, [`stats`] and [`report`] summarise, [`plot`]
//! draws, [`merge`] joins shards. The formats are in `docs/TOURNAMENTS.md`.

pub mod config;
pub mod merge;
pub mod plot;
pub mod report;
pub mod results;
pub mod runner;
pub mod schedule;
pub mod stats;

use std::path::PathBuf;

use anyhow::Result;

pub use config::{Prepared, Tournament, TournamentError};
pub use runner::{RunOptions, RunReport, SyncFactory, run};
pub use schedule::Shard;

use crate::store::Store;

/// `sds tournament FILE.toml [--out DIR] [--jobs N] [--shard I/N] [--resume]`, or `sds tournament merge DIR...`.
#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    /// `merge`, instead of running a file.
    #[command(subcommand)]
    pub command: Option<Command>,
    /// The tournament file (TOML; see docs/TOURNAMENTS.md).
    #[arg(required = true)]
    pub file: Option<PathBuf>,
    /// Output directory (default: `tournament-<name>`, or `tournament-<name>-shard-I-of-N`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long, short)]
    pub jobs: Option<usize>,
    /// Run only shard I of N (0-based, e.g. 0/4), for job arrays; join the shards with `merge`.
    #[arg(long)]
    pub shard: Option<Shard>,
    /// Continue an interrupted run in --out, skipping the episodes it already finished.
    #[arg(long)]
    pub resume: bool,
    /// Stop after this many episodes, as if interrupted (resume later with --resume).
    #[arg(long)]
    pub limit: Option<usize>,
    /// No progress line or warnings on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Subcommands of `sds tournament`.
#[derive(Debug, clap::Subcommand)]
pub enum Command {
    /// Join shard directories (from one tournament file) into one results file and summary.
    Merge {
        /// Shard output directories.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Where the merged results and summary go.
        #[arg(long, default_value = "tournament-merged")]
        out: PathBuf,
    },
}

/// Runs `sds tournament`: `store` holds the rooms of ghosts, `factory` turns agent kinds into
/// controllers (the host's `Agents::controller` in the binary).
pub fn main(args: Args, store: &Store, factory: &SyncFactory<'_>) -> Result<()> {
    if let Some(Command::Merge { dirs, out }) = args.command {
        let m = merge::merge(&dirs, &out)?;
        print!("{}", report::table(&m.summary));
        println!(
            "merged {} episode(s) from {} director{} into {}{}",
            m.episodes,
            dirs.len(),
            if dirs.len() == 1 { "y" } else { "ies" },
            out.display(),
            if m.duplicates > 0 { format!(" ({} duplicate(s) counted once)", m.duplicates) } else { String::new() }
        );
        return Ok(());
    }
    let Some(file) = args.file else { anyhow::bail!("give a tournament file, or `merge DIR...`") };
    let prep = config::load(&file)?;
    let shard = args.shard.unwrap_or(Shard::ALL);
    let out = args.out.unwrap_or_else(|| {
        let name = config::slug(&prep.plan.name);
        if shard == Shard::ALL {
            PathBuf::from(format!("tournament-{name}"))
        } else {
            PathBuf::from(format!("tournament-{name}-shard-{}-of-{}", shard.index, shard.count))
        }
    });
    let jobs = args.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())).max(1);
    let opts =
        RunOptions { out: out.clone(), jobs, shard, resume: args.resume, limit: args.limit, progress: !args.quiet };
    let r = run(&prep, store, factory, &opts)?;
    print!("{}", report::table(&r.summary));
    println!(
        "ran {} episode(s) on {jobs} thread(s), {} already done{}; results, summary.json, summary.csv, plots/ and replays/ in {}",
        r.ran,
        r.skipped,
        if r.missing > 0 { format!(", {} left (rerun with --resume)", r.missing) } else { String::new() },
        out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;
    use std::path::Path;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    #[test]
    fn the_command_line_parses() {
        let a = Cli::try_parse_from(["t", "x.toml", "--jobs", "2", "--shard", "1/3", "--resume"]).unwrap().args;
        assert_eq!(a.file, Some(PathBuf::from("x.toml")));
        assert_eq!((a.jobs, a.shard, a.resume), (Some(2), Some(Shard { index: 1, count: 3 }), true));
        let a = Cli::try_parse_from(["t", "merge", "a", "b", "--out", "m"]).unwrap().args;
        assert!(matches!(a.command, Some(Command::Merge { dirs, out }) if dirs.len() == 2 && out == Path::new("m")));
        assert!(Cli::try_parse_from(["t"]).is_err(), "a file or merge is required");
        assert!(Cli::try_parse_from(["t", "x.toml", "--shard", "3/3"]).is_err());
    }
}
