//! `sds serve`: the game over SSH, with shared rooms and a live multiplayer room (docs/SERVE.md).
//!
//! Threads: a tokio runtime (two workers) runs russh; every session with a PTY gets its own thread
//! that owns its `App`; one thread ticks the live room at 60 Hz; one thread writes recordings.
//! Ctrl-C (or SIGTERM) stops the sessions first, so their runs are saved by the usual rules, then
//! disconnects everyone and waits for the writes to finish.

pub mod bench;
pub mod client;
pub mod config;
pub mod error;
pub mod input;
pub mod keys;
pub mod live;
pub mod options;
pub mod saver;
pub mod server;
pub mod session;

use std::collections::BTreeMap;
use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::error::{Context, Error, Result};
use sds_core::episode::Setup;

use self::config::{Access, Limits};
use self::live::{LiveRoom, RoomSetup};
pub use self::options::Args;
use self::options::is_loopback;
use self::saver::Saver;
use sds_run::agents::Agents;
use sds_run::catalog::Loaded;
use sds_run::store::Store;

/// Server-wide counters, printed at shutdown.
#[derive(Debug, Default)]
pub struct Stats {
    /// Bytes handed to clients.
    pub bytes: Arc<AtomicU64>,
    /// Frames drawn.
    pub frames: AtomicU64,
    /// Frames skipped because a client was not keeping up.
    pub skipped: AtomicU64,
    /// Sessions served.
    pub sessions: AtomicU64,
}

#[derive(Debug, Default)]
struct Conns {
    total: usize,
    per_ip: BTreeMap<IpAddr, usize>,
    /// Connections not yet authenticated, in all and per address.
    pre_total: usize,
    pre_per_ip: BTreeMap<IpAddr, usize>,
}

/// A connection's place among those not yet authenticated; dropping it gives the place back.
pub struct PreAuthSlot {
    shared: Arc<Shared>,
    ip: Option<IpAddr>,
    counted: bool,
}

impl PreAuthSlot {
    /// A slot that counts nothing (for connections the limits do not see).
    pub fn untracked(shared: Arc<Shared>) -> Self {
        Self { shared, ip: None, counted: false }
    }
}

impl Drop for PreAuthSlot {
    fn drop(&mut self) {
        if self.counted
            && let Ok(mut c) = self.shared.conns.lock()
        {
            c.pre_total = c.pre_total.saturating_sub(1);
            if let Some(ip) = self.ip
                && let Some(n) = c.pre_per_ip.get_mut(&ip)
            {
                *n = n.saturating_sub(1);
                if *n == 0 {
                    c.pre_per_ip.remove(&ip);
                }
            }
        }
    }
}

/// What every connection and session shares.
pub struct Shared {
    /// Limits in force.
    pub limits: Limits,
    /// Who may connect.
    pub access: Access,
    /// The room store (read by sessions; writes go through `saver`).
    pub store: Store,
    /// The one writer of recordings.
    pub saver: Arc<Saver>,
    /// The scenario played.
    pub loaded: Loaded,
    /// The shared room.
    pub room: String,
    /// Agent kinds resolved to controllers.
    pub agents: Arc<Agents>,
    /// The live room.
    pub live: Arc<LiveRoom>,
    /// Set once the server is stopping.
    pub stop: Arc<AtomicBool>,
    /// Next connection id.
    pub next_id: AtomicU64,
    /// Counters.
    pub stats: Stats,
    conns: Mutex<Conns>,
    threads: Mutex<Vec<JoinHandle<()>>>,
}

impl Shared {
    /// Takes a connection slot for `ip`, or says why not.
    fn admit(&self, ip: Option<IpAddr>) -> Result<(), String> {
        if self.stop.load(Ordering::Relaxed) {
            return Err("the server is stopping".into());
        }
        let mut c = self.conns.lock().map_err(|_| "internal error".to_string())?;
        if c.total >= self.limits.max_sessions {
            return Err(format!("the server is full ({} sessions); try again soon", self.limits.max_sessions));
        }
        if let Some(ip) = ip {
            let n = c.per_ip.entry(ip).or_insert(0);
            if *n >= self.limits.max_per_address {
                return Err(format!("too many sessions from {ip} (at most {})", self.limits.max_per_address));
            }
            *n += 1;
        }
        c.total += 1;
        self.stats.sessions.fetch_add(1, Ordering::Relaxed);
        Ok(())
    }

    /// Takes a place among the unauthenticated connections, or says why not.
    fn pre_auth(self: &Arc<Self>, ip: IpAddr) -> Result<PreAuthSlot, String> {
        let mut c = self.conns.lock().map_err(|_| "internal error".to_string())?;
        if c.pre_total >= self.limits.max_unauthenticated {
            return Err(format!(
                "too many connections logging in ({}); try again soon",
                self.limits.max_unauthenticated
            ));
        }
        let n = c.pre_per_ip.entry(ip).or_insert(0);
        if *n >= self.limits.max_unauthenticated_per_address {
            return Err(format!(
                "too many connections logging in from {ip} (at most {})",
                self.limits.max_unauthenticated_per_address
            ));
        }
        *n += 1;
        c.pre_total += 1;
        Ok(PreAuthSlot { shared: Arc::clone(self), ip: Some(ip), counted: true })
    }

    /// Gives back a slot taken by [`Shared::admit`].
    fn release(&self, ip: Option<IpAddr>) {
        if let Ok(mut c) = self.conns.lock() {
            c.total = c.total.saturating_sub(1);
            if let Some(ip) = ip
                && let Some(n) = c.per_ip.get_mut(&ip)
            {
                *n = n.saturating_sub(1);
                if *n == 0 {
                    c.per_ip.remove(&ip);
                }
            }
        }
    }

    /// Keeps a session thread's handle for shutdown.
    fn track(&self, t: JoinHandle<()>) {
        if let Ok(mut threads) = self.threads.lock() {
            threads.retain(|t| !t.is_finished());
            threads.push(t);
        }
    }

    /// Waits for the session threads until `deadline`; returns how many were still running.
    fn join_sessions(&self, deadline: Instant) -> usize {
        let threads = self.threads.lock().map(|mut t| std::mem::take(&mut *t)).unwrap_or_default();
        let mut left = 0;
        for t in threads {
            while !t.is_finished() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(10));
            }
            if t.is_finished() {
                t.join().ok();
            } else {
                left += 1;
            }
        }
        left
    }
}

/// Runs `sds serve` until Ctrl-C or SIGTERM.
pub fn main(args: Args, store: &Store, overrides: &BTreeMap<String, PathBuf>) -> Result<()> {
    let access = match (&args.authorized_keys, args.open) {
        (Some(path), _) => Access::Keys(keys::AuthorizedKeys::read(path)?),
        (None, true) => Access::Open,
        (None, false) => {
            if !is_loopback(&args.listen)? {
                sds_run::bail!(
                    "--listen {} is not a loopback address: say who may connect with --open or --authorized-keys FILE",
                    args.listen
                );
            }
            Access::Open
        }
    };
    let limits = args.limits()?;
    let mut loaded = sds_run::catalog::load(&args.scenario)?;
    sds_run::agents::apply_overrides(&mut loaded.scenario, overrides);
    if !loaded.scenario.agents.iter().any(|a| a.human) {
        sds_run::bail!("scenario `{}` has no agent with `human = true` to play", loaded.scenario.name);
    }
    let room = args.room.clone().unwrap_or_else(|| sds_run::seed::default_room(&loaded.scenario));
    store.room_dir(&room)?;
    let key_path = args.host_key.clone().unwrap_or_else(|| store.root().join(keys::HOST_KEY_FILE));
    let (host_key, created) = keys::load_or_create_host_key(&key_path)?;
    eprintln!(
        "host key {} ({}): {}",
        key_path.display(),
        if created { "new" } else { "kept" },
        keys::fingerprint(host_key.public_key())
    );
    let agents = Arc::new(Agents::new(loaded.base.clone(), overrides.clone())?);
    if store.recording_files(&room)?.is_empty() {
        // Seed the room before anyone connects, as `sds play` would on first use.
        let factory = |s: &Setup| agents.controller(s);
        let seeded =
            sds_run::seed::generate_room(store, &room, &loaded, "social", sds_run::seed::SEED_PLAYERS, 0, &factory)
                .with_context(|| format!("seeding room `{room}` with social players"))?;
        eprintln!("new room {room}: {} social players joined first", seeded.len());
    }
    let saver = Arc::new(Saver::start(store.clone())?);
    let stop = Arc::new(AtomicBool::new(false));
    let room_data = store.load_room(&room)?;
    let factory: live::SharedFactory = {
        let agents = Arc::clone(&agents);
        Arc::new(move |s: &Setup| agents.controller(s))
    };
    let (live, live_thread) = live::start(
        RoomSetup {
            loaded: loaded.clone(),
            room: room.clone(),
            ghosts: room_data.recordings,
            max_ghosts: limits.live_ghosts,
            max_players: limits.max_live_players,
            min_ghost_seconds: limits.min_ghost_seconds,
            seed: sds_run::seed::clock_seed(),
        },
        factory,
        Arc::clone(&saver),
        Arc::clone(&stop),
    )?;
    let shared = Arc::new(Shared {
        limits,
        access,
        store: store.clone(),
        saver: Arc::clone(&saver),
        loaded,
        room,
        agents,
        live,
        stop: Arc::clone(&stop),
        next_id: AtomicU64::new(1),
        stats: Stats::default(),
        conns: Mutex::new(Conns::default()),
        threads: Mutex::new(Vec::new()),
    });
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .thread_name("sds-net")
        .build()
        .context("starting the network runtime")?;
    let result = runtime.block_on(serve(Arc::clone(&shared), host_key, &args.listen));
    // However serving ended, stop everything and finish the writes.
    stop.store(true, Ordering::Relaxed);
    let left = shared.join_sessions(Instant::now() + Duration::from_secs(5));
    if left > 0 {
        eprintln!("warning: {left} sessions did not stop in time");
    }
    live_thread.join().ok();
    saver.finish();
    runtime.shutdown_timeout(Duration::from_secs(1));
    let s = &shared.stats;
    eprintln!(
        "served {} sessions: {} frames drawn, {} skipped for slow clients, {} bytes",
        s.sessions.load(Ordering::Relaxed),
        s.frames.load(Ordering::Relaxed),
        s.skipped.load(Ordering::Relaxed),
        s.bytes.load(Ordering::Relaxed)
    );
    result
}

async fn serve(shared: Arc<Shared>, host_key: russh::keys::PrivateKey, listen: &str) -> Result<()> {
    use russh::MethodKind;
    let methods: &[MethodKind] = match shared.access {
        Access::Open => &[MethodKind::None, MethodKind::PublicKey],
        Access::Keys(_) => &[MethodKind::PublicKey],
    };
    let config = russh::server::Config {
        methods: methods.into(),
        keys: vec![host_key],
        auth_rejection_time: Duration::from_millis(500),
        auth_rejection_time_initial: Some(Duration::ZERO),
        inactivity_timeout: Some(shared.limits.idle_timeout + Duration::from_secs(60)),
        keepalive_interval: Some(Duration::from_secs(15)),
        keepalive_max: 3,
        nodelay: true,
        ..Default::default()
    };
    let listener = tokio::net::TcpListener::bind(listen).await.with_context(|| format!("listening on {listen}"))?;
    let addr = listener.local_addr()?;
    {
        use std::io::Write;
        let mut out = std::io::stdout();
        writeln!(out, "sds serve: listening on {addr}")?;
        out.flush()?;
    }
    eprintln!(
        "room {} · {} · connect with: ssh -p {} play@{}",
        shared.room,
        match &shared.access {
            Access::Open => "open to anyone who can reach this address".to_string(),
            Access::Keys(k) => format!("{} authorized keys", k.len()),
        },
        addr.port(),
        addr.ip()
    );
    let config = Arc::new(config);
    let (shutdown, _) = tokio::sync::broadcast::channel::<String>(1);
    let accept = accept_loop(&shared, &listener, &config, &shutdown);
    tokio::select! {
        r = accept => r.context("serving")?,
        () = stop_signal() => eprintln!("stopping: saving runs and closing sessions"),
    }
    // Sessions first, so each can end its run by the rules and say goodbye; then disconnect.
    shared.stop.store(true, Ordering::Relaxed);
    let waiter = Arc::clone(&shared);
    let left = tokio::task::spawn_blocking(move || waiter.join_sessions(Instant::now() + Duration::from_secs(5)))
        .await
        .unwrap_or(0);
    if left > 0 {
        eprintln!("warning: {left} sessions did not stop in time");
    }
    shutdown.send("the server is stopping".into()).ok();
    tokio::time::sleep(Duration::from_millis(200)).await;
    Ok(())
}

/// Accepts connections: each takes a pre-authentication place (or is told why not and closed)
/// and runs under [`watch_connection`].
async fn accept_loop(
    shared: &Arc<Shared>,
    listener: &tokio::net::TcpListener,
    config: &Arc<russh::server::Config>,
    shutdown: &tokio::sync::broadcast::Sender<String>,
) -> std::io::Result<()> {
    use tokio::io::AsyncWriteExt as _;
    loop {
        let (mut socket, peer) = match listener.accept().await {
            Ok(c) => c,
            Err(e) => {
                // Out of file descriptors and the like: wait a little instead of spinning.
                eprintln!("accept: {e}");
                tokio::time::sleep(Duration::from_millis(100)).await;
                continue;
            }
        };
        let slot = match shared.pre_auth(peer.ip()) {
            Ok(slot) => slot,
            Err(why) => {
                eprintln!("refused {peer} before authentication: {why}");
                // Lines before the SSH version string are allowed (RFC 4253 4.2); then close.
                tokio::spawn(async move {
                    let line = format!("sds: {why}\r\n");
                    let _ = tokio::time::timeout(Duration::from_secs(2), socket.write_all(line.as_bytes())).await;
                    let _ = socket.shutdown().await;
                });
                continue;
            }
        };
        socket.set_nodelay(true).ok();
        let watch = Arc::new(server::Watch::new(slot));
        let conn = server::Conn::new(shared, Some(peer), Arc::clone(&watch));
        let limits = shared.limits;
        tokio::spawn(watch_connection(Arc::clone(config), socket, conn, watch, shutdown.subscribe(), limits, peer));
    }
}

/// Runs one SSH connection and closes it when it has not authenticated within the login grace
/// time, when its client sent no input for longer than the idle timeout (whatever it asked
/// for), or when the server stops.
async fn watch_connection(
    config: Arc<russh::server::Config>,
    socket: tokio::net::TcpStream,
    conn: server::Conn,
    watch: Arc<server::Watch>,
    mut shutdown: tokio::sync::broadcast::Receiver<String>,
    limits: Limits,
    peer: SocketAddr,
) {
    use russh::Disconnect;
    let grace = tokio::time::sleep(limits.login_grace);
    tokio::pin!(grace);
    let session = tokio::select! {
        r = russh::server::run_stream(config, socket, conn) => match r {
            Ok(s) => s,
            Err(e) => {
                eprintln!("connection error from {peer}: {e}");
                return;
            }
        },
        () = &mut grace => {
            eprintln!("closed {peer}: no SSH handshake within the login grace time");
            return;
        }
        _ = shutdown.recv() => return,
    };
    let handle = session.handle();
    tokio::pin!(session);
    // The session thread closes an idle game itself, with a goodbye; this is the backstop for
    // connections that never started one, so it waits a little longer.
    let idle_limit = limits.idle_timeout + Duration::from_secs(5);
    let mut tick = tokio::time::interval(Duration::from_secs(1));
    let reason = loop {
        tokio::select! {
            r = &mut session => {
                if let Err(e) = r {
                    eprintln!("connection error from {peer}: {e}");
                }
                return;
            }
            reason = shutdown.recv() => break reason.unwrap_or_default(),
            () = &mut grace, if !watch.authenticated() => {
                eprintln!("closed {peer}: not authenticated within the login grace time");
                break "not authenticated within the login grace time".to_string();
            }
            _ = tick.tick() => {
                if watch.idle() > idle_limit {
                    eprintln!("closed {peer}: idle for {} s", idle_limit.as_secs());
                    break "idle for too long".to_string();
                }
            }
        }
    };
    handle.disconnect(Disconnect::ByApplication, reason, String::new()).await.ok();
}

async fn stop_signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{SignalKind, signal};
        let mut term = signal(SignalKind::terminate()).ok();
        let terminated = async {
            match term.as_mut() {
                Some(t) => {
                    t.recv().await;
                }
                None => std::future::pending::<()>().await,
            }
        };
        tokio::select! {
            _ = tokio::signal::ctrl_c() => {}
            () = terminated => {}
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}
