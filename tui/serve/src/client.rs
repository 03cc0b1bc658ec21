//! A small SSH client for the server's tests and load test: connect, ask for a PTY, type, read.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use russh::ChannelMsg;
use russh::client::{self, Handle};
use russh::keys::{PrivateKey, PrivateKeyWithHashAlg, PublicKeyOrCertificate};

/// Why a client could not connect or talk.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// The SSH layer failed.
    #[error("ssh: {0}")]
    Ssh(#[from] russh::Error),
    /// The server refused authentication.
    #[error("authentication refused")]
    Refused,
}

/// Remembers the host key the server showed.
struct Recorder {
    seen: Arc<Mutex<Option<String>>>,
}

impl client::Handler for Recorder {
    type Error = russh::Error;

    async fn check_server_key(&mut self, key: &PublicKeyOrCertificate) -> Result<bool, Self::Error> {
        if let PublicKeyOrCertificate::PublicKey { key, .. } = key
            && let Ok(mut seen) = self.seen.lock()
        {
            *seen = Some(super::keys::fingerprint(key));
        }
        Ok(true)
    }
}

/// How to connect.
#[derive(Debug, Clone)]
pub struct Connect {
    /// `host:port`.
    pub addr: String,
    /// SSH user name.
    pub user: String,
    /// Key to authenticate with; `None` tries the "none" method.
    pub key: Option<PrivateKey>,
    /// PTY size (columns, rows); `None` asks for no PTY.
    pub pty: Option<(u32, u32)>,
    /// Command to run instead of a shell (`solo`, `live`).
    pub command: Option<String>,
}

/// A connected session.
pub struct Client {
    handle: Handle<Recorder>,
    channel: russh::Channel<client::Msg>,
    /// Fingerprint of the server's host key.
    pub host_key: Option<String>,
    /// Everything received so far (the last 4 MiB).
    pub screen: Vec<u8>,
    /// Bytes received in total.
    pub received: u64,
    /// Set once the server closed the channel.
    pub closed: bool,
    /// Where the next [`Client::wait_for`] starts looking.
    mark: usize,
}

const KEEP: usize = 4 << 20;

/// Connects, authenticates, opens a session, and starts a shell or the command.
pub async fn connect(opts: &Connect) -> Result<Client, ClientError> {
    let seen = Arc::new(Mutex::new(None));
    let config = Arc::new(client::Config { nodelay: true, ..Default::default() });
    let mut handle = client::connect(config, opts.addr.as_str(), Recorder { seen: Arc::clone(&seen) }).await?;
    let auth = match &opts.key {
        Some(key) => {
            let key = PrivateKeyWithHashAlg::new(Arc::new(key.clone()), None);
            handle.authenticate_publickey(opts.user.clone(), key).await?
        }
        None => handle.authenticate_none(opts.user.clone()).await?,
    };
    if !auth.success() {
        return Err(ClientError::Refused);
    }
    let channel = handle.channel_open_session().await?;
    if let Some((cols, rows)) = opts.pty {
        channel.request_pty(true, "xterm-256color", cols, rows, 0, 0, &[]).await?;
    }
    match &opts.command {
        Some(c) => channel.exec(true, c.as_bytes()).await?,
        None => channel.request_shell(true).await?,
    }
    let host_key = seen.lock().ok().and_then(|s| s.clone());
    Ok(Client { handle, channel, host_key, screen: Vec::new(), received: 0, closed: false, mark: 0 })
}

impl Client {
    /// Types `bytes`.
    pub async fn send(&self, bytes: &[u8]) -> Result<(), ClientError> {
        Ok(self.channel.data_bytes(bytes.to_vec()).await?)
    }

    /// Tells the server the window changed.
    pub async fn resize(&self, cols: u32, rows: u32) -> Result<(), ClientError> {
        Ok(self.channel.window_change(cols, rows, 0, 0).await?)
    }

    /// Reads whatever arrives for `d`; returns the bytes read.
    pub async fn read_for(&mut self, d: Duration) -> usize {
        let deadline = tokio::time::Instant::now() + d;
        let mut n = 0;
        while !self.closed {
            match tokio::time::timeout_at(deadline, self.channel.wait()).await {
                Ok(Some(msg)) => n += self.take(msg),
                Ok(None) => self.closed = true,
                Err(_) => break,
            }
        }
        n
    }

    /// Reads until the screen text received since the last match contains `needle` (compared
    /// without escape sequences and spaces, since a terminal diff moves the cursor over blanks).
    pub async fn wait_for(&mut self, needle: &str, timeout: Duration) -> bool {
        let needle: Vec<u8> = needle.bytes().filter(|b| *b != b' ').collect();
        let deadline = tokio::time::Instant::now() + timeout;
        loop {
            let from = self.mark.min(self.screen.len());
            let text = plain(&self.screen[from..]);
            if let Some(at) = find(&text.0, &needle) {
                self.mark = from + text.1[at + needle.len().saturating_sub(1)] + 1;
                return true;
            }
            if self.closed {
                return false;
            }
            match tokio::time::timeout_at(deadline, self.channel.wait()).await {
                Ok(Some(msg)) => {
                    self.take(msg);
                }
                Ok(None) => self.closed = true,
                Err(_) => return false,
            }
        }
    }

    fn take(&mut self, msg: ChannelMsg) -> usize {
        match msg {
            ChannelMsg::Data { data } => {
                self.received += data.len() as u64;
                self.screen.extend_from_slice(&data);
                if self.screen.len() > KEEP {
                    let cut = self.screen.len() - KEEP;
                    self.screen.drain(..cut);
                    self.mark = self.mark.saturating_sub(cut);
                }
                data.len()
            }
            ChannelMsg::Close | ChannelMsg::Eof => {
                self.closed = true;
                0
            }
            _ => 0,
        }
    }

    /// Closes the connection politely.
    pub async fn disconnect(self) {
        let _ = self.handle.disconnect(russh::Disconnect::ByApplication, "bye", "en").await;
    }

    /// Drops the connection without a word, as a vanishing client would.
    pub fn vanish(self) {
        drop(self);
    }
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    if needle.is_empty() {
        return Some(0);
    }
    hay.windows(needle.len()).position(|w| w == needle)
}

/// The printable bytes of terminal output without escape sequences and spaces, with the offset
/// of each kept byte in the input.
fn plain(bytes: &[u8]) -> (Vec<u8>, Vec<usize>) {
    let (mut text, mut at) = (Vec::new(), Vec::new());
    let mut i = 0;
    while i < bytes.len() {
        let b = bytes[i];
        if b == 0x1b {
            i += 1;
            if bytes.get(i) == Some(&b'[') {
                i += 1;
                while i < bytes.len() && !(0x40..=0x7e).contains(&bytes[i]) {
                    i += 1;
                }
            }
            i += 1;
            continue;
        }
        if b != b' ' {
            text.push(b);
            at.push(i);
        }
        i += 1;
    }
    (text, at)
}
