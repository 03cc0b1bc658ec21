//! `sds bench`: headless simulator throughput in `three_rooms`, single thread.
//!
//! Ghost traffic comes from native wandering test doubles (`sds_core::testing::Wander`), so the
//! figures measure the simulator, not any agent: motion, walls, ghost replay, broad phase, contacts,
//! goals, metrics and observation building.

use std::sync::Arc;
use std::time::Instant;

use sds_core::agent::Controller;
use sds_core::episode::{Episode, run_episode};
use sds_core::recording::Recording;
use sds_core::scenario::{AgentSpec, GoalSpec, Limits, Scenario, Spawn};
use sds_core::testing::Wander;
use sds_run::Result;

use sds_run::catalog;

/// One measured configuration.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BenchRow {
    /// What was measured.
    pub name: String,
    /// Live agents.
    pub live: usize,
    /// Ghosts replayed.
    pub ghosts: usize,
    /// Ticks simulated.
    pub ticks: u64,
    /// Ticks per second.
    pub ticks_per_sec: f64,
    /// Agent-ticks per second (live plus present ghosts, per tick).
    pub agent_ticks_per_sec: f64,
}

fn crowd(base: &Scenario, n: usize, radius: f64, seconds: f64) -> Scenario {
    let rooms: Vec<String> = base.map.rooms.iter().map(|r| r.name.clone()).collect();
    let agents = (0..n)
        .map(|i| {
            let room = base.map.room(&rooms[i % rooms.len()]).map(|r| r.area).unwrap_or(base.map.bounds());
            AgentSpec {
                name: format!("w{i}"),
                kind: "wander".into(),
                human: false,
                goal: GoalSpec::Fixed(sds_core::goal::GoalKind::Isolate, None),
                spawn: Spawn::Region { area: room, heading: None, room: None },
                radius,
                kinematics: Default::default(),
                params: Vec::new(),
                assets: Vec::new(),
                limits: Limits::default(),
            }
        })
        .collect();
    let mut rules = base.rules;
    // Nobody finishes early: every agent walks for the whole measured window.
    rules.isolate_hold = u32::MAX;
    Scenario {
        agents,
        rules,
        time_limit: sds_core::scenario::seconds_to_ticks(seconds),
        end_on_collision: false,
        ..base.clone()
    }
}

fn wanderers(n: usize) -> Vec<Box<dyn Controller>> {
    (0..n).map(|_| Box::new(Wander::default()) as Box<dyn Controller>).collect()
}

/// Records `n` wandering runs, in episodes of at most 60 agents, as a room's ghosts.
pub fn make_ghosts(base: &Scenario, n: usize, seconds: f64) -> Vec<Arc<Recording>> {
    let mut out = Vec::new();
    let mut batch = 0u64;
    while out.len() < n {
        let k = (n - out.len()).min(60);
        let s = crowd(base, k, 10.0, seconds);
        let Ok(ep) = Episode::new(&s, &[], 1000 + batch) else { break };
        out.extend(run_episode(ep, &mut wanderers(k)).recordings.into_iter().map(Arc::new));
        batch += 1;
    }
    out
}

fn measure(name: &str, base: &Scenario, live: usize, ghosts: &[Arc<Recording>], seconds: f64) -> Result<BenchRow> {
    let s = crowd(base, live, if live > 60 { 5.0 } else { 10.0 }, seconds);
    let mut ep = Episode::new(&s, ghosts, 7)?;
    let mut c = wanderers(live);
    ep.init(&mut c);
    let mut agent_ticks = 0u64;
    let start = Instant::now();
    while !ep.is_done() {
        ep.tick(&mut c, &mut |_| Vec::new());
        agent_ticks += ep.world.bodies().iter().filter(|b| b.present).count() as u64;
    }
    let secs = start.elapsed().as_secs_f64();
    Ok(BenchRow {
        name: name.into(),
        live,
        ghosts: ghosts.len(),
        ticks: ep.world.tick(),
        ticks_per_sec: ep.world.tick() as f64 / secs,
        agent_ticks_per_sec: agent_ticks as f64 / secs,
    })
}

/// Runs the benchmark suite; `seconds` is the simulated length of each measured episode.
pub fn run(seconds: f64) -> Result<Vec<BenchRow>> {
    let base = catalog::load("three_rooms")?.scenario;
    let ghosts_1000 = make_ghosts(&base, 1000, seconds);
    let ghosts_12: Vec<Arc<Recording>> = ghosts_1000.iter().take(12).cloned().collect();
    Ok(vec![
        measure("12 ghosts + 1 live", &base, 1, &ghosts_12, seconds)?,
        measure("1000 ghosts + 1 live", &base, 1, &ghosts_1000, seconds)?,
        measure("12 live", &base, 12, &[], seconds)?,
        measure("1000 live (radius 5)", &base, 1000, &[], seconds)?,
    ])
}

/// Renders the rows as a table.
pub fn table(rows: &[BenchRow]) -> String {
    let mut out = format!(
        "{:<24} {:>6} {:>7} {:>7} {:>12} {:>16}\n",
        "case", "live", "ghosts", "ticks", "ticks/s", "agent-ticks/s"
    );
    for r in rows {
        out.push_str(&format!(
            "{:<24} {:>6} {:>7} {:>7} {:>12.0} {:>16.0}\n",
            r.name, r.live, r.ghosts, r.ticks, r.ticks_per_sec, r.agent_ticks_per_sec
        ));
    }
    out
}

/// Frame cost of the game screen.
#[derive(Debug, Clone, serde::Serialize)]
pub struct FrameBench {
    /// Terminal width in cells.
    pub width: u16,
    /// Terminal height in cells.
    pub height: u16,
    /// Bodies on screen (live plus ghosts).
    pub agents: usize,
    /// Frames measured.
    pub frames: usize,
    /// Median time to build and diff one frame, microseconds.
    pub median_us: f64,
    /// 99th percentile, microseconds.
    pub p99_us: f64,
    /// Mean bytes written to the terminal per frame while playing.
    pub bytes_per_frame: f64,
}

/// A `Write` sink that counts bytes, standing in for a terminal or an SSH channel.
#[derive(Default, Clone)]
struct Counter(Arc<std::sync::atomic::AtomicUsize>);

impl std::io::Write for Counter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.fetch_add(buf.len(), std::sync::atomic::Ordering::Relaxed);
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Draws `frames` frames of a game in `three_rooms` with 12 ghosts at `width` × `height`.
pub fn frames(width: u16, height: u16, frames: usize) -> Result<FrameBench> {
    use ratatui::backend::CrosstermBackend;
    use ratatui::layout::Rect;
    use ratatui::{Terminal, TerminalOptions, Viewport};

    let base = catalog::load("three_rooms")?.scenario;
    let ghosts: Vec<Arc<Recording>> = make_ghosts(&base, 12, 60.0);
    let mut scenario = crowd(&base, 1, 10.0, 60.0);
    scenario.agents[0].human = true;
    let episode = Episode::new(&scenario, &ghosts, 1)?;
    let mut app = crate::app::App::new(crate::app::Mode::Play, "bench".into(), episode, wanderers(1));
    app.update(crate::app::Msg::ToggleTrails);
    let viewport = Viewport::Fixed(Rect::new(0, 0, width, height));
    let counter = Counter::default();
    let mut terminal = Terminal::with_options(CrosstermBackend::new(counter.clone()), TerminalOptions { viewport })?;
    let mut times = Vec::with_capacity(frames);
    let mut bytes = 0usize;
    for _ in 0..frames {
        app.update(crate::app::Msg::Frame);
        let before = counter.0.load(std::sync::atomic::Ordering::Relaxed);
        let start = Instant::now();
        terminal.draw(|f| f.render_widget(&app, f.area()))?;
        times.push(start.elapsed().as_secs_f64() * 1e6);
        bytes += counter.0.load(std::sync::atomic::Ordering::Relaxed) - before;
    }
    times.sort_by(f64::total_cmp);
    let agents = app.episode.world.bodies().len();
    Ok(FrameBench {
        width,
        height,
        agents,
        frames,
        median_us: times[times.len() / 2],
        p99_us: times[(times.len() * 99 / 100).min(times.len() - 1)],
        bytes_per_frame: bytes as f64 / frames as f64,
    })
}

/// `sds bench`: the simulator table and the screen line as text, and both as JSON figures.
pub fn report(seconds: f64) -> Result<(String, serde_json::Value)> {
    let rows = run(seconds)?;
    let f = frames(200, 60, 600)?;
    let text = format!(
        "{}\nscreen {}x{} with {} agents: build+diff median {:.0} us, p99 {:.0} us, {:.0} bytes/frame over {} frames\n",
        table(&rows),
        f.width,
        f.height,
        f.agents,
        f.median_us,
        f.p99_us,
        f.bytes_per_frame,
        f.frames
    );
    Ok((text, serde_json::json!({ "sim": rows, "screen": f })))
}
