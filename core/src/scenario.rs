//! Scenario and map files: TOML parsed into plain structs, with errors naming file, line and field.
//!
//! The syntax is documented in `docs/FORMATS.md`. Parsing takes text, never a path: the caller
//! reads files and resolves named maps (see [`parse_scenario`]).

use std::collections::BTreeMap;
use std::ops::Range;

use serde::Deserialize;
use toml::Spanned;

use crate::dynamics::{Kinematics, Pose, Vec2};
use crate::goal::{GoalKind, GoalRules};
use crate::map::{Gem, GemColor, Map, Rect, Room};

/// A scenario error: where in which file, and what is wrong.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{file}:{line}:{column}: {message}")]
pub struct ScenarioError {
    /// File name as given by the caller.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// What is wrong, starting with the field's path.
    pub message: String,
}

/// The 1-based (line, column) where `span` starts in `src`; the start of the file for no span.
pub fn line_column(src: &str, span: Option<Range<usize>>) -> (usize, usize) {
    let offset = span.map_or(0, |s| s.start).min(src.len());
    let before = &src[..offset];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

fn error_at(file: &str, src: &str, span: Option<Range<usize>>, message: String) -> ScenarioError {
    let (line, column) = line_column(src, span);
    ScenarioError { file: file.to_string(), line, column, message }
}

fn toml_error(file: &str, src: &str, e: toml::de::Error) -> ScenarioError {
    let message = e.message().trim().to_string();
    // toml points at the bad value; name its key too when it sits on a `key = value` line.
    let key = e.span().and_then(|s| {
        let start = s.start.min(src.len());
        let line_start = src[..start].rfind('\n').map_or(0, |i| i + 1);
        let (key, _) = src[line_start..start].split_once('=')?;
        let key = key.trim();
        (!key.is_empty() && key.chars().all(|c| c.is_alphanumeric() || c == '_' || c == '.')).then(|| key.to_string())
    });
    let message = match key {
        Some(k) if !message.contains(&format!("`{k}`")) => format!("{k}: {message}"),
        _ => message,
    };
    error_at(file, src, e.span(), message)
}

/// Which goal an agent gets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GoalSpec {
    /// Drawn at random from the five social goals at spawn (the paper's game).
    Random,
    /// A fixed goal; point goals carry their target.
    Fixed(GoalKind, Option<Vec2>),
}

/// Where an agent starts.
#[derive(Debug, Clone, PartialEq)]
pub enum Spawn {
    /// A fixed pose.
    At(Pose),
    /// A random free spot in a rectangle; the heading is random unless given.
    Region {
        /// Area to sample.
        area: Rect,
        /// Fixed heading in degrees, if any.
        heading: Option<f64>,
        /// Room name when the region is a named room (for messages).
        room: Option<String>,
    },
}

/// Resource limits for a sandboxed agent; `None` means the host's default.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Limits {
    /// Fuel for `init`.
    pub init_fuel: Option<u64>,
    /// Fuel per `act` call.
    pub act_fuel: Option<u64>,
    /// Memory cap in MiB.
    pub memory_mib: Option<u32>,
}

/// One agent entry after expanding `count`.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentSpec {
    /// Unique display name.
    pub name: String,
    /// Agent kind: a bundled agent name or a path to a `.wasm` file.
    pub kind: String,
    /// Driven by the keyboard.
    pub human: bool,
    /// Goal.
    pub goal: GoalSpec,
    /// Start.
    pub spawn: Spawn,
    /// Disc radius in pixels.
    pub radius: f64,
    /// Kinematics.
    pub kinematics: Kinematics,
    /// Parameters passed to the agent, sorted by key.
    pub params: Vec<(String, String)>,
    /// Named assets: (name, path relative to the scenario file).
    pub assets: Vec<(String, String)>,
    /// Sandbox limits.
    pub limits: Limits,
}

/// A parsed, validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Scenario name.
    pub name: String,
    /// One-line description.
    pub description: String,
    /// Map name (the file stem for named maps).
    pub map_name: String,
    /// The map.
    pub map: Map,
    /// Episode length in ticks.
    pub time_limit: u64,
    /// End an agent's run on its first contact with another agent or a ghost.
    pub end_on_collision: bool,
    /// Observations reveal other agents' goals.
    pub goals_visible: bool,
    /// Observations list at most this many other agents, nearest first.
    pub observe_limit: usize,
    /// Goal thresholds.
    pub rules: GoalRules,
    /// Name of the room of ghosts replayed by default, if any.
    pub ghosts: Option<String>,
    /// Agents, in slot order.
    pub agents: Vec<AgentSpec>,
}

/// Default agent radius in pixels.
pub const DEFAULT_RADIUS: f64 = 10.0;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRect {
    x: f64,
    y: f64,
    w: f64,
    h: f64,
}

impl RawRect {
    fn rect(&self) -> Rect {
        Rect::from_xywh(self.x, self.y, self.w, self.h)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGem {
    color: GemColor,
    at: [f64; 2],
    #[serde(default = "default_gem_radius")]
    radius: f64,
}

fn default_gem_radius() -> f64 {
    8.0
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRoom {
    name: String,
    x: f64,
    y: f64,
    w: f64,
    h: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMap {
    #[serde(default)]
    name: Option<String>,
    width: f64,
    height: f64,
    #[serde(default)]
    walls: Vec<Spanned<RawRect>>,
    #[serde(default)]
    gems: Vec<Spanned<RawGem>>,
    #[serde(default)]
    rooms: Vec<Spanned<RawRoom>>,
}

/// `map = "name"` or an inline `[map]` table; hand-written so errors inside the table stay precise.
enum RawMapRef {
    Name(String),
    Inline(RawMap),
}

impl<'de> Deserialize<'de> for RawMapRef {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = RawMapRef;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a map name or a map table")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<RawMapRef, E> {
                Ok(RawMapRef::Name(v.to_string()))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, m: A) -> Result<RawMapRef, A::Error> {
                RawMap::deserialize(serde::de::value::MapAccessDeserializer::new(m)).map(RawMapRef::Inline)
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawRules {
    reach_distance: Option<f64>,
    isolate_distance: Option<f64>,
    isolate_hold: Option<f64>,
    socialize_distance: Option<f64>,
    socialize_hold: Option<f64>,
    personal_space: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpawn {
    room: Option<String>,
    at: Option<[f64; 2]>,
    region: Option<RawRect>,
    heading: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAgent {
    name: Option<String>,
    kind: String,
    #[serde(default)]
    human: bool,
    goal: Spanned<String>,
    target: Option<[f64; 2]>,
    spawn: Spanned<RawSpawn>,
    count: Option<Spanned<u32>>,
    radius: Option<Spanned<f64>>,
    kinematics: Option<Spanned<String>>,
    grid_step: Option<f64>,
    #[serde(default)]
    params: BTreeMap<String, toml::Value>,
    #[serde(default)]
    assets: BTreeMap<String, String>,
    init_fuel: Option<u64>,
    act_fuel: Option<u64>,
    memory_mib: Option<u32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: String,
    #[serde(default)]
    description: String,
    map: Spanned<RawMapRef>,
    #[serde(default = "default_time_limit")]
    time_limit: Spanned<f64>,
    #[serde(default)]
    end_on_collision: bool,
    #[serde(default = "default_true")]
    goals_visible: bool,
    #[serde(default = "default_observe_limit")]
    observe_limit: usize,
    #[serde(default)]
    rules: RawRules,
    ghosts: Option<String>,
    #[serde(default)]
    agents: Vec<Spanned<RawAgent>>,
}

fn default_time_limit() -> Spanned<f64> {
    Spanned::new(0..0, 60.0)
}

/// Default number of others in an observation: enough for the predictor's 11 neighbours and more.
pub const DEFAULT_OBSERVE_LIMIT: usize = 32;

fn default_observe_limit() -> usize {
    DEFAULT_OBSERVE_LIMIT
}

fn default_true() -> bool {
    true
}

/// Converts seconds to whole ticks at 60 Hz.
pub fn seconds_to_ticks(s: f64) -> u64 {
    (s * 60.0).round().max(0.0) as u64
}

/// Parses a map file.
pub fn parse_map(src: &str, file: &str) -> Result<Map, ScenarioError> {
    let raw: RawMap = toml::from_str(src).map_err(|e| toml_error(file, src, e))?;
    build_map(raw, src, file)
}

fn build_map(raw: RawMap, src: &str, file: &str) -> Result<Map, ScenarioError> {
    let err = |span: Range<usize>, m: String| error_at(file, src, Some(span), m);
    if !(raw.width > 0.0 && raw.height > 0.0 && raw.width.is_finite() && raw.height.is_finite()) {
        return Err(err(0..0, format!("map: width and height must be positive, got {} x {}", raw.width, raw.height)));
    }
    let bounds = Rect::from_xywh(0.0, 0.0, raw.width, raw.height);
    let mut walls = Vec::new();
    for (i, w) in raw.walls.iter().enumerate() {
        let r = w.get_ref().rect();
        if !(r.width() > 0.0 && r.height() > 0.0) {
            return Err(err(
                w.span(),
                format!("walls[{i}]: size must be positive, got {} x {}", r.width(), r.height()),
            ));
        }
        if !bounds.overlaps(&r) {
            return Err(err(w.span(), format!("walls[{i}]: lies outside the {} x {} world", raw.width, raw.height)));
        }
        walls.push(r);
    }
    let mut gems: Vec<Gem> = Vec::new();
    for (i, g) in raw.gems.iter().enumerate() {
        let gem = g.get_ref();
        let p = Vec2::new(gem.at[0], gem.at[1]);
        if gems.iter().any(|o| o.color == gem.color) {
            return Err(err(g.span(), format!("gems[{i}]: a second {} gem", gem.color.name())));
        }
        if !bounds.contains(p) || walls.iter().any(|w| w.contains(p)) {
            return Err(err(g.span(), format!("gems[{i}]: ({}, {}) is outside the world or inside a wall", p.x, p.y)));
        }
        gems.push(Gem { color: gem.color, position: p, radius: gem.radius });
    }
    let mut rooms: Vec<Room> = Vec::new();
    for (i, r) in raw.rooms.iter().enumerate() {
        let room = r.get_ref();
        let area = Rect::from_xywh(room.x, room.y, room.w, room.h);
        if rooms.iter().any(|o| o.name == room.name) {
            return Err(err(r.span(), format!("rooms[{i}]: a second room named `{}`", room.name)));
        }
        if !(area.width() > 0.0 && area.height() > 0.0 && bounds.overlaps(&area)) {
            return Err(err(
                r.span(),
                format!("rooms[{i}]: `{}` must have a positive size inside the world", room.name),
            ));
        }
        rooms.push(Room { name: room.name.clone(), area });
    }
    Ok(Map::new(raw.width, raw.height, walls, gems, rooms))
}

/// Parses a scenario. `load_map(name)` returns `(file name, text)` of a named map file.
pub fn parse_scenario(
    src: &str,
    file: &str,
    load_map: &dyn Fn(&str) -> Option<(String, String)>,
) -> Result<Scenario, ScenarioError> {
    let raw: RawScenario = toml::from_str(src).map_err(|e| toml_error(file, src, e))?;
    let err = |span: Range<usize>, m: String| error_at(file, src, Some(span), m);
    let map_span = raw.map.span();
    let (map_name, map) = match raw.map.into_inner() {
        RawMapRef::Name(name) => {
            let (map_file, text) =
                load_map(&name).ok_or_else(|| err(map_span.clone(), format!("map: no map named `{name}`")))?;
            (name, parse_map(&text, &map_file)?)
        }
        RawMapRef::Inline(m) => (m.name.clone().unwrap_or_else(|| raw.name.clone()), build_map(m, src, file)?),
    };
    let limit = *raw.time_limit.get_ref();
    if !(limit > 0.0 && limit.is_finite()) {
        return Err(err(
            raw.time_limit.span(),
            format!("time_limit: must be a positive number of seconds, got {limit}"),
        ));
    }
    let d = GoalRules::default();
    let r = &raw.rules;
    let rules = GoalRules {
        reach_distance: r.reach_distance.unwrap_or(d.reach_distance),
        isolate_distance: r.isolate_distance.unwrap_or(d.isolate_distance),
        isolate_hold: r.isolate_hold.map_or(d.isolate_hold, |s| seconds_to_ticks(s) as u32),
        socialize_distance: r.socialize_distance.unwrap_or(d.socialize_distance),
        socialize_hold: r.socialize_hold.map_or(d.socialize_hold, |s| seconds_to_ticks(s) as u32),
        personal_space: r.personal_space.unwrap_or(d.personal_space),
    };
    let mut agents: Vec<AgentSpec> = Vec::new();
    for (i, a) in raw.agents.iter().enumerate() {
        let span = a.span();
        let a = a.get_ref();
        let field = |f: &str| format!("agents[{i}].{f}");
        let goal_text = a.goal.get_ref().as_str();
        let goal = if goal_text == "random" {
            GoalSpec::Random
        } else {
            let kind = GoalKind::from_name(goal_text).ok_or_else(|| {
                err(
                    a.goal.span(),
                    format!(
                        "{}: unknown goal `{goal_text}`, expected one of random, blue-gem, green-gem, red-gem, isolate, socialize, point",
                        field("goal")
                    ),
                )
            })?;
            if let Some(color) = kind.gem()
                && map.gem(color).is_none()
            {
                return Err(err(
                    a.goal.span(),
                    format!("{}: map `{map_name}` has no {} gem", field("goal"), color.name()),
                ));
            }
            let target = match (kind, a.target) {
                (GoalKind::Point, Some([x, y])) => Some(Vec2::new(x, y)),
                (GoalKind::Point, None) => {
                    return Err(err(a.goal.span(), format!("{}: a point goal needs `target = [x, y]`", field("goal"))));
                }
                _ => None,
            };
            GoalSpec::Fixed(kind, target)
        };
        let radius = a.radius.as_ref().map_or(DEFAULT_RADIUS, |r| *r.get_ref());
        if !(radius > 0.0 && radius < 100.0) {
            let s = a.radius.as_ref().map_or(span.clone(), |r| r.span());
            return Err(err(s, format!("{}: must be in (0, 100) pixels, got {radius}", field("radius"))));
        }
        let kinematics = match a.kinematics.as_ref().map(|k| (k.get_ref().as_str(), k.span())) {
            None | Some(("unicycle", _)) => Kinematics::Unicycle,
            Some(("grid", _)) => Kinematics::Grid { step: a.grid_step.unwrap_or(1.0) },
            Some((other, s)) => {
                return Err(err(
                    s,
                    format!("{}: unknown kinematics `{other}`, expected unicycle or grid", field("kinematics")),
                ));
            }
        };
        let sp = a.spawn.get_ref();
        let spawn_span = a.spawn.span();
        let spawn = match (&sp.at, &sp.room, &sp.region) {
            (Some([x, y]), None, None) => {
                let pose = Pose::new(*x, *y, sp.heading.unwrap_or(0.0));
                if !map.disc_is_free(pose.position(), radius) {
                    return Err(err(
                        spawn_span,
                        format!(
                            "{}: ({x}, {y}) is inside a wall or outside the world for radius {radius}",
                            field("spawn")
                        ),
                    ));
                }
                Spawn::At(pose)
            }
            (None, Some(room), None) => {
                let area = map.room(room).map(|r| r.area).ok_or_else(|| {
                    let known: Vec<&str> = map.rooms.iter().map(|r| r.name.as_str()).collect();
                    err(
                        spawn_span.clone(),
                        format!(
                            "{}: map `{map_name}` has no room `{room}` (rooms: {})",
                            field("spawn"),
                            known.join(", ")
                        ),
                    )
                })?;
                Spawn::Region { area, heading: sp.heading, room: Some(room.clone()) }
            }
            (None, None, Some(r)) => Spawn::Region { area: r.rect(), heading: sp.heading, room: None },
            _ => {
                return Err(err(
                    spawn_span,
                    format!("{}: give exactly one of `at`, `room` or `region`", field("spawn")),
                ));
            }
        };
        let params: Vec<(String, String)> = a
            .params
            .iter()
            .map(|(k, v)| {
                (
                    k.clone(),
                    match v {
                        toml::Value::String(s) => s.clone(),
                        other => other.to_string(),
                    },
                )
            })
            .collect();
        let count = a.count.as_ref().map_or(1, |c| *c.get_ref());
        if count == 0 || count > 10_000 {
            let s = a.count.as_ref().map_or(span.clone(), |c| c.span());
            return Err(err(s, format!("{}: must be between 1 and 10000, got {count}", field("count"))));
        }
        let base = a.name.clone().unwrap_or_else(|| format!("{}-{i}", a.kind));
        for k in 0..count {
            let name = if count == 1 { base.clone() } else { format!("{base}-{}", k + 1) };
            if agents.iter().any(|o| o.name == name) {
                return Err(err(span.clone(), format!("{}: a second agent named `{name}`", field("name"))));
            }
            agents.push(AgentSpec {
                name,
                kind: a.kind.clone(),
                human: a.human,
                goal,
                spawn: spawn.clone(),
                radius,
                kinematics,
                params: params.clone(),
                assets: a.assets.iter().map(|(k, v)| (k.clone(), v.clone())).collect(),
                limits: Limits { init_fuel: a.init_fuel, act_fuel: a.act_fuel, memory_mib: a.memory_mib },
            });
        }
    }
    Ok(Scenario {
        name: raw.name,
        description: raw.description,
        map_name,
        map,
        time_limit: seconds_to_ticks(limit),
        end_on_collision: raw.end_on_collision,
        goals_visible: raw.goals_visible,
        observe_limit: raw.observe_limit,
        rules,
        ghosts: raw.ghosts,
        agents,
    })
}
