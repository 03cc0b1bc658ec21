//! Every command-line struct of `sds`: what clap parses, and how it becomes the options the
//! library crates take (they know nothing of clap).

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

/// The Social Distancing Simulator.
#[derive(Parser)]
#[command(name = "sds", version, about)]
pub struct Cli {
    /// Where rooms of recorded runs live (default: the platform data directory, e.g. ~/.local/share/sds).
    #[arg(long, global = true)]
    pub data_dir: Option<PathBuf>,
    /// Replace an agent (by name or kind) with a component file or a bundled agent: `NAME=FILE.wasm` or `NAME=KIND` (repeatable).
    #[arg(long = "agent", global = true, value_name = "NAME=FILE.wasm")]
    pub agents: Vec<String>,
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand)]
pub enum Command {
    /// Play as the keyboard agent among the ghosts of everyone who played the room before you.
    Play {
        /// A bundled scenario name or a path to a .toml file.
        #[arg(default_value = "three_rooms")]
        scenario: String,
        /// Room to play in (default: the scenario's ghost room).
        #[arg(long)]
        room: Option<String>,
        /// Your goal (default: drawn at random, as in the paper's game).
        #[arg(long, value_parser = goal)]
        goal: Option<sds_core::goal::GoalKind>,
        /// Seed for spawns and goals (default: from the clock).
        #[arg(long)]
        seed: Option<u64>,
    },
    /// Watch agents play a scenario, with no human.
    Watch {
        /// A bundled scenario name or a path to a .toml file.
        scenario: String,
        /// Replay this room's ghosts among them (default: the scenario's ghost room, if it exists).
        #[arg(long)]
        room: Option<String>,
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Replay a recording file or a whole room.
    Replay {
        /// A recording (.json) or a room name.
        target: String,
        /// Show the agents' log lines from FILE (`sds run --log` output or a tournament episode
        /// log; a tournament replay finds its own `logs/<episode>.log`).
        #[arg(long, value_name = "FILE")]
        log: Option<PathBuf>,
        /// The episode of a multi-episode `--log` file to show (default: the first).
        #[arg(long, value_name = "N", requires = "log")]
        log_episode: Option<u64>,
    },
    /// Run a tournament of agents over scenarios and seeds (docs/TOURNAMENTS.md).
    Tournament(TournamentArgs),
    /// Serve the game over SSH: solo games in a shared room and a live room (docs/SERVE.md).
    Serve(ServeArgs),
    /// Work with agent components.
    Agent {
        #[command(subcommand)]
        command: AgentCommand,
    },
    /// Manage rooms of recorded runs.
    Rooms {
        #[command(subcommand)]
        command: RoomsCommand,
    },
    /// Run episodes headless and print a per-agent metrics table.
    Run {
        /// A bundled scenario name (three_rooms, crowded, ...) or a path to a .toml file.
        scenario: String,
        /// Number of episodes.
        #[arg(long, default_value_t = 1)]
        episodes: u64,
        /// Master seed; episode seeds derive from it.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Also write the numbers as JSON (format in docs/FORMATS.md).
        #[arg(long)]
        json: Option<PathBuf>,
        /// Replay this room's ghosts instead of the scenario's `ghosts` room.
        #[arg(long)]
        room: Option<String>,
        /// Replay no ghosts at all.
        #[arg(long)]
        no_ghosts: bool,
        /// Write every WASM agent's log lines and faults, per episode and tick, to FILE (`-`: standard output).
        #[arg(long, value_name = "FILE|-")]
        log: Option<PathBuf>,
    },
    /// Train learning agents natively, in-process.
    Train {
        #[command(subcommand)]
        command: TrainCommand,
    },
    /// Evaluate trained models.
    Eval {
        #[command(subcommand)]
        command: EvalCommand,
    },
    /// Import recorded real-world trajectories as a room of ghosts.
    Import {
        #[command(subcommand)]
        command: ImportCommand,
    },
    /// Measure simulator throughput (ticks per second) in three_rooms, single thread.
    Bench {
        /// Simulated seconds per measured episode.
        #[arg(long, default_value_t = 60.0)]
        seconds: f64,
        /// Also write the figures as JSON.
        #[arg(long)]
        json: Option<PathBuf>,
    },
}

#[derive(Subcommand)]
pub enum TrainCommand {
    /// Train the DQN agent (the paper's pipeline 2) on a scenario.
    Dqn(Box<DqnArgs>),
    /// Train the GRU social predictor on recorded rooms (eq. 9-11, Table A.2).
    Predictor(TrainPredictorArgs),
    /// Train the goal-free GRU on the early part of every ETH/UCY scene, for the planner among real people.
    Ethucy(TrainEthArgs),
}

#[derive(Subcommand)]
pub enum ImportCommand {
    /// An ETH/UCY scene file (`frame ped x y` in metres, 2.5 Hz) as recordings at 60 ticks per second.
    Ethucy(ImportArgs),
}

#[derive(Subcommand)]
pub enum EvalCommand {
    /// Action error, ADE and FDE of predictor models against constant velocity on test rooms.
    Predictor(EvalPredictorArgs),
    /// The ETH/UCY benchmark (observe 8, predict 12, leave one scene out): constant velocity and the GRU, ADE/FDE in metres.
    Ethucy(EvalArgs),
}

#[derive(Subcommand)]
pub enum AgentCommand {
    /// Load a component, print its info and interface version, run it a few ticks, report faults.
    Check {
        /// The .wasm component.
        file: PathBuf,
        /// Ticks to run.
        #[arg(long, default_value_t = 120)]
        ticks: u64,
    },
    /// List the bundled agents.
    List,
    /// Write a new agent project that builds with one command and passes `sds agent check`.
    New {
        /// Folder to create; its name is the agent's name.
        path: PathBuf,
        /// Language of the project: rust or python.
        #[arg(long, default_value = "rust")]
        lang: sds_run::agent_new::Lang,
        /// The agents/sdk folder a Rust project depends on by path (default: the checkout sds was built from).
        #[arg(long, value_name = "DIR")]
        sdk: Option<PathBuf>,
    },
}

#[derive(Subcommand)]
pub enum RoomsCommand {
    /// List rooms and how many runs each holds.
    List,
    /// Add players one after another, each meeting the ghosts of the earlier ones.
    Generate {
        /// Room name.
        #[arg(long)]
        room: String,
        /// Number of players to add.
        #[arg(long, default_value_t = 10)]
        players: usize,
        /// Scenario whose map and rules the room uses.
        #[arg(long, default_value = "three_rooms")]
        scenario: String,
        /// Agent kind that plays (a bundled name or a .wasm path).
        #[arg(long = "player", default_value = "social")]
        agent: String,
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Replay with the next seed any player who comes within personal space of the
        /// scenario's fixed starts in the first second (the rooms `sds train dqn` seeds).
        #[arg(long)]
        clear_of_start: bool,
    },
}

/// Arguments of `sds train dqn`.
#[derive(Debug, Clone, Args)]
pub struct DqnArgs {
    /// Scenario name or path (one agent with a point goal, e.g. paper_fig5).
    pub scenario: String,
    /// Preset to start from: faithful, improved or rich.
    #[arg(long, default_value = "improved")]
    pub variant: sds_lab::train_dqn::Variant,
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

/// Arguments of `sds train predictor`.
#[derive(Debug, Clone, Args)]
pub struct TrainPredictorArgs {
    /// Training rooms (comma-separated or repeated), read from `<data-dir>/rooms/<name>/`.
    #[arg(long, value_delimiter = ',', required = true)]
    pub rooms: Vec<String>,
    /// Validation rooms for early stopping (whole rooms, never shared with training).
    #[arg(long, value_delimiter = ',', required = true)]
    pub val_rooms: Vec<String>,
    /// A goal (`blue-gem`, ..., `socialize`), `conditioned`, or `all` (the five per-goal models and the conditioned one).
    #[arg(long, default_value = "all")]
    pub goal: String,
    /// No progress bar (it is never drawn when stderr is not a terminal).
    #[arg(long)]
    pub quiet: bool,
    /// Maximum epochs.
    #[arg(long, default_value_t = 30)]
    pub epochs: usize,
    /// Mini-batch size.
    #[arg(long, default_value_t = 64)]
    pub batch: usize,
    /// Seed of the weights and the shuffles.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Adam learning rate.
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f32,
    /// Epochs without a better validation loss before stopping.
    #[arg(long, default_value_t = 5)]
    pub patience: usize,
    /// Use at most this many training (and validation) samples per model.
    #[arg(long)]
    pub max_samples: Option<usize>,
    /// Ticks between samples of one recording.
    #[arg(long, default_value_t = 5)]
    pub sample_every: usize,
    /// Output directory for `<goal>.safetensors`, `<goal>.json` and `<goal>.svg`.
    #[arg(long)]
    pub out: PathBuf,
}

/// Arguments of `sds eval predictor`.
#[derive(Debug, Clone, Args)]
pub struct EvalPredictorArgs {
    /// Test rooms (comma-separated or repeated), never used in training.
    #[arg(long, value_delimiter = ',', required = true)]
    pub rooms: Vec<String>,
    /// Directory of `<goal>.safetensors` files written by `sds train predictor`.
    #[arg(long)]
    pub models: PathBuf,
    /// Ticks between samples of one recording.
    #[arg(long, default_value_t = 5)]
    pub sample_every: usize,
    /// Also write the tables as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// Arguments of `sds import ethucy`.
#[derive(Debug, Clone, Args)]
pub struct ImportArgs {
    /// An ETH/UCY file (`frame ped x y`, metres), e.g. scenarios/data/ethucy/biwi_hotel.txt.
    pub file: PathBuf,
    /// Room to create; it must not hold recordings yet.
    #[arg(long)]
    pub room: String,
    /// Pixels per metre (default: the largest up to 40 that fits the scene into the world).
    #[arg(long)]
    pub scale: Option<f64>,
    /// World position in pixels of the scene's (0, 0) m, as `X,Y` (default: the scene centred).
    #[arg(long, value_parser = sds_lab::ethucy::parse_xy)]
    pub offset: Option<sds_core::dynamics::Vec2>,
    /// Keep annotations from this many seconds after the file's first frame (tick 0 is then).
    #[arg(long, default_value_t = 0.0)]
    pub from: f64,
    /// Keep this many seconds of annotations (default: to the end of the file).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Disc radius of each pedestrian in pixels.
    #[arg(long, default_value_t = 10.0)]
    pub radius: f64,
    /// Map the scene is placed in (a bundled map name).
    #[arg(long, default_value = "open")]
    pub map: String,
}

/// Arguments of `sds eval ethucy`.
#[derive(Debug, Clone, Args)]
pub struct EvalArgs {
    /// Directory with the eight scene files (default: the copy shipped in the binary).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Output directory: results.md, results.csv, results.json and the models per split.
    #[arg(long)]
    pub out: PathBuf,
    /// Splits to run (comma-separated): eth, hotel, univ, zara1, zara2.
    #[arg(long, value_delimiter = ',', default_value = "eth,hotel,univ,zara1,zara2")]
    pub splits: Vec<String>,
    /// Only constant velocity (no training).
    #[arg(long)]
    pub cv_only: bool,
    /// Training settings.
    #[command(flatten)]
    pub train: TrainArgs,
}

/// Training settings shared by `sds eval ethucy` and `sds train ethucy`.
#[derive(Debug, Clone, Args)]
pub struct TrainArgs {
    /// Maximum epochs.
    #[arg(long, default_value_t = 30)]
    pub epochs: usize,
    /// Epochs without a better validation loss before stopping.
    #[arg(long, default_value_t = 4)]
    pub patience: usize,
    /// Use at most this many training (and validation) windows per model, drawn with the seed.
    #[arg(long, default_value_t = 12_000)]
    pub max_samples: usize,
    /// Seed of the weights and the shuffles.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Adam learning rate.
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f32,
    /// Pixels per metre of the import the models see.
    #[arg(long, default_value_t = sds_lab::ethucy::BENCH_SCALE)]
    pub scale: f64,
    /// No progress bar (it is never drawn when stderr is not a terminal).
    #[arg(long)]
    pub quiet: bool,
}

/// Arguments of `sds train ethucy`: the planner's model, trained on the early part of every scene.
#[derive(Debug, Clone, Args)]
pub struct TrainEthArgs {
    /// Directory with the eight scene files (default: the copy shipped in the binary).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Output directory for `any.safetensors` (and its .json and .svg).
    #[arg(long)]
    pub out: PathBuf,
    /// Train on each scene's first fraction of time (validation: the next 10%); later times are for testing.
    #[arg(long, default_value_t = 0.7)]
    pub train_fraction: f64,
    /// Training settings.
    #[command(flatten)]
    pub train: TrainArgs,
}

/// Options of `sds serve`.
#[derive(Args, Debug, Clone)]
#[command(args_conflicts_with_subcommands = true)]
pub struct ServeArgs {
    /// Measure instead of serving: see `sds serve bench --help`.
    #[command(subcommand)]
    pub command: Option<ServeCommand>,
    /// Address to listen on. Loopback by default; binding elsewhere needs --open or --authorized-keys.
    #[arg(long, default_value = "127.0.0.1:2222")]
    pub listen: String,
    /// Admit only the public keys in this OpenSSH authorized_keys file.
    #[arg(long, value_name = "FILE")]
    pub authorized_keys: Option<PathBuf>,
    /// Admit anyone, with any key or none; the SSH user name becomes the display name.
    #[arg(long, conflicts_with = "authorized_keys")]
    pub open: bool,
    /// Scenario played (a bundled name or a .toml file).
    #[arg(long, default_value = "three_rooms")]
    pub scenario: String,
    /// Room shared by solo and live games (default: the scenario's ghost room).
    #[arg(long)]
    pub room: Option<String>,
    /// Host key file (default: ssh_host_ed25519_key in the data directory; created if missing).
    #[arg(long, value_name = "FILE")]
    pub host_key: Option<PathBuf>,
    /// Concurrent connections, over all clients.
    #[arg(long, default_value_t = 64)]
    pub max_sessions: usize,
    /// Concurrent connections from one IP address.
    #[arg(long, default_value_t = 8)]
    pub max_per_address: usize,
    /// Seconds without input after which a session is closed.
    #[arg(long, default_value_t = 300.0)]
    pub idle_timeout: f64,
    /// Key events accepted per second per session; more are dropped.
    #[arg(long, default_value_t = 120.0)]
    pub input_rate: f64,
    /// Frames drawn per second per session, at most.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Bytes in flight to a client above which its frames are skipped.
    #[arg(long, default_value_t = 262_144)]
    pub max_pending_output: usize,
    /// Unfinished runs of vanished players shorter than this (seconds of game time) are not saved.
    #[arg(long, default_value_t = 5.0)]
    pub min_ghost_seconds: f64,
    /// Players in the live room at once.
    #[arg(long, default_value_t = 32)]
    pub max_live_players: usize,
    /// Most recent recordings of the room replayed as ghosts in the live room.
    #[arg(long, default_value_t = 64)]
    pub live_ghosts: usize,
    /// Seconds a connection may take to authenticate before it is closed.
    #[arg(long, default_value_t = 30.0)]
    pub login_grace_time: f64,
    /// Connections still authenticating, over all clients; more are closed at once.
    #[arg(long, default_value_t = 32)]
    pub max_unauthenticated: usize,
    /// Connections still authenticating from one IP address; more are closed at once.
    #[arg(long, default_value_t = 4)]
    pub max_unauthenticated_per_address: usize,
}

/// Subcommands of `sds serve`.
#[derive(Subcommand, Debug, Clone)]
pub enum ServeCommand {
    /// Load test: start a server and connect many SSH clients to its live room (docs/BENCHMARKS.md).
    Bench(ServeBenchArgs),
}

/// Options of `sds serve bench`.
#[derive(Args, Debug, Clone)]
pub struct ServeBenchArgs {
    /// Concurrent SSH sessions in the live room.
    #[arg(long, default_value_t = 20)]
    pub sessions: usize,
    /// Frames per second per session (the server's --fps).
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Measured seconds.
    #[arg(long, default_value_t = 30.0)]
    pub seconds: f64,
    /// Terminal size of every client, columns.
    #[arg(long, default_value_t = 120)]
    pub cols: u32,
    /// Terminal size of every client, rows.
    #[arg(long, default_value_t = 40)]
    pub rows: u32,
    /// Also write the figures as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// `sds tournament FILE.toml [--out DIR] [--jobs N] [--shard I/N] [--resume]`, or `sds tournament merge DIR...`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct TournamentArgs {
    /// `merge`, instead of running a file.
    #[command(subcommand)]
    pub command: Option<TournamentCommand>,
    /// The tournament file (TOML; see docs/TOURNAMENTS.md).
    #[arg(required = true)]
    pub file: Option<PathBuf>,
    /// Output directory (default: `tournament-<name>`, or `tournament-<name>-shard-I-of-N`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long, short)]
    pub jobs: Option<usize>,
    /// Run only shard I of N (0-based, e.g. 0/4), for job arrays; join the shards with `merge`.
    #[arg(long)]
    pub shard: Option<sds_lab::tournament::schedule::Shard>,
    /// Continue an interrupted run in --out, skipping the episodes it already finished.
    #[arg(long)]
    pub resume: bool,
    /// Stop after this many episodes, as if interrupted (resume later with --resume).
    #[arg(long)]
    pub limit: Option<usize>,
    /// No progress line or warnings on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Subcommands of `sds tournament`.
#[derive(Debug, Subcommand)]
pub enum TournamentCommand {
    /// Join shard directories (from one tournament file) into one results file and summary.
    Merge {
        /// Shard output directories.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Where the merged results and summary go.
        #[arg(long, default_value = "tournament-merged")]
        out: PathBuf,
    },
}

/// `From<CLI struct> for` the library's options struct, field by field (each through `Into`, so nested
/// structs and enums convert too).
macro_rules! into_options {
    ($from:ident => $to:path { $($field:ident),* $(,)? }) => {
        impl From<$from> for $to {
            fn from(a: $from) -> Self {
                Self { $($field: a.$field.into()),* }
            }
        }
    };
}

into_options!(DqnArgs => sds_lab::train_dqn::DqnArgs {
    scenario, variant, episodes, seed, quiet, out, room, no_ghosts, eval_rooms, train_rooms, room_block,
    checkpoint_every, grid_step, max_steps, goal_reward, contact_penalty, gamma, lr, lr_decay, lr_min,
    epsilon_decay, target_sync, double, loss, n_step, batch, train_every, position_cells, hidden, end_on_contact,
    name
});

into_options!(TrainPredictorArgs => sds_lab::train_predictor::TrainPredictorArgs {
    rooms, val_rooms, goal, quiet, epochs, batch, seed, lr, patience, max_samples, sample_every, out
});

into_options!(EvalPredictorArgs => sds_lab::eval_predictor::EvalPredictorArgs {
    rooms, models, sample_every, json
});

into_options!(ImportArgs => sds_lab::ethucy::ImportArgs {
    file, room, scale, offset, from, duration, radius, map
});

into_options!(EvalArgs => sds_lab::ethucy::EvalArgs {
    data, out, splits, cv_only, train
});

into_options!(TrainArgs => sds_lab::ethucy::TrainArgs {
    epochs, patience, max_samples, seed, lr, scale, quiet
});

into_options!(TrainEthArgs => sds_lab::ethucy::TrainEthArgs {
    data, out, train_fraction, train
});

into_options!(ServeArgs => sds_serve::Args {
    listen, authorized_keys, open, scenario, room, host_key, max_sessions, max_per_address, idle_timeout,
    input_rate, fps, max_pending_output, min_ghost_seconds, max_live_players, live_ghosts, login_grace_time,
    max_unauthenticated, max_unauthenticated_per_address
});

into_options!(ServeBenchArgs => sds_serve::bench::Args {
    sessions, fps, seconds, cols, rows, json
});

into_options!(TournamentArgs => sds_lab::tournament::Args {
    file, out, jobs, shard, resume, limit, quiet
});

fn goal(name: &str) -> Result<sds_core::goal::GoalKind, String> {
    sds_core::goal::GoalKind::from_name(name)
        .ok_or_else(|| format!("unknown goal `{name}`: use blue-gem, green-gem, red-gem, isolate or socialize"))
}
