//! Checkpoints: the Q-network's tensors and what the agent needs to rebuild its features, as
//! safetensors with a `__metadata__` map.

use std::collections::BTreeMap;

use sds_nn::{Activation, Mlp, NnError, load_safetensors, save_safetensors};

use crate::features::{FEATURE_VERSION, FeatureKind, FeatureSpec};
use crate::qnet::{ACTIONS, QNet};

/// Value of the `format` metadata key.
pub const CHECKPOINT_FORMAT: &str = "sds-dqn";
/// Value of the `version` metadata key.
pub const CHECKPOINT_VERSION: u32 = 1;

/// Why a checkpoint could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DqnError {
    /// The safetensors data or its tensors are bad.
    #[error(transparent)]
    Nn(#[from] NnError),
    /// A metadata entry is missing or malformed.
    #[error("checkpoint metadata `{key}`: {reason}")]
    Metadata {
        /// The key.
        key: String,
        /// What is wrong.
        reason: String,
    },
    /// The network does not fit the features.
    #[error("checkpoint network: {0}")]
    Network(String),
}

/// What a checkpoint says besides its weights.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckpointMeta {
    /// `faithful`, `improved`, `rich`, or an ablation's name.
    pub variant: String,
    /// How the features were computed.
    pub features: FeatureSpec,
    /// The grid step (px per move) the network was trained with.
    pub grid_step: f64,
    /// Scenario trained on.
    pub scenario: String,
    /// Training episodes completed.
    pub episode: u64,
    /// Training seed.
    pub seed: u64,
    /// Further entries (the training configuration), kept as given.
    pub extra: BTreeMap<String, String>,
}

/// A Q-network with its metadata.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    /// The network.
    pub net: QNet,
    /// The metadata.
    pub meta: CheckpointMeta,
}

fn get<'a>(m: &'a BTreeMap<String, String>, key: &str) -> Result<&'a str, DqnError> {
    m.get(key).map(String::as_str).ok_or_else(|| DqnError::Metadata { key: key.into(), reason: "missing".into() })
}

fn num<T: std::str::FromStr>(m: &BTreeMap<String, String>, key: &str) -> Result<T, DqnError> {
    let s = get(m, key)?;
    s.parse().map_err(|_| DqnError::Metadata { key: key.into(), reason: format!("`{s}` is not a number") })
}

impl Checkpoint {
    /// The safetensors bytes.
    #[must_use]
    pub fn to_bytes(&self) -> Vec<u8> {
        let m = &self.meta;
        let mut meta = m.extra.clone();
        let (kind, k) = match m.features.kind {
            FeatureKind::Own => ("own", 0),
            FeatureKind::Rich { k } => ("rich", k),
        };
        for (key, value) in [
            ("format", CHECKPOINT_FORMAT.to_string()),
            ("version", CHECKPOINT_VERSION.to_string()),
            ("variant", m.variant.clone()),
            ("features", kind.to_string()),
            ("feature_version", FEATURE_VERSION.to_string()),
            ("neighbours", k.to_string()),
            ("width", m.features.width.to_string()),
            ("height", m.features.height.to_string()),
            ("pm_scale", m.features.pm_scale.to_string()),
            ("neighbour_range", m.features.neighbour_range.to_string()),
            ("position_cells", m.features.position_cells.to_string()),
            ("grid_step", m.grid_step.to_string()),
            ("scenario", m.scenario.clone()),
            ("episode", m.episode.to_string()),
            ("seed", m.seed.to_string()),
        ] {
            meta.insert(key.to_string(), value);
        }
        save_safetensors(&self.net.mlp.to_tensors(), &meta)
            .expect("a network's own tensors fill their shapes, the one thing the writer checks")
    }

    /// Reads a checkpoint, checking its format, feature version and network shape.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, DqnError> {
        let st = load_safetensors(bytes)?;
        let m = &st.metadata;
        let format = get(m, "format")?;
        if format != CHECKPOINT_FORMAT {
            return Err(DqnError::Metadata { key: "format".into(), reason: format!("`{format}` is not `sds-dqn`") });
        }
        let version: u32 = num(m, "version")?;
        if version != CHECKPOINT_VERSION {
            return Err(DqnError::Metadata { key: "version".into(), reason: format!("{version} is not supported") });
        }
        let fv: u32 = num(m, "feature_version")?;
        if fv != FEATURE_VERSION {
            return Err(DqnError::Metadata {
                key: "feature_version".into(),
                reason: format!("{fv}, but this agent computes version {FEATURE_VERSION}"),
            });
        }
        let kind = match get(m, "features")? {
            "own" => FeatureKind::Own,
            "rich" => FeatureKind::Rich { k: num(m, "neighbours")? },
            other => {
                return Err(DqnError::Metadata { key: "features".into(), reason: format!("unknown kind `{other}`") });
            }
        };
        let features = FeatureSpec {
            kind,
            width: num(m, "width")?,
            height: num(m, "height")?,
            pm_scale: num(m, "pm_scale")?,
            neighbour_range: num(m, "neighbour_range")?,
            // Checkpoints from before the one-hot option scaled the position.
            position_cells: if m.contains_key("position_cells") { num(m, "position_cells")? } else { 0 },
        };
        let mlp = Mlp::from_tensors(&st.tensors, Activation::Relu, Activation::Identity)?;
        if mlp.inputs() != features.inputs() || mlp.outputs() != ACTIONS.len() {
            return Err(DqnError::Network(format!(
                "{} inputs and {} outputs, but the features need {} inputs and 4 outputs",
                mlp.inputs(),
                mlp.outputs(),
                features.inputs()
            )));
        }
        let known = [
            "format",
            "version",
            "variant",
            "features",
            "feature_version",
            "neighbours",
            "width",
            "height",
            "pm_scale",
            "neighbour_range",
            "position_cells",
            "grid_step",
            "scenario",
            "episode",
            "seed",
        ];
        let extra =
            m.iter().filter(|(k, _)| !known.contains(&k.as_str())).map(|(k, v)| (k.clone(), v.clone())).collect();
        let meta = CheckpointMeta {
            variant: get(m, "variant")?.to_string(),
            features,
            grid_step: num(m, "grid_step")?,
            scenario: get(m, "scenario")?.to_string(),
            episode: num(m, "episode")?,
            seed: num(m, "seed")?,
            extra,
        };
        Ok(Self { net: QNet { mlp }, meta })
    }
}
