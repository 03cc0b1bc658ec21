//! The live room: one world shared by everyone connected, ticked at 60 Hz by one thread.
//!
//! Sessions send joins, keys and leaves in; the thread publishes a lean snapshot of the world
//! after every tick, and sessions draw the latest one at their own frame rate (a slow session
//! skips snapshots, it never holds the room back).
//!
//! The simulator has no notion of agents arriving mid-episode, so membership changes rebuild the
//! world from its parts: running players keep their pose, goal progress, counters and frames, and
//! the body ids are renumbered. A joining player is spawned by `Episode::new` on a one-agent
//! scenario whose "ghosts" are the bodies present now, so the scenario's spawn rules (rooms,
//! regions, clearance) apply unchanged. Each player has the scenario's time limit from their own
//! join. The room's recordings replay as ghosts in rounds of one time limit, so a ghost that ran
//! late in a round carries on into the next; a round change also rebuilds the world, which is when
//! finished players leave the list.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::error::{Error, Result};
use sds_core::agent::{Controller, KeyEvent, Outcome};
use sds_core::dynamics::DT;
use sds_core::episode::{Episode, Setup, SpawnError};
use sds_core::metrics::{self, AgentMetrics};
use sds_core::recording::{Frame, RecordedAgent, Recording};
use sds_core::rng::derive_seed;
use sds_core::scenario::Scenario;
use sds_core::world::{Body, LiveAgent, World};

use super::saver::{Saved, Saver, keep_unfinished};
use sds_run::catalog::Loaded;
use sds_run::run::Factory;

/// How a player leaves before their run ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Leave {
    /// They pressed `q`: the run is saved, as in `sds play`.
    Quit,
    /// The connection dropped, idled out, or the server is stopping: the unfinished-run rule applies.
    Vanished,
}

/// Messages from sessions to the room.
pub enum ToRoom {
    /// A player asks to join.
    Join {
        /// Session id.
        id: u64,
        /// Display name (sanitised).
        name: String,
        /// Where the room answers.
        reply: Sender<FromRoom>,
    },
    /// Keys for a player's keyboard agent.
    Keys {
        /// Session id.
        id: u64,
        /// The keys, in order.
        keys: Vec<KeyEvent>,
    },
    /// A player leaves before the end of their run.
    Leave {
        /// Session id.
        id: u64,
        /// Why.
        why: Leave,
    },
}

/// Messages from the room to one session.
#[expect(
    clippy::large_enum_variant,
    reason = "one message per run end, sent over a channel; boxing buys nothing measurable"
)]
pub enum FromRoom {
    /// The player is in the world.
    Joined,
    /// The player could not join.
    Refused(String),
    /// The player's run is over.
    Ended {
        /// Their numbers (times from their own join).
        metrics: AgentMetrics,
        /// The save in progress, if the run is kept.
        save: Option<Receiver<Saved>>,
    },
}

/// One player as a snapshot lists them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlayerInfo {
    /// Session id.
    pub id: u64,
    /// Slot in the snapshot's world.
    pub slot: usize,
    /// Room tick (see [`Snapshot::tick`]) at which they joined.
    pub joined: u64,
}

/// What sessions draw: the world after a tick, without the parts a view never reads.
pub struct Snapshot {
    /// Increases with every published snapshot.
    pub seq: u64,
    /// Increases whenever body ids were renumbered (trails must restart).
    pub generation: u64,
    /// The world; its tick is the round clock and its time limit one round.
    pub episode: Episode,
    /// The players, by session id.
    pub players: Vec<PlayerInfo>,
    /// Ticks since the room's clock started.
    pub tick: u64,
}

/// The room's handle, shared by sessions.
pub struct LiveRoom {
    tx: Mutex<Sender<ToRoom>>,
    latest: Mutex<Option<Arc<Snapshot>>>,
    /// Players in the room now.
    pub players: AtomicUsize,
    /// Scenario time limit: each player's run length and the ghost round.
    pub round: u64,
}

impl LiveRoom {
    /// Sends a message to the room thread (ignored once it has stopped).
    pub fn send(&self, msg: ToRoom) {
        if let Ok(tx) = self.tx.lock() {
            tx.send(msg).ok();
        }
    }

    /// The latest snapshot, if the room has ticked since someone joined.
    pub fn latest(&self) -> Option<Arc<Snapshot>> {
        self.latest.lock().ok().and_then(|s| s.clone())
    }
}

/// What the room thread needs.
pub struct RoomSetup {
    /// Scenario (its human agent's spec is every player's) and where its assets live.
    pub loaded: Loaded,
    /// Room whose recordings replay and which receives the runs.
    pub room: String,
    /// Recordings replayed as ghosts (the most recent `max_ghosts`).
    pub ghosts: Vec<Arc<Recording>>,
    /// Most recent recordings kept as ghosts.
    pub max_ghosts: usize,
    /// Players at once.
    pub max_players: usize,
    /// Shorter unfinished runs of vanished players are dropped.
    pub min_ghost_seconds: f64,
    /// Seed of spawns and goals.
    pub seed: u64,
}

struct Player {
    id: u64,
    reply: Sender<FromRoom>,
    /// Absolute tick of the join.
    joined: u64,
    keys: Vec<KeyEvent>,
    /// Set when the player left before their run ended.
    left: Option<Leave>,
    /// Set once the end of the run was handled.
    reported: bool,
}

/// Where a ghost instance came from: round `k` of pool recording `index`.
type GhostKey = (u64, usize);

struct Room<'a> {
    setup: RoomSetup,
    scenario: Scenario,
    factory: &'a Factory<'a>,
    saver: &'a Saver,
    episode: Episode,
    controllers: Vec<Box<dyn Controller>>,
    players: Vec<Player>,
    pool: Vec<Arc<Recording>>,
    /// Runs saved during this round; they join the pool at the next round.
    fresh: Vec<Arc<Recording>>,
    ghost_keys: Vec<GhostKey>,
    shifted: BTreeMap<GhostKey, Arc<Recording>>,
    joins: u64,
    seq: u64,
    generation: u64,
}

/// Makes a controller for a setup; shared by the sessions and the live room's thread.
pub type SharedFactory = Arc<dyn Fn(&Setup) -> sds_run::Result<Box<dyn Controller>> + Send + Sync>;

/// A newcomer's parts, ready to join the world at the next rebuild.
type Joiner = (LiveAgent, Body, Setup, Box<dyn Controller>, Player);

/// Starts the room thread; it runs until `stop` is set, then ends every run and returns.
pub fn start(
    setup: RoomSetup,
    factory: SharedFactory,
    saver: Arc<Saver>,
    stop: Arc<AtomicBool>,
) -> std::io::Result<(Arc<LiveRoom>, std::thread::JoinHandle<()>)> {
    let (tx, rx) = mpsc::channel();
    let round = setup.loaded.scenario.time_limit.max(1);
    let room = Arc::new(LiveRoom { tx: Mutex::new(tx), latest: Mutex::new(None), players: AtomicUsize::new(0), round });
    let shared = Arc::clone(&room);
    let thread = std::thread::Builder::new().name("sds-live".into()).spawn(move || {
        let f = |s: &Setup| factory(s);
        match Room::new(setup, &f, &saver) {
            Ok(mut r) => r.run(&rx, &shared, &stop),
            Err(e) => eprintln!("error: the live room could not start: {e}"),
        }
    })?;
    Ok((room, thread))
}

impl<'a> Room<'a> {
    fn new(setup: RoomSetup, factory: &'a Factory<'a>, saver: &'a Saver) -> Result<Self, SpawnError> {
        let mut scenario = setup.loaded.scenario.clone();
        // Each player's own limit is enforced here; the world itself never times out.
        scenario.time_limit = u64::MAX;
        let mut pool = setup.ghosts.clone();
        let excess = pool.len().saturating_sub(setup.max_ghosts);
        pool.drain(..excess);
        // A scenario without agents has nobody to spawn, but the error type stays honest.
        let mut episode = Episode::new(&Scenario { agents: Vec::new(), ..scenario.clone() }, &[], 0)?;
        episode.config.time_limit = u64::MAX;
        let mut room = Self {
            setup,
            scenario,
            factory,
            saver,
            episode,
            controllers: Vec::new(),
            players: Vec::new(),
            pool,
            fresh: Vec::new(),
            ghost_keys: Vec::new(),
            shifted: BTreeMap::new(),
            joins: 0,
            seq: 0,
            generation: 0,
        };
        room.rebuild(None);
        Ok(room)
    }

    fn round(&self) -> u64 {
        self.setup.loaded.scenario.time_limit.max(1)
    }

    fn tick(&self) -> u64 {
        self.episode.world.tick()
    }

    fn run(&mut self, rx: &Receiver<ToRoom>, shared: &LiveRoom, stop: &AtomicBool) {
        let frame = sds_game::term::FRAME;
        let mut next = Instant::now() + frame;
        loop {
            if stop.load(Ordering::Relaxed) {
                break;
            }
            if self.players.is_empty() {
                // Nobody here: the room's clock stands still and costs nothing.
                match rx.recv_timeout(Duration::from_millis(200)) {
                    Ok(msg) => self.handle(msg),
                    Err(RecvTimeoutError::Timeout) => continue,
                    Err(RecvTimeoutError::Disconnected) => break,
                }
                next = Instant::now() + frame;
            }
            loop {
                match rx.try_recv() {
                    Ok(msg) => self.handle(msg),
                    Err(mpsc::TryRecvError::Empty) => break,
                    Err(mpsc::TryRecvError::Disconnected) => return self.close(),
                }
            }
            if !self.players.is_empty() {
                self.step();
                self.finish_runs();
                let rollover = self.tick().is_multiple_of(self.round());
                if rollover {
                    self.pool.append(&mut self.fresh);
                    self.trim_pool();
                }
                if rollover || self.players.iter().any(|p| p.reported) {
                    self.rebuild(None);
                }
                self.publish(shared);
            }
            shared.players.store(self.players.iter().filter(|p| !p.reported).count(), Ordering::Relaxed);
            let now = Instant::now();
            if next > now {
                std::thread::sleep(next - now);
            }
            next += frame;
            // After a stall, skip ahead rather than racing to catch up.
            let now = Instant::now();
            if now > next + frame * 5 {
                next = now + frame;
            }
        }
        self.close();
    }

    /// The server is stopping: every running player vanishes, and their runs get the usual rule.
    fn close(&mut self) {
        for p in self.players.iter_mut() {
            p.left.get_or_insert(Leave::Vanished);
        }
        self.end_left();
        self.finish_runs();
    }

    fn slot_of(&self, id: u64) -> Option<usize> {
        self.players.iter().position(|p| p.id == id)
    }

    fn handle(&mut self, msg: ToRoom) {
        match msg {
            ToRoom::Join { id, name, reply } => {
                let running = self.players.iter().filter(|p| !p.reported && p.left.is_none()).count();
                if running >= self.setup.max_players {
                    let msg = format!("the live room is full ({} players); try again soon", self.setup.max_players);
                    reply.send(FromRoom::Refused(msg)).ok();
                    return;
                }
                match self.join(id, &name, reply.clone()) {
                    Ok(()) => {
                        reply.send(FromRoom::Joined).ok();
                    }
                    Err(e) => {
                        reply.send(FromRoom::Refused(format!("could not join: {e:#}"))).ok();
                    }
                }
            }
            ToRoom::Keys { id, keys } => {
                if let Some(slot) = self.slot_of(id) {
                    let pending = &mut self.players[slot].keys;
                    // As in `App`: a flood of keys between two ticks carries no more intent.
                    let room = 64usize.saturating_sub(pending.len());
                    pending.extend(keys.into_iter().take(room));
                }
            }
            ToRoom::Leave { id, why } => {
                if let Some(slot) = self.slot_of(id) {
                    self.players[slot].left.get_or_insert(why);
                    self.end_left();
                    self.finish_runs();
                    self.rebuild(None);
                }
            }
        }
    }

    /// Ends the runs of players who left.
    fn end_left(&mut self) {
        for (slot, p) in self.players.iter().enumerate() {
            if p.left.is_some() {
                self.episode.end_run(slot, Outcome::Timeout);
            }
        }
    }

    fn join(&mut self, id: u64, name: &str, reply: Sender<FromRoom>) -> Result<()> {
        let spec = self
            .scenario
            .agents
            .iter()
            .find(|a| a.human)
            .cloned()
            .ok_or_else(|| Error::Invalid(format!("scenario `{}` has no human agent", self.scenario.name)))?;
        let spawn = sds_run::seed::free_spawn(&self.scenario, &spec.spawn);
        let spec = sds_core::scenario::AgentSpec { name: name.to_string(), spawn, ..spec };
        let one = Scenario { agents: vec![spec], ..self.scenario.clone() };
        // Everyone present now is an obstacle the newcomer must not spawn on.
        let obstacles: Vec<Arc<Recording>> = self
            .episode
            .world
            .bodies()
            .iter()
            .filter(|b| b.present)
            .map(|b| Arc::new(obstacle(b, &one.name)))
            .collect();
        self.joins += 1;
        let seed = derive_seed(self.setup.seed, &[self.joins]);
        let mut solo = Episode::new(&one, &obstacles, seed)?;
        sds_run::run::fill_assets(&Loaded { scenario: one.clone(), base: self.setup.loaded.base.clone() }, &mut solo)?;
        let mut setup = solo.setups.swap_remove(0);
        setup.human = true;
        let mut controller = (self.factory)(&setup)?;
        if let Err(fault) = controller.init(&setup.config) {
            sds_run::bail!("the keyboard agent failed to start: {}", fault.message);
        }
        let Some((agent, body)) = solo.world.into_agent(0) else {
            sds_run::bail!("scenario `{}`: the player did not spawn", self.scenario.name);
        };
        let player = Player { id, reply, joined: self.tick(), keys: Vec::new(), left: None, reported: false };
        self.rebuild(Some((agent, body, setup, controller, player)));
        Ok(())
    }

    /// Ghost instances of the round the clock is in: this round's and the last round's still running.
    fn round_ghosts(&mut self) -> Vec<(GhostKey, Arc<Recording>)> {
        let tick = self.tick();
        let round = self.round();
        let k = tick / round;
        let mut out = Vec::new();
        for r in k.saturating_sub(1)..=k {
            for (i, rec) in self.pool.iter().enumerate() {
                let start = r * round + rec.start_tick;
                if start + rec.frames.len() as u64 <= tick {
                    continue;
                }
                let inst = self
                    .shifted
                    .entry((r, i))
                    .or_insert_with(|| Arc::new(Recording { start_tick: start, ..(**rec).clone() }))
                    .clone();
                out.push(((r, i), inst));
            }
        }
        // Instances of rounds that are over are never needed again.
        self.shifted.retain(|key, _| key.0 + 1 >= k);
        out
    }

    /// Rebuilds the world: running players are kept (renumbered), finished ones leave, `add` joins,
    /// and the ghosts become those of the current round.
    fn rebuild(&mut self, add: Option<Joiner>) {
        let tick = self.tick();
        let map = Arc::clone(self.episode.world.map());
        let old = std::mem::replace(&mut self.episode.world, World::new(map, Vec::new(), Vec::new()));
        let old_ghost_keys = std::mem::take(&mut self.ghost_keys);
        let setups = std::mem::take(&mut self.episode.setups);
        let mut controllers: Vec<Option<Box<dyn Controller>>> =
            std::mem::take(&mut self.controllers).into_iter().map(Some).collect();
        let mut players: Vec<Option<Player>> = std::mem::take(&mut self.players).into_iter().map(Some).collect();
        let keep: Vec<usize> =
            (0..old.live().len()).filter(|&s| players[s].as_ref().is_some_and(|p| !p.reported)).collect();
        let ghosts = self.round_ghosts();
        let n_live = keep.len() + usize::from(add.is_some());
        // Old body id -> new body id, for the contact lists.
        let mut ids: BTreeMap<u32, u32> = BTreeMap::new();
        for (new, &s) in keep.iter().enumerate() {
            ids.insert(old.live()[s].id, new as u32);
        }
        for (track, key) in old_ghost_keys.iter().enumerate() {
            if let Some(new_track) = ghosts.iter().position(|(k, _)| k == key) {
                ids.insert((old.live().len() + track) as u32, (n_live + new_track) as u32);
            }
        }
        let mut live: Vec<(LiveAgent, Body)> =
            keep.iter().map(|&s| (old.live()[s].clone(), old.bodies()[old.live()[s].id as usize].clone())).collect();
        let mut new_setups: Vec<Setup> = keep.iter().map(|&s| setups[s].clone()).collect();
        let mut new_controllers: Vec<Box<dyn Controller>> =
            keep.iter().filter_map(|&s| controllers[s].take()).collect();
        let mut new_players: Vec<Player> = keep.iter().filter_map(|&s| players[s].take()).collect();
        for agent in live.iter_mut().map(|(a, _)| a) {
            agent.contacts = agent.contacts.iter().filter_map(|c| ids.get(c).copied()).collect();
            agent.contacts.sort_unstable();
        }
        if let Some((agent, body, setup, controller, player)) = add {
            live.push((agent, body));
            new_setups.push(setup);
            new_controllers.push(controller);
            new_players.push(player);
        }
        let rules = self.episode.config.rules;
        let world = World::resume(
            Arc::clone(old.map()),
            live,
            ghosts.iter().map(|(_, g)| Arc::clone(g)).collect(),
            tick,
            &rules,
        );
        for (slot, s) in new_setups.iter_mut().enumerate() {
            s.config.id = slot as u32;
        }
        self.episode.world = world;
        self.episode.setups = new_setups;
        self.controllers = new_controllers;
        self.players = new_players;
        self.ghost_keys = ghosts.into_iter().map(|(k, _)| k).collect();
        self.generation += 1;
    }

    fn step(&mut self) {
        let keys: Vec<Vec<KeyEvent>> = self.players.iter_mut().map(|p| std::mem::take(&mut p.keys)).collect();
        let mut keys: Vec<Option<Vec<KeyEvent>>> = keys.into_iter().map(Some).collect();
        self.episode
            .tick(&mut self.controllers, &mut |slot| keys.get_mut(slot).and_then(Option::take).unwrap_or_default());
        // The room never reads its event log; keep it from growing.
        self.episode.events.clear();
        let tick = self.tick();
        let round = self.round();
        for (slot, p) in self.players.iter().enumerate() {
            if tick >= p.joined + round {
                self.episode.end_run(slot, Outcome::Timeout);
            }
        }
    }

    /// Reports every run that ended and has not been reported, saving the ones the rules keep.
    fn finish_runs(&mut self) {
        let tick = self.tick();
        let round = self.round();
        let mut all: Option<(Vec<Recording>, Vec<AgentMetrics>)> = None;
        for slot in 0..self.players.len() {
            let outcome = self.episode.world.live()[slot].outcome;
            if self.players[slot].reported || outcome.is_none() {
                continue;
            }
            let (recs, mets) = all.get_or_insert_with(|| {
                (
                    self.episode.world.recordings(&self.scenario.name, self.setup.seed),
                    metrics::collect(&self.episode.world),
                )
            });
            let p = &self.players[slot];
            let mut rec = recs[slot].clone();
            // Recordings are relative to the ghost round the player joined in.
            rec.start_tick = p.joined % round;
            let mut m = mets[slot].clone();
            let end = self.episode.world.live()[slot].end_tick.unwrap_or(tick);
            m.time_to_goal = (m.outcome == Outcome::Success).then(|| end.saturating_sub(p.joined) as f64 * DT);
            self.controllers[slot].end_episode(outcome.unwrap_or(Outcome::Timeout));
            let keep = match p.left {
                Some(Leave::Vanished) => keep_unfinished(&rec, self.setup.min_ghost_seconds),
                _ => true,
            };
            let save = keep.then(|| {
                self.fresh.push(Arc::new(rec.clone()));
                self.saver.submit(&self.setup.room, rec)
            });
            if !keep {
                eprintln!(
                    "live room: dropped the {:.1} s unfinished run of {} (shorter than {} s)",
                    super::saver::run_seconds(&recs[slot]),
                    p.id,
                    self.setup.min_ghost_seconds
                );
            }
            p.reply.send(FromRoom::Ended { metrics: m, save }).ok();
            self.players[slot].reported = true;
        }
    }

    /// Keeps the most recent `max_ghosts` recordings.
    fn trim_pool(&mut self) {
        let excess = self.pool.len().saturating_sub(self.setup.max_ghosts);
        if excess > 0 {
            self.pool.drain(..excess);
            // Pool indices moved: cached instances are stale.
            self.shifted.clear();
            self.ghost_keys.clear();
        }
    }

    fn publish(&mut self, shared: &LiveRoom) {
        let round = self.round();
        let ep = &self.episode;
        // Frames, fuel logs and setups are the bulk of an episode and no view reads them.
        let tick = ep.world.tick();
        let mut copy = Episode {
            world: ep.world.view(tick % round),
            config: ep.config,
            setups: Vec::new(),
            scenario: ep.scenario.clone(),
            seed: ep.seed,
            events: ep.events.clone(),
        };
        copy.config.time_limit = round;
        let players = self
            .players
            .iter()
            .enumerate()
            .filter(|(_, p)| !p.reported)
            .map(|(slot, p)| PlayerInfo { id: p.id, slot, joined: p.joined })
            .collect();
        self.seq += 1;
        let snap = Snapshot { seq: self.seq, generation: self.generation, episode: copy, players, tick };
        if let Ok(mut latest) = shared.latest.lock() {
            *latest = Some(Arc::new(snap));
        }
    }
}

/// A one-frame recording standing where `body` stands, so that spawning avoids it.
fn obstacle(body: &Body, scenario: &str) -> Recording {
    Recording {
        format: sds_core::recording::RECORDING_FORMAT.to_string(),
        version: sds_core::recording::RECORDING_VERSION,
        scenario: scenario.to_string(),
        seed: 0,
        agent: RecordedAgent {
            name: String::new(),
            kind: String::new(),
            human: false,
            goal: body.goal,
            radius: body.radius,
            kinematics: Default::default(),
        },
        start_tick: 0,
        outcome: Outcome::Timeout,
        frames: vec![Frame { pose: body.pose, action: None }],
        fuel: Vec::new(),
    }
}
