//! A trained predictor as one safetensors file: the GRU network, its normalisation, and its metadata.
//!
//! Tensors: the network's (`gru0.*`, `gru1.*`, `dense0.*`, `dense1.*`, see `sds_nn::GruNet`)
//! and `norm.in_mean`, `norm.in_std` (`[inputs]`), `norm.out_mean`, `norm.out_std`
//! (`[outputs]`). The `__metadata__` holds `format = "sds-predictor"` and `meta`, the
//! [`ModelMeta`] as JSON, so a single file is a whole model.

use std::collections::BTreeMap;

use sds_nn::{GruNet, NnError, Rng, Tensor, load_safetensors, save_safetensors};
use sds_planning::GoalKind;
use serde::{Deserialize, Serialize};

use crate::features::{FEATURE_VERSION, FeatureConfig, Normalizer};

/// Value of the `format` metadata field.
pub const MODEL_FORMAT: &str = "sds-predictor";

/// Which agents a model predicts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GoalScope {
    /// Trained on, and used for, agents with this goal only (the paper's per-goal models).
    Goal(GoalName),
    /// One model for every goal, with the goal as a one-hot input.
    Conditioned,
    /// One model for every agent, goal known or not, without a goal input (ETH/UCY's people).
    Any,
}

/// One of the five social goals ([`GoalKind::SOCIAL`]) spelled as in scenarios, for the metadata.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GoalName(pub GoalKind);

impl Serialize for GoalName {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.0.name())
    }
}

impl<'de> Deserialize<'de> for GoalName {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        GoalKind::from_name(&name)
            .filter(|g| g.social_index().is_some())
            .map(GoalName)
            .ok_or_else(|| serde::de::Error::custom(format!("unknown social goal `{name}`")))
    }
}

impl GoalScope {
    /// The scope for one goal.
    pub fn goal(goal: GoalKind) -> Self {
        GoalScope::Goal(GoalName(goal))
    }

    /// The file stem: the goal's name or `conditioned`.
    pub fn name(&self) -> &'static str {
        match self {
            GoalScope::Goal(g) => g.0.name(),
            GoalScope::Conditioned => "conditioned",
            GoalScope::Any => "any",
        }
    }

    /// The scope spelled `name` (a goal name or `conditioned`).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "conditioned" => Some(GoalScope::Conditioned),
            "any" => Some(GoalScope::Any),
            _ => GoalKind::from_name(name).filter(|g| g.social_index().is_some()).map(Self::goal),
        }
    }

    /// True if the model is meant for agents with `goal`.
    pub fn covers(&self, goal: GoalKind) -> bool {
        match self {
            GoalScope::Goal(g) => g.0 == goal,
            GoalScope::Conditioned | GoalScope::Any => true,
        }
    }
}

/// What a model is and how it was made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelMeta {
    /// [`FEATURE_VERSION`] at training time.
    pub feature_version: u32,
    /// The window and target shape.
    pub features: FeatureConfig,
    /// The goal it predicts, or conditioned.
    pub scope: GoalScope,
    /// Training seed.
    pub seed: u64,
    /// Epochs run.
    pub epochs: usize,
    /// Epoch (1-based) whose weights were kept; 0 if untrained.
    pub best_epoch: usize,
    /// Training loss per epoch (normalised MSE).
    pub train_loss: Vec<f32>,
    /// Validation loss per epoch (normalised MSE).
    pub val_loss: Vec<f32>,
    /// Training samples used.
    pub train_samples: usize,
    /// Validation samples used.
    pub val_samples: usize,
}

impl ModelMeta {
    /// Metadata of a fresh, untrained model.
    pub fn untrained(features: FeatureConfig, scope: GoalScope, seed: u64) -> Self {
        Self {
            feature_version: FEATURE_VERSION,
            features,
            scope,
            seed,
            epochs: 0,
            best_epoch: 0,
            train_loss: Vec::new(),
            val_loss: Vec::new(),
            train_samples: 0,
            val_samples: 0,
        }
    }
}

/// Why a model blob was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// Not a readable safetensors file, or a tensor is missing or misshapen.
    #[error("model tensors: {0}")]
    Tensors(#[from] NnError),
    /// The `__metadata__` lacks a field.
    #[error("model metadata: no `{0}` field")]
    MissingMetadata(&'static str),
    /// The `format` field names something else.
    #[error("model metadata: format is `{0}`, expected `{MODEL_FORMAT}`")]
    Format(String),
    /// The `meta` JSON does not parse.
    #[error("model metadata: `meta` is not valid: {0}")]
    Meta(String),
    /// Trained on another definition of the features.
    #[error("model metadata: feature version {found}, this build computes version {FEATURE_VERSION}")]
    FeatureVersion {
        /// The version in the file.
        found: u32,
    },
    /// A tensor's size disagrees with the feature configuration.
    #[error("tensor `{name}`: {actual} values, the feature configuration needs {expected}")]
    Shape {
        /// The tensor.
        name: String,
        /// Size implied by the metadata.
        expected: usize,
        /// Size found.
        actual: usize,
    },
    /// A tensor holds NaN or infinity, or a deviation is not positive.
    #[error("tensor `{0}` holds a value that is not finite (or a deviation that is not positive)")]
    NotFinite(String),
    /// The one-hot setting disagrees with the scope.
    #[error("model metadata: scope `{scope}` with goal_onehot = {onehot}")]
    Scope {
        /// The scope's name.
        scope: &'static str,
        /// The one-hot flag.
        onehot: bool,
    },
}

/// A predictor network with everything needed to use it.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictorModel {
    /// What it is.
    pub meta: ModelMeta,
    /// The network of Table A.2.
    pub net: GruNet,
    /// Input and target normalisation.
    pub norm: Normalizer,
}

const NORM: [&str; 4] = ["norm.in_mean", "norm.in_std", "norm.out_mean", "norm.out_std"];

impl PredictorModel {
    /// A freshly initialised (untrained) model with identity normalisation.
    pub fn new(features: FeatureConfig, scope: GoalScope, seed: u64) -> Self {
        let mut rng = Rng::new(seed);
        let net = GruNet::new(features.inputs(), features.outputs(), &mut rng);
        Self { meta: ModelMeta::untrained(features, scope, seed), net, norm: Normalizer::identity(&features) }
    }

    /// The feature configuration.
    pub fn features(&self) -> &FeatureConfig {
        &self.meta.features
    }

    /// Scalar parameters of the network.
    pub fn param_count(&self) -> usize {
        self.net.param_count()
    }

    /// The whole model as a safetensors file.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut tensors = self.net.to_tensors();
        let n = &self.norm;
        for (name, v) in NORM.iter().zip([&n.in_mean, &n.in_std, &n.out_mean, &n.out_std]) {
            tensors.push(Tensor::new(*name, vec![v.len()], v.clone()));
        }
        let mut meta = BTreeMap::new();
        meta.insert("format".to_string(), MODEL_FORMAT.to_string());
        // Plain data with finite floats always serialises.
        meta.insert("meta".to_string(), serde_json::to_string(&self.meta).unwrap_or_default());
        save_safetensors(&tensors, &meta)
            .expect("a network's own tensors fill their shapes, the one thing the writer checks")
    }

    /// Reads a model written by [`PredictorModel::to_bytes`], checking versions, shapes and values.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, ModelError> {
        let st = load_safetensors(bytes)?;
        let format = st.metadata.get("format").ok_or(ModelError::MissingMetadata("format"))?;
        if format != MODEL_FORMAT {
            return Err(ModelError::Format(format.clone()));
        }
        let text = st.metadata.get("meta").ok_or(ModelError::MissingMetadata("meta"))?;
        // Read the version first, so an old file names its version rather than a missing field.
        let version: Option<u32> = serde_json::from_str::<serde_json::Value>(text)
            .ok()
            .and_then(|v| v.get("feature_version")?.as_u64())
            .and_then(|v| u32::try_from(v).ok());
        match version {
            Some(FEATURE_VERSION) => {}
            Some(found) => return Err(ModelError::FeatureVersion { found }),
            None => return Err(ModelError::MissingMetadata("meta.feature_version")),
        }
        let meta: ModelMeta = serde_json::from_str(text).map_err(|e| ModelError::Meta(e.to_string()))?;
        let onehot = meta.features.goal_onehot;
        if onehot != (meta.scope == GoalScope::Conditioned) {
            return Err(ModelError::Scope { scope: meta.scope.name(), onehot });
        }
        let net = GruNet::from_tensors(&st.tensors)?;
        let cfg = net.config();
        let (inputs, outputs) = (meta.features.inputs(), meta.features.outputs());
        let shape = |name: &str, expected, actual| {
            if expected == actual {
                Ok(())
            } else {
                Err(ModelError::Shape { name: name.to_string(), expected, actual })
            }
        };
        shape("gru0.w_ih", inputs, cfg.inputs)?;
        shape("dense1.b", outputs, cfg.outputs)?;
        let mut norm = Vec::with_capacity(4);
        for (k, name) in NORM.iter().enumerate() {
            let t = st.get(name).ok_or_else(|| NnError::MissingTensor { name: (*name).to_string() })?;
            shape(name, if k < 2 { inputs } else { outputs }, t.data.len())?;
            let positive = k % 2 == 0 || t.data.iter().all(|&s| s > 0.0);
            if !positive || !t.data.iter().all(|x| x.is_finite()) {
                return Err(ModelError::NotFinite((*name).to_string()));
            }
            norm.push(t.data.clone());
        }
        for t in &st.tensors {
            if !t.data.iter().all(|x| x.is_finite()) {
                return Err(ModelError::NotFinite(t.name.clone()));
            }
        }
        let mut norm = norm.into_iter();
        let mut next = || norm.next().unwrap_or_default();
        let norm = Normalizer { in_mean: next(), in_std: next(), out_mean: next(), out_std: next() };
        Ok(Self { meta, net, norm })
    }

    /// Raw (denormalised, unclamped) outputs for `batch` windows: `batch × outputs()`.
    pub fn predict_raw(&self, windows: &[f32], batch: usize) -> Vec<f32> {
        let f = self.features();
        let batch = batch.min(windows.len() / f.window_len().max(1));
        if batch == 0 {
            return Vec::new();
        }
        let mut x = windows[..batch * f.window_len()].to_vec();
        self.norm.apply_inputs(&mut x);
        let mut y = self.net.forward(&x, batch, f.history);
        self.norm.invert_targets(&mut y);
        y
    }

    /// Predicted actions `(v_p, v_r)` for `batch` windows, `horizon` per window, clamped to [-2, 2].
    ///
    /// Windows beyond `windows.len() / window_len()` are ignored; a non-finite output reads as 0.
    pub fn predict_actions(&self, windows: &[f32], batch: usize) -> Vec<(f64, f64)> {
        let h = self.features().horizon;
        let y = self.predict_raw(windows, batch);
        let clean = |x: f32| if x.is_finite() { f64::from(x).clamp(-2.0, 2.0) } else { 0.0 };
        y.chunks_exact(2 * h).flat_map(|row| (0..h).map(move |k| (clean(row[k]), clean(row[h + k])))).collect()
    }

    /// Adds each sample's baseline actions (one per block, from
    /// [`crate::features::baseline_actions`]) to its `horizon` predicted actions when the model
    /// is residual (`features().residual`), clamped to ±2; otherwise leaves them as they are.
    pub fn add_baselines(&self, actions: &mut [(f64, f64)], baselines: &[Vec<(f64, f64)>]) {
        if !self.features().residual {
            return;
        }
        let h = self.features().horizon.max(1);
        for (row, base) in actions.chunks_exact_mut(h).zip(baselines) {
            for (a, b) in row.iter_mut().zip(base) {
                *a = ((a.0 + b.0).clamp(-2.0, 2.0), (a.1 + b.1).clamp(-2.0, 2.0));
            }
        }
    }
}
