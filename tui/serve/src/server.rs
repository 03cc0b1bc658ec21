//! The SSH side: russh's `Server` and `Handler`, admission, authentication, and the channel plumbing
//! between a connection and its session thread.
//!
//! A connection gets one session channel. Its PTY size goes into a shared cell, its bytes into a
//! bounded queue to the session thread (a full queue drops input), and the thread's frames come back
//! through a task that writes them with the channel's window-aware `data_bytes`, so a client that
//! stops reading fills only its own window.

use std::net::IpAddr;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use russh::server::{Auth, ChannelOpenHandle, Msg, PublicKeyOffer, Session, VerifiedPublicKey};
use russh::{Channel, ChannelId, ChannelWriteHalf, Pty};

use super::Shared;
use super::config::Access;
use super::session::{self, Event, Output, Spec, pack_size};

/// Input packets queued for a session thread before further input is dropped.
const INPUT_QUEUE: usize = 64;

/// Turns an SSH user name into a display name: letters, digits, `-`, `_` and `.`, at most 16.
pub fn display_name(user: &str) -> String {
    let name: String =
        user.chars().filter(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.')).take(16).collect();
    if name.is_empty() { "guest".into() } else { name }
}

/// What the connection's watchdog task (in `serve`) sees of a connection: whether it has
/// authenticated, when its client last sent input, and its place among the unauthenticated.
pub struct Watch {
    start: Instant,
    authenticated: AtomicBool,
    last_input_ms: AtomicU64,
    /// Released when the connection authenticates or ends, whichever comes first.
    pre_auth: Mutex<Option<super::PreAuthSlot>>,
}

impl Watch {
    /// A watch holding the connection's pre-authentication slot.
    pub fn new(slot: super::PreAuthSlot) -> Self {
        Self {
            start: Instant::now(),
            authenticated: AtomicBool::new(false),
            last_input_ms: AtomicU64::new(0),
            pre_auth: Mutex::new(Some(slot)),
        }
    }

    /// True once the client has authenticated.
    pub fn authenticated(&self) -> bool {
        self.authenticated.load(Ordering::Relaxed)
    }

    fn touch(&self) {
        self.last_input_ms.store(self.start.elapsed().as_millis() as u64, Ordering::Relaxed);
    }

    /// Time since the client last sent input (or connected).
    pub fn idle(&self) -> Duration {
        self.start.elapsed().saturating_sub(Duration::from_millis(self.last_input_ms.load(Ordering::Relaxed)))
    }

    fn authenticate(&self) {
        self.authenticated.store(true, Ordering::Relaxed);
        if let Ok(mut slot) = self.pre_auth.lock() {
            slot.take();
        }
    }
}

/// The russh server: makes one [`Conn`] per TCP connection.
pub struct SdsServer {
    /// State shared by every connection.
    pub shared: Arc<Shared>,
}

impl russh::server::Server for SdsServer {
    type Handler = Conn;

    fn new_client(&mut self, peer: Option<std::net::SocketAddr>) -> Conn {
        // `serve` accepts connections itself and calls `Conn::new`; this path is not used.
        let slot = super::PreAuthSlot::untracked(Arc::clone(&self.shared));
        Conn::new(&self.shared, peer, Arc::new(Watch::new(slot)))
    }

    fn handle_session_error(&mut self, error: russh::Error) {
        // Clients that vanish mid-handshake are routine; log and carry on.
        eprintln!("connection error: {error}");
    }
}

impl Conn {
    /// A connection from `peer`, admitted or refused by the session limits, watched by `watch`.
    pub fn new(shared: &Arc<Shared>, peer: Option<std::net::SocketAddr>, watch: Arc<Watch>) -> Conn {
        let ip = peer.map(|p| p.ip());
        let refused = shared.admit(ip).err();
        if let Some(why) = &refused {
            eprintln!("refused {}: {why}", peer.map_or("?".into(), |p| p.to_string()));
        }
        let id = shared.next_id.fetch_add(1, Ordering::Relaxed);
        watch.touch();
        Conn {
            shared: Arc::clone(shared),
            watch,
            id,
            ip,
            counted: refused.is_none(),
            refused,
            user: String::new(),
            channel: None,
            writer: None,
            size: Arc::new(AtomicU32::new(0)),
            pty: false,
            input: None,
        }
    }
}

/// One client connection.
pub struct Conn {
    shared: Arc<Shared>,
    watch: Arc<Watch>,
    id: u64,
    ip: Option<IpAddr>,
    /// Whether this connection holds a slot in the limits (released on drop).
    counted: bool,
    /// Why the connection may not play (limits); authentication is refused with this banner.
    refused: Option<String>,
    user: String,
    channel: Option<ChannelId>,
    writer: Option<ChannelWriteHalf<Msg>>,
    size: Arc<AtomicU32>,
    pty: bool,
    input: Option<SyncSender<Event>>,
}

impl Drop for Conn {
    fn drop(&mut self) {
        if self.counted {
            self.shared.release(self.ip);
        }
        // Dropping `input` tells the session thread the client is gone.
    }
}

impl Conn {
    fn allowed(&self, key: &russh::keys::PublicKey) -> bool {
        self.refused.is_none()
            && match &self.shared.access {
                Access::Open => true,
                Access::Keys(keys) => keys.admits(key),
            }
    }

    /// Refuses a request on `channel`: a failure reply, `text` on stderr, exit status 1, close.
    fn refuse(&mut self, channel: ChannelId, text: &str, session: &mut Session) -> Result<(), russh::Error> {
        session.channel_failure(channel)?;
        if Some(channel) == self.channel && self.input.is_none() {
            session.extended_data(channel, 1, text.as_bytes().to_vec())?;
            session.exit_status_request(channel, 1)?;
            session.eof(channel)?;
            return session.close(channel);
        }
        Ok(())
    }

    /// Starts the session thread, or explains why not and closes the channel.
    fn start(
        &mut self,
        channel: ChannelId,
        command: Option<String>,
        session: &mut Session,
    ) -> Result<(), russh::Error> {
        if self.input.is_some() {
            return Ok(());
        }
        if !self.pty {
            let text = "sds is a terminal game and needs a terminal: connect with `ssh -t` (or without a command)\r\n";
            session.data(channel, text.as_bytes().to_vec())?;
            session.exit_status_request(channel, 1)?;
            session.eof(channel)?;
            return session.close(channel);
        }
        let Some(writer) = self.writer.take() else { return Ok(()) };
        let (tx, rx) = std::sync::mpsc::sync_channel(INPUT_QUEUE);
        self.input = Some(tx);
        let (out_tx, mut out_rx) = tokio::sync::mpsc::unbounded_channel::<Vec<u8>>();
        let in_flight = Arc::new(AtomicUsize::new(0));
        let output = Output::new(out_tx, Arc::clone(&in_flight), Arc::clone(&self.shared.stats.bytes));
        let pending = Arc::clone(&in_flight);
        tokio::spawn(async move {
            while let Some(bytes) = out_rx.recv().await {
                let n = bytes.len();
                let ok = writer.data_bytes(bytes).await.is_ok();
                pending.fetch_sub(n, Ordering::Relaxed);
                if !ok {
                    return;
                }
            }
            // The session thread is done: let the client's ssh exit.
            let _ = writer.exit_status(0).await;
            let _ = writer.eof().await;
            let _ = writer.close().await;
        });
        let spec = Spec { id: self.id, name: display_name(&self.user), command, size: Arc::clone(&self.size) };
        eprintln!(
            "session {} started: {} from {}",
            self.id,
            spec.name,
            self.ip.map_or("?".into(), |ip| ip.to_string())
        );
        let shared = Arc::clone(&self.shared);
        let id = self.id;
        let thread = std::thread::Builder::new().name(format!("sds-session-{id}")).spawn(move || {
            // A panic here ends only this session; the rest of the server carries on.
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                session::run(&shared, spec, rx, output);
            }));
            if result.is_err() {
                eprintln!("session {id}: ended by an internal error");
            }
            eprintln!("session {id} ended");
        });
        match thread {
            Ok(t) => self.shared.track(t),
            Err(e) => {
                eprintln!("session {}: could not start a thread: {e}", self.id);
                session.close(channel)?;
            }
        }
        Ok(())
    }
}

impl russh::server::Handler for Conn {
    type Error = russh::Error;

    async fn authentication_banner(&mut self) -> Result<Option<String>, Self::Error> {
        Ok(self.refused.as_ref().map(|why| format!("sds: {why}\r\n")))
    }

    async fn auth_succeeded(&mut self, _session: &mut Session) -> Result<(), Self::Error> {
        self.watch.authenticate();
        Ok(())
    }

    async fn auth_none(&mut self, user: &str) -> Result<Auth, Self::Error> {
        if self.refused.is_none() && matches!(self.shared.access, Access::Open) {
            self.user = user.to_string();
            return Ok(Auth::Accept);
        }
        Ok(Auth::reject())
    }

    async fn auth_publickey_offered(&mut self, _user: &str, offer: PublicKeyOffer<'_>) -> Result<Auth, Self::Error> {
        Ok(if self.allowed(offer.public_key) { Auth::Accept } else { Auth::reject() })
    }

    async fn auth_publickey(&mut self, user: &str, key: VerifiedPublicKey<'_>) -> Result<Auth, Self::Error> {
        if self.allowed(key.public_key) {
            self.user = user.to_string();
            return Ok(Auth::Accept);
        }
        Ok(Auth::reject())
    }

    async fn channel_open_session(
        &mut self,
        channel: Channel<Msg>,
        reply: ChannelOpenHandle,
        _session: &mut Session,
    ) -> Result<(), Self::Error> {
        if self.channel.is_some() {
            // One game per connection; dropping the handle refuses the channel.
            return Ok(());
        }
        self.channel = Some(channel.id());
        // Requests and input arrive through the handler; only the writing half is kept.
        let (_read, write) = channel.split();
        self.writer = Some(write);
        reply.accept().await;
        Ok(())
    }

    async fn pty_request(
        &mut self,
        channel: ChannelId,
        _term: &str,
        cols: u32,
        rows: u32,
        _pix_width: u32,
        _pix_height: u32,
        _modes: &[(Pty, u32)],
        session: &mut Session,
    ) -> Result<(), Self::Error> {
        if Some(channel) != self.channel {
            return session.channel_failure(channel);
        }
        self.pty = true;
        self.size.store(pack_size(cols, rows), Ordering::Relaxed);
        session.channel_success(channel)
    }

    async fn shell_request(&mut self, channel: ChannelId, session: &mut Session) -> Result<(), Self::Error> {
        if Some(channel) != self.channel {
            return session.channel_failure(channel);
        }
        session.channel_success(channel)?;
        self.start(channel, None, session)
    }

    async fn exec_request(
        &mut self,
        channel: ChannelId,
        data: &[u8],
        session: &mut Session,
    ) -> Result<(), Self::Error> {
        if Some(channel) != self.channel {
            return session.channel_failure(channel);
        }
        let command = String::from_utf8_lossy(data).trim().to_ascii_lowercase();
        session.channel_success(channel)?;
        if !matches!(command.as_str(), "solo" | "live" | "") {
            let text =
                format!("unknown command `{}`: use `solo`, `live`, or none for the menu\r\n", command.escape_default());
            session.data(channel, text.into_bytes())?;
            session.exit_status_request(channel, 2)?;
            session.eof(channel)?;
            return session.close(channel);
        }
        self.start(channel, (!command.is_empty()).then_some(command), session)
    }

    async fn subsystem_request(
        &mut self,
        channel: ChannelId,
        name: &str,
        session: &mut Session,
    ) -> Result<(), Self::Error> {
        // sftp and scp ask for a subsystem; refuse it and say so, then close, so the client exits.
        let text = format!(
            "sds: the `{}` subsystem is not offered: this server only plays the game (ssh -t -p PORT HOST)\r\n",
            name.escape_default()
        );
        self.refuse(channel, &text, session)
    }

    async fn x11_request(
        &mut self,
        channel: ChannelId,
        _single_connection: bool,
        _x11_auth_protocol: &str,
        _x11_auth_cookie: &str,
        _x11_screen_number: u32,
        session: &mut Session,
    ) -> Result<(), Self::Error> {
        // A failure reply: OpenSSH prints "X11 forwarding request failed" and the game goes on.
        session.channel_failure(channel)
    }

    async fn env_request(
        &mut self,
        channel: ChannelId,
        _variable_name: &str,
        _variable_value: &str,
        session: &mut Session,
    ) -> Result<(), Self::Error> {
        // Environment variables are never taken over; russh only replies if one was asked for.
        session.channel_failure(channel)
    }

    async fn window_change_request(
        &mut self,
        channel: ChannelId,
        cols: u32,
        rows: u32,
        _pix_width: u32,
        _pix_height: u32,
        _session: &mut Session,
    ) -> Result<(), Self::Error> {
        if Some(channel) == self.channel {
            self.size.store(pack_size(cols, rows), Ordering::Relaxed);
            if let Some(tx) = &self.input {
                // A full queue already holds a wake-up; the size cell has the latest value.
                tx.try_send(Event::Resize).ok();
            }
        }
        Ok(())
    }

    async fn data(&mut self, channel: ChannelId, data: &[u8], _session: &mut Session) -> Result<(), Self::Error> {
        self.watch.touch();
        if Some(channel) != self.channel {
            return Ok(());
        }
        if let Some(tx) = &self.input {
            match tx.try_send(Event::Data(data.to_vec())) {
                Ok(()) | Err(TrySendError::Full(_)) => {}
                Err(TrySendError::Disconnected(_)) => self.input = None,
            }
        }
        Ok(())
    }

    async fn channel_eof(&mut self, channel: ChannelId, _session: &mut Session) -> Result<(), Self::Error> {
        if Some(channel) == self.channel {
            self.input = None;
        }
        Ok(())
    }

    async fn channel_close(&mut self, channel: ChannelId, _session: &mut Session) -> Result<(), Self::Error> {
        if Some(channel) == self.channel {
            self.input = None;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::display_name;

    #[test]
    fn user_names_become_safe_display_names() {
        assert_eq!(display_name("alice"), "alice");
        assert_eq!(display_name("\x1b[31mbob\x07"), "31mbob");
        assert_eq!(display_name("../../etc"), "....etc");
        assert_eq!(display_name(""), "guest");
        assert_eq!(display_name("ünïcödé"), "ncd");
        assert_eq!(display_name(&"x".repeat(100)).len(), 16);
    }
}
