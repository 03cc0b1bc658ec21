//! Drawing: `impl Widget for &App` renders the world, the side panel, overlays and screens.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::canvas::{Canvas, Circle, Context, Line as CLine, Points};
use ratatui::widgets::{Block, Borders, Clear, Paragraph, Widget, Wrap};
use sds_core::agent::Outcome;
use sds_core::dynamics::DT;
use sds_core::goal::GoalKind;
use sds_core::map::GemColor;
use sds_core::world::{Body, Role};

use crate::app::{App, Mode, SPEEDS};
use sds_host::LogLevel;
use sds_run::agentlog::LineKind;

/// Smallest terminal the game draws in.
pub const MIN_WIDTH: u16 = 64;
/// Smallest terminal height.
pub const MIN_HEIGHT: u16 = 20;
const PANEL: u16 = 34;
/// Agents listed in the side panel while the log pane is open.
const LIST_WITH_LOG: usize = 5;

/// The paper's colours: the player in blue, ghosts in orange.
pub const PLAYER: Color = Color::Rgb(80, 150, 255);
/// Ghost colour.
pub const GHOST: Color = Color::Rgb(255, 150, 40);
const WALL: Color = Color::Rgb(110, 110, 120);
const PALETTE: [Color; 6] = [
    Color::Rgb(120, 220, 120),
    Color::Rgb(220, 120, 220),
    Color::Rgb(100, 220, 220),
    Color::Rgb(230, 230, 110),
    Color::Rgb(240, 130, 130),
    Color::Rgb(200, 200, 200),
];

fn gem_color(c: GemColor) -> Color {
    match c {
        GemColor::Blue => Color::Rgb(60, 110, 255),
        GemColor::Green => Color::Rgb(40, 210, 90),
        GemColor::Red => Color::Rgb(235, 50, 50),
    }
}

fn goal_name(kind: GoalKind) -> &'static str {
    match kind {
        GoalKind::BlueGem => "reach the blue gem",
        GoalKind::GreenGem => "reach the green gem",
        GoalKind::RedGem => "reach the red gem",
        GoalKind::Isolate => "isolate from everyone",
        GoalKind::Socialize => "socialize with someone",
        GoalKind::Point => "reach the marked point",
    }
}

fn dim(c: Color) -> Color {
    match c {
        Color::Rgb(r, g, b) => Color::Rgb(r / 3, g / 3, b / 3),
        other => other,
    }
}

impl App {
    /// The agent whose numbers the side panel shows: the human, else the selected live agent.
    pub fn focus(&self) -> Option<usize> {
        let live = self.episode.world.live().len();
        self.human.or((live > 0).then(|| self.selected.min(live - 1)))
    }

    /// True when the log pane is wanted: watch or replay, with an agent to show.
    fn log_open(&self) -> bool {
        self.show_log && self.mode != Mode::Play && self.selected_name().is_some()
    }

    fn body_color(&self, b: &Body) -> Color {
        match b.role {
            Role::Ghost { track } if self.mode == Mode::Replay && track == self.selected => Color::White,
            Role::Ghost { .. } => GHOST,
            Role::Live { slot } if Some(slot) == self.human => PLAYER,
            Role::Live { slot } => {
                if self.episode.world.live()[slot].outcome == Some(Outcome::Fault) {
                    Color::Red
                } else {
                    PALETTE[slot % PALETTE.len()]
                }
            }
        }
    }

    fn draw_world(&self, ctx: &mut Context<'_>) {
        let world = &self.episode.world;
        let map = &world.map();
        // Walls are solid: half-block cells give them full colour at double vertical resolution.
        ctx.marker(Marker::HalfBlock);
        for w in &map.walls {
            let mut y = w.min.y;
            while y <= w.max.y {
                ctx.draw(&CLine { x1: w.min.x, y1: y, x2: w.max.x, y2: y, color: WALL });
                y += 2.0;
            }
        }
        ctx.layer();
        ctx.marker(Marker::Braille);
        let frame = [
            (0.0, 0.0, map.width, 0.0),
            (map.width, 0.0, map.width, map.height),
            (map.width, map.height, 0.0, map.height),
            (0.0, map.height, 0.0, 0.0),
        ];
        for (x1, y1, x2, y2) in frame {
            ctx.draw(&CLine { x1, y1, x2, y2, color: WALL });
        }
        if self.show_trails {
            for (b, trail) in world.bodies().iter().zip(&self.trails) {
                let pts: Vec<(f64, f64)> = trail.iter().step_by(3).map(|p| (p.x, p.y)).collect();
                ctx.draw(&Points { coords: &pts, color: dim(self.body_color(b)) });
            }
        }
        for g in &map.gems {
            for r in [g.radius, g.radius * 0.5] {
                ctx.draw(&Circle { x: g.position.x, y: g.position.y, radius: r, color: gem_color(g.color) });
            }
        }
        if let Some(slot) = self.focus() {
            let body = &world.bodies()[world.live()[slot].id as usize];
            let goal = body.goal;
            if let (GoalKind::Point, Some(t)) = (goal.kind, goal.target) {
                ctx.draw(&CLine { x1: t.x - 8.0, y1: t.y, x2: t.x + 8.0, y2: t.y, color: Color::White });
                ctx.draw(&CLine { x1: t.x, y1: t.y - 8.0, x2: t.x, y2: t.y + 8.0, color: Color::White });
            }
        }
        if self.show_overlay {
            for (slot, agent) in world.live().iter().enumerate() {
                let color = dim(PALETTE[slot % PALETTE.len()]);
                for line in &agent.debug {
                    let c = if line.label.starts_with("pred") { dim(GHOST) } else { color };
                    for seg in line.points.windows(2) {
                        ctx.draw(&CLine { x1: seg[0].x, y1: seg[0].y, x2: seg[1].x, y2: seg[1].y, color: c });
                    }
                }
            }
        }
        ctx.layer();
        let rings = self.show_rings.then_some(self.episode.config.rules.personal_space);
        for b in world.bodies().iter().filter(|b| b.present) {
            let color = self.body_color(b);
            if let Some(r) = rings.filter(|_| matches!(b.role, Role::Live { .. })) {
                ctx.draw(&Circle { x: b.pose.x, y: b.pose.y, radius: r, color: dim(color) });
            }
            ctx.draw(&Circle { x: b.pose.x, y: b.pose.y, radius: b.radius, color });
            let rad = b.pose.theta.to_radians();
            let (hx, hy) = (b.pose.x + 1.7 * b.radius * rad.cos(), b.pose.y + 1.7 * b.radius * rad.sin());
            ctx.draw(&CLine { x1: b.pose.x, y1: b.pose.y, x2: hx, y2: hy, color });
        }
    }

    fn panel_lines(&self) -> Vec<Line<'static>> {
        let world = &self.episode.world;
        let cfg = &self.episode.config;
        let mut lines = Vec::new();
        let secs = world.tick() as f64 * DT;
        let limit = match self.mode {
            Mode::Replay => self.replay_end as f64 * DT,
            _ => cfg.time_limit as f64 * DT,
        };
        // A replay of a few ticks would read "/ 0 s".
        let limit = if limit < 10.0 { format!("{limit:.1}") } else { format!("{limit:.0}") };
        let mut status = vec![Span::raw(format!(" {secs:5.1} s / {limit} s"))];
        if self.paused {
            status.push(Span::styled("  paused", Style::new().yellow().bold()));
        }
        if self.mode != Mode::Play {
            status.push(Span::raw(format!("  ×{}", SPEEDS[self.speed])));
        }
        lines.push(Line::from(status));
        if let Some(slot) = self.focus() {
            let agent = &world.live()[slot];
            let body = &world.bodies()[agent.id as usize];
            let who = if Some(slot) == self.human { "you".to_string() } else { agent.name.clone() };
            lines.push(Line::from(""));
            lines.push(Line::from(vec![
                Span::styled(format!(" {who} "), Style::new().fg(self.body_color(body)).bold()),
                Span::raw(goal_name(body.goal.kind)),
            ]));
            let progress = agent.tracker.progress(&body.goal, &cfg.rules, body.pose.position());
            let filled = (progress * 20.0).round() as usize;
            let detail = match (body.goal.kind, body.goal.target) {
                (GoalKind::Isolate, _) => {
                    format!("alone {:.1}/{:.1} s", agent.tracker.held as f64 * DT, cfg.rules.isolate_hold as f64 * DT)
                }
                (GoalKind::Socialize, _) => format!(
                    "together {:.1}/{:.1} s",
                    agent.tracker.held as f64 * DT,
                    cfg.rules.socialize_hold as f64 * DT
                ),
                (_, Some(t)) => {
                    format!("{:.0} px to go", (t.distance(body.pose.position()) - cfg.rules.reach_distance).max(0.0))
                }
                _ => String::new(),
            };
            lines.push(Line::from(vec![
                Span::raw(" "),
                Span::styled("█".repeat(filled), Style::new().fg(PLAYER)),
                Span::styled("░".repeat(20 - filled.min(20)), Style::new().dark_gray()),
                Span::raw(format!(" {:3.0}%", progress * 100.0)),
            ]));
            lines.push(Line::from(format!(" {detail}")));
            // A grid move walks at its speed on its full ticks (2 px/tick for 10 px moves).
            let speed = body.last_action.map_or(0.0, |a| a.as_unicycle(agent.kinematics).0 / DT);
            lines.push(Line::from(format!(" speed {speed:4.0} px/s  heading {:4.0}°", body.pose.theta)));
            let s = &agent.stats;
            lines.push(Line::from(format!(
                " contacts: {} people, {} walls",
                s.agent_contacts + s.ghost_contacts,
                s.wall_contacts
            )));
            let nearest = world
                .bodies()
                .iter()
                .filter(|b| b.present && b.id != body.id)
                .map(|b| b.pose.position().distance(body.pose.position()))
                .fold(f64::INFINITY, f64::min);
            let near_style = if nearest < cfg.rules.personal_space {
                Style::new().fg(Color::Red).bold()
            } else {
                Style::new().green()
            };
            let near = if nearest.is_finite() { format!("{nearest:.0} px") } else { "nobody".into() };
            lines.push(Line::from(vec![Span::raw(" nearest "), Span::styled(near, near_style)]));
        }
        let ghosts = world.bodies().iter().filter(|b| matches!(b.role, Role::Ghost { .. }) && b.present).count();
        lines.push(Line::from(""));
        lines.push(Line::from(Span::styled(
            format!(" agents: {} live, {ghosts} ghosts here", world.live().len()),
            Style::new().add_modifier(Modifier::UNDERLINED),
        )));
        // With the log open the list shows a window round the selected agent, so the log keeps
        // its rows in a crowd.
        let n = world.live().len();
        let (from, to) = if self.log_open() && n > LIST_WITH_LOG {
            let from = self.selected.min(n - 1).saturating_sub(LIST_WITH_LOG / 2).min(n - LIST_WITH_LOG);
            (from, from + LIST_WITH_LOG)
        } else {
            (0, n)
        };
        for (slot, a) in world.live().iter().enumerate().take(to).skip(from) {
            let body = &world.bodies()[a.id as usize];
            let (status, style) = match a.outcome {
                None => ("running".to_string(), Style::new()),
                Some(Outcome::Success) => ("done ✓".to_string(), Style::new().green()),
                Some(Outcome::Collision) => ("collided".to_string(), Style::new().yellow()),
                Some(Outcome::Timeout) => ("timed out".to_string(), Style::new().dark_gray()),
                Some(Outcome::Fault) => (
                    format!("fault: {:?}", a.fault.as_ref().map(|f| f.kind)).replace("Some(", "").replace(')', ""),
                    Style::new().red(),
                ),
            };
            let name: String = if Some(slot) == self.human { "you".into() } else { a.name.chars().take(12).collect() };
            lines.push(Line::from(vec![
                Span::styled(" ● ", Style::new().fg(self.body_color(body))),
                Span::raw(format!("{name:<12} {:<9} ", a.kind.chars().take(9).collect::<String>())),
                Span::styled(status, style),
            ]));
        }
        if to - from < n {
            lines.push(Line::from(Span::styled(
                format!(" {} more · tab selects", n - (to - from)),
                Style::new().dark_gray(),
            )));
        }
        for n in &self.notices {
            lines.push(Line::from(Span::styled(format!(" {n}"), Style::new().yellow())));
        }
        lines
    }

    /// The selected agent's log up to the current tick, newest at the bottom, wrapped to `width`
    /// cells and cut to the last `height` rows.
    fn log_lines(&self, name: &str, width: usize, height: usize) -> Vec<Line<'static>> {
        let width = width.max(8);
        let mut rows: Vec<Line<'static>> = Vec::new();
        for (at, l) in self.log.lines_of(name, self.tick()) {
            let style = match l.kind {
                LineKind::Log(LogLevel::Debug) => Style::new().dark_gray(),
                LineKind::Log(LogLevel::Info) => Style::new(),
                LineKind::Log(LogLevel::Warn) => Style::new().yellow(),
                LineKind::Log(LogLevel::Error) | LineKind::Fault => Style::new().red().bold(),
                LineKind::Log(LogLevel::Stderr) => Style::new().magenta(),
            };
            // Lines outside `act` show the tick they belong to; only init's read "init".
            let at = if l.tick.is_none() && at == 0 { " init".to_owned() } else { format!("{at:>5}") };
            let text = format!("{at} {}: {}", l.kind.name(), l.message);
            for (i, row) in wrap(&text, width - 1, 6).into_iter().enumerate() {
                let indent = if i == 0 { " " } else { "       " };
                rows.push(Line::from(Span::styled(format!("{indent}{row}"), style)));
            }
        }
        if rows.is_empty() {
            rows.push(Line::from(Span::styled(" no log lines yet", Style::new().dark_gray())));
        }
        let skip = rows.len().saturating_sub(height);
        rows.split_off(skip)
    }

    fn render_help(&self, area: Rect, buf: &mut Buffer) {
        let keys: &[(&str, &str)] = &[
            ("↑ / w", "speed up"),
            ("↓ / s", "slow down, reverse"),
            ("← → / a d", "turn"),
            ("space", "pause"),
            ("t", "trails"),
            ("o", "plans and predictions"),
            ("p", "personal-space rings"),
            ("tab / S-tab", "select agent (watch, replay)"),
            ("l", "selected agent's log (watch, replay)"),
            ("+ / -", "simulation speed (watch, replay)"),
            (". ", "one tick (watch, replay)"),
            ("[ / ]", "seek 5 s (replay)"),
            ("?", "this help"),
            ("q", "quit (your run is saved)"),
        ];
        let lines: Vec<Line> = keys
            .iter()
            .map(|(k, v)| Line::from(vec![Span::styled(format!(" {k:<11}"), Style::new().bold()), Span::raw(*v)]))
            .collect();
        let w = 48.min(area.width);
        let h = (lines.len() as u16 + 2).min(area.height);
        let r = Rect { x: area.x + (area.width - w) / 2, y: area.y + (area.height - h) / 2, width: w, height: h };
        Clear.render(r, buf);
        Paragraph::new(lines).block(Block::bordered().title(" keys ")).render(r, buf);
    }

    fn render_end(&self, metrics: &[sds_core::metrics::AgentMetrics], area: Rect, buf: &mut Buffer) {
        let focus = self.focus().and_then(|s| metrics.get(s));
        let mut lines = Vec::new();
        if let Some(m) = focus {
            let headline = match (m.outcome, self.mode) {
                (Outcome::Success, _) => "goal reached!",
                (Outcome::Collision, _) => "collision: the run is over",
                (Outcome::Timeout, Mode::Play) if m.time + DT < self.episode.config.time_limit as f64 * DT => {
                    "you left the game"
                }
                (Outcome::Timeout, _) => "time is up",
                (Outcome::Fault, _) => "the agent faulted",
            };
            lines.push(Line::from(Span::styled(format!(" {headline}"), Style::new().bold())));
            lines.push(Line::from(""));
            lines.push(Line::from(format!(" goal            {}", goal_name(m.goal))));
            lines.push(Line::from(format!(" time            {:.1} s", m.time)));
            lines.push(Line::from(format!(" path length     {:.0} px", m.path_length)));
            lines.push(Line::from(format!(
                " collisions      {} people, {} walls",
                m.collisions.with_people(),
                m.collisions.wall
            )));
            let near = m.min_distance.map_or("nobody came near".into(), |d| format!("{d:.0} px"));
            lines.push(Line::from(format!(" closest approach {near}")));
            lines.push(Line::from(format!(" in personal space {:.1} s", m.personal_space_time)));
        } else {
            lines.push(Line::from(" the replay is over"));
        }
        if let Some(s) = &self.saved {
            lines.push(Line::from(""));
            lines.push(Line::from(Span::styled(format!(" {s}"), Style::new().fg(GHOST))));
        }
        lines.push(Line::from(""));
        lines.push(Line::from(Span::styled(" [r] play again   [q] quit", Style::new().bold())));
        let w = 50.min(area.width);
        let h = (lines.len() as u16 + 2).min(area.height);
        let r = Rect { x: area.x + (area.width - w) / 2, y: area.y + (area.height - h) / 2, width: w, height: h };
        Clear.render(r, buf);
        Paragraph::new(lines).wrap(Wrap { trim: false }).block(Block::bordered().title(" the end ")).render(r, buf);
    }
}

/// Cuts `text` into rows of at most `width` characters, breaking after a space where one is near,
/// with rows after the first `indent` narrower. Control characters are dropped.
fn wrap(text: &str, width: usize, indent: usize) -> Vec<String> {
    let mut chars: &[char] = &text.chars().filter(|c| !c.is_control()).collect::<Vec<_>>();
    let mut rows = Vec::new();
    while !chars.is_empty() {
        let w = if rows.is_empty() { width } else { width.saturating_sub(indent).max(4) };
        let cut = if chars.len() <= w {
            chars.len()
        } else {
            chars[..w].iter().rposition(|c| *c == ' ').filter(|&i| i >= w / 2).map_or(w, |i| i + 1)
        };
        rows.push(chars[..cut].iter().collect::<String>().trim_end().to_owned());
        chars = &chars[cut..];
    }
    rows
}

/// Splits the screen into the world (square in pixels, so twice as wide as tall in cells),
/// the side panel and the status line.
pub fn layout(area: Rect) -> (Rect, Rect, Rect) {
    let [main, status] = Layout::vertical([Constraint::Min(1), Constraint::Length(1)]).areas(area);
    let rows = main.height.min(main.width.saturating_sub(PANEL) / 2);
    let world = Rect { x: main.x, y: main.y, width: rows * 2, height: rows };
    let panel = Rect { x: main.x + world.width, y: main.y, width: main.width - world.width, height: main.height };
    (world, panel, status)
}

impl Widget for &App {
    fn render(self, area: Rect, buf: &mut Buffer) {
        if area.width < MIN_WIDTH || area.height < MIN_HEIGHT {
            let msg = format!(
                "terminal too small: {}×{}, the world needs at least {MIN_WIDTH}×{MIN_HEIGHT}. Enlarge the window or press q.",
                area.width, area.height
            );
            Paragraph::new(msg).wrap(Wrap { trim: true }).render(area, buf);
            return;
        }
        let (world_area, panel_area, status_area) = layout(area);
        let title = format!(" {} ", self.title);
        Canvas::default()
            .block(Block::default().borders(Borders::NONE))
            .x_bounds([0.0, self.episode.world.map().width])
            .y_bounds([0.0, self.episode.world.map().height])
            .paint(|ctx| self.draw_world(ctx))
            .render(world_area, buf);
        let info = self.panel_lines();
        // The log takes what the numbers leave, if that is enough to read a few lines.
        let log_rows = panel_area.height.saturating_sub(info.len() as u16 + 1);
        let log_name = self.selected_name().filter(|_| self.log_open() && log_rows >= 5);
        let (info_area, log_area) = match log_name {
            Some(_) => {
                let [a, b] =
                    Layout::vertical([Constraint::Length(info.len() as u16 + 1), Constraint::Min(1)]).areas(panel_area);
                (a, Some(b))
            }
            None => (panel_area, None),
        };
        Paragraph::new(info)
            .block(Block::new().borders(Borders::LEFT).title(Span::styled(title, Style::new().bold())))
            .render(info_area, buf);
        if let (Some(name), Some(area)) = (log_name, log_area) {
            let block = Block::new()
                .borders(Borders::LEFT | Borders::TOP)
                .title(Span::styled(format!(" log · {name} "), Style::new().bold()));
            let inner = block.inner(area);
            Paragraph::new(self.log_lines(name, inner.width as usize, inner.height as usize))
                .block(block)
                .render(area, buf);
        }
        let hint = match self.mode {
            Mode::Play => " arrows/wasd move · space pause · t trails · p rings · ? help · q quit",
            Mode::Watch => " space pause · +/- speed · . step · tab agent · l log · o plans · ? help · q quit",
            Mode::Replay => " space pause · +/- speed · . step · [ ] seek · tab agent · l log · ? help · q quit",
        };
        Paragraph::new(Span::styled(hint, Style::new().dark_gray())).render(status_area, buf);
        if let Some(m) = &self.ended {
            self.render_end(m, world_area, buf);
        } else if self.show_help {
            self.render_help(world_area, buf);
        }
    }
}
