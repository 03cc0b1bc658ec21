//! The error of the `sds-run` library: every cause kept as a typed source, with what was being
//! done on top, so `sds` prints one line (`reading scenario x.toml: x.toml:3:7: ...`).
//!
//! The other library crates (`sds-game`, `sds-serve`, `sds-lab`) wrap this error in their own and
//! get the same `context` methods from [`error_context!`](crate::error_context).

use crate::{bounded, store};

/// Why an `sds-run` operation failed.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read (not a regular file, too large, not text, or IO).
    #[error(transparent)]
    Read(#[from] bounded::ReadError),
    /// A recording file could not be read.
    #[error(transparent)]
    Recording(#[from] store::ReadError),
    /// The room store refused to list, read or save.
    #[error(transparent)]
    Store(#[from] store::StoreError),
    /// A scenario or map file is malformed.
    #[error(transparent)]
    Scenario(#[from] sds_core::scenario::ScenarioError),
    /// An episode could not spawn its agents.
    #[error(transparent)]
    Spawn(#[from] sds_core::episode::SpawnError),
    /// The WASM host refused a component or could not start.
    #[error(transparent)]
    Host(#[from] sds_host::HostError),
    /// JSON could not be written.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// Input or output failed where no file is involved (a terminal, a pipe).
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// A value given by the user is refused; the message names it.
    #[error("{0}")]
    Invalid(String),
    /// A step failed: `what` says which, the source why.
    #[error("{what}")]
    Context {
        /// What was being done (`reading scenario x.toml`, `episode 3: agent robot`).
        what: String,
        /// Why it failed.
        #[source]
        source: Box<Error>,
    },
}

/// A result with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Defines, for the error type `$error` of the calling crate (an enum with `Invalid(String)` and
/// `Context { what: String, source: Box<$error> }` variants), a `Context` trait whose
/// `context`/`with_context` add what was being done to any error that converts into `$error`,
/// and whose `Option` form turns a missing value into `Invalid`.
#[macro_export]
macro_rules! error_context {
    ($error:ident) => {
        /// Adds what was being done to a failure, keeping the failure as the source.
        pub trait Context<T> {
            /// Wraps the failure with `what`.
            fn context(self, what: impl Into<String>) -> ::std::result::Result<T, $error>;
            /// Wraps the failure with `what()`, computed only on failure.
            fn with_context<S: Into<String>>(self, what: impl FnOnce() -> S) -> ::std::result::Result<T, $error>;
        }

        impl<T, E: Into<$error>> Context<T> for ::std::result::Result<T, E> {
            fn context(self, what: impl Into<String>) -> ::std::result::Result<T, $error> {
                self.map_err(|e| $error::Context { what: what.into(), source: Box::new(e.into()) })
            }
            fn with_context<S: Into<String>>(self, what: impl FnOnce() -> S) -> ::std::result::Result<T, $error> {
                self.map_err(|e| $error::Context { what: what().into(), source: Box::new(e.into()) })
            }
        }

        impl<T> Context<T> for Option<T> {
            fn context(self, what: impl Into<String>) -> ::std::result::Result<T, $error> {
                self.ok_or_else(|| $error::Invalid(what.into()))
            }
            fn with_context<S: Into<String>>(self, what: impl FnOnce() -> S) -> ::std::result::Result<T, $error> {
                self.ok_or_else(|| $error::Invalid(what().into()))
            }
        }
    };
}

error_context!(Error);

/// Returns early with an [`Error::Invalid`] (or the calling crate's `Invalid`) built by `format!`.
#[macro_export]
macro_rules! bail {
    ($($arg:tt)*) => {
        return Err(Error::Invalid(format!($($arg)*)))
    };
}

/// Implements `From<T> for $error` for each listed type by way of the `$error::$variant` that
/// wraps [`Error`]: the crates built on `sds-run` meet its own error types directly too.
#[macro_export]
macro_rules! from_via_run {
    ($error:ident :: $variant:ident, $($t:ty),* $(,)?) => {$(
        impl From<$t> for $error {
            fn from(e: $t) -> Self {
                $error::$variant($crate::Error::from(e))
            }
        }
    )*};
}
