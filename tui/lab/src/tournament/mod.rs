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

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

pub use config::{Prepared, Tournament, TournamentError};
pub use runner::{RunOptions, RunReport, SyncFactory, run};
pub use schedule::Shard;

use sds_run::store::Store;

/// `sds tournament FILE.toml [--out DIR] [--jobs N] [--shard I/N] [--resume]`, or `sds tournament merge DIR...`.
#[derive(Debug)]
pub struct Args {
    /// The tournament file (TOML; see docs/TOURNAMENTS.md).
    pub file: Option<PathBuf>,
    /// Output directory (default: `tournament-<name>`, or `tournament-<name>-shard-I-of-N`).
    pub out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    pub jobs: Option<usize>,
    /// Run only shard I of N (0-based, e.g. 0/4), for job arrays; join the shards with `merge`.
    pub shard: Option<Shard>,
    /// Continue an interrupted run in --out, skipping the episodes it already finished.
    pub resume: bool,
    /// Stop after this many episodes, as if interrupted (resume later with --resume).
    pub limit: Option<usize>,
    /// No progress line or warnings on stderr.
    pub quiet: bool,
}

/// Runs `sds tournament merge`: joins shard directories into `out`.
pub fn merge_main(dirs: &[PathBuf], out: &Path) -> Result<()> {
    let m = merge::merge(dirs, out)?;
    print!("{}", report::table(&m.summary));
    println!(
        "merged {} episode(s) from {} director{} into {}{}",
        m.episodes,
        dirs.len(),
        if dirs.len() == 1 { "y" } else { "ies" },
        out.display(),
        if m.duplicates > 0 { format!(" ({} duplicate(s) counted once)", m.duplicates) } else { String::new() }
    );
    Ok(())
}

/// Runs `sds tournament`: `store` holds the rooms of ghosts, `factory` turns agent kinds into
/// controllers (the host's `Agents::controller` in the binary).
pub fn main(args: Args, store: &Store, factory: &SyncFactory<'_>) -> Result<()> {
    let Some(file) = args.file else { sds_run::bail!("give a tournament file, or `merge DIR...`") };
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
