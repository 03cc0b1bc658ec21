//! `sds train predictor`: trains the paper's RNN predictors from room recordings, with a progress
//! line, atomic safetensors files, a metadata copy and a loss-curve SVG per model.
//!
//! The dataset, the trainer and the model format live in `sds_predictor` (pure, deterministic);
//! this module only reads the rooms, keeps the clock and writes the files.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::error::{Context, Error, Result};
use sds_predictor::SocialGoal;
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
        let mut v: Vec<GoalScope> = SocialGoal::ALL.into_iter().map(GoalScope::goal).collect();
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
    SocialGoal::ALL.iter().map(|g| format!("{} {}", g.name(), c[g.index()])).collect::<Vec<_>>().join(", ")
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
        loss_svg(name, &model.meta.train_loss, &model.meta.val_loss).as_bytes(),
    )?;
    Ok(())
}

/// A round axis maximum at or above `x`.
fn nice_max(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let step = 10f64.powf(x.log10().floor());
    [1.0, 2.0, 2.5, 5.0, 10.0].iter().map(|m| m * step).find(|&v| v >= x).unwrap_or(10.0 * step)
}

/// The loss curves (training and validation, per epoch) as a hand-written SVG.
pub fn loss_svg(title: &str, train: &[f32], val: &[f32]) -> String {
    let (w, h, left, top, right, bottom) = (560.0, 320.0, 60.0, 34.0, 20.0, 44.0);
    let (pw, ph) = (w - left - right, h - top - bottom);
    let n = train.len().max(val.len()).max(2);
    let ymax = nice_max(train.iter().chain(val).copied().filter(|v| v.is_finite()).fold(0.0f32, f32::max).into());
    let px = |i: usize| left + pw * i as f64 / (n - 1) as f64;
    let py = |v: f32| top + ph * (1.0 - (f64::from(v) / ymax).clamp(0.0, 1.0));
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = write!(s, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    let _ = write!(s, r#"<text x="{left}" y="20" font-size="14">{title}: loss per epoch (normalised MSE)</text>"#);
    for k in 0..=4 {
        let v = ymax * f64::from(k) / 4.0;
        let y = top + ph * (1.0 - f64::from(k) / 4.0);
        let _ = write!(
            s,
            r##"<line x1="{left}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#ddd"/><text x="{:.1}" y="{:.1}" text-anchor="end">{v:.3}</text>"##,
            left + pw,
            left - 6.0,
            y + 4.0
        );
    }
    let _ = write!(
        s,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">epoch (1 … {})</text>"#,
        left + pw / 2.0,
        h - 12.0,
        train.len()
    );
    for (series, colour, label, row) in [(train, "#0072B2", "train", 0.0), (val, "#D55E00", "validation", 1.0)] {
        let pts: Vec<String> = series.iter().enumerate().map(|(i, &v)| format!("{:.1},{:.1}", px(i), py(v))).collect();
        let _ = write!(s, r#"<polyline fill="none" stroke="{colour}" stroke-width="2" points="{}"/>"#, pts.join(" "));
        let ly = top + 14.0 + 16.0 * row;
        let _ = write!(
            s,
            r#"<line x1="{:.1}" y1="{ly:.1}" x2="{:.1}" y2="{ly:.1}" stroke="{colour}" stroke-width="2"/><text x="{:.1}" y="{:.1}">{label}</text>"#,
            left + pw - 110.0,
            left + pw - 90.0,
            left + pw - 84.0,
            ly + 4.0
        );
    }
    s.push_str("</svg>\n");
    s
}
