//! Keys of the SSH server: the Ed25519 host key kept on disk, and the authorized client keys.
//!
//! The host key is generated on first start and written with owner-only permissions (0600 on
//! Unix) through a temporary file and a rename, so a crash never leaves half a key; later starts
//! read it back, so clients never see the server's key change.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use russh::keys::ssh_key::LineEnding;
use russh::keys::{Algorithm, HashAlg, PrivateKey, PublicKey};

/// Errors reading or creating keys.
#[derive(Debug, thiserror::Error)]
pub enum KeyError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A key file is not a valid OpenSSH key.
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// An authorized-keys file admits nobody.
    #[error("{0}: no keys found (one OpenSSH public key per line, as in ~/.ssh/authorized_keys)")]
    Empty(PathBuf),
}

/// The host key's file name inside the data directory.
pub const HOST_KEY_FILE: &str = "ssh_host_ed25519_key";

/// Reads the host key at `path`, or generates an Ed25519 key and saves it there first.
///
/// Returns the key and whether it was generated.
pub fn load_or_create_host_key(path: &Path) -> Result<(PrivateKey, bool), KeyError> {
    let io = |source| KeyError::Io { path: path.to_path_buf(), source };
    if path.exists() {
        let text = std::fs::read_to_string(path).map_err(io)?;
        let key = PrivateKey::from_openssh(text.as_bytes())
            .map_err(|e| KeyError::Format { path: path.to_path_buf(), message: e.to_string() })?;
        return Ok((key, false));
    }
    let key = PrivateKey::random(&mut rand::rng(), Algorithm::Ed25519)
        .map_err(|e| KeyError::Format { path: path.to_path_buf(), message: e.to_string() })?;
    let text = key
        .to_openssh(LineEnding::LF)
        .map_err(|e| KeyError::Format { path: path.to_path_buf(), message: e.to_string() })?;
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|source| KeyError::Io { path: dir.to_path_buf(), source })?;
    }
    write_private(path, text.as_bytes()).map_err(io)?;
    Ok((key, true))
}

/// Writes a secret through a temporary file created owner-only, then renames it into place.
fn write_private(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let mut options = std::fs::OpenOptions::new();
    options.write(true).create_new(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.mode(0o600);
    }
    let result = (|| {
        let mut f = options.open(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        std::fs::remove_file(&tmp).ok();
    }
    result
}

/// The SHA-256 fingerprint of a public key, as `ssh-keygen -l` prints it (`SHA256:...`).
pub fn fingerprint(key: &PublicKey) -> String {
    key.fingerprint(HashAlg::Sha256).to_string()
}

/// The rest of an `authorized_keys` line after its options: everything up to the first blank
/// outside double quotes (a backslash escapes a quote inside them, as in OpenSSH's `auth2-pubkeyfile.c`).
fn skip_options(line: &str) -> Option<&str> {
    let mut quoted = false;
    let mut escaped = false;
    for (i, c) in line.char_indices() {
        match c {
            _ if escaped => escaped = false,
            '\\' if quoted => escaped = true,
            '"' => quoted = !quoted,
            ' ' | '\t' if !quoted => return Some(&line[i..]),
            _ => {}
        }
    }
    None
}

/// The public keys admitted by `--authorized-keys`, compared by key material (comments ignored).
#[derive(Debug, Clone, Default)]
pub struct AuthorizedKeys {
    keys: BTreeSet<Vec<u8>>,
}

fn material(key: &PublicKey) -> Vec<u8> {
    key.to_bytes().unwrap_or_default()
}

impl AuthorizedKeys {
    /// Reads an OpenSSH `authorized_keys` file (options before a key are accepted and ignored).
    pub fn read(path: &Path) -> Result<Self, KeyError> {
        let text = sds_run::bounded::read_text(path, sds_run::bounded::Kind::Key)
            .map_err(|e| KeyError::Format { path: path.to_path_buf(), message: e.to_string() })?;
        Self::parse(&text, path)
    }

    /// Parses the text of an `authorized_keys` file; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, KeyError> {
        let mut keys = BTreeSet::new();
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            // As sshd does: the line is a key, or options and then a key; options are skipped
            // whole, including quoted strings with spaces (`command="a b"`).
            let key = PublicKey::from_openssh(line).or_else(|e| match skip_options(line) {
                Some(rest) => PublicKey::from_openssh(rest.trim_start()),
                None => Err(e),
            });
            let key = key
                .map_err(|e| KeyError::Format { path: path.to_path_buf(), message: format!("line {}: {e}", i + 1) })?;
            keys.insert(material(&key));
        }
        if keys.is_empty() {
            return Err(KeyError::Empty(path.to_path_buf()));
        }
        Ok(Self { keys })
    }

    /// True when `key` is one of the admitted keys.
    pub fn admits(&self, key: &PublicKey) -> bool {
        self.keys.contains(&material(key))
    }

    /// Number of admitted keys.
    pub fn len(&self) -> usize {
        self.keys.len()
    }

    /// True when no key is admitted.
    pub fn is_empty(&self) -> bool {
        self.keys.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_host_key_is_created_once_and_read_back() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub").join(HOST_KEY_FILE);
        let (a, created) = load_or_create_host_key(&path).unwrap();
        assert!(created);
        let (b, created) = load_or_create_host_key(&path).unwrap();
        assert!(!created);
        assert_eq!(fingerprint(a.public_key()), fingerprint(b.public_key()));
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&path).unwrap().permissions().mode();
            assert_eq!(mode & 0o777, 0o600, "{mode:o}");
        }
    }

    #[test]
    fn authorized_keys_admit_only_their_keys() {
        let a = PrivateKey::random(&mut rand::rng(), Algorithm::Ed25519).unwrap();
        let b = PrivateKey::random(&mut rand::rng(), Algorithm::Ed25519).unwrap();
        let line = a.public_key().to_openssh().unwrap();
        let text = format!(
            "# players\n\nno-pty {line} alice@example\ncommand=\"a b\",from=\"127.0.0.1\" {line}\ncommand=\"say \\\"hi there\\\"\" {line} x\n"
        );
        let keys = AuthorizedKeys::parse(&text, Path::new("ak")).unwrap();
        assert_eq!(keys.len(), 1);
        assert!(keys.admits(a.public_key()));
        assert!(!keys.admits(b.public_key()));
        assert!(matches!(AuthorizedKeys::parse("# nobody\n", Path::new("ak")), Err(KeyError::Empty(_))));
        let bad = AuthorizedKeys::parse("ssh-ed25519 AAAA!!\n", Path::new("ak")).unwrap_err();
        assert!(bad.to_string().contains("line 1"), "{bad}");
    }
}
