//! Errors from loading a plugin; faults while running are `AgentFault` values instead.

use std::path::PathBuf;

/// Why an agent could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum HostError {
    /// The bytes are not WebAssembly at all.
    #[error("agent {agent}: not a webassembly file (missing the `\\0asm` header)")]
    NotWasm {
        /// Agent name.
        agent: String,
    },
    /// A core module instead of a component.
    #[error(
        "agent {agent}: is a core webassembly module, not a component; build it with `cargo build --release --target wasm32-wasip2`"
    )]
    CoreModule {
        /// Agent name.
        agent: String,
    },
    /// The component does not implement the `sds:agent/agent` world.
    #[error("agent {agent}: does not implement world `sds:agent/agent@0.1.0`: {missing}")]
    WrongWorld {
        /// Agent name.
        agent: String,
        /// What is missing or extra, for example "missing export `act`".
        missing: String,
    },
    /// The component was built against another version of the interface.
    #[error("agent {agent}: built for {found}, but this host speaks {host}; rebuild it against agents/wit of this version", host = crate::INTERFACE_VERSION)]
    WrongVersion {
        /// Agent name.
        agent: String,
        /// The version the component imports, such as `sds:agent@0.2.0`.
        found: String,
    },
    /// The component imports an interface the sandbox does not offer.
    #[error("agent {agent}: imports `{import}`, which the sandbox does not provide")]
    UnknownImport {
        /// Agent name.
        agent: String,
        /// The import, such as `wasi:http/types@0.2.0`.
        import: String,
    },
    /// The component is larger than the host compiles.
    #[error("agent {agent}: the component is {bytes} bytes, more than the limit of {max} bytes")]
    TooLarge {
        /// Agent name.
        agent: String,
        /// Its size.
        bytes: u64,
        /// The limit, [`crate::MAX_COMPONENT_BYTES`].
        max: usize,
    },
    /// A load error of an agent file, naming the file.
    #[error("{}: {error}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        error: Box<HostError>,
    },
    /// Wasmtime could not compile or link the component.
    #[error("agent {agent}: {message}")]
    Compile {
        /// Agent name.
        agent: String,
        /// Wasmtime's explanation.
        message: String,
    },
    /// The engine could not be configured.
    #[error("cannot configure the webassembly engine: {0}")]
    Engine(String),
    /// The compiled-component cache could not be written.
    #[error("cannot write the component cache at {path}: {source}")]
    Cache {
        /// Cache file or folder.
        path: PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
    /// Reading an agent file failed.
    #[error("cannot read agent file {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
}
