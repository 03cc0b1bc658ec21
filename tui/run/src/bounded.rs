//! Bounded reads: every file sds reads is opened as a regular file and read up to a stated size.
//!
//! A FIFO would block a read for ever, a device such as `/dev/zero` never ends, and a symlink
//! may point at either; so the target of every path is checked to be a regular file, and the
//! read stops one byte past the limit. The limits are documented in `docs/FORMATS.md`; the
//! environment variable `SDS_MAX_READ_MIB` replaces all of them for users who need more.

use std::fs::{self, File, OpenOptions};
use std::io::Read;
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
use std::path::{Path, PathBuf};

/// What a file is read as, which decides its size limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Scenario, map and tournament TOML files.
    Config,
    /// One recording in a room.
    Recording,
    /// An ETH/UCY scene file.
    Scene,
    /// Agent components (`.wasm`) and assets such as weights.
    Asset,
    /// Host keys and `authorized_keys`.
    Key,
    /// Files sds itself writes and reads back (tournament results, checkpoints, models).
    Output,
    /// Agent logs read back by `sds replay` (`sds run --log` files, tournament episode logs).
    Log,
}

impl Kind {
    /// The default limit in bytes.
    pub fn default_limit(self) -> u64 {
        const MIB: u64 = 1 << 20;
        match self {
            Kind::Config => 4 * MIB,
            Kind::Recording => 64 * MIB,
            Kind::Scene => 64 * MIB,
            Kind::Asset => 256 * MIB,
            Kind::Key => MIB,
            Kind::Output => 512 * MIB,
            Kind::Log => 64 * MIB,
        }
    }

    /// The limit in force: `SDS_MAX_READ_MIB` when set to a positive number, else the default.
    pub fn limit(self) -> u64 {
        std::env::var("SDS_MAX_READ_MIB")
            .ok()
            .and_then(|v| v.trim().parse::<u64>().ok())
            .filter(|&m| m > 0)
            .map_or_else(|| self.default_limit(), |m| m.saturating_mul(1 << 20))
    }
}

/// Why a file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The path does not lead to a regular file.
    #[error("{path}: not a regular file (it is {what}); sds reads only regular files")]
    NotRegular {
        /// The path as given.
        path: PathBuf,
        /// What it is instead.
        what: &'static str,
    },
    /// The file is larger than the limit.
    #[error("{path}: larger than the {limit} byte limit for this kind of file (set SDS_MAX_READ_MIB to raise it)")]
    TooLarge {
        /// The path as given.
        path: PathBuf,
        /// The limit in bytes.
        limit: u64,
    },
    /// The file is not UTF-8 text.
    #[error("{path}: not UTF-8 text")]
    NotText {
        /// The path as given.
        path: PathBuf,
    },
    /// The operating system refused.
    #[error("{path}: {source}")]
    Io {
        /// The path as given.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

impl ReadError {
    /// True when the file does not exist (callers with fallbacks test this).
    pub fn is_not_found(&self) -> bool {
        matches!(self, ReadError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound)
    }
}

fn describe(t: fs::FileType) -> &'static str {
    if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a file"
    }
}

/// True when `path` (after following symlinks) is a regular file; what `rooms list` counts.
pub fn is_regular_file(path: &Path) -> bool {
    fs::metadata(path).is_ok_and(|m| m.is_file())
}

/// Opens `path` for reading if it resolves to a regular file.
pub fn open(path: &Path) -> Result<File, ReadError> {
    let io = |source| ReadError::Io { path: path.to_path_buf(), source };
    // Checked before opening, because opening a FIFO for reading blocks until a writer appears.
    let meta = fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        return Err(ReadError::NotRegular { path: path.to_path_buf(), what: describe(meta.file_type()) });
    }
    // O_NONBLOCK covers a swap between the check and the open; it does not affect regular files.
    let file = OpenOptions::new().read(true).custom_flags(libc::O_NONBLOCK).open(path).map_err(io)?;
    let meta = file.metadata().map_err(io)?;
    if !meta.is_file() {
        return Err(ReadError::NotRegular { path: path.to_path_buf(), what: describe(meta.file_type()) });
    }
    Ok(file)
}

/// Reads a regular file of at most `kind`'s limit.
pub fn read(path: &Path, kind: Kind) -> Result<Vec<u8>, ReadError> {
    let limit = kind.limit();
    let file = open(path)?;
    let io = |source| ReadError::Io { path: path.to_path_buf(), source };
    let len = file.metadata().map_err(io)?.len();
    if len > limit {
        return Err(ReadError::TooLarge { path: path.to_path_buf(), limit });
    }
    // The file may grow after the check: read one byte past the limit to notice.
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(limit + 1).read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 > limit {
        return Err(ReadError::TooLarge { path: path.to_path_buf(), limit });
    }
    Ok(bytes)
}

/// Reads a regular UTF-8 text file of at most `kind`'s limit.
pub fn read_text(path: &Path, kind: Kind) -> Result<String, ReadError> {
    String::from_utf8(read(path, kind)?).map_err(|_| ReadError::NotText { path: path.to_path_buf() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_fifos_and_directories_are_refused_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("fifo");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status().unwrap();
        assert!(made.success(), "mkfifo is needed for this test");
        let link = dir.path().join("zero.json");
        std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
        for (path, what) in
            [(&fifo, "a FIFO"), (&link, "a character device"), (&dir.path().to_path_buf(), "a directory")]
        {
            match read(path, Kind::Recording) {
                Err(ReadError::NotRegular { what: w, .. }) => assert_eq!(w, what),
                other => panic!("{}: {other:?}", path.display()),
            }
        }
    }

    #[test]
    fn a_file_over_the_limit_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let big = dir.path().join("big");
        fs::write(&big, vec![b'x'; (Kind::Key.default_limit() + 1) as usize]).unwrap();
        assert!(matches!(read(&big, Kind::Key), Err(ReadError::TooLarge { .. })));
        fs::write(&big, b"ok").unwrap();
        assert_eq!(read_text(&big, Kind::Key).unwrap(), "ok");
        fs::write(&big, [0xff, 0xfe]).unwrap();
        assert!(matches!(read_text(&big, Kind::Key), Err(ReadError::NotText { .. })));
    }
}
