//! The error of the lab: the shared library's failures, the trainers' and the file formats', and
//! what was being done on top.

/// Why a tournament, a training run or an evaluation failed.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Loading a scenario, the agents or a room, or running an episode, failed.
    #[error(transparent)]
    Run(#[from] sds_run::Error),
    /// A tournament file is malformed or names something that does not exist.
    #[error(transparent)]
    Tournament(#[from] crate::tournament::config::TournamentError),
    /// A tournament's results, manifest or summary could not be read or written.
    #[error(transparent)]
    Results(#[from] crate::tournament::results::ResultsError),
    /// A DQN checkpoint or model could not be read or written.
    #[error(transparent)]
    Dqn(#[from] sds_dqn::DqnError),
    /// The DQN trainer refused its settings.
    #[error(transparent)]
    DqnTrain(#[from] sds_dqn::train::TrainError),
    /// A predictor model could not be read or written.
    #[error(transparent)]
    Model(#[from] sds_predictor::model::ModelError),
    /// The predictor trainer refused its data or settings.
    #[error(transparent)]
    PredictorTrain(#[from] sds_predictor::train::TrainError),
    /// An ETH/UCY file is malformed.
    #[error(transparent)]
    EthUcy(#[from] sds_core::ethucy::EthUcyError),
    /// An episode could not spawn its agents.
    #[error(transparent)]
    Spawn(#[from] sds_core::episode::SpawnError),
    /// A chart could not be drawn.
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
    /// JSON could not be read or written.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// Files or directories could not be created, locked or written.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// A value given by the user, or a file's content, is refused; the message names it.
    #[error("{0}")]
    Invalid(String),
    /// A step failed: `what` says which, the source why.
    #[error("{what}")]
    Context {
        /// What was being done (`writing results/summary.json`, `episode e-3: agent robot`).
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
sds_run::from_via_run!(
    Error::Run,
    sds_run::store::StoreError,
    sds_run::store::ReadError,
    sds_run::bounded::ReadError,
    sds_core::scenario::ScenarioError,
    sds_host::HostError
);

/// Returns early with [`Error::Invalid`] unless `cond` holds.
macro_rules! ensure {
    ($cond:expr, $($arg:tt)*) => {
        if !$cond {
            return Err($crate::error::Error::Invalid(format!($($arg)*)));
        }
    };
}
pub(crate) use ensure;
