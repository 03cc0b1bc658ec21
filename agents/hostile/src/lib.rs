//! Misbehaving agents for the sandbox tests, one per `mode` parameter.
//!
//! From the tick given by the `tick` parameter (default 3), the agent misbehaves as `mode` says:
//! `loop` (never returns), `memory` (allocates without end), `panic`, `unreachable`, `nan`
//! (a NaN action), `debug` (oversized debug drawing), `stack` (unbounded recursion). `init-panic`
//! panics in init, `init-refuse` returns an error from init. Two well-behaved modes feed the
//! determinism tests: `hashmap` walks a std `HashMap` (whose order comes from the seeded random
//! source) and `random` hashes the tick with a fresh `RandomState`; both encode what they saw in
//! the action. Before the misbehaving tick every mode walks forward slowly.

use std::collections::HashMap;
use std::hash::{BuildHasher, RandomState};
use std::hint::black_box;
use std::sync::atomic::{AtomicU64, Ordering};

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
            _ => return None,
        })
    }
}

/// The hostile agent.
#[derive(Debug)]
pub struct Hostile {
    mode: Mode,
    from_tick: u64,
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
            _ => {}
        }
        log(LogLevel::Info, &format!("hostile mode {name} from tick {from_tick}"));
        Ok(Hostile { mode, from_tick, hoard: Vec::new() })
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
        if obs.tick < self.from_tick {
            return Action::unicycle(0.5, 0.0);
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
                for i in 0..100 {
                    let points = (0..100).map(|j| Vec2::new(f64::from(i), f64::from(j))).collect();
                    action = action.with_debug("flood", points);
                }
                action
            }
            Mode::Stack => {
                let depth = recurse(0);
                Action::unicycle(encode(depth), 0.0)
            }
            Mode::InitPanic | Mode::InitRefuse | Mode::HashMap | Mode::Random => {
                unreachable!("handled above")
            }
        }
    }
}

sds_sdk::export_agent!(Hostile);
