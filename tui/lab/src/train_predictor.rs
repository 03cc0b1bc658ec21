//! `sds train predictor`: trains the paper's RNN predictors from room recordings, with a progress
//! line, atomic safetensors files, a metadata copy and a loss-curve SVG per model.
//!
//! The dataset, the trainer and the model format live in `sds_predictor` (pure, deterministic);
//! this module only reads the rooms, keeps the clock and writes the files.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::error::{Context, Error, Result};
use crate::plot::{self, LinePanel, PlotError, Series};
use sds_predictor::GoalKind;
use sds_predictor::dataset::{Dataset, DatasetConfig};
use sds_predictor::features::FeatureConfig;
use sds_predictor::model::{GoalScope, PredictorModel};
use sds_predictor::train::{TrainConfig, Trainer};
use sds_run::bail;

use sds_run::store::{Store, write_atomic};

/// Arguments of `sds train predictor`.
#[derive(Debug, Clone)]
pub struct TrainPredictorArgs {
    /// Training rooms (comma-separated or repeated), read from `<data-dir>/rooms/<name>/`.
    pub rooms: Vec<String>,
    /// Validation rooms for early stopping (whole rooms, never shared with training).
    pub val_rooms: Vec<String>,
    /// A goal (`blue-gem`, ..., `socialize`), `conditioned`, or `all` (the five per-goal models and the conditioned one).
    pub goal: String,
    /// No progress bar (it is never drawn when stderr is not a terminal).
    pub quiet: bool,
    /// Maximum epochs.
    pub epochs: usize,
    /// Mini-batch size.
    pub batch: usize,
    /// Seed of the weights and the shuffles.
    pub seed: u64,
    /// Adam learning rate.
    pub lr: f32,
    /// Epochs without a better validation loss before stopping.
    pub patience: usize,
    /// Use at most this many training (and validation) samples per model.
    pub max_samples: Option<usize>,
    /// Ticks between samples of one recording.
    pub sample_every: usize,
    /// Output directory for `<goal>.safetensors`, `<goal>.json` and `<goal>.svg`.
    pub out: PathBuf,
}

/// The scopes `--goal` names.
pub fn scopes(goal: &str) -> Result<Vec<GoalScope>> {
    if goal == "all" {
        let mut v: Vec<GoalScope> = GoalKind::SOCIAL.into_iter().map(GoalScope::goal).collect();
        v.push(GoalScope::Conditioned);
        return Ok(v);
    }
    GoalScope::from_name(goal).map(|s| vec![s]).with_context(|| {
        format!("unknown --goal `{goal}`: use blue-gem, green-gem, red-gem, isolate, socialize, conditioned or all")
    })
}

/// Loads rooms into one dataset (rooms are never split).
pub fn load_rooms(store: &Store, rooms: &[String], cfg: &DatasetConfig) -> Result<Dataset> {
    let mut data = Dataset::empty(cfg.features);
    for name in rooms {
        let room = store.load_room(name)?;
        for s in &room.skipped {
            eprintln!("warning: skipping damaged recording {}: {}", s.path.display(), s.reason);
        }
        if room.recordings.is_empty() {
            bail!("room `{name}` has no recordings in {}", store.root().display());
        }
        let recs: Vec<_> = room.recordings.iter().map(|r| (**r).clone()).collect();
        data.extend(Dataset::from_room(name, &recs, cfg));
    }
    Ok(data)
}

fn counts(d: &Dataset) -> String {
    let c = d.goal_counts();
    GoalKind::SOCIAL.iter().zip(c).map(|(g, n)| format!("{} {n}", g.name())).collect::<Vec<_>>().join(", ")
}

/// Runs `sds train predictor`.
pub fn train_main(args: &TrainPredictorArgs, data_dir: &Path) -> Result<()> {
    let scopes = scopes(&args.goal)?;
    if let Some(r) = args.rooms.iter().find(|r| args.val_rooms.contains(r)) {
        bail!("room `{r}` is both a training and a validation room");
    }
    let store = Store::new(data_dir);
    let cfg = DatasetConfig { features: FeatureConfig::default(), sample_every: args.sample_every };
    let t0 = Instant::now();
    let train = load_rooms(&store, &args.rooms, &cfg)?;
    let val = load_rooms(&store, &args.val_rooms, &cfg)?;
    eprintln!(
        "{} training samples ({}), {} validation samples ({}) in {:.1} s",
        train.len(),
        counts(&train),
        val.len(),
        counts(&val),
        t0.elapsed().as_secs_f64()
    );
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let mut trained = 0;
    for scope in scopes.iter().copied() {
        let tc = TrainConfig {
            epochs: args.epochs,
            batch: args.batch,
            lr: args.lr,
            patience: args.patience,
            seed: args.seed,
            scope,
            max_samples: args.max_samples,
            ..TrainConfig::default()
        };
        let mut trainer = match Trainer::new(&train, &val, tc) {
            Ok(t) => t,
            Err(e) if scopes.len() > 1 => {
                eprintln!("skipping {}: {e}", scope.name());
                continue;
            }
            Err(e) => return Err(e.into()),
        };
        let (nt, nv) = trainer.sizes();
        let start = Instant::now();
        let mut best = f32::INFINITY;
        let bar = sds_run::progress::status(args.epochs as u64, args.quiet);
        while !trainer.done() {
            let r = trainer.epoch();
            best = best.min(r.val_loss);
            let per = start.elapsed().as_secs_f64() / r.epoch as f64;
            bar.set_position(r.epoch as u64);
            bar.set_message(format!(
                "{:<11} epoch {:>3}/{}  train {:.4}  val {:.4}{}  best {:.4}  {:.1} s/epoch ({nt} + {nv} samples)",
                scope.name(),
                r.epoch,
                args.epochs,
                r.train_loss,
                r.val_loss,
                if r.improved { '*' } else { ' ' },
                best,
                per
            ));
        }
        bar.abandon();
        let model = trainer.model();
        let secs = start.elapsed().as_secs_f64();
        write_model(&args.out, &model, secs)?;
        eprintln!(
            "{}: kept epoch {} of {}, val loss {:.4}, {:.1} s; wrote {}",
            scope.name(),
            model.meta.best_epoch,
            model.meta.epochs,
            best,
            secs,
            args.out.join(format!("{}.safetensors", scope.name())).display()
        );
        trained += 1;
    }
    if trained == 0 {
        bail!("no model was trained: no samples for {}", args.goal);
    }
    Ok(())
}

/// Writes `<scope>.safetensors`, `<scope>.json` and `<scope>.svg` into `dir`, each atomically.
pub fn write_model(dir: &Path, model: &PredictorModel, seconds: f64) -> Result<()> {
    let name = model.meta.scope.name();
    write_atomic(&dir.join(format!("{name}.safetensors")), &model.to_bytes())?;
    let json = serde_json::json!({
        "format": "sds-predictor-meta",
        "version": 1,
        "meta": model.meta,
        "parameters": model.param_count(),
        "train_seconds": seconds,
    });
    write_atomic(&dir.join(format!("{name}.json")), serde_json::to_string_pretty(&json)?.as_bytes())?;
    write_atomic(
        &dir.join(format!("{name}.svg")),
        loss_svg(name, &model.meta.train_loss, &model.meta.val_loss)?.as_bytes(),
    )?;
    Ok(())
}

/// The loss curves (training and validation, per epoch).
pub fn loss_svg(title: &str, train: &[f32], val: &[f32]) -> Result<String, PlotError> {
    let epochs = |xs: &[f32]| xs.iter().enumerate().map(|(i, &v)| ((i + 1) as f64, f64::from(v))).collect();
    plot::lines(
        &format!("{title}: loss per epoch (normalised MSE)"),
        "epoch",
        &[LinePanel {
            y_label: "loss",
            y_range: None,
            series: vec![
                Series { label: "train", points: epochs(train) },
                Series { label: "validation", points: epochs(val) },
            ],
        }],
    )
}
