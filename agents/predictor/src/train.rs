//! A pure, deterministic trainer: Adam on mini-batches, early stopping on the validation rooms.
//!
//! The loss is the MSE of the normalised targets. The training set is shuffled every epoch
//! with the seeded `sds_nn::Rng`; there are no threads and every sum runs in a fixed order, so
//! the same data, configuration and seed give bit-identical weights. The binary calls
//! [`Trainer::epoch`] until [`Trainer::done`] and draws its progress line in between.

use std::borrow::Cow;

use sds_nn::{Adam, Grads, GruNet, Rng, mse};

use crate::dataset::Dataset;
use crate::features::{FeatureConfig, Normalizer};
use crate::model::{GoalScope, ModelMeta, PredictorModel};

/// Training settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainConfig {
    /// Maximum epochs.
    pub epochs: usize,
    /// Mini-batch size.
    pub batch: usize,
    /// Adam learning rate.
    pub lr: f32,
    /// Stop after this many epochs without a better validation loss.
    pub patience: usize,
    /// Seed of the initial weights and the shuffles.
    pub seed: u64,
    /// The goal to train for (its samples only), or the conditioned model (all samples).
    pub scope: GoalScope,
    /// Use at most this many training (and validation) samples, drawn with the seed.
    pub max_samples: Option<usize>,
    /// Clip gradients to this global norm (recurrent nets occasionally spike).
    pub clip_norm: f32,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            epochs: 30,
            batch: 64,
            lr: 1e-3,
            patience: 5,
            seed: 1,
            scope: GoalScope::Conditioned,
            max_samples: None,
            clip_norm: 1.0,
        }
    }
}

/// One epoch's outcome.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpochReport {
    /// 1-based epoch number.
    pub epoch: usize,
    /// Mean mini-batch loss over the epoch.
    pub train_loss: f32,
    /// Loss on the validation set after the epoch.
    pub val_loss: f32,
    /// True if this is the best validation loss so far (these weights are kept).
    pub improved: bool,
}

/// Why training cannot start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrainError {
    /// No training samples for the scope.
    #[error("no training samples for `{0}`")]
    NoTrainingSamples(&'static str),
    /// No validation samples for the scope.
    #[error("no validation samples for `{0}`")]
    NoValidationSamples(&'static str),
    /// The two datasets were built with different shapes.
    #[error("training and validation sets have different feature shapes")]
    ShapeMismatch,
}

/// Normalised windows and targets of one split.
#[derive(Debug, Clone)]
struct Split {
    x: Vec<f32>,
    y: Vec<f32>,
    n: usize,
}

/// The data of `scope`, at most `max` samples drawn with `rng` (order kept); borrowed when whole.
fn pick<'a>(data: &'a Dataset, scope: GoalScope, max: Option<usize>, rng: &mut Rng) -> Cow<'a, Dataset> {
    let d = match scope {
        GoalScope::Goal(g) => Cow::Owned(data.for_goal(Some(g.0))),
        GoalScope::Conditioned | GoalScope::Any => Cow::Borrowed(data),
    };
    match max {
        Some(m) if d.len() > m => {
            let mut idx: Vec<usize> = (0..d.len()).collect();
            shuffle(&mut idx, rng);
            let mut keep = vec![false; d.len()];
            for &i in &idx[..m] {
                keep[i] = true;
            }
            Cow::Owned(d.select(|i| keep[i]))
        }
        _ => d,
    }
}

/// Fisher-Yates with the seeded generator.
fn shuffle(v: &mut [usize], rng: &mut Rng) {
    for i in (1..v.len()).rev() {
        let j = rng.below(i + 1);
        v.swap(i, j);
    }
}

/// The training state between epochs.
#[derive(Debug, Clone)]
pub struct Trainer {
    cfg: TrainConfig,
    features: FeatureConfig,
    norm: Normalizer,
    net: GruNet,
    best: GruNet,
    adam: Adam,
    grads: Grads,
    rng: Rng,
    train: Split,
    val: Split,
    epoch: usize,
    best_epoch: usize,
    best_val: f32,
    since_best: usize,
    train_losses: Vec<f32>,
    val_losses: Vec<f32>,
}

impl Trainer {
    /// Prepares training on `train`, early-stopping on `val` (whole rooms each).
    pub fn new(train: &Dataset, val: &Dataset, cfg: TrainConfig) -> Result<Self, TrainError> {
        if train.features != val.features {
            return Err(TrainError::ShapeMismatch);
        }
        let features = FeatureConfig { goal_onehot: cfg.scope == GoalScope::Conditioned, ..train.features };
        let mut rng = Rng::new(cfg.seed);
        let net = GruNet::new(features.inputs(), features.outputs(), &mut rng);
        let tr = pick(train, cfg.scope, cfg.max_samples, &mut rng);
        let va = pick(val, cfg.scope, cfg.max_samples, &mut rng);
        if tr.is_empty() {
            return Err(TrainError::NoTrainingSamples(cfg.scope.name()));
        }
        if va.is_empty() {
            return Err(TrainError::NoValidationSamples(cfg.scope.name()));
        }
        let (xt, xv) = (tr.windows_for(&features), va.windows_for(&features));
        let norm = Normalizer::fit(&features, &xt, &tr.targets);
        let split = |mut x: Vec<f32>, mut y: Vec<f32>, n| {
            norm.apply_inputs(&mut x);
            norm.apply_targets(&mut y);
            Split { x, y, n }
        };
        let train = split(xt, tr.targets.clone(), tr.len());
        let val = split(xv, va.targets.clone(), va.len());
        let grads = Grads::zeros(&net);
        Ok(Self {
            adam: Adam::new(cfg.lr).with_clip_norm(cfg.clip_norm),
            best: net.clone(),
            net,
            grads,
            rng,
            cfg,
            features,
            norm,
            train,
            val,
            epoch: 0,
            best_epoch: 0,
            best_val: f32::INFINITY,
            since_best: 0,
            train_losses: Vec::new(),
            val_losses: Vec::new(),
        })
    }

    /// Training and validation sample counts.
    pub fn sizes(&self) -> (usize, usize) {
        (self.train.n, self.val.n)
    }

    /// True once the epoch budget is spent or patience ran out.
    pub fn done(&self) -> bool {
        self.epoch >= self.cfg.epochs || (self.epoch > 0 && self.since_best >= self.cfg.patience.max(1))
    }

    /// The mean loss of the current weights on the validation set.
    pub fn val_loss(&self) -> f32 {
        loss_of(&self.net, &self.features, &self.val)
    }

    /// One pass over the shuffled training set, then validation.
    pub fn epoch(&mut self) -> EpochReport {
        let f = self.features;
        let (w, o) = (f.window_len(), f.outputs());
        let mut order: Vec<usize> = (0..self.train.n).collect();
        shuffle(&mut order, &mut self.rng);
        let batch = self.cfg.batch.max(1);
        let (mut sum, mut count) = (0.0f64, 0usize);
        let mut x = Vec::with_capacity(batch * w);
        let mut y = Vec::with_capacity(batch * o);
        for chunk in order.chunks(batch) {
            x.clear();
            y.clear();
            for &i in chunk {
                x.extend_from_slice(&self.train.x[i * w..(i + 1) * w]);
                y.extend_from_slice(&self.train.y[i * o..(i + 1) * o]);
            }
            let (pred, tape) = self.net.forward_train(&x, chunk.len(), f.history);
            let (loss, grad) = mse(&pred, &y);
            self.grads.zero();
            self.net.backward(&tape, &grad, &mut self.grads);
            self.adam.step(&mut self.net, &self.grads);
            sum += f64::from(loss) * chunk.len() as f64;
            count += chunk.len();
        }
        self.epoch += 1;
        let train_loss = (sum / count.max(1) as f64) as f32;
        let val_loss = self.val_loss();
        let improved = val_loss < self.best_val;
        if improved {
            self.best_val = val_loss;
            self.best = self.net.clone();
            self.best_epoch = self.epoch;
            self.since_best = 0;
        } else {
            self.since_best += 1;
        }
        self.train_losses.push(train_loss);
        self.val_losses.push(val_loss);
        EpochReport { epoch: self.epoch, train_loss, val_loss, improved }
    }

    /// The model with the best validation weights so far (the initial weights before any epoch).
    pub fn model(&self) -> PredictorModel {
        let meta = ModelMeta {
            epochs: self.epoch,
            best_epoch: self.best_epoch,
            train_loss: self.train_losses.clone(),
            val_loss: self.val_losses.clone(),
            train_samples: self.train.n,
            val_samples: self.val.n,
            ..ModelMeta::untrained(self.features, self.cfg.scope, self.cfg.seed)
        };
        PredictorModel { meta, net: self.best.clone(), norm: self.norm.clone() }
    }
}

/// Mean normalised MSE of `net` over a split, in batches.
fn loss_of(net: &GruNet, f: &FeatureConfig, s: &Split) -> f32 {
    let (w, o) = (f.window_len(), f.outputs());
    let (mut sum, mut count) = (0.0f64, 0usize);
    for start in (0..s.n).step_by(256) {
        let n = (s.n - start).min(256);
        let pred = net.forward(&s.x[start * w..(start + n) * w], n, f.history);
        let (loss, _) = mse(&pred, &s.y[start * o..(start + n) * o]);
        sum += f64::from(loss) * n as f64;
        count += n;
    }
    (sum / count.max(1) as f64) as f32
}
