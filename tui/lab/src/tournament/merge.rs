//! `sds tournament merge DIR...`: joins shard directories, run on any number of machines, into one
//! directory with one `results.jsonl` and one summary.
//!
//! Shards must come from the same tournament file and the same rooms of ghosts; their manifests
//! say so, and anything else is refused rather than averaged.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use crate::error::{Context, Error, Result};
use sds_run::bail;

use super::report::{self, Summary, in_schedule_order};
use super::results::{self, EpisodeLine, Manifest};
use sds_run::store::write_atomic;

/// What a merge produced.
#[derive(Debug)]
pub struct Merged {
    /// Episodes with a result.
    pub episodes: usize,
    /// Episodes found in more than one directory (identical, counted once).
    pub duplicates: usize,
    /// The summary written to the output directory.
    pub summary: Summary,
}

fn without_replays(l: &EpisodeLine) -> EpisodeLine {
    let mut l = l.clone();
    for e in &mut l.entrants {
        e.replay = None;
    }
    l
}

/// Merges shard directories `dirs` into `out`.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Merged> {
    if dirs.is_empty() {
        bail!("merge: give at least one tournament directory");
    }
    let out_abs = fs::canonicalize(out).ok();
    let mut first: Option<(PathBuf, Manifest)> = None;
    let mut lines: BTreeMap<String, (PathBuf, EpisodeLine)> = BTreeMap::new();
    let mut duplicates = 0;
    for dir in dirs {
        let abs = fs::canonicalize(dir).with_context(|| format!("merge: {}", dir.display()))?;
        if out_abs.as_ref() == Some(&abs) {
            bail!("merge: the output directory {} is also an input; choose another --out", out.display());
        }
        let m = Manifest::read(dir)?
            .with_context(|| format!("merge: {} has no tournament.json: not a tournament directory", dir.display()))?;
        match &first {
            None => first = Some((dir.clone(), m.clone())),
            Some((d0, m0)) => {
                if m.plan != m0.plan {
                    bail!("merge: {} and {} hold different tournaments", d0.display(), dir.display());
                }
                if m.ghosts != m0.ghosts {
                    bail!(
                        "merge: {} and {} ran with different rooms of ghosts (see `ghosts` in their tournament.json)",
                        d0.display(),
                        dir.display()
                    );
                }
            }
        }
        let read = results::read(&dir.join("results.jsonl"))?;
        if read.truncated {
            eprintln!(
                "warning: {}: the last line of results.jsonl is partial and is left out; rerun that shard with --resume",
                dir.display()
            );
        }
        for mut line in read.lines {
            // Replays stay where the shard wrote them; point at them from the merged directory.
            for e in &mut line.entrants {
                if let Some(r) = &e.replay {
                    e.replay = Some(abs.join(r).display().to_string());
                }
            }
            match lines.get(&line.id) {
                Some((d, other)) => {
                    if without_replays(other) != without_replays(&line) {
                        bail!(
                            "merge: episode `{}` has different results in {} and {}",
                            line.id,
                            d.display(),
                            dir.display()
                        );
                    }
                    duplicates += 1;
                }
                None => {
                    lines.insert(line.id.clone(), (dir.clone(), line));
                }
            }
        }
    }
    let Some((_, manifest)) = first else { bail!("merge: no directories") };
    let all: Vec<EpisodeLine> = lines.into_values().map(|(_, l)| l).collect();
    let ordered = in_schedule_order(&manifest.plan, &all)?;
    fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut text = String::new();
    for l in &ordered {
        text.push_str(&serde_json::to_string(l)?);
        text.push('\n');
    }
    write_atomic(&out.join("results.jsonl"), text.as_bytes())
        .with_context(|| format!("writing {}/results.jsonl", out.display()))?;
    Manifest { shard: None, ..manifest.clone() }.write(out)?;
    let summary = report::summarize(&manifest.plan, &all)?;
    report::write(out, &summary)?;
    for dir in dirs {
        let plots = dir.join("plots");
        let Ok(entries) = fs::read_dir(&plots) else { continue };
        for entry in entries.filter_map(|e| e.ok()) {
            let name = entry.file_name();
            if name.to_string_lossy().starts_with("trajectory-") {
                fs::copy(entry.path(), out.join("plots").join(&name))
                    .with_context(|| format!("copying {}", entry.path().display()))?;
            }
        }
    }
    Ok(Merged { episodes: ordered.len(), duplicates, summary })
}
