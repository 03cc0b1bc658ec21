//! The options of `sds serve` and the limits they set, each refused at start when zero,
//! non-finite or absurd.

use std::net::{SocketAddr, ToSocketAddrs};
use std::path::PathBuf;
use std::time::Duration;

use crate::config::Limits;
use crate::error::{Context, Error, Result};

/// Options of `sds serve`.
#[derive(Debug, Clone)]
pub struct Args {
    /// Address to listen on. Loopback by default; binding elsewhere needs --open or --authorized-keys.
    pub listen: String,
    /// Admit only the public keys in this OpenSSH authorized_keys file.
    pub authorized_keys: Option<PathBuf>,
    /// Admit anyone, with any key or none; the SSH user name becomes the display name.
    pub open: bool,
    /// Scenario played (a bundled name or a .toml file).
    pub scenario: String,
    /// Room shared by solo and live games (default: the scenario's ghost room).
    pub room: Option<String>,
    /// Host key file (default: ssh_host_ed25519_key in the data directory; created if missing).
    pub host_key: Option<PathBuf>,
    /// Concurrent connections, over all clients.
    pub max_sessions: usize,
    /// Concurrent connections from one IP address.
    pub max_per_address: usize,
    /// Seconds without input after which a session is closed.
    pub idle_timeout: f64,
    /// Key events accepted per second per session; more are dropped.
    pub input_rate: f64,
    /// Frames drawn per second per session, at most.
    pub fps: f64,
    /// Bytes in flight to a client above which its frames are skipped.
    pub max_pending_output: usize,
    /// Unfinished runs of vanished players shorter than this (seconds of game time) are not saved.
    pub min_ghost_seconds: f64,
    /// Players in the live room at once.
    pub max_live_players: usize,
    /// Most recent recordings of the room replayed as ghosts in the live room.
    pub live_ghosts: usize,
    /// Seconds a connection may take to authenticate before it is closed.
    pub login_grace_time: f64,
    /// Connections still authenticating, over all clients; more are closed at once.
    pub max_unauthenticated: usize,
    /// Connections still authenticating from one IP address; more are closed at once.
    pub max_unauthenticated_per_address: usize,
}

impl Args {
    /// The limits these options set; a zero, non-finite or absurd value is refused with the
    /// option's name and its range (docs/SERVE.md).
    pub fn limits(&self) -> Result<Limits> {
        use sds_core::limits::{Range, check, check_count};
        let count = |name: &str, v: usize, lo: u64, hi: u64| -> Result<usize> {
            check_count(&format!("--{name}"), v as u64, lo, hi).map(|v| v as usize).map_err(Error::Invalid)
        };
        let real =
            |name: &str, v: f64, r: Range| -> Result<f64> { check(&format!("--{name}"), v, r).map_err(Error::Invalid) };
        let max_sessions = count("max-sessions", self.max_sessions, 1, 10_000)?;
        Ok(Limits {
            max_sessions,
            max_per_address: count("max-per-address", self.max_per_address, 1, max_sessions as u64)?,
            idle_timeout: Duration::from_secs_f64(real(
                "idle-timeout",
                self.idle_timeout,
                Range::closed(1.0, 86_400.0),
            )?),
            input_rate: real("input-rate", self.input_rate, Range::closed(1.0, 10_000.0))?,
            fps: real("fps", self.fps, Range::closed(1.0, 120.0))?,
            max_pending_output: count("max-pending-output", self.max_pending_output, 1024, 1 << 30)?,
            min_ghost_seconds: real("min-ghost-seconds", self.min_ghost_seconds, Range::closed(0.0, 86_400.0))?,
            max_live_players: count("max-live-players", self.max_live_players, 1, 1_000)?,
            live_ghosts: count("live-ghosts", self.live_ghosts, 0, 10_000)?,
            login_grace: Duration::from_secs_f64(real(
                "login-grace-time",
                self.login_grace_time,
                Range::closed(1.0, 600.0),
            )?),
            max_unauthenticated: count("max-unauthenticated", self.max_unauthenticated, 1, 10_000)?,
            max_unauthenticated_per_address: count(
                "max-unauthenticated-per-address",
                self.max_unauthenticated_per_address,
                1,
                self.max_unauthenticated as u64,
            )?,
        })
    }
}

/// True when every address `listen` resolves to is a loopback one.
pub(crate) fn is_loopback(listen: &str) -> Result<bool> {
    let addrs: Vec<SocketAddr> =
        listen.to_socket_addrs().with_context(|| format!("--listen {listen}: not an address"))?.collect();
    Ok(!addrs.is_empty() && addrs.iter().all(|a| a.ip().is_loopback()))
}

#[cfg(test)]
mod tests {
    /// The defaults `sds serve --help` and docs/SERVE.md state.
    fn documented() -> super::Args {
        super::Args {
            listen: "127.0.0.1:2222".into(),
            authorized_keys: None,
            open: false,
            scenario: "three_rooms".into(),
            room: None,
            host_key: None,
            max_sessions: 64,
            max_per_address: 8,
            idle_timeout: 300.0,
            input_rate: 120.0,
            fps: 30.0,
            max_pending_output: 262_144,
            min_ghost_seconds: 5.0,
            max_live_players: 32,
            live_ghosts: 64,
            login_grace_time: 30.0,
            max_unauthenticated: 32,
            max_unauthenticated_per_address: 4,
        }
    }

    #[test]
    fn the_documented_defaults_are_the_default_limits() {
        assert_eq!(documented().limits().unwrap(), super::Limits::default());
        let zero = super::Args { fps: 0.0, ..documented() };
        assert_eq!(zero.limits().unwrap_err().to_string(), "--fps: must be a finite number in [1, 120], got 0");
    }

    #[test]
    fn only_loopback_is_implicitly_open() {
        assert!(super::is_loopback("127.0.0.1:2222").unwrap());
        assert!(super::is_loopback("[::1]:2222").unwrap());
        assert!(!super::is_loopback("0.0.0.0:2222").unwrap());
    }
}
