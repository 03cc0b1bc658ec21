//! `sds import ethucy`, `sds eval ethucy` and `sds train ethucy`: real pedestrians as ghosts, and the predictor on the standard benchmark.
//!
//! Parsing, import, windows and metrics live in `sds_core::ethucy` and `sds_predictor::ethucy`
//! (pure); this module reads files, keeps the clock, trains and writes tables and models.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::error::{Context, Error, Result};
use sds_core::dynamics::Vec2;
use sds_core::ethucy::{ImportConfig, Scene, import, parse};
use sds_core::scenario::parse_map;
use sds_predictor::dataset::Dataset;
pub use sds_predictor::ethucy::BENCH_SCALE;
use sds_predictor::ethucy::{
    Baseline, FILES, SPLITS, Sample, SceneData, ade_fde, cv_prediction, dataset, features, model_predictions,
    sgan_samples, time_split,
};
use sds_predictor::model::{GoalScope, PredictorModel};
use sds_predictor::train::{TrainConfig, Trainer};
use sds_run::bail;
use serde::Serialize;

use sds_run::store::{Store, write_atomic};

/// The shipped scene files (`scenarios/data/ethucy/`), embedded so the benchmark runs anywhere.
const SHIPPED: [(&str, &str); 8] = [
    ("biwi_eth.txt", include_str!("../../../scenarios/data/ethucy/biwi_eth.txt")),
    ("biwi_hotel.txt", include_str!("../../../scenarios/data/ethucy/biwi_hotel.txt")),
    ("crowds_zara01.txt", include_str!("../../../scenarios/data/ethucy/crowds_zara01.txt")),
    ("crowds_zara02.txt", include_str!("../../../scenarios/data/ethucy/crowds_zara02.txt")),
    ("crowds_zara03.txt", include_str!("../../../scenarios/data/ethucy/crowds_zara03.txt")),
    ("students001.txt", include_str!("../../../scenarios/data/ethucy/students001.txt")),
    ("students003.txt", include_str!("../../../scenarios/data/ethucy/students003.txt")),
    ("uni_examples.txt", include_str!("../../../scenarios/data/ethucy/uni_examples.txt")),
];

/// Arguments of `sds import ethucy`.
#[derive(Debug, Clone)]
pub struct ImportArgs {
    /// An ETH/UCY file (`frame ped x y`, metres), e.g. scenarios/data/ethucy/biwi_hotel.txt.
    pub file: PathBuf,
    /// Room to create; it must not hold recordings yet.
    pub room: String,
    /// Pixels per metre (default: the largest up to 40 that fits the scene into the world).
    pub scale: Option<f64>,
    /// World position in pixels of the scene's (0, 0) m, as `X,Y` (default: the scene centred).
    pub offset: Option<Vec2>,
    /// Keep annotations from this many seconds after the file's first frame (tick 0 is then).
    pub from: f64,
    /// Keep this many seconds of annotations (default: to the end of the file).
    pub duration: Option<f64>,
    /// Disc radius of each pedestrian in pixels.
    pub radius: f64,
    /// Map the scene is placed in (a bundled map name).
    pub map: String,
}

/// Parses `X,Y` (the `--offset` of `sds import ethucy`).
pub fn parse_xy(s: &str) -> Result<Vec2, String> {
    let (x, y) = s.split_once(',').ok_or_else(|| format!("`{s}`: expected X,Y"))?;
    let num = |t: &str| t.trim().parse::<f64>().map_err(|_| format!("`{t}` is not a number"));
    Ok(Vec2::new(num(x)?, num(y)?))
}

/// Seconds to a frame id of `scene`: 0.4 s per annotation step.
fn frame_at(scene: &Scene, seconds: f64) -> i64 {
    scene.first_frame + (seconds / 0.4 * scene.frame_step as f64).round() as i64
}

/// Runs `sds import ethucy`.
pub fn import_main(args: &ImportArgs, store: &Store) -> Result<()> {
    let path = &args.file;
    let name = path.display().to_string();
    let text =
        sds_run::bounded::read_text(path, sds_run::bounded::Kind::Scene).with_context(|| format!("reading {name}"))?;
    let scene = parse(&text, &name)?;
    for b in &scene.report.bad_rows {
        eprintln!("warning: {name}:{}: skipped: {}", b.line, b.reason);
    }
    for (kept, dropped) in &scene.report.conflicts {
        eprintln!(
            "warning: {name}:{dropped}: same frame and pedestrian as line {kept} with another position; kept line {kept}"
        );
    }
    let (_, map_text) = sds_run::catalog::MAPS
        .iter()
        .find(|(n, _)| *n == args.map)
        .with_context(|| format!("no bundled map `{}`", args.map))?;
    let map = parse_map(map_text, &format!("<bundled>/maps/{}.toml", args.map))?;
    sds_core::limits::check("--radius", args.radius, sds_core::limits::RADIUS).map_err(Error::Invalid)?;
    if let Some(s) = args.scale {
        sds_core::limits::check(
            "--scale",
            s,
            sds_core::limits::Range::positive_up_to(sds_core::limits::MAX_WORLD_SIZE),
        )
        .map_err(Error::Invalid)?;
    }
    sds_core::limits::check(
        "--from",
        args.from,
        sds_core::limits::Range::closed(0.0, sds_core::limits::MAX_TIME_LIMIT),
    )
    .map_err(Error::Invalid)?;
    if let Some(d) = args.duration {
        sds_core::limits::check("--duration", d, sds_core::limits::TIME_LIMIT).map_err(Error::Invalid)?;
    }
    let margin = args.radius + 5.0;
    let (fit_scale, _) = ImportConfig::fit(&scene, &map, 40.0, margin);
    let scale = args.scale.unwrap_or(fit_scale);
    let offset = args.offset.unwrap_or_else(|| ImportConfig::centred(&scene, &map, scale));
    if !(args.from >= 0.0 && args.duration.is_none_or(|d| d > 0.0)) {
        bail!("--from must be at least 0 and --duration positive");
    }
    let from_frame = frame_at(&scene, args.from);
    let to_frame = args.duration.map(|d| frame_at(&scene, args.from + d));
    let existing = store.recording_files(&args.room)?;
    if !existing.is_empty() {
        bail!(
            "room `{}` already holds {} recordings in {}; import into a new room",
            args.room,
            existing.len(),
            store.root().display()
        );
    }
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("scene");
    let cfg = ImportConfig {
        scale,
        offset,
        radius: args.radius,
        scenario: format!("ethucy:{stem}"),
        kind: format!("ethucy:{stem}"),
        from_frame: Some(from_frame),
        to_frame,
    };
    let (recs, report) = import(&scene, &map, &cfg, &name)?;
    if recs.is_empty() {
        bail!("{name}: no pedestrian has two annotations in the chosen segment");
    }
    for r in &recs {
        store.save(&args.room, r)?;
    }
    let r = &scene.report;
    println!(
        "imported {} pedestrians ({} s, {} ticks) from {name} into room `{}` in {}",
        recs.len(),
        recs.iter().map(|r| r.end_tick()).max().unwrap_or(0) / 60,
        report.ticks,
        args.room,
        store.root().display()
    );
    println!(
        "scale {scale:.2} px/m, offset ({:.1}, {:.1}) px; {} rows read, {} bad, {} duplicates, {} conflicting, {} gaps bridged, {} tracks split at long gaps, {} single-annotation tracks dropped",
        offset.x,
        offset.y,
        r.rows,
        r.bad_rows.len(),
        r.duplicates,
        r.conflicts.len(),
        r.bridged_gaps,
        r.splits,
        report.single_annotation
    );
    println!(
        "tracking error at annotations: mean {:.2} px, max {:.2} px; {} ticks at the 2 px/tick speed bound",
        report.mean_error_px, report.max_error_px, report.saturated_ticks
    );
    Ok(())
}

/// Arguments of `sds eval ethucy`.
#[derive(Debug, Clone)]
pub struct EvalArgs {
    /// Directory with the eight scene files (default: the copy shipped in the binary).
    pub data: Option<PathBuf>,
    /// Output directory: results.md, results.csv, results.json and the models per split.
    pub out: PathBuf,
    /// Splits to run (comma-separated): eth, hotel, univ, zara1, zara2.
    pub splits: Vec<String>,
    /// Only constant velocity (no training).
    pub cv_only: bool,
    /// Training settings.
    pub train: TrainArgs,
}

/// Training settings shared by `sds eval ethucy` and `sds train ethucy`.
#[derive(Debug, Clone)]
pub struct TrainArgs {
    /// Maximum epochs.
    pub epochs: usize,
    /// Epochs without a better validation loss before stopping.
    pub patience: usize,
    /// Use at most this many training (and validation) windows per model, drawn with the seed.
    pub max_samples: usize,
    /// Seed of the weights and the shuffles.
    pub seed: u64,
    /// Adam learning rate.
    pub lr: f32,
    /// Pixels per metre of the import the models see.
    pub scale: f64,
    /// No progress bar (it is never drawn when stderr is not a terminal).
    pub quiet: bool,
}

/// Arguments of `sds train ethucy`: the planner's model, trained on the early part of every scene.
#[derive(Debug, Clone)]
pub struct TrainEthArgs {
    /// Directory with the eight scene files (default: the copy shipped in the binary).
    pub data: Option<PathBuf>,
    /// Output directory for `any.safetensors` (and its .json and .svg).
    pub out: PathBuf,
    /// Train on each scene's first fraction of time (validation: the next 10%); later times are for testing.
    pub train_fraction: f64,
    /// Training settings.
    pub train: TrainArgs,
}

fn load_scene(data: Option<&Path>, file: &str, scale: f64) -> Result<SceneData> {
    let text = match data {
        Some(dir) => {
            let p = dir.join(file);
            sds_run::bounded::read_text(&p, sds_run::bounded::Kind::Scene)
                .with_context(|| format!("reading {}", p.display()))?
        }
        None => SHIPPED.iter().find(|(n, _)| *n == file).map(|(_, t)| t.to_string()).unwrap_or_default(),
    };
    let sd = SceneData::load(file, &text, scale)?;
    for b in &sd.scene.report.bad_rows {
        eprintln!("warning: {file}:{}: skipped: {}", b.line, b.reason);
    }
    Ok(sd)
}

/// One row of the benchmark table.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// Split name.
    pub split: String,
    /// Test windows × pedestrians.
    pub samples: usize,
    /// Constant velocity (ADE, FDE), metres.
    pub cv: (f64, f64),
    /// Goal-free GRU.
    pub gru: Option<(f64, f64)>,
    /// GRU with the oracle destination.
    pub oracle: Option<(f64, f64)>,
    /// Training windows used.
    pub train_samples: usize,
    /// Seconds spent training both models.
    pub train_seconds: f64,
}

fn train_model(
    train: &Dataset,
    val: &Dataset,
    scope: GoalScope,
    args: &TrainArgs,
    label: &str,
) -> Result<PredictorModel> {
    let tc = TrainConfig {
        epochs: args.epochs,
        patience: args.patience,
        seed: args.seed,
        lr: args.lr,
        scope,
        max_samples: Some(args.max_samples),
        ..TrainConfig::default()
    };
    let mut trainer = Trainer::new(train, val, tc).with_context(|| format!("training {label}"))?;
    let (nt, nv) = trainer.sizes();
    let start = Instant::now();
    let bar = sds_run::progress::status(args.epochs as u64, args.quiet);
    while !trainer.done() {
        let r = trainer.epoch();
        bar.set_position(r.epoch as u64);
        bar.set_message(format!(
            "{label:<18} epoch {:>3}/{}  train {:.4}  val {:.4}{}  {:.1} s/epoch ({nt} + {nv} windows)",
            r.epoch,
            args.epochs,
            r.train_loss,
            r.val_loss,
            if r.improved { '*' } else { ' ' },
            start.elapsed().as_secs_f64() / r.epoch as f64
        ));
    }
    bar.abandon();
    Ok(trainer.model())
}

/// Windows of the given files' time ranges, as one dataset.
fn datasets(scenes: &[SceneData], baseline: Baseline, pick: impl Fn(&Scene) -> (i64, i64)) -> (Dataset, usize) {
    let mut out = Dataset::empty(features(false));
    let mut windows = 0;
    for sd in scenes {
        let samples: Vec<Sample> = sgan_samples(sd, Some(pick(&sd.scene)));
        windows += samples.len();
        out.extend(dataset(sd, &samples, &features(false), baseline));
    }
    (out, windows)
}

/// Runs `sds eval ethucy`.
pub fn eval_main(args: &EvalArgs) -> Result<()> {
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let scale = args.train.scale;
    let data = args.data.as_deref();
    let mut rows = Vec::new();
    for name in &args.splits {
        let (split, test_files) =
            SPLITS.iter().find(|(s, _)| s == name).with_context(|| format!("unknown split `{name}`"))?;
        let test: Vec<SceneData> = test_files.iter().map(|f| load_scene(data, f, scale)).collect::<Result<_>>()?;
        let per_scene: Vec<Vec<Sample>> = test.iter().map(|sd| sgan_samples(sd, None)).collect();
        let all: Vec<Sample> = per_scene.iter().flatten().cloned().collect();
        let cv: Vec<_> = all.iter().map(cv_prediction).collect();
        let mut row = Row {
            split: split.to_string(),
            samples: all.len(),
            cv: ade_fde(&all, &cv),
            gru: None,
            oracle: None,
            train_samples: 0,
            train_seconds: 0.0,
        };
        eprintln!("{split}: {} test windows, constant velocity ADE {:.3} FDE {:.3} m", all.len(), row.cv.0, row.cv.1);
        if !args.cv_only {
            let train_files: Vec<&str> = FILES.iter().copied().filter(|f| !test_files.contains(f)).collect();
            let scenes: Vec<SceneData> =
                train_files.iter().map(|f| load_scene(data, f, scale)).collect::<Result<_>>()?;
            // Social-GAN's *_val files are the end of each training scene; we cut at 80% of its time.
            let (train, nt) = datasets(&scenes, Baseline::Annotations, |s| time_split(s, 0.8).0);
            let (val, nv) = datasets(&scenes, Baseline::Annotations, |s| time_split(s, 0.8).1);
            eprintln!(
                "{split}: training on {} ({nt} windows, {} with a full recording), validating on their last 20% ({nv})",
                train_files.join(", "),
                train.len()
            );
            row.train_samples = train.len();
            let start = Instant::now();
            let dir = args.out.join(split);
            std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
            for (scope, label) in [(GoalScope::Any, "gru"), (GoalScope::Conditioned, "gru + oracle goal")] {
                let t = Instant::now();
                let model = train_model(&train, &val, scope, &args.train, &format!("{split} {label}"))?;
                crate::train_predictor::write_model(&dir, &model, t.elapsed().as_secs_f64())?;
                let mut preds = Vec::new();
                for (sd, s) in test.iter().zip(&per_scene) {
                    preds.extend(model_predictions(&model, sd, s));
                }
                let m = ade_fde(&all, &preds);
                eprintln!("{split} {label}: ADE {:.3} FDE {:.3} m", m.0, m.1);
                if scope == GoalScope::Any {
                    row.gru = Some(m);
                } else {
                    row.oracle = Some(m);
                }
            }
            row.train_seconds = start.elapsed().as_secs_f64();
        }
        rows.push(row);
        write_tables(&args.out, &rows)?;
    }
    print!("{}", markdown(&rows));
    Ok(())
}

fn cell(m: Option<(f64, f64)>) -> String {
    m.map_or("–".into(), |(a, f)| format!("{a:.2} / {f:.2}"))
}

fn mean(rows: &[Row], f: impl Fn(&Row) -> Option<(f64, f64)>) -> Option<(f64, f64)> {
    let v: Vec<(f64, f64)> = rows.iter().filter_map(f).collect();
    (v.len() == rows.len() && !v.is_empty()).then(|| {
        (v.iter().map(|x| x.0).sum::<f64>() / v.len() as f64, v.iter().map(|x| x.1).sum::<f64>() / v.len() as f64)
    })
}

/// The table in Markdown: ADE / FDE in metres per split and their average.
pub fn markdown(rows: &[Row]) -> String {
    let mut s = String::from(
        "| split | test windows | constant velocity | GRU (goal-free) | GRU + oracle destination | training windows | training s |\n|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {:.0} |",
            r.split,
            r.samples,
            cell(Some(r.cv)),
            cell(r.gru),
            cell(r.oracle),
            r.train_samples,
            r.train_seconds
        );
    }
    if rows.len() > 1 {
        let _ = writeln!(
            s,
            "| **average** | | {} | {} | {} | | |",
            cell(mean(rows, |r| Some(r.cv))),
            cell(mean(rows, |r| r.gru)),
            cell(mean(rows, |r| r.oracle))
        );
    }
    s
}

fn write_tables(dir: &Path, rows: &[Row]) -> Result<()> {
    write_atomic(&dir.join("results.md"), markdown(rows).as_bytes())?;
    let mut csv =
        String::from("split,samples,cv_ade,cv_fde,gru_ade,gru_fde,oracle_ade,oracle_fde,train_samples,train_seconds\n");
    let num = |m: Option<(f64, f64)>| m.map_or(",".to_string(), |(a, f)| format!("{a:.4},{f:.4}"));
    for r in rows {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{:.1}",
            r.split,
            r.samples,
            num(Some(r.cv)),
            num(r.gru),
            num(r.oracle),
            r.train_samples,
            r.train_seconds
        );
    }
    write_atomic(&dir.join("results.csv"), csv.as_bytes())?;
    let json = serde_json::json!({ "format": "sds-ethucy-eval", "version": 1, "rows": rows });
    write_atomic(&dir.join("results.json"), serde_json::to_string_pretty(&json)?.as_bytes())?;
    Ok(())
}

/// Runs `sds train ethucy`.
pub fn train_main(args: &TrainEthArgs) -> Result<()> {
    let f = args.train_fraction;
    if !(f > 0.0 && f + 0.1 <= 1.0) {
        bail!("--train-fraction must be in (0, 0.9]");
    }
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let scenes: Vec<SceneData> =
        FILES.iter().map(|file| load_scene(args.data.as_deref(), file, args.train.scale)).collect::<Result<_>>()?;
    // The planner observes poses, not annotations: train against the baseline it will add.
    let (train, nt) = datasets(&scenes, Baseline::Observations, |s| time_split(s, f).0);
    let (val, nv) = datasets(&scenes, Baseline::Observations, |s| {
        let (lo, _) = time_split(s, f).1;
        (lo, time_split(s, f + 0.1).0.1)
    });
    eprintln!(
        "training on the first {:.0}% of all eight scenes ({nt} windows), validating on the next 10% ({nv})",
        f * 100.0
    );
    let t = Instant::now();
    let model = train_model(&train, &val, GoalScope::Any, &args.train, "gru (all scenes)")?;
    crate::train_predictor::write_model(&args.out, &model, t.elapsed().as_secs_f64())?;
    eprintln!(
        "kept epoch {} of {}; wrote {}",
        model.meta.best_epoch,
        model.meta.epochs,
        args.out.join("any.safetensors").display()
    );
    Ok(())
}
