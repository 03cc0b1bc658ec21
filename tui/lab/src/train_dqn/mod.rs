//! `sds train dqn`: trains the DQN agent natively in-process, with a progress line, a learning
//! curve (CSV and SVG) and atomic safetensors checkpoints.
//!
//! The training loop is `sds_dqn::train::Trainer` (pure, deterministic); this module only adds
//! the room of ghosts, the clock, the terminal and the files.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use crate::error::{Context, Error, Result};
use sds_core::recording::Recording;
use sds_dqn::train::{DqnConfig, EpisodeStats, Loss, Rollout, Trainer};
use serde::Serialize;

use sds_run::catalog::Loaded;
use sds_run::run::Factory;
use sds_run::store::{Store, write_atomic};

mod curve;
use curve::{csv, svg, window};

/// The preset a training run starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variant {
    /// Table A.1 and eq. 22 as printed (1 px moves, M = step budget, MSE, no target network).
    Faithful,
    /// The converging version (10 px moves, one-hot position, target network, Double DQN, Huber,
    /// 3-step returns, a contact penalty, slower ε and decaying learning rate).
    Improved,
    /// `improved` with the 4 nearest others in the state.
    Rich,
}

impl std::str::FromStr for Variant {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "faithful" => Ok(Self::Faithful),
            "improved" => Ok(Self::Improved),
            "rich" => Ok(Self::Rich),
            _ => Err(format!("unknown variant `{s}`: use faithful, improved or rich")),
        }
    }
}

/// Arguments of `sds train dqn`.
#[derive(Debug, Clone)]
pub struct DqnArgs {
    /// Scenario name or path (one agent with a point goal, e.g. paper_fig5).
    pub scenario: String,
    /// Preset to start from.
    pub variant: Variant,
    /// Training episodes [default: 500; faithful: 100].
    pub episodes: Option<u64>,
    /// Seed for weights, exploration and replay sampling.
    pub seed: u64,
    /// No progress bar (it is never drawn when stderr is not a terminal).
    pub quiet: bool,
    /// Output directory (default: `dqn-<scenario>-<variant>-s<seed>`).
    pub out: Option<PathBuf>,
    /// Room of ghosts to train among [default: the scenario's]; seeded with social players if empty.
    pub room: Option<String>,
    /// Train without ghosts.
    pub no_ghosts: bool,
    /// Rooms (not trained on) to evaluate the greedy policy in afterwards; repeatable.
    pub eval_rooms: Vec<String>,
    /// Train over this many rooms `<room>-train-<i>` (seeded with social players if empty), one
    /// block of `--room-block` episodes each in turn, instead of the one room.
    pub train_rooms: usize,
    /// Episodes in one training room before the next (with `--train-rooms`).
    pub room_block: u64,
    /// Write the checkpoint every this many episodes (and at the end).
    pub checkpoint_every: u64,
    /// Override: px per move.
    pub grid_step: Option<f64>,
    /// Override: moves per episode at most.
    pub max_steps: Option<u64>,
    /// Override: the goal reward M.
    pub goal_reward: Option<f32>,
    /// Override: extra reward on a move that starts a contact with an agent or a ghost (e.g. -2).
    pub contact_penalty: Option<f32>,
    /// Override: discount factor γ.
    pub gamma: Option<f32>,
    /// Override: Adam learning rate.
    pub lr: Option<f32>,
    /// Override: the learning rate is multiplied by this after every episode.
    pub lr_decay: Option<f32>,
    /// Override: the learning rate's floor.
    pub lr_min: Option<f32>,
    /// Override: ε is multiplied by this after every move.
    pub epsilon_decay: Option<f32>,
    /// Override: target network sync period in moves (0 = none).
    pub target_sync: Option<u64>,
    /// Override: Double DQN.
    pub double: Option<bool>,
    /// Override: `mse` or `huber`.
    pub loss: Option<String>,
    /// Override: n-step returns.
    pub n_step: Option<usize>,
    /// Override: minibatch size.
    pub batch: Option<usize>,
    /// Override: moves between updates.
    pub train_every: Option<u64>,
    /// Override: the position one-hot over this many columns and rows (0 = two scaled coordinates).
    pub position_cells: Option<usize>,
    /// Override: hidden widths, e.g. `600,600,800`.
    pub hidden: Option<String>,
    /// Override: end training episodes on a contact onset after the first move.
    pub end_on_contact: bool,
    /// Override: name written to the checkpoint (for ablations).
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

/// The DQN settings for `args`: the variant's preset with every override checked and applied.
pub fn config_for(args: &DqnArgs, loaded: &Loaded) -> Result<DqnConfig> {
    let s = &loaded.scenario;
    let mut cfg = match args.variant {
        Variant::Faithful => DqnConfig::faithful(s.time_limit, s.map.width),
        Variant::Improved => DqnConfig::improved(s.map.width),
        Variant::Rich => DqnConfig::rich(s.map.width),
    };
    if let Some(v) = args.grid_step {
        crate::error::ensure!(v > 0.0 && v.is_finite(), "--grid-step must be a positive number of px, got {v}");
        cfg.grid_step = v;
    }
    if let Some(v) = args.max_steps {
        cfg.max_steps = v;
    }
    if let Some(v) = args.goal_reward {
        cfg.reward.goal = v;
    }
    if let Some(v) = args.contact_penalty {
        crate::error::ensure!(v.is_finite(), "--contact-penalty must be a number, got {v}");
        cfg.reward.contact_onset = v;
    }
    if let Some(v) = args.gamma {
        crate::error::ensure!((0.0..=1.0).contains(&v), "--gamma must lie in [0, 1], got {v}");
        cfg.gamma = v;
    }
    if let Some(v) = args.lr {
        crate::error::ensure!(v > 0.0 && v.is_finite(), "--lr must be a positive number, got {v}");
        cfg.lr = v;
    }
    if let Some(v) = args.lr_decay {
        crate::error::ensure!(v > 0.0 && v <= 1.0, "--lr-decay must lie in (0, 1], got {v}");
        cfg.lr_decay = v;
    }
    if let Some(v) = args.lr_min {
        crate::error::ensure!(v >= 0.0 && v.is_finite(), "--lr-min must be a non-negative number, got {v}");
        cfg.lr_min = v;
    }
    if let Some(v) = args.epsilon_decay {
        crate::error::ensure!(v > 0.0 && v <= 1.0, "--epsilon-decay must lie in (0, 1], got {v}");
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
            other => sds_run::bail!("--loss must be `mse` or `huber`, got `{other}`"),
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
        crate::error::ensure!(v <= 1000, "--position-cells must be at most 1000, got {v}");
        cfg.position_cells = v;
    }
    if let Some(h) = &args.hidden {
        cfg.hidden = h
            .split(',')
            .map(|w| w.trim().parse::<usize>().map_err(|_| Error::Invalid(format!("--hidden: `{w}` is not a width"))))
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
        let saved = sds_run::seed::seed_room_clear_of_start(
            store,
            room,
            loaded,
            ("social", sds_run::seed::SEED_PLAYERS),
            seed,
            factory,
        )
        .with_context(|| format!("seeding room `{room}` with social players"))?;
        eprintln!("room `{room}` was empty: {saved} social players joined it, clear of the start for the first second");
    }
    let loaded_room = store.load_room(room)?;
    for s in &loaded_room.skipped {
        eprintln!("warning: skipping damaged recording {}: {}", s.path.display(), s.reason);
    }
    Ok(loaded_room.recordings)
}

/// Runs `sds train dqn`.
pub fn main(args: &DqnArgs, store: &Store, factory: &Factory<'_>) -> Result<()> {
    let loaded = sds_run::catalog::load(&args.scenario)?;
    let cfg = config_for(args, &loaded)?;
    let episodes = args.episodes.unwrap_or(if args.variant == Variant::Faithful { 100 } else { 500 });
    let room = if args.no_ghosts { None } else { args.room.clone().or_else(|| loaded.scenario.ghosts.clone()) };
    let train_rooms: Vec<String> = match &room {
        Some(r) if args.train_rooms > 0 => (0..args.train_rooms).map(|i| format!("{r}-train-{i}")).collect(),
        Some(r) => vec![r.clone()],
        None => Vec::new(),
    };
    if args.train_rooms > 0 && room.is_none() {
        sds_run::bail!("--train-rooms needs ghosts: drop --no-ghosts or name a --room");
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
        sds_run::bail!("--eval-room `{clash}` is also a training room: held-out rooms must not be trained on");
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
    let bar = sds_run::progress::status(episodes, args.quiet);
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
    write("learning_curve.svg", svg(rows, title)?.as_bytes())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `sds train dqn paper_fig5` with no overrides (the CLI's defaults).
    fn plain() -> DqnArgs {
        DqnArgs {
            scenario: "paper_fig5".into(),
            variant: Variant::Improved,
            episodes: None,
            seed: 0,
            quiet: true,
            out: None,
            room: None,
            no_ghosts: false,
            eval_rooms: Vec::new(),
            train_rooms: 0,
            room_block: 1,
            checkpoint_every: 25,
            grid_step: None,
            max_steps: None,
            goal_reward: None,
            contact_penalty: None,
            gamma: None,
            lr: None,
            lr_decay: None,
            lr_min: None,
            epsilon_decay: None,
            target_sync: None,
            double: None,
            loss: None,
            n_step: None,
            batch: None,
            train_every: None,
            position_cells: None,
            hidden: None,
            end_on_contact: false,
            name: None,
        }
    }

    fn config(args: DqnArgs) -> Result<DqnConfig> {
        config_for(&args, &sds_run::catalog::load("paper_fig5")?)
    }

    #[test]
    fn overrides_replace_the_preset() {
        assert_eq!(config(plain()).unwrap(), DqnConfig::improved(600.0));
        let c = config(DqnArgs {
            contact_penalty: Some(-2.0),
            lr: Some(5e-4),
            lr_decay: Some(0.99),
            lr_min: Some(1e-5),
            epsilon_decay: Some(0.9998),
            gamma: Some(0.9),
            position_cells: Some(0),
            room_block: 5,
            ..plain()
        })
        .unwrap();
        assert_eq!((c.reward.contact_onset, c.lr, c.lr_decay, c.lr_min), (-2.0, 5e-4, 0.99, 1e-5));
        assert_eq!((c.epsilon_decay, c.gamma, c.position_cells, c.room_block), (0.9998, 0.9, 0, 5));
        let off = config(DqnArgs {
            target_sync: Some(0),
            double: Some(false),
            loss: Some("mse".into()),
            n_step: Some(1),
            ..plain()
        })
        .unwrap();
        assert_eq!((off.target_sync, off.double, off.loss, off.n_step), (0, false, Loss::Mse, 1));
        let faithful = config(DqnArgs { variant: Variant::Faithful, ..plain() }).unwrap();
        let fig5 = sds_run::catalog::load("paper_fig5").unwrap().scenario;
        assert_eq!(faithful, DqnConfig::faithful(fig5.time_limit, 600.0));
    }

    #[test]
    fn variants_and_bad_hidden_widths_parse_with_clear_errors() {
        assert_eq!("rich".parse::<Variant>(), Ok(Variant::Rich));
        let e = config(DqnArgs { hidden: Some("600,x".into()), ..plain() }).unwrap_err().to_string();
        assert!(e.contains("--hidden: `x` is not a width"), "{e}");
    }
}
