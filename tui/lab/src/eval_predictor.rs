//! `sds eval predictor`: action error, ADE and FDE per goal on test rooms, for the trained models
//! against constant velocity, as a table and optionally JSON.
//!
//! A models directory may hold per-goal models and a conditioned one; each variant present is
//! evaluated on its own: `per-goal` (the paper's set, goals without a model fall back to
//! constant velocity) and `conditioned`.

use std::path::{Path, PathBuf};

use crate::error::{Context, Error, Result};
use sds_predictor::dataset::DatasetConfig;
use sds_predictor::eval::{EvalTable, evaluate};
use sds_predictor::model::{GoalScope, PredictorModel};
use sds_predictor::rnn::ModelSet;
use sds_run::bail;
use serde::Serialize;

use crate::train_predictor::load_rooms;
use sds_run::store::{Store, write_atomic};

/// Arguments of `sds eval predictor`.
#[derive(Debug, Clone)]
pub struct EvalPredictorArgs {
    /// Test rooms (comma-separated or repeated), never used in training.
    pub rooms: Vec<String>,
    /// Directory of `<goal>.safetensors` files written by `sds train predictor`.
    pub models: PathBuf,
    /// Ticks between samples of one recording.
    pub sample_every: usize,
    /// Also write the tables as JSON.
    pub json: Option<PathBuf>,
}

/// The JSON report.
#[derive(Debug, Serialize)]
pub struct EvalReport {
    /// Always `sds-predictor-eval`.
    pub format: &'static str,
    /// Report version.
    pub version: u32,
    /// The test rooms.
    pub rooms: Vec<String>,
    /// One table per model variant.
    pub variants: Vec<(String, EvalTable)>,
}

/// Reads every `*.safetensors` model in `dir`, sorted by file name.
pub fn read_models(dir: &Path) -> Result<Vec<PredictorModel>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "safetensors"))
        .collect();
    files.sort();
    files
        .iter()
        .map(|p| {
            let bytes = std::fs::read(p).with_context(|| format!("reading {}", p.display()))?;
            PredictorModel::from_bytes(&bytes).with_context(|| format!("{}", p.display()))
        })
        .collect()
}

/// Runs `sds eval predictor`.
pub fn eval_main(args: &EvalPredictorArgs, data_dir: &Path) -> Result<()> {
    let models = read_models(&args.models)?;
    let Some(first) = models.first() else { bail!("no .safetensors models in {}", args.models.display()) };
    let features = first.features().base();
    if let Some(m) = models.iter().find(|m| m.features().base() != features) {
        bail!("model `{}` has a different feature shape from `{}`", m.meta.scope.name(), first.meta.scope.name());
    }
    let store = Store::new(data_dir);
    let data = load_rooms(&store, &args.rooms, &DatasetConfig { features, sample_every: args.sample_every })?;
    if data.is_empty() {
        bail!("the test rooms give no samples");
    }
    let mut per_goal = ModelSet::new();
    let mut conditioned = ModelSet::new();
    for m in models {
        if m.meta.scope == GoalScope::Conditioned { conditioned.insert(m) } else { per_goal.insert(m) }
    }
    let mut variants = Vec::new();
    for (name, set) in [("per-goal", per_goal), ("conditioned", conditioned)] {
        if set.is_empty() {
            continue;
        }
        let table = evaluate(&set, &data);
        println!(
            "{name} models vs constant velocity on {} ({} samples, {} ticks ahead):",
            args.rooms.join(", "),
            data.len(),
            table.horizon_ticks
        );
        print!("{}", table.to_text());
        println!();
        variants.push((name.to_string(), table));
    }
    if let Some(path) = &args.json {
        let report = EvalReport { format: "sds-predictor-eval", version: 1, rooms: args.rooms.clone(), variants };
        write_atomic(path, serde_json::to_string_pretty(&report)?.as_bytes())?;
    }
    Ok(())
}
