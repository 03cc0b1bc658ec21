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
    /// The converging version (10 px moves, one-hot position, target network, Double DQN, Huber,
    /// 3-step returns, a contact penalty, slower ε and decaying learning rate).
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
    /// Training episodes [default: 500; faithful: 100].
    #[arg(long)]
    pub episodes: Option<u64>,
    /// Seed for weights, exploration and replay sampling.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// No progress bar (it is never drawn when stderr is not a terminal).
    #[arg(long)]
    pub quiet: bool,
    /// Output directory (default: `dqn-<scenario>-<variant>-s<seed>`).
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
    /// Train over this many rooms `<room>-train-<i>` (seeded with social players if empty), one
    /// block of `--room-block` episodes each in turn, instead of the one room.
    #[arg(long, default_value_t = 0)]
    pub train_rooms: usize,
    /// Episodes in one training room before the next (with `--train-rooms`).
    #[arg(long, default_value_t = 1)]
    pub room_block: u64,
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
    /// Override: extra reward on a move that starts a contact with an agent or a ghost (e.g. -2).
    #[arg(long, allow_hyphen_values = true)]
    pub contact_penalty: Option<f32>,
    /// Override: discount factor γ.
    #[arg(long)]
    pub gamma: Option<f32>,
    /// Override: Adam learning rate.
    #[arg(long)]
    pub lr: Option<f32>,
    /// Override: the learning rate is multiplied by this after every episode.
    #[arg(long)]
    pub lr_decay: Option<f32>,
    /// Override: the learning rate's floor.
    #[arg(long)]
    pub lr_min: Option<f32>,
    /// Override: ε is multiplied by this after every move.
    #[arg(long)]
    pub epsilon_decay: Option<f32>,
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
    /// Override: the position one-hot over this many columns and rows (0 = two scaled coordinates).
    #[arg(long)]
    pub position_cells: Option<usize>,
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
    train_rooms: Vec<String>,
    ghosts: usize,
    config: std::collections::BTreeMap<String, String>,
    grid_step: f64,
    success_rate_last100: f64,
    mean_return_last100: f64,
    successes: u64,
    wall_seconds: f64,
    cpu_seconds: Option<f64>,
    greedy: Option<Eval>,
    /// The greedy rollout in the (first) training room at every checkpoint, to show how stable
    /// the greedy policy is while training goes on (it never feeds back into training).
    greedy_curve: Vec<GreedyPoint>,
    eval_rooms: Vec<Eval>,
    done: bool,
}

#[derive(Debug, Clone, Serialize)]
struct Eval {
    room: String,
    success: bool,
    contacts: u32,
    wall_contacts: u32,
    steps: u64,
    /// Ticks the rollout took (a move is `ceil(step / 2)` ticks).
    ticks: u64,
    final_distance: f64,
}

#[derive(Debug, Clone, Serialize)]
struct GreedyPoint {
    episode: u64,
    success: bool,
    contacts: u32,
    steps: u64,
}

fn eval(room: &str, r: Rollout) -> Eval {
    Eval {
        room: room.into(),
        success: r.success,
        contacts: r.contacts,
        wall_contacts: r.wall_contacts,
        steps: r.steps,
        ticks: r.ticks,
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
    if let Some(v) = args.contact_penalty {
        anyhow::ensure!(v.is_finite(), "--contact-penalty must be a number, got {v}");
        cfg.reward.contact_onset = v;
    }
    if let Some(v) = args.gamma {
        anyhow::ensure!((0.0..=1.0).contains(&v), "--gamma must lie in [0, 1], got {v}");
        cfg.gamma = v;
    }
    if let Some(v) = args.lr {
        anyhow::ensure!(v > 0.0 && v.is_finite(), "--lr must be a positive number, got {v}");
        cfg.lr = v;
    }
    if let Some(v) = args.lr_decay {
        anyhow::ensure!(v > 0.0 && v <= 1.0, "--lr-decay must lie in (0, 1], got {v}");
        cfg.lr_decay = v;
    }
    if let Some(v) = args.lr_min {
        anyhow::ensure!(v >= 0.0 && v.is_finite(), "--lr-min must be a non-negative number, got {v}");
        cfg.lr_min = v;
    }
    if let Some(v) = args.epsilon_decay {
        anyhow::ensure!(v > 0.0 && v <= 1.0, "--epsilon-decay must lie in (0, 1], got {v}");
        cfg.epsilon_decay = v;
    }
    cfg.room_block = args.room_block.max(1);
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
    if let Some(v) = args.position_cells {
        anyhow::ensure!(v <= 1000, "--position-cells must be at most 1000, got {v}");
        cfg.position_cells = v;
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

/// How long (ticks) and how far (px beyond contact) a seeded player keeps off the scenario's
/// fixed start: one second, and the personal space (40 px) on top of touching.
const START_CLEAR_TICKS: u64 = 60;

/// Tries per seeded player before giving up on keeping the start clear.
const START_CLEAR_TRIES: u64 = 64;

/// The fixed starts of the scenario's agents with their radii.
fn fixed_starts(loaded: &Loaded) -> Vec<(sds_core::dynamics::Vec2, f64)> {
    loaded
        .scenario
        .agents
        .iter()
        .filter_map(|a| match &a.spawn {
            sds_core::scenario::Spawn::At(p) => Some((p.position(), a.radius)),
            _ => None,
        })
        .collect()
}

/// True when `rec` stays clear of every start during its first [`START_CLEAR_TICKS`] ticks.
fn keeps_clear(rec: &Recording, starts: &[(sds_core::dynamics::Vec2, f64)], personal_space: f64) -> bool {
    (0..START_CLEAR_TICKS)
        .filter_map(|t| rec.frame_at(t))
        .all(|f| starts.iter().all(|&(p, r)| f.pose.position().distance(p) >= r + rec.agent.radius + personal_space))
}

/// Seeds `room` with `n` players of `kind` one after another, each among the ghosts of the
/// earlier ones, like `play::generate_room`, but a player who comes within the personal space of
/// the scenario's fixed start during the first second is played again with the next seed: the
/// trained agent stands there at tick 0 and cannot step out of a ghost that walks over it.
/// `sds rooms generate --clear-of-start` makes the same rooms.
pub fn seed_room_clear_of_start(
    store: &Store,
    room: &str,
    loaded: &Loaded,
    (kind, n): (&str, usize),
    seed: u64,
    factory: &Factory<'_>,
) -> Result<usize> {
    let starts = fixed_starts(loaded);
    let space = loaded.scenario.rules.personal_space;
    let player = Loaded { scenario: crate::play::single_player(&loaded.scenario, kind), base: loaded.base.clone() };
    let mut ghosts: Vec<Arc<Recording>> = store.load_room(room)?.recordings;
    let mut saved = 0;
    for i in 0..n as u64 {
        let mut kept = None;
        for attempt in 0..START_CLEAR_TRIES {
            let s = crate::run::episode_seed(seed, ghosts.len() as u64 + i + attempt * 1_000);
            let result = crate::run::run_one(&player, &ghosts, s, factory)?;
            if result.recordings.iter().all(|r| keeps_clear(r, &starts, space)) {
                kept = Some(result.recordings);
                break;
            }
        }
        let recs =
            kept.with_context(|| format!("no seeded player kept clear of the start after {START_CLEAR_TRIES} tries"))?;
        for rec in recs {
            store.save(room, &rec)?;
            ghosts.push(Arc::new(rec));
            saved += 1;
        }
    }
    Ok(saved)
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
        let saved = seed_room_clear_of_start(store, room, loaded, ("social", crate::play::SEED_PLAYERS), seed, factory)
            .with_context(|| format!("seeding room `{room}` with social players"))?;
        eprintln!("room `{room}` was empty: {saved} social players joined it, clear of the start for the first second");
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
    let episodes = args.episodes.unwrap_or(if args.variant == Variant::Faithful { 100 } else { 500 });
    let room = if args.no_ghosts { None } else { args.room.clone().or_else(|| loaded.scenario.ghosts.clone()) };
    let train_rooms: Vec<String> = match &room {
        Some(r) if args.train_rooms > 0 => (0..args.train_rooms).map(|i| format!("{r}-train-{i}")).collect(),
        Some(r) => vec![r.clone()],
        None => Vec::new(),
    };
    if args.train_rooms > 0 && room.is_none() {
        anyhow::bail!("--train-rooms needs ghosts: drop --no-ghosts or name a --room");
    }
    // A single room is seeded with seed 0 (as `sds play` seeds it); training rooms with 2000 + i,
    // held-out rooms below with 1000 + i, so no two of them share social players.
    let seeds = |i: usize| if args.train_rooms > 0 { 2000 + i as u64 } else { 0 };
    let rooms = train_rooms
        .iter()
        .enumerate()
        .map(|(i, r)| room_ghosts(store, r, &loaded, seeds(i), factory))
        .collect::<Result<Vec<_>>>()?;
    let ghosts = rooms.first().cloned().unwrap_or_default();
    if let Some(clash) = args.eval_rooms.iter().find(|r| train_rooms.contains(r)) {
        anyhow::bail!("--eval-room `{clash}` is also a training room: held-out rooms must not be trained on");
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("dqn-{}-{}-s{}", loaded.scenario.name, cfg.variant, args.seed)));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let describe = cfg.describe();
    let grid_step = cfg.grid_step;
    let variant = cfg.variant.clone();
    let mut trainer = Trainer::with_rooms(&loaded.scenario, rooms.clone(), cfg, args.seed)
        .with_context(|| format!("setting up training on `{}`", loaded.scenario.name))?;
    eprintln!(
        "training dqn ({variant}) on {} among {} ghosts{}: {} episodes, seed {}, grid step {grid_step} px, {} parameters -> {}",
        loaded.scenario.name,
        ghosts.len(),
        match train_rooms.len() {
            0 => String::new(),
            1 => format!(" of room {}", train_rooms[0]),
            n => format!(" of room {} (and {} more training rooms)", train_rooms[0], n - 1),
        },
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
        room: train_rooms.first().cloned(),
        train_rooms: train_rooms.clone(),
        ghosts: ghosts.len(),
        config: describe,
        grid_step,
        success_rate_last100: 0.0,
        mean_return_last100: 0.0,
        successes: 0,
        wall_seconds: 0.0,
        cpu_seconds: None,
        greedy: None,
        greedy_curve: Vec::new(),
        eval_rooms: Vec::new(),
        done: false,
    };
    let title = format!("sds train dqn {} --variant {variant} --seed {}", loaded.scenario.name, args.seed);
    let bar = crate::progress::status(episodes, args.quiet);
    for e in 0..episodes {
        let stats = trainer.train_episode()?;
        rows.push(stats);
        let (rate, mean) = window(&rows);
        bar.set_position(e + 1);
        bar.set_message(format!(
            "episode {:>5}/{episodes}  success {:>5.1}%  mean return {:>10.2}  ε {:.3}  steps {:>5}",
            e + 1,
            100.0 * rate,
            mean,
            stats.epsilon,
            stats.steps,
        ));
        let last = e + 1 == episodes;
        if last || (args.checkpoint_every > 0 && (e + 1).is_multiple_of(args.checkpoint_every)) {
            summary.episodes = e + 1;
            summary.success_rate_last100 = rate;
            summary.mean_return_last100 = mean;
            summary.successes = rows.iter().filter(|r| r.success).count() as u64;
            summary.wall_seconds = started.elapsed().as_secs_f64();
            summary.cpu_seconds = cpu_seconds().zip(cpu0).map(|(a, b)| a - b);
            let g = trainer.evaluate(None)?;
            summary.greedy_curve.push(GreedyPoint {
                episode: e + 1,
                success: g.success,
                contacts: g.contacts,
                steps: g.steps,
            });
            if last {
                summary.greedy =
                    Some(eval(train_rooms.first().map_or("none", String::as_str), trainer.evaluate(None)?));
                for (i, r) in args.eval_rooms.iter().enumerate() {
                    let g = room_ghosts(store, r, &loaded, 1000 + i as u64, factory)?;
                    summary.eval_rooms.push(eval(r, trainer.evaluate(Some(&g))?));
                }
                summary.done = true;
            }
            write_outputs(&out, &trainer, &rows, &summary, &title)?;
        }
    }
    bar.abandon();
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
            "greedy in room {}: {} with {} contacts ({} wall) after {} moves, {:.1} s ({:.0} px from the goal)",
            g.room,
            if g.success { "reached the goal" } else { "did not reach the goal" },
            g.contacts,
            g.wall_contacts,
            g.steps,
            g.ticks as f64 * sds_core::dynamics::DT,
            g.final_distance
        );
    }
    if !summary.eval_rooms.is_empty() {
        let e = &summary.eval_rooms;
        println!(
            "held-out rooms: {}/{} reached the goal, {}/{} without a contact, {} contacts in all",
            e.iter().filter(|g| g.success).count(),
            e.len(),
            e.iter().filter(|g| g.success && g.contacts == 0).count(),
            e.len(),
            e.iter().map(|g| g.contacts).sum::<u32>()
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

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;
    use sds_core::dynamics::{Kinematics, Pose};

    #[derive(Debug, clap::Parser)]
    struct Cli {
        #[command(flatten)]
        args: DqnArgs,
    }

    fn config(flags: &[&str]) -> Result<DqnConfig> {
        let args = Cli::try_parse_from([&["sds", "paper_fig5"][..], flags].concat())?.args;
        config_for(&args, &crate::catalog::load("paper_fig5")?)
    }

    fn check_rejected(flags: &[&str], want: &str) {
        let err = config(flags).map(|_| ()).unwrap_err().to_string();
        assert!(err.contains(want), "{err:?} should contain {want:?}");
    }

    #[test]
    fn flags_override_the_preset() {
        let preset = config(&[]).unwrap();
        assert_eq!(preset, DqnConfig::improved(600.0));
        let c = config(&[
            "--contact-penalty=-2",
            "--lr=0.0005",
            "--lr-decay=0.99",
            "--lr-min=0.00001",
            "--epsilon-decay=0.9998",
            "--gamma=0.9",
            "--position-cells=0",
            "--room-block=5",
        ])
        .unwrap();
        assert_eq!((c.reward.contact_onset, c.lr, c.lr_decay, c.lr_min), (-2.0, 5e-4, 0.99, 1e-5));
        assert_eq!((c.epsilon_decay, c.gamma, c.position_cells, c.room_block), (0.9998, 0.9, 0, 5));
        let off = config(&["--target-sync=0", "--double=false", "--loss=mse", "--n-step=1"]).unwrap();
        assert_eq!((off.target_sync, off.double, off.loss, off.n_step), (0, false, Loss::Mse, 1));
    }

    #[test]
    fn bad_values_are_refused_by_name() {
        check_rejected(&["--lr=0"], "--lr must be a positive number");
        check_rejected(&["--lr-decay=1.5"], "--lr-decay must lie in (0, 1]");
        check_rejected(&["--gamma=2"], "--gamma must lie in [0, 1]");
        check_rejected(&["--epsilon-decay=0"], "--epsilon-decay must lie in (0, 1]");
        check_rejected(&["--contact-penalty=NaN"], "--contact-penalty must be a number");
        check_rejected(&["--loss=l1"], "--loss must be `mse` or `huber`");
    }

    /// A recording of one frame per tick at `at(tick)` (poses written over a grid run's).
    fn walker(at: impl Fn(u64) -> (f64, f64)) -> Recording {
        let loaded = crate::catalog::load("paper_fig5").unwrap();
        let mut ep = sds_core::episode::Episode::new(&loaded.scenario, &[], 0).unwrap();
        let idle =
            sds_core::agent::ActOutput::action(sds_core::dynamics::Action::Grid(sds_core::dynamics::GridMove::Up));
        for _ in 0..100 {
            ep.step_with(&[Some(Ok(idle.clone()))]);
        }
        let mut rec = ep.result().recordings.remove(0);
        for (t, f) in rec.frames.iter_mut().enumerate() {
            let (x, y) = at(t as u64);
            f.pose = Pose::new(x, y, 0.0);
        }
        rec
    }

    #[test]
    fn a_seeded_player_must_keep_off_the_start_for_the_first_second() {
        let loaded = crate::catalog::load("paper_fig5").unwrap();
        let starts = fixed_starts(&loaded);
        assert_eq!(starts, vec![(sds_core::dynamics::Vec2::new(400.0, 100.0), 10.0)]);
        // Contact (20 px) plus the personal space (40 px): 60 px from the start is clear.
        assert!(keeps_clear(&walker(|_| (460.0, 100.0)), &starts, 40.0));
        assert!(!keeps_clear(&walker(|_| (459.0, 100.0)), &starts, 40.0));
        // Walking over the start at tick 30 is refused, at tick 60 (after the first second) not.
        assert!(!keeps_clear(&walker(|t| (400.0, if t == 30 { 100.0 } else { 300.0 })), &starts, 40.0));
        assert!(keeps_clear(&walker(|t| (400.0, if t == 60 { 100.0 } else { 300.0 })), &starts, 40.0));
    }

    #[test]
    fn seeded_players_walk_unless_they_are_the_scenario_agent() {
        let fig5 = crate::catalog::load("paper_fig5").unwrap().scenario;
        assert_eq!(fig5.agents[0].kinematics, Kinematics::Grid { step: 10.0 });
        assert_eq!(crate::play::single_player(&fig5, "social").agents[0].kinematics, Kinematics::Unicycle);
        assert_eq!(crate::play::single_player(&fig5, "dqn").agents[0].kinematics, Kinematics::Grid { step: 10.0 });
    }
}
