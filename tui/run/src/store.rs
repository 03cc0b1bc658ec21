//! Rooms on disk: the data directory layout, atomic writes, and loading that survives damaged files.
//!
//! Layout: `<data>/rooms/<room>/<seq>-<agent>.json`, one recording per finished run, replayed in
//! sequence order. A write goes to a temporary file in the same directory and is renamed into
//! place, so a crash never leaves half a recording under a `.json` name.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use sds_core::recording::{Recording, RecordingError};

/// Errors of the room store.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// A file-system operation failed.
    #[error("{path}: {source}")]
    Io {
        /// The path involved.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A room name that would escape the rooms directory.
    #[error("room name `{0}` is not allowed: use letters, digits, '-', '_' and '.'")]
    BadRoomName(String),
    /// A recording that a reader would refuse; it is never written.
    #[error("refusing to save a recording that could not be read back: frame {frame}: {message}")]
    Invalid {
        /// The first bad frame (0 for the header's numbers).
        frame: usize,
        /// What is wrong.
        message: String,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> StoreError + '_ {
    move |source| StoreError::Io { path: path.to_path_buf(), source }
}

/// The platform's data directory for sds (XDG on Linux), unless overridden.
pub fn default_data_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("XDG_DATA_HOME").filter(|d| !d.is_empty()) {
        return PathBuf::from(d).join("sds");
    }
    dirs::data_dir().map_or_else(|| PathBuf::from(".sds"), |d| d.join("sds"))
}

/// A recording that could not be read, with the reason.
#[derive(Debug)]
pub struct Skipped {
    /// The file.
    pub path: PathBuf,
    /// Why it was skipped.
    pub reason: String,
}

/// A room loaded from disk.
#[derive(Debug, Default)]
pub struct LoadedRoom {
    /// Recordings in play order.
    pub recordings: Vec<Arc<Recording>>,
    /// Files that were skipped; the caller warns about each.
    pub skipped: Vec<Skipped>,
}

/// The room store rooted at a data directory.
#[derive(Debug, Clone)]
pub struct Store {
    root: PathBuf,
}

fn valid_room_name(name: &str) -> bool {
    !name.is_empty()
        && name != "."
        && name != ".."
        && name.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
}

impl Store {
    /// A store at `root` (created lazily on first write).
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Self { root: root.into() }
    }

    /// The data directory.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Directory of a room.
    pub fn room_dir(&self, room: &str) -> Result<PathBuf, StoreError> {
        if !valid_room_name(room) {
            return Err(StoreError::BadRoomName(room.to_string()));
        }
        Ok(self.root.join("rooms").join(room))
    }

    /// Names of the rooms that exist, sorted.
    pub fn rooms(&self) -> Result<Vec<String>, StoreError> {
        let dir = self.root.join("rooms");
        if !dir.exists() {
            return Ok(Vec::new());
        }
        let mut names: Vec<String> = fs::read_dir(&dir)
            .map_err(io(&dir))?
            .filter_map(|e| e.ok())
            .filter(|e| e.path().is_dir())
            .filter_map(|e| e.file_name().into_string().ok())
            .collect();
        names.sort();
        Ok(names)
    }

    /// The recording files of a room in play order.
    pub fn recording_files(&self, room: &str) -> Result<Vec<PathBuf>, StoreError> {
        let dir = self.room_dir(room)?;
        if !dir.exists() {
            return Ok(Vec::new());
        }
        let mut files: Vec<PathBuf> = fs::read_dir(&dir)
            .map_err(io(&dir))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "json"))
            .collect();
        // Names start with a zero-padded sequence number, so name order is play order.
        files.sort();
        Ok(files)
    }

    /// Loads every readable recording of a room; damaged files are skipped and listed.
    pub fn load_room(&self, room: &str) -> Result<LoadedRoom, StoreError> {
        let mut out = LoadedRoom::default();
        for path in self.recording_files(room)? {
            match read_recording(&path) {
                Ok(r) => out.recordings.push(Arc::new(r)),
                Err(e) => out.skipped.push(Skipped { path, reason: e.to_string() }),
            }
        }
        Ok(out)
    }

    /// The ghosts of `room` (none without a room), warning on stderr about each damaged file.
    pub fn load_ghosts(&self, room: Option<&str>) -> Result<Vec<Arc<Recording>>, StoreError> {
        let Some(room) = room else { return Ok(Vec::new()) };
        let loaded = self.load_room(room)?;
        for s in &loaded.skipped {
            eprintln!("warning: skipping damaged recording {}: {}", s.path.display(), s.reason);
        }
        Ok(loaded.recordings)
    }

    /// `sds rooms list`: one line per room with its playable runs (every file is read and checked
    /// as a replay would, so damaged ones are not counted), warning on stderr about the others.
    pub fn list_rooms(&self) -> Result<String, StoreError> {
        let mut out = String::new();
        for room in self.rooms()? {
            let loaded = self.load_room(&room)?;
            let skipped =
                if loaded.skipped.is_empty() { String::new() } else { format!("  ({} skipped)", loaded.skipped.len()) };
            out.push_str(&format!("{room:<24} {:>5} runs{skipped}\n", loaded.recordings.len()));
            for s in &loaded.skipped {
                eprintln!("warning: room {room}: skipping {}", s.reason);
            }
        }
        Ok(out)
    }

    /// Appends a recording to a room atomically and returns its path; a recording that a reader
    /// would refuse is not written.
    pub fn save(&self, room: &str, rec: &Recording) -> Result<PathBuf, StoreError> {
        rec.check().map_err(|(frame, message)| StoreError::Invalid { frame, message })?;
        let dir = self.room_dir(room)?;
        fs::create_dir_all(&dir).map_err(io(&dir))?;
        let next = self
            .recording_files(room)?
            .iter()
            .filter_map(|p| p.file_name()?.to_str()?.split('-').next()?.parse::<u64>().ok())
            .max()
            .map_or(1, |n| n + 1);
        let agent: String =
            rec.agent.name.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).take(32).collect();
        let path = dir.join(format!("{next:06}-{agent}.json"));
        write_atomic(&path, rec.to_json().as_bytes())?;
        Ok(path)
    }
}

/// Reads and validates one recording file (a regular file within the recording size limit).
pub fn read_recording(path: &Path) -> Result<Recording, ReadError> {
    let text = crate::bounded::read_text(path, crate::bounded::Kind::Recording)?;
    Ok(Recording::from_json(&text, &path.display().to_string())?)
}

/// Why a recording file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be read (not a regular file, too large, not text, or IO).
    #[error(transparent)]
    File(#[from] crate::bounded::ReadError),
    /// The file is not a valid recording.
    #[error(transparent)]
    Format(#[from] RecordingError),
}

/// Writes `bytes` to `path` through a temporary file and a rename, syncing before the rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), StoreError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        fs::rename(&tmp, path)?;
        // Persist the rename itself; not every platform can open a directory, hence `ok()`.
        if let Ok(d) = fs::File::open(dir) {
            d.sync_all().ok();
        }
        Ok(())
    })();
    result.map_err(|source: std::io::Error| {
        fs::remove_file(&tmp).ok();
        StoreError::Io { path: path.to_path_buf(), source }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use sds_core::episode::{Episode, run_episode};
    use sds_core::testing::Seek;

    fn recordings() -> Vec<Recording> {
        let s = crate::catalog::load("mixed_rooms").unwrap().scenario;
        let mut c: Vec<Box<dyn sds_core::agent::Controller>> =
            s.agents.iter().map(|_| Box::new(Seek) as Box<dyn sds_core::agent::Controller>).collect();
        run_episode(Episode::new(&s, &[], 1).unwrap(), &mut c).recordings
    }

    #[test]
    fn saved_runs_load_back_in_order() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::new(dir.path());
        let recs = recordings();
        for r in &recs {
            store.save("lobby", r).unwrap();
        }
        let room = store.load_room("lobby").unwrap();
        assert!(room.skipped.is_empty());
        let back: Vec<Recording> = room.recordings.iter().map(|r| (**r).clone()).collect();
        assert_eq!(back, recs);
        assert_eq!(store.rooms().unwrap(), vec!["lobby".to_string()]);
        let leftovers: Vec<_> = fs::read_dir(store.room_dir("lobby").unwrap())
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
            .collect();
        assert!(leftovers.is_empty(), "temporary files left behind");
    }

    #[test]
    fn damaged_recordings_are_skipped_with_their_name() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::new(dir.path());
        let recs = recordings();
        store.save("lobby", &recs[0]).unwrap();
        let bad = store.save("lobby", &recs[1]).unwrap();
        store.save("lobby", &recs[2]).unwrap();
        // A crash mid-write of an old version, a truncated file and a stray temp file.
        let text = fs::read_to_string(&bad).unwrap();
        fs::write(&bad, &text[..text.len() / 2]).unwrap();
        fs::write(store.room_dir("lobby").unwrap().join(".000004-x.json.tmp-1"), "{").unwrap();
        let room = store.load_room("lobby").unwrap();
        assert_eq!(room.recordings.len(), 2);
        assert_eq!(room.skipped.len(), 1);
        assert_eq!(room.skipped[0].path, bad);
        assert!(room.skipped[0].reason.contains(&bad.display().to_string()), "{}", room.skipped[0].reason);
    }

    #[test]
    fn fifos_devices_directories_and_absurd_numbers_are_skipped_by_name() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::new(dir.path());
        let recs = recordings();
        store.save("lobby", &recs[0]).unwrap();
        let room = store.room_dir("lobby").unwrap();
        let fifo = room.join("000002-fifo.json");
        assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success(), "mkfifo is needed");
        std::os::unix::fs::symlink("/dev/zero", room.join("000003-zero.json")).unwrap();
        fs::create_dir(room.join("000004-dir.json")).unwrap();
        let mut huge = recs[1].clone();
        huge.agent.radius = 1e308;
        fs::write(room.join("000005-huge.json"), huge.to_json()).unwrap();
        let mut wrap = recs[1].clone();
        wrap.start_tick = u64::MAX;
        fs::write(room.join("000006-wrap.json"), wrap.to_json()).unwrap();
        let loaded = store.load_room("lobby").unwrap();
        assert_eq!(loaded.recordings.len(), 1);
        let names: Vec<String> =
            loaded.skipped.iter().map(|s| s.path.file_name().unwrap().to_string_lossy().into_owned()).collect();
        assert_eq!(
            names,
            ["000002-fifo.json", "000003-zero.json", "000004-dir.json", "000005-huge.json", "000006-wrap.json"]
        );
        // The writer refuses what the reader would refuse.
        assert!(matches!(store.save("lobby", &huge), Err(StoreError::Invalid { .. })));
    }

    #[test]
    fn room_names_cannot_escape_the_data_directory() {
        let store = Store::new("/tmp/x");
        for bad in ["../etc", "a/b", "", "..", "a b"] {
            assert!(store.room_dir(bad).is_err(), "{bad:?}");
        }
        assert!(store.room_dir("three_rooms").is_ok());
    }
}
