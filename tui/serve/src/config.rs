//! Server limits and access policy: every number a `sds serve` operator can change, with defaults.

use std::time::{Duration, Instant};

use super::keys::AuthorizedKeys;

/// Who may connect.
#[derive(Debug, Clone)]
pub enum Access {
    /// Anyone: any key, or no key at all (the "none" method).
    Open,
    /// Only these public keys.
    Keys(AuthorizedKeys),
}

/// Resource limits; each is a `sds serve` option.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Concurrent SSH connections, over all clients.
    pub max_sessions: usize,
    /// Concurrent connections from one IP address.
    pub max_per_address: usize,
    /// A session with no input for this long is closed.
    pub idle_timeout: Duration,
    /// Key events accepted per second per session (a burst of as many is allowed); the rest are dropped.
    pub input_rate: f64,
    /// Frames drawn per second per session, at most.
    pub fps: f64,
    /// Bytes sent to a client but not yet accepted by its SSH window; above this, frames are skipped.
    pub max_pending_output: usize,
    /// An unfinished run is saved as a ghost only if it lasted at least this long (game time).
    pub min_ghost_seconds: f64,
    /// Players in the live room at once.
    pub max_live_players: usize,
    /// Most recent recordings of the room replayed as ghosts in the live room.
    pub live_ghosts: usize,
    /// A connection that has not authenticated within this time is closed.
    pub login_grace: Duration,
    /// Connections not yet authenticated, over all clients; more are closed at once.
    pub max_unauthenticated: usize,
    /// Connections not yet authenticated from one IP address; more are closed at once.
    pub max_unauthenticated_per_address: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_sessions: 64,
            max_per_address: 8,
            idle_timeout: Duration::from_secs(300),
            input_rate: 120.0,
            fps: 30.0,
            max_pending_output: 256 * 1024,
            min_ghost_seconds: 5.0,
            max_live_players: 32,
            live_ghosts: 64,
            login_grace: Duration::from_secs(30),
            max_unauthenticated: 32,
            max_unauthenticated_per_address: 4,
        }
    }
}

impl Limits {
    /// Time between two drawn frames.
    pub fn frame_interval(&self) -> Duration {
        Duration::from_secs_f64(1.0 / self.fps.clamp(1.0, 120.0))
    }
}

/// A token bucket: `rate` tokens per second, holding at most `rate` (one second of burst).
#[derive(Debug, Clone)]
pub struct Bucket {
    rate: f64,
    tokens: f64,
    last: Instant,
}

impl Bucket {
    /// A full bucket.
    pub fn new(rate: f64, now: Instant) -> Self {
        let rate = rate.max(1.0);
        Self { rate, tokens: rate, last: now }
    }

    /// Takes one token if there is one.
    pub fn take(&mut self, now: Instant) -> bool {
        let dt = now.saturating_duration_since(self.last).as_secs_f64();
        self.last = now;
        self.tokens = (self.tokens + dt * self.rate).min(self.rate);
        if self.tokens >= 1.0 {
            self.tokens -= 1.0;
            true
        } else {
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bucket_allows_a_burst_then_the_rate() {
        let t0 = Instant::now();
        let mut b = Bucket::new(10.0, t0);
        assert_eq!((0..20).filter(|_| b.take(t0)).count(), 10);
        assert!(b.take(t0 + Duration::from_millis(100)));
        assert!(!b.take(t0 + Duration::from_millis(100)));
        assert_eq!((0..20).filter(|_| b.take(t0 + Duration::from_secs(60))).count(), 10);
    }
}
