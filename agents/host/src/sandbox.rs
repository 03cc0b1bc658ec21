//! The sandbox's bounds on host resources: fuel per host call, the guest's virtual clock, the
//! memory and table limiter, and the `log` import that never copies more than it keeps.
//!
//! Every bound here is decided by the guest's own actions (fuel, bytes, counts), never by the wall
//! clock, so a hostile guest faults at the same tick on every machine. The measured figures behind
//! the constants are in the limits table of `agents/README.md`.

use std::borrow::Cow;

use wasmtime::component::{HasSelf, Linker, Resource, ResourceTable, WasmStr};
use wasmtime::{CallHook, ResourceLimiter, StoreContextMut, Trap};
use wasmtime_wasi::p2::bindings::clocks::monotonic_clock;
use wasmtime_wasi::p2::{DynPollable, Pollable, subscribe};

use crate::bindings::types;
use crate::controller::{LogLevel, StoreState};

/// Fuel charged for every call from the guest into the host (WASI, `log`, memory growth).
///
/// A host call may make the host copy or check up to [`MAX_HOST_CALL_BYTES`]; without a charge
/// in proportion, a guest spinning on a cheap call (a zero-length sleep, a long log line) would
/// use little fuel and much wall time. With it one `act` (20 M fuel) makes at most 2,000 host
/// calls, which move at most 256 MiB.
pub const HOST_CALL_FUEL: u64 = 10_000;

/// Bytes a guest may hand to the host in one call (a log line, a debug drawing, a stream write).
///
/// Wasmtime copies strings and lists out of guest memory before the host sees them; this caps
/// that copy (counted in host bytes). The largest legal debug drawing is about 85 KB.
pub const MAX_HOST_CALL_BYTES: usize = 128 << 10;

/// Entries a guest may have at once in the host's table of WASI resources (a clock pollable is
/// two, a stream one); Rust guests hold a handful.
pub const MAX_HOST_RESOURCES: usize = 2_000;

/// Component-model handles a guest may hold at once (wasmtime's default is 100,000).
pub const MAX_COMPONENT_HANDLES: usize = 10_000;

/// Bytes one `get-random-bytes` call may ask for (wasmtime's default is 64 MiB, allocated on the host).
pub const MAX_RANDOM_BYTES: u64 = 1 << 20;

/// Table elements a guest may have across all its tables; far above what Rust guests use.
pub const MAX_TABLE_ELEMENTS: usize = 100_000;

/// Core instances, memories and tables per store; far above what Rust guests use (a handful).
pub const MAX_INSTANCES: usize = 1_000;
/// See [`MAX_INSTANCES`].
pub const MAX_MEMORIES: usize = 100;
/// See [`MAX_INSTANCES`].
pub const MAX_TABLES: usize = 1_000;

/// Memory limiter over the sum of every linear memory and table of the store, which remembers
/// whether the guest ran into the cap.
pub(crate) struct CapLimiter {
    pub(crate) memory_bytes: usize,
    pub(crate) memory_used: usize,
    pub(crate) table_elements: usize,
    pub(crate) hit_cap: bool,
}

impl CapLimiter {
    pub(crate) fn new(memory_bytes: usize) -> Self {
        Self { memory_bytes, memory_used: 0, table_elements: 0, hit_cap: false }
    }
}

impl ResourceLimiter for CapLimiter {
    fn memory_growing(&mut self, current: usize, desired: usize, _maximum: Option<usize>) -> wasmtime::Result<bool> {
        // A component may hold several memories: the cap is on their sum, not on each.
        let total = self.memory_used.saturating_sub(current).saturating_add(desired);
        if total > self.memory_bytes {
            self.hit_cap = true;
            return Ok(false);
        }
        self.memory_used = total;
        Ok(true)
    }

    fn table_growing(&mut self, current: usize, desired: usize, _maximum: Option<usize>) -> wasmtime::Result<bool> {
        let total = self.table_elements.saturating_sub(current).saturating_add(desired);
        if total > MAX_TABLE_ELEMENTS {
            // A refused table grow returns -1 to the guest, which decides what to do.
            return Ok(false);
        }
        self.table_elements = total;
        Ok(true)
    }

    fn instances(&self) -> usize {
        MAX_INSTANCES
    }

    fn tables(&self) -> usize {
        MAX_TABLES
    }

    fn memories(&self) -> usize {
        MAX_MEMORIES
    }
}

/// The call hook: charges [`HOST_CALL_FUEL`] on every entry into the host, and runs the guest out
/// of fuel when it cannot pay.
pub(crate) fn charge_host_call(mut cx: StoreContextMut<'_, StoreState>, hook: CallHook) -> wasmtime::Result<()> {
    if !matches!(hook, CallHook::CallingHost) {
        return Ok(());
    }
    let fuel = cx.get_fuel()?;
    if fuel < HOST_CALL_FUEL {
        cx.set_fuel(0)?;
        return Err(Trap::OutOfFuel.into());
    }
    cx.set_fuel(fuel - HOST_CALL_FUEL)
}

/// A pollable that is ready at once: waits on the virtual clock never block the host thread.
struct Ready;

impl Pollable for Ready {
    // The signature `#[async_trait]` would write, spelled out to spare a proc-macro dependency.
    fn ready<'life, 'future>(
        &'life mut self,
    ) -> std::pin::Pin<Box<dyn std::future::Future<Output = ()> + Send + 'future>>
    where
        'life: 'future,
        Self: 'future,
    {
        Box::pin(std::future::ready(()))
    }
}

fn ready_pollable(table: &mut ResourceTable) -> wasmtime::Result<Resource<DynPollable>> {
    let ready = table.push(Ready)?;
    subscribe(table, ready)
}

/// The guest's monotonic clock is virtual: it starts at zero in each store and moves only when
/// the guest subscribes to it, by exactly the time asked for, at once. `std::thread::sleep(d)`
/// returns immediately with the clock `d` later (saturating at `u64::MAX` nanoseconds, which is
/// where `Duration::MAX` ends); every wait costs [`HOST_CALL_FUEL`] per host call like any call.
impl monotonic_clock::Host for StoreState {
    fn now(&mut self) -> wasmtime::Result<monotonic_clock::Instant> {
        Ok(self.clock)
    }

    fn resolution(&mut self) -> wasmtime::Result<monotonic_clock::Duration> {
        Ok(1)
    }

    fn subscribe_instant(&mut self, when: monotonic_clock::Instant) -> wasmtime::Result<Resource<DynPollable>> {
        self.clock = self.clock.max(when);
        ready_pollable(&mut self.table)
    }

    fn subscribe_duration(&mut self, duration: monotonic_clock::Duration) -> wasmtime::Result<Resource<DynPollable>> {
        self.clock = self.clock.saturating_add(duration);
        ready_pollable(&mut self.table)
    }
}

/// Replaces wasmtime-wasi's monotonic clock (whose pollables sleep on the host) with the virtual one.
pub(crate) fn add_virtual_clock(linker: &mut Linker<StoreState>) -> wasmtime::Result<()> {
    linker.allow_shadowing(true);
    let added = monotonic_clock::add_to_linker::<StoreState, HasSelf<StoreState>>(linker, |s| s);
    linker.allow_shadowing(false);
    added
}

/// The `log` import over the guest's own memory: only the kept prefix of a line is copied.
pub(crate) fn add_log(linker: &mut Linker<StoreState>) -> wasmtime::Result<()> {
    crate::bindings::sds::agent::types::add_to_linker::<StoreState, HasSelf<StoreState>>(linker, |s| s)?;
    linker.root().func_wrap(
        "log",
        |mut cx: StoreContextMut<'_, StoreState>,
         (level, message): (types::LogLevel, WasmStr)|
         -> wasmtime::Result<()> {
            let level = match level {
                types::LogLevel::Debug => LogLevel::Debug,
                types::LogLevel::Info => LogLevel::Info,
                types::LogLevel::Warn => LogLevel::Warn,
                types::LogLevel::Error => LogLevel::Error,
            };
            let max = cx.data().max_log_line;
            let kept = {
                let text: Cow<'_, str> = message.to_str(&cx)?;
                prefix(&text, max).to_owned()
            };
            cx.data_mut().push_line(level, kept);
            Ok(())
        },
    )
}

/// The longest prefix of `s` of at most `max` bytes that ends on a character boundary.
pub(crate) fn prefix(s: &str, max: usize) -> &str {
    if s.len() <= max {
        return s;
    }
    let mut cut = max;
    while !s.is_char_boundary(cut) {
        cut -= 1;
    }
    &s[..cut]
}
