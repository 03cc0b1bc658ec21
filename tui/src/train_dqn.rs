//! `sds train dqn`: trains the DQN agent natively in-process, with a progress line, a learning
//! curve (CSV and SVG) and atomic safetensors checkpoints.
//!
//! The training loop is `sds_dqn::train::Trainer` (pure, deterministic); this module only adds
//! the room of ghosts, the clock, the terminal and the files.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, Result};
use sds_core::recording::Recording;
use sds_dqn::train::{DqnConfig, EpisodeStats, Loss, Rollout, Trainer};
use serde::Serialize;

use crate::catalog::Loaded;
use crate::run::Factory;
use crate::store::{Store, write_atomic};

/// The preset a training run starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Variant {
    /// Table A.1 and eq. 22 as printed (1 px moves, M = step budget, MSE, no target network).
    Faithful,
    /// The converging version (10 px moves, target network, Double DQN, Huber, 3-step returns).
    Improved,
    /// `improved` with the 4 nearest others in the state.
    Rich,
}

/// Arguments of `sds train dqn`.
#[derive(Debug, Clone, clap::Args)]
pub struct DqnArgs {
    /// Scenario name or path (one agent with a point goal, e.g. paper_fig5).
    pub scenario: String,
    /// Preset to start from.
    #[arg(long, value_enum, default_value = "improved")]
    pub variant: Variant,
    /// Training episodes [default: 300; faithful: 100].
    #[arg(long)]
    pub episodes: Option<u64>,
    /// Seed for weights, exploration and replay sampling.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output directory [default: dqn-<scenario>-<variant>-s<seed>].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Room of ghosts to train among [default: the scenario's]; seeded with social players if empty.
    #[arg(long)]
    pub room: Option<String>,
    /// Train without ghosts.
    #[arg(long)]
    pub no_ghosts: bool,
    /// Rooms (not trained on) to evaluate the greedy policy in afterwards; repeatable.
    #[arg(long = "eval-room")]
    pub eval_rooms: Vec<String>,
    /// Write the checkpoint every this many episodes (and at the end).
    #[arg(long, default_value_t = 25)]
    pub checkpoint_every: u64,
    /// Override: px per move.
    #[arg(long)]
    pub grid_step: Option<f64>,
    /// Override: moves per episode at most.
    #[arg(long)]
    pub max_steps: Option<u64>,
    /// Override: the goal reward M.
    #[arg(long)]
    pub goal_reward: Option<f32>,
    /// Override: target network sync period in moves (0 = none).
    #[arg(long)]
    pub target_sync: Option<u64>,
    /// Override: Double DQN.
    #[arg(long)]
    pub double: Option<bool>,
    /// Override: `mse` or `huber`.
    #[arg(long)]
    pub loss: Option<String>,
    /// Override: n-step returns.
    #[arg(long)]
    pub n_step: Option<usize>,
    /// Override: minibatch size.
    #[arg(long)]
    pub batch: Option<usize>,
    /// Override: moves between updates.
    #[arg(long)]
    pub train_every: Option<u64>,
    /// Override: hidden widths, e.g. `600,600,800`.
    #[arg(long)]
    pub hidden: Option<String>,
    /// Override: end training episodes on a contact onset after the first move.
    #[arg(long)]
    pub end_on_contact: bool,
    /// Override: name written to the checkpoint (for ablations).
    #[arg(long)]
    pub name: Option<String>,
}

/// The summary written next to the checkpoint as `checkpoint.json`.
#[derive(Debug, Clone, Serialize)]
struct RunSummary {
    format: &'static str,
    version: u32,
    scenario: String,
    variant: String,
    seed: u64,
    episodes: u64,
    room: Option<String>,
    ghosts: usize,
    config: std::collections::BTreeMap<String, String>,
    grid_step: f64,
    success_rate_last100: f64,
    mean_return_last100: f64,
    successes: u64,
    wall_seconds: f64,
    cpu_seconds: Option<f64>,
    greedy: Option<Eval>,
    eval_rooms: Vec<Eval>,
    done: bool,
}

#[derive(Debug, Clone, Serialize)]
struct Eval {
    room: String,
    success: bool,
    contacts: u32,
    steps: u64,
    final_distance: f64,
}

fn eval(room: &str, r: Rollout) -> Eval {
    Eval {
        room: room.into(),
        success: r.success,
        contacts: r.contacts,
        steps: r.steps,
        final_distance: r.final_distance,
    }
}

/// CPU seconds used by this process (user + system), from `/proc/self/stat` where available.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let (u, s): (f64, f64) = (f.get(11)?.parse().ok()?, f.get(12)?.parse().ok()?);
    Some((u + s) / 100.0)
}

fn config_for(args: &DqnArgs, loaded: &Loaded) -> Result<DqnConfig> {
    let s = &loaded.scenario;
    let mut cfg = match args.variant {
        Variant::Faithful => DqnConfig::faithful(s.time_limit, s.map.width),
        Variant::Improved => DqnConfig::improved(s.map.width),
        Variant::Rich => DqnConfig::rich(s.map.width),
    };
    if let Some(v) = args.grid_step {
        anyhow::ensure!(v > 0.0 && v.is_finite(), "--grid-step must be a positive number of px, got {v}");
        cfg.grid_step = v;
    }
    if let Some(v) = args.max_steps {
        cfg.max_steps = v;
    }
    if let Some(v) = args.goal_reward {
        cfg.reward.goal = v;
    }
    if let Some(v) = args.target_sync {
        cfg.target_sync = v;
    }
    if let Some(v) = args.double {
        cfg.double = v;
    }
    if let Some(v) = &args.loss {
        cfg.loss = match v.as_str() {
            "mse" => Loss::Mse,
            "huber" => Loss::Huber(1.0),
            other => anyhow::bail!("--loss must be `mse` or `huber`, got `{other}`"),
        };
    }
    if let Some(v) = args.n_step {
        cfg.n_step = v.max(1);
    }
    if let Some(v) = args.batch {
        cfg.batch = v.max(1);
    }
    if let Some(v) = args.train_every {
        cfg.train_every = v.max(1);
    }
    if let Some(h) = &args.hidden {
        cfg.hidden = h
            .split(',')
            .map(|w| w.trim().parse::<usize>().with_context(|| format!("--hidden: `{w}` is not a width")))
            .collect::<Result<_>>()?;
    }
    if args.end_on_contact {
        cfg.end_on_contact = true;
    }
    if let Some(n) = &args.name {
        cfg.variant.clone_from(n);
    }
    Ok(cfg)
}

/// The room's recordings, seeding it with social players first if it is empty.
fn room_ghosts(
    store: &Store,
    room: &str,
    loaded: &Loaded,
    seed: u64,
    factory: &Factory<'_>,
) -> Result<Vec<Arc<Recording>>> {
    if store.recording_files(room)?.is_empty() {
        let saved = crate::play::generate_room(store, room, loaded, "social", crate::play::SEED_PLAYERS, seed, factory)
            .with_context(|| format!("seeding room `{room}` with social players"))?;
        eprintln!("room `{room}` was empty: {} social players joined it", saved.len());
    }
    let loaded_room = store.load_room(room)?;
    for s in &loaded_room.skipped {
        eprintln!("warning: skipping damaged recording {}: {}", s.path.display(), s.reason);
    }
    Ok(loaded_room.recordings)
}

fn csv(rows: &[EpisodeStats]) -> String {
    let mut out = String::from(
        "episode,steps,return,success,contacts,epsilon,loss,final_distance,success_rate_100,mean_return_100\n",
    );
    for (i, r) in rows.iter().enumerate() {
        let (rate, mean) = window(&rows[..=i]);
        let _ = writeln!(
            out,
            "{},{},{:.4},{},{},{:.4},{:.6},{:.1},{:.3},{:.4}",
            r.episode,
            r.steps,
            r.ret,
            u8::from(r.success),
            r.contacts,
            r.epsilon,
            r.loss,
            r.final_distance,
            rate,
            mean
        );
    }
    out
}

/// Success rate and mean return over the last 100 episodes of `rows`.
fn window(rows: &[EpisodeStats]) -> (f64, f64) {
    let last = &rows[rows.len().saturating_sub(100)..];
    if last.is_empty() {
        return (0.0, 0.0);
    }
    let n = last.len() as f64;
    (last.iter().filter(|r| r.success).count() as f64 / n, last.iter().map(|r| r.ret).sum::<f64>() / n)
}

/// A two-panel learning curve: success rate and mean return over the trailing 100 episodes.
fn svg(rows: &[EpisodeStats], title: &str) -> String {
    let (w, ph, left, top) = (640.0, 200.0, 60.0, 30.0);
    let pw = w - left - 20.0;
    let n = rows.len().max(2) as f64 - 1.0;
    let series: Vec<(f64, f64)> = (0..rows.len()).map(|i| window(&rows[..=i])).collect();
    let (rmin, rmax) = series.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| (a.min(s.1), b.max(s.1)));
    let (rmin, rmax) =
        if rmin.is_finite() && rmax > rmin { (rmin, rmax) } else { (rmin.min(0.0) - 1.0, rmin.max(0.0) + 1.0) };
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{}" font-family="sans-serif" font-size="12">"#,
        2.0 * ph + 3.0 * top
    );
    let _ = writeln!(
        s,
        r#"<rect width="100%" height="100%" fill="white"/><text x="{left}" y="18">{}</text>"#,
        title.replace('&', "&amp;").replace('<', "&lt;")
    );
    for (panel, label, lo, hi) in [(0, "success rate (last 100)", 0.0, 1.0), (1, "mean return (last 100)", rmin, rmax)]
    {
        let y0 = top + f64::from(panel) * (ph + top);
        let _ = writeln!(s, r##"<rect x="{left}" y="{y0}" width="{pw}" height="{ph}" fill="none" stroke="#999"/>"##);
        let _ = writeln!(s, r#"<text x="{}" y="{}">{label}</text>"#, left + 5.0, y0 + 14.0);
        let _ =
            writeln!(s, r#"<text x="5" y="{}">{hi:.2}</text><text x="5" y="{}">{lo:.2}</text>"#, y0 + 10.0, y0 + ph);
        let pts: Vec<String> = series
            .iter()
            .enumerate()
            .map(|(i, v)| {
                let val = if panel == 0 { v.0 } else { v.1 };
                let x = left + pw * i as f64 / n;
                let y = y0 + ph - ph * ((val - lo) / (hi - lo)).clamp(0.0, 1.0);
                format!("{x:.1},{y:.1}")
            })
            .collect();
        let _ =
            writeln!(s, r##"<polyline fill="none" stroke="#0072B2" stroke-width="1.5" points="{}"/>"##, pts.join(" "));
    }
    let _ = writeln!(
        s,
        r#"<text x="{left}" y="{}">episode 0 … {}</text>"#,
        2.0 * ph + 2.5 * top,
        rows.len().saturating_sub(1)
    );
    s.push_str("</svg>\n");
    s
}

/// Runs `sds train dqn`.
pub fn main(args: &DqnArgs, store: &Store, factory: &Factory<'_>) -> Result<()> {
    let loaded = crate::catalog::load(&args.scenario)?;
    let cfg = config_for(args, &loaded)?;
    let episodes = args.episodes.unwrap_or(if args.variant == Variant::Faithful { 100 } else { 300 });
    let room = if args.no_ghosts { None } else { args.room.clone().or_else(|| loaded.scenario.ghosts.clone()) };
    let ghosts = match &room {
        Some(r) => room_ghosts(store, r, &loaded, 0, factory)?,
        None => Vec::new(),
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("dqn-{}-{}-s{}", loaded.scenario.name, cfg.variant, args.seed)));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let describe = cfg.describe();
    let grid_step = cfg.grid_step;
    let variant = cfg.variant.clone();
    let mut trainer = Trainer::new(&loaded.scenario, ghosts.clone(), cfg, args.seed)
        .with_context(|| format!("setting up training on `{}`", loaded.scenario.name))?;
    eprintln!(
        "training dqn ({variant}) on {} among {} ghosts{}: {} episodes, seed {}, grid step {grid_step} px, {} parameters -> {}",
        loaded.scenario.name,
        ghosts.len(),
        room.as_ref().map(|r| format!(" of room {r}")).unwrap_or_default(),
        episodes,
        args.seed,
        trainer.net().mlp.param_count(),
        out.display()
    );
    let started = Instant::now();
    let cpu0 = cpu_seconds();
    let mut rows: Vec<EpisodeStats> = Vec::new();
    let mut summary = RunSummary {
        format: "sds-dqn-run",
        version: 1,
        scenario: loaded.scenario.name.clone(),
        variant: variant.clone(),
        seed: args.seed,
        episodes: 0,
        room: room.clone(),
        ghosts: ghosts.len(),
        config: describe,
        grid_step,
        success_rate_last100: 0.0,
        mean_return_last100: 0.0,
        successes: 0,
        wall_seconds: 0.0,
        cpu_seconds: None,
        greedy: None,
        eval_rooms: Vec::new(),
        done: false,
    };
    let title = format!("sds train dqn {} --variant {variant} --seed {}", loaded.scenario.name, args.seed);
    for e in 0..episodes {
        let stats = trainer.train_episode()?;
        rows.push(stats);
        let (rate, mean) = window(&rows);
        eprint!(
            "\repisode {:>5}/{episodes}  success {:>5.1}%  mean return {:>10.2}  ε {:.3}  steps {:>5}  {:.0}s   ",
            e + 1,
            100.0 * rate,
            mean,
            stats.epsilon,
            stats.steps,
            started.elapsed().as_secs_f64()
        );
        let last = e + 1 == episodes;
        if last || (args.checkpoint_every > 0 && (e + 1).is_multiple_of(args.checkpoint_every)) {
            summary.episodes = e + 1;
            summary.success_rate_last100 = rate;
            summary.mean_return_last100 = mean;
            summary.successes = rows.iter().filter(|r| r.success).count() as u64;
            summary.wall_seconds = started.elapsed().as_secs_f64();
            summary.cpu_seconds = cpu_seconds().zip(cpu0).map(|(a, b)| a - b);
            if last {
                summary.greedy = Some(eval(room.as_deref().unwrap_or("none"), trainer.evaluate(None)?));
                for (i, r) in args.eval_rooms.iter().enumerate() {
                    let g = room_ghosts(store, r, &loaded, 1000 + i as u64, factory)?;
                    summary.eval_rooms.push(eval(r, trainer.evaluate(Some(&g))?));
                }
                summary.done = true;
            }
            write_outputs(&out, &trainer, &rows, &summary, &title)?;
        }
    }
    eprintln!();
    println!(
        "{} episodes in {:.1}s wall ({} CPU): success rate over the last 100 episodes {:.1}%, {} successes in all",
        summary.episodes,
        summary.wall_seconds,
        summary.cpu_seconds.map_or("?".into(), |c| format!("{c:.1}s")),
        100.0 * summary.success_rate_last100,
        summary.successes
    );
    for g in summary.greedy.iter().chain(&summary.eval_rooms) {
        println!(
            "greedy in room {}: {} with {} contacts after {} moves ({:.0} px from the goal)",
            g.room,
            if g.success { "reached the goal" } else { "did not reach the goal" },
            g.contacts,
            g.steps,
            g.final_distance
        );
    }
    println!("checkpoint: {}", out.join("checkpoint.safetensors").display());
    Ok(())
}

fn write_outputs(
    out: &Path,
    trainer: &Trainer,
    rows: &[EpisodeStats],
    summary: &RunSummary,
    title: &str,
) -> Result<()> {
    let write = |name: &str, bytes: &[u8]| {
        let path = out.join(name);
        write_atomic(&path, bytes).with_context(|| format!("writing {}", path.display()))
    };
    write("checkpoint.safetensors", &trainer.checkpoint())?;
    write("checkpoint.json", (serde_json::to_string_pretty(summary)? + "\n").as_bytes())?;
    write("learning_curve.csv", csv(rows).as_bytes())?;
    write("learning_curve.svg", svg(rows, title).as_bytes())?;
    Ok(())
}
