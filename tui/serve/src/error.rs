//! The error of `sds serve`: the shared library's failures, the SSH layer's, and what was being
//! done on top.

/// Why serving (or its load test) failed.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Loading the scenario, the agents or the room failed.
    #[error(transparent)]
    Run(#[from] sds_run::Error),
    /// The host key or the `authorized_keys` file could not be used.
    #[error(transparent)]
    Keys(#[from] crate::keys::KeyError),
    /// The SSH layer failed.
    #[error(transparent)]
    Ssh(#[from] russh::Error),
    /// A load-test client could not connect or talk.
    #[error(transparent)]
    Client(#[from] crate::client::ClientError),
    /// The live room's episode could not spawn.
    #[error(transparent)]
    Spawn(#[from] sds_core::episode::SpawnError),
    /// Network or process input and output failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// JSON could not be written.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// An option or a state is refused; the message names it.
    #[error("{0}")]
    Invalid(String),
    /// A step failed: `what` says which, the source why.
    #[error("{what}")]
    Context {
        /// What was being done (`listening on 0.0.0.0:22`).
        what: String,
        /// Why it failed.
        #[source]
        source: Box<Error>,
    },
}

/// A result with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

sds_run::error_context!(Error);

// The shared library's own failures that this crate meets directly.
sds_run::from_via_run!(Error::Run, sds_run::store::StoreError, sds_run::store::ReadError, sds_run::bounded::ReadError);
