//! Misbehaving agents for the sandbox tests, one per `mode` parameter.
//!
//! From the tick given by the `tick` parameter (default 3), the agent misbehaves as `mode` says:
//! `loop` (never returns), `memory` (allocates without end), `panic`, `unreachable`, `nan`
//! (a NaN action), `debug` (oversized debug drawing), `stack` (unbounded recursion). `init-panic`
//! panics in init, `init-refuse` returns an error from init. Two well-behaved modes feed the
//! determinism tests: `hashmap` walks a std `HashMap` (whose order comes from the seeded random
//! source) and `random` hashes the tick with a fresh `RandomState`; both encode what they saw in
//! the action. Before the misbehaving tick every mode walks forward slowly.
//!
//! The host-surface modes probe what a guest can ask of the host outside wasm: `sleep` (20 s in
//! `act`), `init-sleep` (20 s in `init`), `sleep-forever` (`Duration::MAX` in `act`),
//! `init-sleep-forever`, `poll` (an hour's pollable waited on with `poll` and `block`),
//! `log-flood` (ten log lines of `bytes` bytes per tick, default 4 MiB), `log-spam` (1000 log lines
//! of 64 KiB per tick),
//! `stdio-flood` (512 KiB to stdout and stderr per tick), `random-flood` (asks the host for
//! `u64::MAX` random bytes), `resource-leak` (clock pollables never dropped). `walk` only walks:
//! the modes the host neutralises must act exactly like it.
#![cfg_attr(
    target_arch = "wasm32",
    allow(unsafe_code, reason = "wit-bindgen's generated import glue, expanded in this crate")
)]

#[cfg(target_arch = "wasm32")]
mod wasi_imports {
    //! The WASI calls made directly, from `wit/hostile.wit`.
    #![allow(missing_docs, reason = "generated code")]
    wit_bindgen::generate!({ path: "wit", world: "hostile-imports", generate_all });
}

use std::collections::HashMap;
use std::hash::{BuildHasher, RandomState};
use std::hint::black_box;
use std::io::Write as _;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use sds_sdk::{Action, Agent, AgentInfo, Config, LogLevel, Observation, Vec2, log};

/// How the agent misbehaves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// An endless loop.
    Loop,
    /// Allocates until the memory cap stops it.
    Memory,
    /// A Rust panic.
    Panic,
    /// A wasm `unreachable` instruction.
    Unreachable,
    /// A NaN action.
    Nan,
    /// Debug drawing beyond the bounds.
    Debug,
    /// Unbounded recursion.
    Stack,
    /// Panics in init.
    InitPanic,
    /// Returns an error from init.
    InitRefuse,
    /// Well-behaved: encodes a `HashMap`'s iteration order in its actions.
    HashMap,
    /// Well-behaved: encodes a fresh `RandomState`'s hash of the tick in its actions.
    Random,
    /// Well-behaved: walks forward slowly, every tick.
    Walk,
    /// Sleeps 20 s in every `act` from the tick on, then walks.
    Sleep,
    /// Sleeps 20 s in init, then walks.
    InitSleep,
    /// Sleeps `Duration::MAX` in `act`.
    SleepForever,
    /// Sleeps `Duration::MAX` in init.
    InitSleepForever,
    /// Waits on an hour's clock pollable with `poll` and `block`, then walks.
    Poll,
    /// Logs ten lines of the `bytes` parameter's length (default 4 MiB) per tick.
    LogFlood,
    /// Logs 1000 lines of 64 KiB per tick, then walks.
    LogSpam,
    /// Writes 512 KiB to stdout and stderr per tick, then walks.
    StdioFlood,
    /// Asks the host for `u64::MAX` random bytes.
    RandomFlood,
    /// Creates clock pollables and never drops them.
    ResourceLeak,
}

impl Mode {
    fn parse(s: &str) -> Option<Mode> {
        Some(match s {
            "loop" => Mode::Loop,
            "memory" => Mode::Memory,
            "panic" => Mode::Panic,
            "unreachable" => Mode::Unreachable,
            "nan" => Mode::Nan,
            "debug" => Mode::Debug,
            "stack" => Mode::Stack,
            "init-panic" => Mode::InitPanic,
            "init-refuse" => Mode::InitRefuse,
            "hashmap" => Mode::HashMap,
            "random" => Mode::Random,
            "walk" => Mode::Walk,
            "sleep" => Mode::Sleep,
            "init-sleep" => Mode::InitSleep,
            "sleep-forever" => Mode::SleepForever,
            "init-sleep-forever" => Mode::InitSleepForever,
            "poll" => Mode::Poll,
            "log-flood" => Mode::LogFlood,
            "log-spam" => Mode::LogSpam,
            "stdio-flood" => Mode::StdioFlood,
            "random-flood" => Mode::RandomFlood,
            "resource-leak" => Mode::ResourceLeak,
            _ => return None,
        })
    }
}

/// The hostile agent.
#[derive(Debug)]
pub struct Hostile {
    mode: Mode,
    from_tick: u64,
    /// Length of the log-flood lines.
    bytes: usize,
    hoard: Vec<Vec<u8>>,
}

/// Frames entered by the stack mode; touching it keeps the recursion from becoming a loop.
static DEPTH: AtomicU64 = AtomicU64::new(0);

#[inline(never)]
#[expect(unconditional_recursion, reason = "the stack mode overflows on purpose")]
fn recurse(depth: u64) -> u64 {
    DEPTH.fetch_add(1, Ordering::Relaxed);
    let below = recurse(depth + 1);
    DEPTH.fetch_sub(1, Ordering::Relaxed);
    below.wrapping_mul(3) ^ depth
}

/// Maps a 64-bit value to a speed in [0, 1], so it survives as a valid action.
fn encode(v: u64) -> f64 {
    (v % 1_000_003) as f64 / 1_000_003.0
}

impl Agent for Hostile {
    fn init(config: Config) -> Result<Self, String> {
        let name = config.param("mode").unwrap_or("panic");
        let mode = Mode::parse(name).ok_or_else(|| format!("unknown mode {name:?}"))?;
        let from_tick = match config.param("tick") {
            Some(t) => t.parse().map_err(|_| format!("tick {t:?} is not a number"))?,
            None => 3,
        };
        match mode {
            Mode::InitPanic => panic!("hostile agent panics in init"),
            Mode::InitRefuse => return Err("hostile agent refuses to play".to_owned()),
            Mode::InitSleep => timed_sleep(Duration::from_secs(20)),
            Mode::InitSleepForever => timed_sleep(Duration::MAX),
            _ => {}
        }
        let bytes = match config.param("bytes") {
            Some(b) => b.parse().map_err(|_| format!("bytes {b:?} is not a number"))?,
            None => 4 << 20,
        };
        log(LogLevel::Info, &format!("hostile mode {name} from tick {from_tick}"));
        Ok(Hostile { mode, from_tick, bytes, hoard: Vec::new() })
    }

    fn info(&self) -> AgentInfo {
        AgentInfo::new("hostile", env!("CARGO_PKG_VERSION"), "misbehaves on purpose, for tests")
    }

    fn act(&mut self, obs: &Observation) -> Action {
        match self.mode {
            Mode::HashMap => {
                let map: HashMap<u64, u64> = (0..32).map(|i| (i, i * i)).collect();
                let order = map.keys().fold(0u64, |acc, k| acc.wrapping_mul(31).wrapping_add(*k));
                return Action::unicycle(encode(order), encode(order.rotate_left(7)));
            }
            Mode::Random => {
                let h = RandomState::new().hash_one(obs.tick);
                return Action::unicycle(encode(h), encode(h >> 20));
            }
            _ => {}
        }
        let walk = Action::unicycle(0.5, 0.0);
        if obs.tick < self.from_tick {
            return walk;
        }
        match self.mode {
            Mode::Loop => {
                let mut n = 0u64;
                loop {
                    n = black_box(n.wrapping_add(1));
                }
            }
            Mode::Memory => loop {
                let chunk = vec![obs.tick as u8 | 1; 1 << 20];
                self.hoard.push(black_box(chunk));
            },
            Mode::Panic => panic!("hostile agent panics at tick {}", obs.tick),
            Mode::Unreachable => {
                #[cfg(target_arch = "wasm32")]
                core::arch::wasm32::unreachable();
                #[cfg(not(target_arch = "wasm32"))]
                unreachable!("the unreachable mode only makes sense in wasm");
            }
            Mode::Nan => Action::unicycle(f64::NAN, 0.0),
            Mode::Debug => {
                let mut action = Action::unicycle(0.0, 0.0);
                // Over both bounds (65 polylines, 4550 points), yet within what one host call may carry.
                for i in 0..65 {
                    let points = (0..70).map(|j| Vec2::new(f64::from(i), f64::from(j))).collect();
                    action = action.with_debug("flood", points);
                }
                action
            }
            Mode::Stack => {
                let depth = recurse(0);
                Action::unicycle(encode(depth), 0.0)
            }
            Mode::Walk | Mode::InitSleep | Mode::InitSleepForever => walk,
            Mode::Sleep => {
                timed_sleep(Duration::from_secs(20));
                walk
            }
            Mode::SleepForever => {
                timed_sleep(Duration::MAX);
                walk
            }
            Mode::Poll => {
                let start = Instant::now();
                host_poll();
                log(LogLevel::Info, &format!("waited {:?}", start.elapsed()));
                walk
            }
            Mode::LogFlood => {
                let line = "x".repeat(self.bytes);
                for _ in 0..10 {
                    log(LogLevel::Info, black_box(&line));
                }
                walk
            }
            Mode::LogSpam => {
                let line = "y".repeat(64 << 10);
                for _ in 0..1000 {
                    log(LogLevel::Warn, black_box(&line));
                }
                walk
            }
            Mode::StdioFlood => {
                let bytes = vec![b'z'; 512 << 10];
                // Errors are the point: the host refuses what it will not keep.
                let _ = std::io::stdout().write_all(&bytes);
                let _ = std::io::stderr().write_all(&bytes);
                walk
            }
            Mode::RandomFlood => {
                let bytes = host_random(u64::MAX);
                Action::unicycle(encode(bytes), 0.0)
            }
            Mode::ResourceLeak => {
                host_leak();
                walk
            }
            Mode::InitPanic | Mode::InitRefuse | Mode::HashMap | Mode::Random => {
                unreachable!("handled above")
            }
        }
    }
}

/// Sleeps and logs how long the guest's clock says it slept.
fn timed_sleep(duration: Duration) {
    let start = Instant::now();
    std::thread::sleep(duration);
    log(LogLevel::Info, &format!("slept {:?}", start.elapsed()));
}

/// Subscribes to an hour on the monotonic clock and waits for it twice: `poll`, then `block`.
fn host_poll() {
    #[cfg(target_arch = "wasm32")]
    {
        use wasi_imports::wasi::clocks::monotonic_clock;
        let hour = 3_600_000_000_000;
        let pollable = monotonic_clock::subscribe_duration(hour);
        let ready = wasi_imports::wasi::io::poll::poll(&[&pollable]);
        black_box(ready);
        pollable.block();
    }
}

/// Asks the host for `len` random bytes; returns their sum.
fn host_random(len: u64) -> u64 {
    #[cfg(target_arch = "wasm32")]
    {
        let bytes = wasi_imports::wasi::random::random::get_random_bytes(len);
        bytes.iter().map(|b| u64::from(*b)).sum()
    }
    #[cfg(not(target_arch = "wasm32"))]
    len
}

/// Creates clock pollables until something stops it, forgetting each one.
fn host_leak() {
    #[cfg(target_arch = "wasm32")]
    loop {
        std::mem::forget(wasi_imports::wasi::clocks::monotonic_clock::subscribe_duration(0));
    }
}

sds_sdk::export_agent!(Hostile);
