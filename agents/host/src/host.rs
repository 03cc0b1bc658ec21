//! The engine, the compiled-component cache and plugin loading with world checks.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use sha2::{Digest, Sha256};
use wasmtime::component::types::ComponentItem;
use wasmtime::component::{Component, Linker};
use wasmtime::{Config, Engine};

use crate::bindings::AgentPre;
use crate::controller::{Limits, StoreState, WasmController};
use crate::error::HostError;

/// Engine-wide settings; per-agent budgets are [`Limits`].
#[derive(Debug, Clone)]
pub struct HostConfig {
    /// Folder for compiled components; `None` compiles every load in memory only.
    pub cache_dir: Option<PathBuf>,
    /// Wasm stack cap in bytes; deeper recursion faults with `StackOverflow`.
    pub max_wasm_stack: usize,
    /// Period of the epoch ticker, the unit of the wall-clock deadlines in [`Limits`].
    pub epoch_tick: Duration,
    /// Rewrite every NaN a float instruction produces to one canonical bit pattern, so NaN
    /// payloads and signs are the same on every CPU architecture. Off by default: it makes
    /// float-heavy guests about five times slower (the `rrt-mpc` planner with its GRU predictor:
    /// 5.9 ms → 1.2 ms per tick), while results on one machine are deterministic either way and a
    /// NaN action is a fault whatever its bits; only a guest that branches on a NaN's sign or
    /// payload could behave differently on another architecture without it.
    pub nan_canonicalization: bool,
}

impl Default for HostConfig {
    fn default() -> Self {
        Self {
            cache_dir: None,
            max_wasm_stack: 512 * 1024,
            epoch_tick: Duration::from_millis(10),
            nan_canonicalization: false,
        }
    }
}

/// How often loads were served from the disk cache.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CacheStats {
    /// Loads that deserialised a cached artifact.
    pub hits: u64,
    /// Loads that compiled (and, with a cache folder, wrote an artifact).
    pub misses: u64,
}

#[derive(Debug, Default)]
struct Counters {
    hits: AtomicU64,
    misses: AtomicU64,
}

/// The WebAssembly engine shared by every agent, with its linker and cache.
///
/// Cheap to share by reference across threads; plugins keep the engine alive.
pub struct Host {
    engine: Engine,
    linker: Arc<Linker<StoreState>>,
    config: HostConfig,
    compat: String,
    counters: Counters,
}

impl std::fmt::Debug for Host {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Host").field("config", &self.config).finish()
    }
}

/// A loaded, checked and pre-instantiated agent component; clone it freely.
#[derive(Clone)]
pub struct Plugin {
    pub(crate) name: Arc<str>,
    pub(crate) pre: AgentPre<StoreState>,
    pub(crate) epoch_tick: Duration,
    interface_version: Option<String>,
    hash: Arc<str>,
}

impl std::fmt::Debug for Plugin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Plugin").field("name", &self.name).field("hash", &self.hash).finish()
    }
}

impl Plugin {
    /// The name the plugin was loaded under.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The WIT interface the component was built against, such as `sds:agent@0.1.0`, if it says.
    pub fn interface_version(&self) -> Option<&str> {
        self.interface_version.as_deref()
    }

    /// SHA-256 of the component bytes, in hex.
    pub fn hash(&self) -> &str {
        &self.hash
    }

    /// A fresh controller for one agent, with its own store per episode.
    pub fn controller(&self, limits: Limits) -> WasmController {
        WasmController::new(self.clone(), limits)
    }
}

/// Feeds `std::hash::Hash` output into SHA-256, to turn wasmtime's compatibility hash into a key.
struct ShaHasher(Sha256);

impl std::hash::Hasher for ShaHasher {
    fn finish(&self) -> u64 {
        0
    }
    fn write(&mut self, bytes: &[u8]) {
        self.0.update(bytes);
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Largest component the host compiles. Compile time grows with size (an 18 MB Python agent takes
/// about 15 s the first time), so this bounds the work a stranger's file can ask of the host.
pub const MAX_COMPONENT_BYTES: usize = 64 << 20;

/// Component-model binary: magic, then version 0x0d and layer 1.
const COMPONENT_HEADER: [u8; 8] = [0x00, 0x61, 0x73, 0x6d, 0x0d, 0x00, 0x01, 0x00];

impl Host {
    /// Builds the engine with the sandbox settings and starts the epoch ticker thread.
    pub fn new(config: HostConfig) -> Result<Self, HostError> {
        let mut wasm = Config::new();
        wasm.wasm_component_model(true)
            .consume_fuel(true)
            .epoch_interruption(true)
            .cranelift_nan_canonicalization(config.nan_canonicalization)
            .relaxed_simd_deterministic(true)
            .max_wasm_stack(config.max_wasm_stack);
        let engine = Engine::new(&wasm).map_err(|e| HostError::Engine(e.to_string()))?;

        let mut linker = Linker::new(&engine);
        let engine_error = |e: wasmtime::Error| HostError::Engine(e.to_string());
        wasmtime_wasi::p2::add_to_linker_sync(&mut linker).map_err(engine_error)?;
        crate::sandbox::add_virtual_clock(&mut linker).map_err(engine_error)?;
        crate::sandbox::add_log(&mut linker).map_err(engine_error)?;

        let mut hasher = ShaHasher(Sha256::new());
        std::hash::Hash::hash(&engine.precompile_compatibility_hash(), &mut hasher);
        let compat = hex(&hasher.0.finalize()[..8]);

        spawn_ticker(&engine, config.epoch_tick);
        Ok(Self { engine, linker: Arc::new(linker), config, compat, counters: Counters::default() })
    }

    /// How many loads hit or missed the disk cache so far.
    pub fn cache_stats(&self) -> CacheStats {
        CacheStats {
            hits: self.counters.hits.load(Ordering::Relaxed),
            misses: self.counters.misses.load(Ordering::Relaxed),
        }
    }

    /// True when loading these bytes will read a compiled artifact from the cache instead of compiling.
    pub fn is_cached(&self, bytes: &[u8]) -> bool {
        let hash = hex(&Sha256::digest(bytes));
        self.config.cache_dir.as_ref().is_some_and(|dir| dir.join(format!("{hash}-{}.cwasm", self.compat)).is_file())
    }

    /// Reads and loads an agent file; the file name (without extension) becomes its name, and a
    /// load error names the file.
    pub fn load_file(&self, path: &Path) -> Result<Plugin, HostError> {
        use std::io::Read as _;
        let in_file = |error: HostError| HostError::File { path: path.to_owned(), error: Box::new(error) };
        let read_error = |source| HostError::Read { path: path.to_owned(), source };
        let name =
            path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| path.display().to_string());
        // A FIFO or a device would block or never end: checked before opening (opening a FIFO
        // for reading waits for a writer) and again on the opened file (it may have been swapped
        // in between); a file that grows after the size check is still read no further than the
        // limit.
        let not_regular = || read_error(std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a regular file"));
        if !std::fs::metadata(path).map_err(read_error)?.is_file() {
            return Err(not_regular());
        }
        let file = std::fs::File::open(path).map_err(read_error)?;
        let meta = file.metadata().map_err(read_error)?;
        if !meta.is_file() {
            return Err(not_regular());
        }
        if meta.len() > MAX_COMPONENT_BYTES as u64 {
            return Err(in_file(HostError::TooLarge { agent: name, bytes: meta.len(), max: MAX_COMPONENT_BYTES }));
        }
        let mut bytes = Vec::with_capacity(meta.len() as usize);
        file.take(MAX_COMPONENT_BYTES as u64 + 1).read_to_end(&mut bytes).map_err(read_error)?;
        self.load(&name, &bytes).map_err(in_file)
    }

    /// Loads component bytes: checks the header and the world, compiles or reads the cache, and
    /// pre-instantiates against the sandbox linker.
    pub fn load(&self, name: &str, bytes: &[u8]) -> Result<Plugin, HostError> {
        let agent = name.to_owned();
        precheck(name, bytes)?;
        let hash = hex(&Sha256::digest(bytes));
        let component = self.compile(name, bytes, &hash)?;
        // Most telling first: another interface version explains every other mismatch, and an
        // import the sandbox lacks explains a refusal better than the exports it then misses.
        let interface_version = check_version(&self.engine, name, &component)?;
        let instance_pre = self.linker.instantiate_pre(&component).map_err(|e| unlinkable(&agent, &e))?;
        check_world(&self.engine, name, &component)?;
        let pre = AgentPre::new(instance_pre)
            .map_err(|e| HostError::WrongWorld { agent: agent.clone(), missing: format!("{e:#}") })?;
        Ok(Plugin { name: name.into(), pre, epoch_tick: self.config.epoch_tick, interface_version, hash: hash.into() })
    }

    fn compile(&self, name: &str, bytes: &[u8], hash: &str) -> Result<Component, HostError> {
        // One line: wasmtime's cause chain, joined.
        let compile_error = |e: wasmtime::Error| HostError::Compile {
            agent: name.to_owned(),
            message: lower_first(&format!("{e:#}").replace('\n', " ")),
        };
        let Some(dir) = &self.config.cache_dir else {
            self.counters.misses.fetch_add(1, Ordering::Relaxed);
            return Component::new(&self.engine, bytes).map_err(compile_error);
        };
        let path = dir.join(format!("{hash}-{}.cwasm", self.compat));
        if path.is_file()
            && let Ok(component) = deserialize_cached(&self.engine, &path)
        {
            self.counters.hits.fetch_add(1, Ordering::Relaxed);
            return Ok(component);
        }
        self.counters.misses.fetch_add(1, Ordering::Relaxed);
        let component = Component::new(&self.engine, bytes).map_err(compile_error)?;
        let artifact = component.serialize().map_err(compile_error)?;
        let cache_error = |source| HostError::Cache { path: path.clone(), source };
        std::fs::create_dir_all(dir).map_err(cache_error)?;
        // Write then rename, so a concurrent reader never sees half an artifact.
        let tmp = dir.join(format!("{hash}-{}.{}.tmp", self.compat, std::process::id()));
        std::fs::write(&tmp, &artifact).map_err(cache_error)?;
        std::fs::rename(&tmp, &path).map_err(cache_error)?;
        Ok(component)
    }
}

#[expect(
    unsafe_code,
    reason = "the file is named by our own hash and engine key and was written by `Host::compile`; \
              we never deserialise artifacts from elsewhere"
)]
fn deserialize_cached(engine: &Engine, path: &Path) -> wasmtime::Result<Component> {
    // SAFETY: only artifacts this host serialised land under this name in the cache folder.
    unsafe { Component::deserialize_file(engine, path) }
}

/// Refuses, without compiling, what the bytes alone show the host will refuse: too large, not a
/// component, unparsable, another interface version, or an import the sandbox never offers.
/// A large component takes seconds to compile, so this is also what decides whether a load will
/// compile at all (and say so).
pub fn precheck(name: &str, bytes: &[u8]) -> Result<(), HostError> {
    let agent = name.to_owned();
    if bytes.len() > MAX_COMPONENT_BYTES {
        return Err(HostError::TooLarge { agent, bytes: bytes.len() as u64, max: MAX_COMPONENT_BYTES });
    }
    if bytes.len() < 8 || bytes[..4] != COMPONENT_HEADER[..4] {
        return Err(HostError::NotWasm { agent });
    }
    if bytes[4..8] != COMPONENT_HEADER[4..8] {
        return Err(HostError::CoreModule { agent });
    }
    precheck_imports(name, bytes)
}

/// The import checks of [`precheck`], from the component's own import section.
fn precheck_imports(name: &str, bytes: &[u8]) -> Result<(), HostError> {
    let imports = own_imports(bytes).map_err(|e| HostError::Compile {
        agent: name.to_owned(),
        message: format!("failed to parse WebAssembly module: {e}"),
    })?;
    if let Some(found) = imports.iter().find_map(|i| version_of(i)).filter(|v| v != crate::INTERFACE_VERSION) {
        return Err(HostError::WrongVersion { agent: name.to_owned(), found });
    }
    // WASI interfaces the linker lacks (wasi:http) are named by the linker after compiling.
    match imports.into_iter().find(|i| !offered_or_wasi(i)) {
        Some(import) => Err(HostError::UnknownImport { agent: name.to_owned(), import }),
        None => Ok(()),
    }
}

/// The names of what the component itself imports (not its type imports, nor the imports of
/// the modules and components nested in it), read from the binary without validating or
/// compiling it.
fn own_imports(bytes: &[u8]) -> Result<Vec<String>, wasmparser::BinaryReaderError> {
    use wasmparser::Payload;
    let mut depth = 0usize;
    let mut names = Vec::new();
    for payload in wasmparser::Parser::new(0).parse_all(bytes) {
        match payload? {
            Payload::ModuleSection { .. } | Payload::ComponentSection { .. } => depth += 1,
            Payload::End(_) => depth = depth.saturating_sub(1),
            Payload::ComponentImportSection(reader) if depth == 0 => {
                for import in reader {
                    let import = import?;
                    // A world's `use` can import its types by name (`config`, ...): they need
                    // no definition from the host.
                    if !matches!(import.ty, wasmparser::ComponentTypeRef::Type(_)) {
                        names.push(import.name.name.to_owned());
                    }
                }
            }
            _ => {}
        }
    }
    Ok(names)
}

/// `sds:agent@V` for an import of the interface's types at version V.
fn version_of(import: &str) -> Option<String> {
    import.strip_prefix("sds:agent/types@").map(|v| format!("sds:agent@{v}"))
}

/// True for the imports of the world (`log`, the types) and for WASI, which the linker judges.
fn offered_or_wasi(import: &str) -> bool {
    import == "log" || import.starts_with("wasi:") || import.starts_with("sds:agent/types@")
}

/// The exports the `sds:agent/agent` world requires.
const REQUIRED_EXPORTS: [&str; 3] = ["init", "act", "end-episode"];

/// The interface version the component imports, refused when it is not the host's.
fn check_version(engine: &Engine, name: &str, component: &Component) -> Result<Option<String>, HostError> {
    let ty = component.component_type();
    let version = ty.imports(engine).find_map(|(import, _)| version_of(import));
    match version {
        Some(found) if found != crate::INTERFACE_VERSION => {
            Err(HostError::WrongVersion { agent: name.to_owned(), found })
        }
        version => Ok(version),
    }
}

/// Checks exports and imports against the world.
fn check_world(engine: &Engine, name: &str, component: &Component) -> Result<(), HostError> {
    let ty = component.component_type();
    let exports: Vec<(String, bool)> = ty
        .exports(engine)
        .map(|(n, item)| (n.to_owned(), matches!(item.ty, ComponentItem::ComponentFunc(_))))
        .collect();
    let mut problems = Vec::new();
    for required in REQUIRED_EXPORTS {
        match exports.iter().find(|(n, _)| n == required) {
            None => problems.push(format!("missing export `{required}`")),
            Some((_, false)) => problems.push(format!("export `{required}` is not a function")),
            Some(_) => {}
        }
    }
    for (import, _) in ty.imports(engine) {
        if offered_or_wasi(import) {
            continue;
        }
        problems.push(format!("imports `{import}`, which the sandbox does not provide"));
    }
    if problems.is_empty() {
        Ok(())
    } else {
        let found: Vec<&str> = exports.iter().map(|(n, _)| n.as_str()).collect();
        Err(HostError::WrongWorld {
            agent: name.to_owned(),
            missing: format!("{} (it exports: {})", problems.join(", "), found.join(", ")),
        })
    }
}

/// Lower-cases the first letter, for messages built from wasmtime's text.
fn lower_first(s: &str) -> String {
    let mut chars = s.chars();
    chars.next().map(|c| c.to_lowercase().chain(chars).collect()).unwrap_or_default()
}

/// The linker's refusal as one line: which import the sandbox lacks, when wasmtime says.
fn unlinkable(agent: &str, error: &wasmtime::Error) -> HostError {
    let text = format!("{error:#}");
    // Wasmtime says "component imports instance `wasi:http/types@0.2.0`, but a matching
    // implementation was not found in the linker"; the name between the first backticks is the news.
    let named = text.split('`').nth(1).filter(|_| text.contains("not found in the linker"));
    match named {
        Some(import) => HostError::UnknownImport { agent: agent.to_owned(), import: import.to_owned() },
        None => HostError::WrongWorld {
            agent: agent.to_owned(),
            missing: text.lines().next().unwrap_or_default().to_owned(),
        },
    }
}

/// Increments the engine's epoch every `tick` until the engine is dropped.
fn spawn_ticker(engine: &Engine, tick: Duration) {
    let weak = engine.weak();
    let spawned = std::thread::Builder::new().name("sds-epoch".into()).spawn(move || {
        while let Some(engine) = weak.upgrade() {
            engine.increment_epoch();
            drop(engine);
            std::thread::sleep(tick);
        }
    });
    // Without the ticker the deadline never fires; fuel still bounds every call.
    drop(spawned);
}
