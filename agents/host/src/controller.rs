//! [`WasmController`]: one agent's sandbox, a fresh capped store per episode, faults as values.

use std::time::Duration;

use sds_core::agent::{
    ActOutput, AgentConfig, AgentFault, AgentInfo, Controller, FaultKind, MAX_DEBUG_POINTS, MAX_DEBUG_POLYLINES,
    Observation, Outcome,
};
use sds_core::dynamics::{Kinematics, validate_action};
use wasmtime::component::{ResourceTable, ResourceTableError};
use wasmtime::{Store, Trap};
use wasmtime_wasi::p2::pipe::MemoryOutputPipe;
use wasmtime_wasi::{Deterministic, HostWallClock, WasiCtx, WasiCtxBuilder, WasiCtxView, WasiView};

use crate::bindings::{Agent, types};
use crate::convert;
use crate::host::Plugin;
use crate::sandbox::{
    CapLimiter, MAX_COMPONENT_HANDLES, MAX_HOST_CALL_BYTES, MAX_HOST_RESOURCES, MAX_RANDOM_BYTES, charge_host_call,
    prefix,
};

/// Per-agent budgets; the scenario may set them per agent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Fuel (about one unit per wasm instruction) for instantiation plus `init`.
    pub init_fuel: u64,
    /// Fuel for each `act` call; running out faults with `OutOfFuel`.
    pub act_fuel: u64,
    /// Fuel for the `end-episode` call.
    pub end_fuel: u64,
    /// Linear-memory cap in bytes (default 64 MiB); hitting it faults with `Memory`.
    pub memory_bytes: usize,
    /// Wall-clock backstop for instantiation plus `init`; fuel decides outcomes, not this.
    pub init_deadline: Duration,
    /// Wall-clock backstop for each `act` call.
    pub act_deadline: Duration,
    /// Log lines kept per agent per episode (drained or not); later lines are counted, not kept.
    pub max_log_lines: usize,
    /// Longest kept log line in bytes; longer lines are cut.
    pub max_log_line: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            init_fuel: 2_000_000_000,
            act_fuel: 20_000_000,
            end_fuel: 1_000_000,
            memory_bytes: 64 << 20,
            init_deadline: Duration::from_secs(20),
            act_deadline: Duration::from_secs(2),
            max_log_lines: 1000,
            max_log_line: 1024,
        }
    }
}

impl Limits {
    /// The defaults with a scenario's per-agent overrides applied.
    pub fn from_scenario(overrides: &sds_core::scenario::Limits) -> Self {
        let defaults = Self::default();
        Self {
            init_fuel: overrides.init_fuel.unwrap_or(defaults.init_fuel),
            act_fuel: overrides.act_fuel.unwrap_or(defaults.act_fuel),
            memory_bytes: overrides.memory_mib.map_or(defaults.memory_bytes, |mib| (mib as usize) << 20),
            ..defaults
        }
    }
}

/// Severity of a guest log line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LogLevel {
    /// Debug detail.
    Debug,
    /// Information.
    Info,
    /// Something odd.
    Warn,
    /// Something wrong.
    Error,
    /// A line the guest wrote to standard error (panic messages land here).
    Stderr,
}

/// One line an agent logged.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogLine {
    /// Tick of the `act` call that logged it; `None` during `init` or `end-episode`.
    pub tick: Option<u64>,
    /// Severity.
    pub level: LogLevel,
    /// The text, cut to [`Limits::max_log_line`] bytes.
    pub message: String,
}

/// The wall clock stays at the Unix epoch: guests see no passing time. (The monotonic clock is
/// the virtual one of `crate::sandbox`, which wasmtime-wasi's clock setting does not reach.)
struct FrozenClock;

impl HostWallClock for FrozenClock {
    fn resolution(&self) -> Duration {
        Duration::from_secs(1)
    }
    fn now(&self) -> Duration {
        Duration::ZERO
    }
}

/// What a store holds: the WASI context, the limiter and the guest's log lines.
pub struct StoreState {
    wasi: WasiCtx,
    pub(crate) table: ResourceTable,
    limiter: CapLimiter,
    stderr: MemoryOutputPipe,
    log: Vec<LogLine>,
    dropped_lines: u64,
    tick: Option<u64>,
    max_log_lines: usize,
    pub(crate) max_log_line: usize,
    /// The guest's virtual monotonic clock in nanoseconds (see `crate::sandbox`).
    pub(crate) clock: u64,
}

/// Bytes of guest standard error kept per store (panic messages).
const STDERR_CAPACITY: usize = 16 * 1024;

impl StoreState {
    fn new(seed: u64, limits: &Limits) -> Self {
        let stderr = MemoryOutputPipe::new(STDERR_CAPACITY);
        let wasi = WasiCtxBuilder::new()
            .stdin(wasmtime_wasi::p2::pipe::ClosedInputStream)
            .stdout(std::io::empty())
            .stderr(stderr.clone())
            .secure_random(Deterministic::new(seed_bytes(seed, 0x5ec0)))
            .insecure_random(Deterministic::new(seed_bytes(seed, 0x1a5e)))
            .insecure_random_seed(u128::from(seed) << 64 | u128::from(seed.rotate_left(17)))
            .wall_clock(FrozenClock)
            .max_random_size(MAX_RANDOM_BYTES)
            .allow_tcp(false)
            .allow_udp(false)
            .allow_ip_name_lookup(false)
            .build();
        let mut table = ResourceTable::new();
        table.set_max_capacity(MAX_HOST_RESOURCES);
        Self {
            wasi,
            table,
            limiter: CapLimiter::new(limits.memory_bytes),
            stderr,
            log: Vec::new(),
            dropped_lines: 0,
            tick: None,
            max_log_lines: limits.max_log_lines,
            max_log_line: limits.max_log_line,
            clock: 0,
        }
    }

    /// Keeps a line already cut to `max_log_line` bytes, or counts it as dropped.
    pub(crate) fn push_line(&mut self, level: LogLevel, message: String) {
        if self.log.len() >= self.max_log_lines {
            self.dropped_lines += 1;
            return;
        }
        self.log.push(LogLine { tick: self.tick, level, message });
    }
}

/// 256 bytes from SplitMix64, the cycle behind the guest's random sources.
fn seed_bytes(seed: u64, stream: u64) -> Vec<u8> {
    let mut state = seed ^ stream.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    let mut out = Vec::with_capacity(256);
    for _ in 0..32 {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        out.extend_from_slice(&z.to_le_bytes());
    }
    out
}

impl WasiView for StoreState {
    fn ctx(&mut self) -> WasiCtxView<'_> {
        WasiCtxView { ctx: &mut self.wasi, table: &mut self.table }
    }
}

impl types::Host for StoreState {}

/// A live sandbox: the store and the instance inside it.
struct Live {
    store: Store<StoreState>,
    agent: Agent,
}

/// A WebAssembly agent behind the [`Controller`] interface.
///
/// `init` builds a fresh store (a new episode); any fault drops the store for good, and every
/// later `act` returns the same fault without entering the guest.
pub struct WasmController {
    plugin: Plugin,
    limits: Limits,
    live: Option<Live>,
    fault: Option<AgentFault>,
    kinematics: Kinematics,
    log: Vec<LogLine>,
    /// Lines kept this episode, drained or not: the bound is per episode, not per drain.
    kept_lines: usize,
    dropped_lines: u64,
    init_fuel_used: Option<u64>,
}

impl std::fmt::Debug for WasmController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WasmController")
            .field("plugin", &self.plugin)
            .field("limits", &self.limits)
            .field("fault", &self.fault)
            .finish()
    }
}

/// Which call a fault happened in, for the message.
#[derive(Clone, Copy)]
enum Phase {
    Init,
    Act(u64),
}

impl Phase {
    fn describe(self) -> String {
        match self {
            Phase::Init => "init".to_owned(),
            Phase::Act(tick) => format!("act at tick {tick}"),
        }
    }
}

impl WasmController {
    pub(crate) fn new(plugin: Plugin, limits: Limits) -> Self {
        Self {
            plugin,
            limits,
            live: None,
            fault: None,
            kinematics: Kinematics::Unicycle,
            log: Vec::new(),
            kept_lines: 0,
            dropped_lines: 0,
            init_fuel_used: None,
        }
    }

    /// The plugin's name.
    pub fn name(&self) -> &str {
        self.plugin.name()
    }

    /// The fault that stopped this agent, if any.
    pub fn fault(&self) -> Option<&AgentFault> {
        self.fault.as_ref()
    }

    /// Fuel used by instantiation plus the last `init`.
    pub fn init_fuel_used(&self) -> Option<u64> {
        self.init_fuel_used
    }

    /// Takes the log lines collected so far (including guest standard error).
    pub fn drain_log(&mut self) -> Vec<LogLine> {
        self.collect_log();
        std::mem::take(&mut self.log)
    }

    /// Log lines dropped so far (over every episode) because the bound [`Limits::max_log_lines`] was reached.
    pub fn dropped_log_lines(&self) -> u64 {
        self.dropped_lines
    }

    fn ticks(&self, deadline: Duration) -> u64 {
        let tick = self.plugin.epoch_tick.as_nanos().max(1);
        u64::try_from(deadline.as_nanos().div_ceil(tick)).unwrap_or(u64::MAX / 2).saturating_add(1)
    }

    /// Moves log lines out of the live store into the controller.
    fn collect_log(&mut self) {
        if let Some(live) = &mut self.live {
            let state = live.store.data_mut();
            let room = self.limits.max_log_lines.saturating_sub(self.kept_lines);
            let take = state.log.len().min(room);
            self.dropped_lines += state.dropped_lines + (state.log.len() - take) as u64;
            state.dropped_lines = 0;
            self.kept_lines += take;
            self.log.extend(state.log.drain(..take));
            state.log.clear();
        }
    }

    /// Records a fault, keeps the guest's last words, and drops the store.
    fn fail(&mut self, fault: AgentFault) -> AgentFault {
        self.collect_log();
        if let Some(live) = self.live.take() {
            self.keep_stderr(live.store.data());
        }
        self.fault = Some(fault.clone());
        fault
    }

    /// Copies what the guest wrote to standard error into the log.
    fn keep_stderr(&mut self, state: &StoreState) {
        let stderr = state.stderr.contents();
        let text = String::from_utf8_lossy(&stderr);
        for line in text.lines().filter(|l| !l.trim().is_empty()) {
            if self.kept_lines < self.limits.max_log_lines {
                self.kept_lines += 1;
                let message = prefix(line, self.limits.max_log_line).to_owned();
                self.log.push(LogLine { tick: None, level: LogLevel::Stderr, message });
            } else {
                self.dropped_lines += 1;
            }
        }
    }
}

/// Turns a wasmtime error from a call into a fault of the right kind.
fn classify(agent: &str, limits: &Limits, state: &StoreState, error: &wasmtime::Error, phase: Phase) -> AgentFault {
    let during = phase.describe();
    if state.limiter.hit_cap {
        return AgentFault::new(
            FaultKind::Memory,
            format!("agent {agent} hit the memory cap of {} bytes during {during}", limits.memory_bytes),
        );
    }
    // Wasmtime's error for a too large copy out of guest memory is a private type: match its text.
    let text = format!("{error:#}");
    if text.contains("fuel allocated for hostcalls") {
        return AgentFault::new(
            FaultKind::Memory,
            format!(
                "agent {agent} passed more than {MAX_HOST_CALL_BYTES} bytes to the host in one call during {during} \
                 (a log line or debug drawing that large)"
            ),
        );
    }
    if error.downcast_ref::<ResourceTableError>().is_some() || text.contains("resource table has no free keys") {
        return AgentFault::new(
            FaultKind::Memory,
            format!("agent {agent} held more than {MAX_HOST_RESOURCES} host resources at once during {during}"),
        );
    }
    let panic_line = panic_message(&state.stderr.contents());
    match error.downcast_ref::<Trap>() {
        Some(Trap::OutOfFuel) => {
            let budget = match phase {
                Phase::Init => limits.init_fuel,
                Phase::Act(_) => limits.act_fuel,
            };
            AgentFault::new(
                FaultKind::OutOfFuel,
                format!("agent {agent} ran out of fuel ({budget} units) during {during}"),
            )
        }
        Some(Trap::Interrupt) => AgentFault::new(
            FaultKind::Deadline,
            format!("agent {agent} passed the wall-clock deadline during {during}"),
        ),
        Some(Trap::StackOverflow) => {
            AgentFault::new(FaultKind::StackOverflow, format!("agent {agent} overflowed its stack during {during}"))
        }
        Some(trap) => {
            let kind = match phase {
                Phase::Init => FaultKind::Init,
                Phase::Act(_) => FaultKind::Trap,
            };
            let reason = match panic_line {
                Some(p) => format!("{trap} ({p})"),
                None => trap.to_string(),
            };
            AgentFault::new(kind, format!("agent {agent} trapped during {during}: {}", lower(&reason)))
        }
        None => AgentFault::new(
            FaultKind::Other,
            format!("agent {agent} failed during {during}: {}", lower(&format!("{error:#}"))),
        ),
    }
}

/// Lower-cases the first letter, for messages built from wasmtime's text.
fn lower(s: &str) -> String {
    let mut chars = s.chars();
    match chars.next() {
        Some(c) => c.to_lowercase().chain(chars).collect(),
        None => String::new(),
    }
}

/// The message of a Rust panic, from the guest's standard error.
fn panic_message(stderr: &[u8]) -> Option<String> {
    let text = String::from_utf8_lossy(stderr);
    let mut lines = text.lines();
    while let Some(line) = lines.next() {
        if line.contains("panicked at") {
            let message = lines.next().unwrap_or("").trim().to_owned();
            return Some(format!("panicked: {message}"));
        }
    }
    None
}

/// What a refusal's message says after the agent's name: `init` returned an error, which is the
/// agent's verdict on its configuration (a parameter, a goal), not a misbehaviour.
const REFUSED: &str = "refused to play";

/// True when `fault` is an agent refusing its configuration at `init` (as opposed to trapping,
/// running out of fuel or memory there): the configuration, not the agent, needs fixing.
pub fn is_refusal(fault: &AgentFault) -> bool {
    fault.kind == FaultKind::Init && fault.message.contains(&format!(" {REFUSED}: "))
}

impl Controller for WasmController {
    fn init(&mut self, config: &AgentConfig) -> Result<AgentInfo, AgentFault> {
        // A new episode: a fresh store, a clean slate.
        self.collect_log();
        self.live = None;
        self.fault = None;
        self.init_fuel_used = None;
        self.kept_lines = self.log.len();
        self.kinematics = config.kinematics;

        let mut store = Store::new(self.plugin.pre.engine(), StoreState::new(config.seed, &self.limits));
        store.limiter(|s| &mut s.limiter);
        store.call_hook(charge_host_call);
        store.set_hostcall_fuel(MAX_HOST_CALL_BYTES);
        store.set_max_component_handles(MAX_COMPONENT_HANDLES);
        let fuel_set = store.set_fuel(self.limits.init_fuel);
        if let Err(e) = fuel_set {
            return Err(self.fail(AgentFault::new(FaultKind::Other, format!("{e:#}"))));
        }
        store.set_epoch_deadline(self.ticks(self.limits.init_deadline));

        let agent = match self.plugin.pre.instantiate(&mut store) {
            Ok(agent) => agent,
            Err(e) => {
                let fault = classify(self.plugin.name(), &self.limits, store.data(), &e, Phase::Init);
                self.keep_stderr(store.data());
                return Err(self.fail(fault));
            }
        };
        let mut live = Live { store, agent };
        let result = live.agent.call_init(&mut live.store, &convert::config(config));
        self.init_fuel_used = Some(self.limits.init_fuel.saturating_sub(live.store.get_fuel().unwrap_or(0)));
        let outcome = match result {
            Ok(Ok(info)) => Ok(info),
            Ok(Err(reason)) => {
                Err(AgentFault::new(FaultKind::Init, format!("agent {} {REFUSED}: {reason}", self.plugin.name())))
            }
            Err(e) => Err(classify(self.plugin.name(), &self.limits, live.store.data(), &e, Phase::Init)),
        };
        self.live = Some(live);
        match outcome {
            Ok(info) => {
                self.collect_log();
                Ok(convert::info(info))
            }
            Err(fault) => Err(self.fail(fault)),
        }
    }

    fn act(&mut self, observation: &Observation) -> Result<ActOutput, AgentFault> {
        if let Some(fault) = &self.fault {
            return Err(fault.clone());
        }
        let tick = observation.tick;
        let act_fuel = self.limits.act_fuel;
        let deadline = self.ticks(self.limits.act_deadline);
        let Some(live) = self.live.as_mut() else {
            return Err(self.fail(AgentFault::new(
                FaultKind::Other,
                format!("agent {} was asked to act before init", self.plugin.name()),
            )));
        };
        live.store.data_mut().tick = Some(tick);
        if let Err(e) = live.store.set_fuel(act_fuel) {
            let fault = AgentFault::new(FaultKind::Other, format!("{e:#}"));
            return Err(self.fail(fault));
        }
        live.store.set_epoch_deadline(deadline);
        let wit_obs = convert::observation(observation);
        let result = live.agent.call_act(&mut live.store, &wit_obs);
        let fuel = act_fuel.saturating_sub(live.store.get_fuel().unwrap_or(0));
        live.store.data_mut().tick = None;
        let action = match result {
            Ok(action) => action,
            Err(e) => {
                let fault = classify(self.plugin.name(), &self.limits, live.store.data(), &e, Phase::Act(tick));
                return Err(self.fail(fault));
            }
        };
        self.collect_log();
        let agent = self.plugin.name().to_owned();
        if let Err(reason) = check_debug(&action.debug) {
            return Err(self
                .fail(AgentFault::new(FaultKind::OversizedDebug, format!("agent {agent} at tick {tick}: {reason}"))));
        }
        let core_action = convert::motion(&action.motion);
        if let Err(e) = validate_action(core_action, self.kinematics) {
            return Err(
                self.fail(AgentFault::new(FaultKind::InvalidAction, format!("agent {agent} at tick {tick}: {e}")))
            );
        }
        Ok(ActOutput {
            action: core_action,
            debug: action.debug.iter().map(convert::polyline).collect(),
            fuel: Some(fuel),
        })
    }

    fn end_episode(&mut self, outcome: Outcome) {
        let deadline = self.ticks(self.limits.act_deadline);
        let end_fuel = self.limits.end_fuel;
        if self.fault.is_none()
            && let Some(live) = self.live.as_mut()
        {
            // Errors in end-episode are ignored by contract; the store goes either way.
            if live.store.set_fuel(end_fuel).is_ok() {
                live.store.set_epoch_deadline(deadline);
                let _ = live.agent.call_end_episode(&mut live.store, convert::outcome(outcome));
            }
        }
        self.collect_log();
        self.live = None;
    }
}

/// Longest accepted polyline label, in bytes.
const MAX_LABEL_BYTES: usize = 256;

/// Refuses drawing beyond the bounds of `sds_core::agent`, before converting it.
fn check_debug(debug: &[types::Polyline]) -> Result<(), String> {
    if debug.len() > MAX_DEBUG_POLYLINES {
        return Err(format!("debug drawing has {} polylines, more than {MAX_DEBUG_POLYLINES}", debug.len()));
    }
    let points: usize = debug.iter().map(|p| p.points.len()).sum();
    if points > MAX_DEBUG_POINTS {
        return Err(format!("debug drawing has {points} points, more than {MAX_DEBUG_POINTS}"));
    }
    if let Some(p) = debug.iter().find(|p| p.label.len() > MAX_LABEL_BYTES) {
        return Err(format!("debug label of {} bytes, more than {MAX_LABEL_BYTES}", p.label.len()));
    }
    Ok(())
}
