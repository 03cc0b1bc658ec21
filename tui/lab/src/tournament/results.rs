//! `results.jsonl`: one line per finished episode, appended and flushed as it ends, and read back
//! for `--resume` and `merge`; plus the `tournament.json` manifest and per-episode replays.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use sds_core::agent::{FaultKind, Outcome};
use sds_core::goal::GoalKind;
use sds_core::metrics::AgentMetrics;
use serde::{Deserialize, Serialize};

use super::config::{Entrant, Tournament};
use super::schedule::Shard;

/// `format` of every results line.
pub const LINE_FORMAT: &str = "sds-tournament-episode";
/// `format` of `tournament.json`.
pub const MANIFEST_FORMAT: &str = "sds-tournament";
/// Version of both.
pub const VERSION: u32 = 1;

/// Errors reading or writing tournament output.
#[derive(Debug, thiserror::Error)]
pub enum ResultsError {
    /// A file that is not a regular file, too large, or not text.
    #[error(transparent)]
    File(#[from] sds_run::bounded::ReadError),
    /// A file-system operation failed.
    #[error("{path}: {source}")]
    Io {
        /// The path involved.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A line that is not a results line (not merely the truncated last one).
    #[error("{path}:{line}: {message}")]
    BadLine {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A manifest that is not one, or of another version.
    #[error("{path}: {message}")]
    BadManifest {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> ResultsError + '_ {
    move |source| ResultsError::Io { path: path.to_path_buf(), source }
}

/// Contact onsets by what was touched.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Contacts {
    /// Walls.
    pub wall: u32,
    /// Live agents.
    pub agent: u32,
    /// Ghosts.
    pub ghost: u32,
}

/// Francis et al.'s social-navigation metrics of one run; absent from lines written before them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SocialMetrics {
    /// Contact onsets where the entrant closed in (at fault).
    pub at_fault: u32,
    /// Contact onsets where the other closed in.
    pub other_closed_in: u32,
    /// Contact onsets while the entrant stood still.
    pub standing: u32,
    /// Contacts nobody closed in on: one of the two appeared on the other (absent from lines
    /// written before it, where such a contact counted as `standing`).
    #[serde(default)]
    pub at_spawn: u32,
    /// Smallest time to collision, seconds.
    pub min_ttc: Option<f64>,
    /// Share of running time with nobody inside personal space.
    pub personal_space_compliance: f64,
    /// Degrees of needless turning per 100 px.
    pub path_irregularity: f64,
    /// Mean jerk, px/s³.
    pub mean_jerk: Option<f64>,
}

impl SocialMetrics {
    /// Contact onsets that somebody's move began (all but `at_spawn`).
    pub fn started(&self) -> u32 {
        self.at_fault + self.other_closed_in + self.standing
    }
}

/// A fault as recorded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fault {
    /// Category.
    pub kind: FaultKind,
    /// Tick.
    pub tick: u64,
    /// Reason.
    pub message: String,
}

/// One entrant's result in one episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EntrantResult {
    /// Entrant label.
    pub entrant: String,
    /// Agent kind.
    pub kind: String,
    /// Scenario agent whose slot it took.
    pub slot: String,
    /// Goal pursued.
    pub goal: GoalKind,
    /// How its run ended.
    pub outcome: Outcome,
    /// Seconds to the goal, on success.
    pub time_to_goal: Option<f64>,
    /// Seconds run.
    pub time: f64,
    /// Pixels travelled.
    pub path_length: f64,
    /// Contact onsets.
    pub collisions: Contacts,
    /// Closest centre distance to anyone, pixels.
    pub min_distance: Option<f64>,
    /// Seconds with someone inside personal space.
    pub personal_space_time: f64,
    /// Contact blame and the other social metrics.
    #[serde(default)]
    pub social: Option<SocialMetrics>,
    /// WASM fuel used over the run; `None` when unmetered (native controllers).
    pub fuel: Option<u64>,
    /// The fault, if any.
    pub fault: Option<Fault>,
    /// Replay file, relative to the output directory.
    pub replay: Option<String>,
}

impl EntrantResult {
    /// Builds a row from core metrics; the kind is the entrant's as written in the file.
    pub fn new(entrant: &Entrant, slot: &str, m: &AgentMetrics, fuel: Option<u64>, replay: Option<String>) -> Self {
        EntrantResult {
            entrant: entrant.label.clone(),
            kind: entrant.kind.clone(),
            slot: slot.to_string(),
            goal: m.goal,
            outcome: m.outcome,
            time_to_goal: m.time_to_goal,
            time: m.time,
            path_length: m.path_length,
            collisions: Contacts { wall: m.collisions.wall, agent: m.collisions.agent, ghost: m.collisions.ghost },
            min_distance: m.min_distance,
            personal_space_time: m.personal_space_time,
            social: Some(SocialMetrics {
                at_fault: m.contact_blame.agent,
                other_closed_in: m.contact_blame.other,
                standing: m.contact_blame.standing,
                at_spawn: m.contact_blame.at_spawn,
                min_ttc: m.min_ttc,
                personal_space_compliance: m.personal_space_compliance,
                path_irregularity: m.path_irregularity,
                mean_jerk: m.mean_jerk,
            }),
            fuel,
            fault: m.fault.as_ref().map(|f| Fault { kind: f.kind, tick: f.tick, message: f.message.clone() }),
            replay,
        }
    }
}

/// One line of `results.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeLine {
    /// [`LINE_FORMAT`].
    pub format: String,
    /// [`VERSION`].
    pub version: u32,
    /// Unit id (`scenario/entrant/index` or `scenario/*/index`).
    pub id: String,
    /// Scenario label.
    pub scenario: String,
    /// Episode index.
    pub episode: u64,
    /// Episode seed.
    pub seed: u64,
    /// Ghost room replayed.
    pub ghost_room: Option<String>,
    /// Number of ghosts.
    pub ghosts: usize,
    /// Ticks simulated.
    pub ticks: u64,
    /// Set when the scenario could not be spawned with this seed; the episode counts for no one.
    pub spawn_error: Option<String>,
    /// The entrants' results.
    pub entrants: Vec<EntrantResult>,
}

/// Digest of a room of ghosts, so shards run against different rooms refuse to merge.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GhostInfo {
    /// Scenario label.
    pub scenario: String,
    /// Room name.
    pub room: Option<String>,
    /// Recordings replayed.
    pub count: usize,
    /// FNV-1a of the recordings' JSON, in hex.
    pub digest: String,
}

/// `tournament.json`: what a directory holds, checked on `--resume` and by `merge`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// [`MANIFEST_FORMAT`].
    pub format: String,
    /// [`VERSION`].
    pub version: u32,
    /// The tournament.
    pub plan: Tournament,
    /// Ghost rooms used.
    pub ghosts: Vec<GhostInfo>,
    /// Which shard this directory holds (`None` after a merge).
    pub shard: Option<Shard>,
}

impl Manifest {
    /// Reads `dir/tournament.json`, if present.
    pub fn read(dir: &Path) -> Result<Option<Manifest>, ResultsError> {
        let path = dir.join("tournament.json");
        if !path.exists() {
            return Ok(None);
        }
        let text = sds_run::bounded::read_text(&path, sds_run::bounded::Kind::Output)?;
        let bad = |message: String| ResultsError::BadManifest { path: path.clone(), message };
        let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
        if v.get("format").and_then(|f| f.as_str()) != Some(MANIFEST_FORMAT) {
            return Err(bad("not a tournament manifest".into()));
        }
        if v.get("version").and_then(|f| f.as_u64()) != Some(u64::from(VERSION)) {
            return Err(bad(format!("manifest version is not {VERSION}")));
        }
        serde_json::from_value(v).map(Some).map_err(|e| bad(e.to_string()))
    }

    /// Writes `dir/tournament.json` atomically.
    pub fn write(&self, dir: &Path) -> crate::error::Result<()> {
        let text = serde_json::to_string_pretty(self)? + "\n";
        sds_run::store::write_atomic(&dir.join("tournament.json"), text.as_bytes())?;
        Ok(())
    }
}

/// What reading `results.jsonl` found.
#[derive(Debug, Default)]
pub struct ReadResults {
    /// Complete lines, in file order.
    pub lines: Vec<EpisodeLine>,
    /// Byte length of the complete lines: where appending resumes.
    pub good_len: u64,
    /// True when a partial last line (an interrupted write) was dropped.
    pub truncated: bool,
}

/// Reads `results.jsonl`; a missing file is empty, a partial last line is dropped, any other bad
/// line is an error naming it.
pub fn read(path: &Path) -> Result<ReadResults, ResultsError> {
    if !path.exists() {
        return Ok(ReadResults::default());
    }
    let text = sds_run::bounded::read_text(path, sds_run::bounded::Kind::Output)?;
    let mut out = ReadResults::default();
    let mut offset = 0usize;
    for (k, chunk) in text.split_inclusive('\n').enumerate() {
        let Some(body) = chunk.strip_suffix('\n') else {
            // No newline: the process died while writing this line. The episode reruns.
            out.truncated = true;
            break;
        };
        offset += chunk.len();
        if body.trim().is_empty() {
            continue;
        }
        let bad = |message: String| ResultsError::BadLine { path: path.to_path_buf(), line: k + 1, message };
        let line: EpisodeLine = serde_json::from_str(body).map_err(|e| bad(e.to_string()))?;
        if line.format != LINE_FORMAT || line.version != VERSION {
            return Err(bad(format!("not a `{LINE_FORMAT}` version {VERSION} line")));
        }
        out.lines.push(line);
    }
    out.good_len = offset as u64;
    Ok(out)
}

/// Appends results lines, one write and flush per line.
#[derive(Debug)]
pub struct Appender {
    file: File,
    path: PathBuf,
}

impl Appender {
    /// Opens `path` for appending, first cutting off anything past `good_len` (a partial line).
    pub fn open(path: &Path, good_len: u64) -> Result<Self, ResultsError> {
        let file = OpenOptions::new().create(true).append(true).open(path).map_err(io(path))?;
        if file.metadata().map_err(io(path))?.len() > good_len {
            file.set_len(good_len).map_err(io(path))?;
        }
        Ok(Self { file, path: path.to_path_buf() })
    }

    /// Appends one line and flushes it to the operating system.
    pub fn push(&mut self, line: &EpisodeLine) -> Result<(), ResultsError> {
        let mut text = serde_json::to_string(line)
            .map_err(|e| ResultsError::Io { path: self.path.clone(), source: std::io::Error::other(e) })?;
        text.push('\n');
        // One write per line: a kill leaves at most one partial line, which `read` drops.
        self.file.write_all(text.as_bytes()).map_err(io(&self.path))?;
        self.file.flush().map_err(io(&self.path))
    }

    /// Syncs the file to disk.
    pub fn sync(&self) -> Result<(), ResultsError> {
        self.file.sync_all().map_err(io(&self.path))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;

    fn line(id: &str) -> EpisodeLine {
        EpisodeLine {
            format: LINE_FORMAT.into(),
            version: VERSION,
            id: id.into(),
            scenario: "s".into(),
            episode: 0,
            seed: 1,
            ghost_room: None,
            ghosts: 0,
            ticks: 10,
            spawn_error: None,
            entrants: vec![EntrantResult {
                entrant: "e".into(),
                kind: "k".into(),
                slot: "a".into(),
                goal: GoalKind::Isolate,
                outcome: Outcome::Success,
                time_to_goal: Some(0.1 + 0.2),
                time: 1.0 / 3.0,
                path_length: 12.5,
                collisions: Contacts::default(),
                min_distance: None,
                personal_space_time: 0.0,
                social: None,
                fuel: Some(3),
                fault: None,
                replay: None,
            }],
        }
    }

    #[test]
    fn lines_round_trip_and_a_partial_last_line_is_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("results.jsonl");
        let mut a = Appender::open(&path, 0).unwrap();
        a.push(&line("x")).unwrap();
        a.push(&line("y")).unwrap();
        let full = fs::read_to_string(&path).unwrap();
        fs::write(&path, &full[..full.len() - 7]).unwrap();
        let r = read(&path).unwrap();
        assert_eq!(r.lines, vec![line("x")]);
        assert!(r.truncated);
        let mut a = Appender::open(&path, r.good_len).unwrap();
        a.push(&line("y")).unwrap();
        assert_eq!(fs::read_to_string(&path).unwrap(), full);
    }

    #[test]
    fn a_bad_line_in_the_middle_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("results.jsonl");
        let good = serde_json::to_string(&line("x")).unwrap();
        fs::write(&path, format!("{good}\n{{\"nope\":1}}\n{good}\n")).unwrap();
        let e = read(&path).unwrap_err().to_string();
        assert!(e.starts_with(&format!("{}:2: ", path.display())), "{e}");
    }
}
