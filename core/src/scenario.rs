//! Scenario and map files: TOML parsed into plain structs, with errors naming file, line and field.
//!
//! The syntax is documented in `docs/FORMATS.md`. Parsing takes text, never a path: the caller
//! reads files and resolves named maps (see [`parse_scenario`]).

use std::collections::{BTreeMap, BTreeSet};
use std::ops::Range;

use serde::Deserialize;
use toml::Spanned;

use crate::dynamics::{Kinematics, Pose, Vec2};
use crate::goal::{GoalKind, GoalRules};
use crate::limits::{self, MAX_AGENTS, MAX_WALLS, check};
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

/// Checks a rectangle's four numbers: a finite corner, a positive size, and either lying wholly
/// within the world (`whole`, for rooms and spawn regions) or touching it (walls may stick out).
fn check_rect(field: &str, x: f64, y: f64, w: f64, h: f64, world: (f64, f64), whole: bool) -> Result<Rect, String> {
    let span = 2.0 * limits::MAX_WORLD_SIZE;
    check(&format!("{field}.x"), x, limits::Range::closed(-span, span))?;
    check(&format!("{field}.y"), y, limits::Range::closed(-span, span))?;
    check(&format!("{field}.w"), w, limits::Range::positive_up_to(span))?;
    check(&format!("{field}.h"), h, limits::Range::positive_up_to(span))?;
    let r = Rect::from_xywh(x, y, w, h);
    // A size that vanishes when added to its corner (1e-112 at x = 10) is no size at all.
    if r.max.x <= r.min.x || r.max.y <= r.min.y {
        return Err(format!("{field}: ({x}, {y}, {w} x {h}) has no area"));
    }
    let bounds = Rect::from_xywh(0.0, 0.0, world.0, world.1);
    let ok = if whole { bounds.contains(r.min) && bounds.contains(r.max) } else { bounds.overlaps(&r) };
    if !ok {
        let how = if whole { "must lie inside" } else { "lies outside" };
        return Err(format!("{field}: ({x}, {y}, {w} x {h}) {how} the {} x {} world", world.0, world.1));
    }
    Ok(r)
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
    width: Spanned<f64>,
    height: Spanned<f64>,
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
    reach_distance: Option<Spanned<f64>>,
    isolate_distance: Option<Spanned<f64>>,
    isolate_hold: Option<Spanned<f64>>,
    socialize_distance: Option<Spanned<f64>>,
    socialize_hold: Option<Spanned<f64>>,
    personal_space: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpawn {
    room: Option<String>,
    at: Option<[f64; 2]>,
    region: Option<Spanned<RawRect>>,
    heading: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAgent {
    name: Option<String>,
    kind: String,
    #[serde(default)]
    human: bool,
    goal: Spanned<String>,
    target: Option<Spanned<[f64; 2]>>,
    spawn: Spanned<RawSpawn>,
    count: Option<Spanned<u32>>,
    radius: Option<Spanned<f64>>,
    kinematics: Option<Spanned<String>>,
    grid_step: Option<Spanned<f64>>,
    #[serde(default)]
    params: BTreeMap<String, toml::Value>,
    #[serde(default)]
    assets: BTreeMap<String, String>,
    init_fuel: Option<Spanned<u64>>,
    act_fuel: Option<Spanned<u64>>,
    memory_mib: Option<Spanned<u32>>,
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
    observe_limit: Spanned<usize>,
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

fn default_observe_limit() -> Spanned<usize> {
    Spanned::new(0..0, DEFAULT_OBSERVE_LIMIT)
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
    let width = check("width", *raw.width.get_ref(), limits::WORLD_SIZE).map_err(|m| err(raw.width.span(), m))?;
    let height = check("height", *raw.height.get_ref(), limits::WORLD_SIZE).map_err(|m| err(raw.height.span(), m))?;
    if raw.walls.len() > MAX_WALLS || raw.rooms.len() > MAX_WALLS {
        return Err(err(0..0, format!("map: at most {MAX_WALLS} walls and {MAX_WALLS} rooms")));
    }
    let world = (width, height);
    let bounds = Rect::from_xywh(0.0, 0.0, width, height);
    let mut walls = Vec::new();
    for (i, w) in raw.walls.iter().enumerate() {
        let r = w.get_ref();
        walls.push(check_rect(&format!("walls[{i}]"), r.x, r.y, r.w, r.h, world, false).map_err(|m| err(w.span(), m))?);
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
        check(&format!("gems[{i}].radius"), gem.radius, limits::GEM_RADIUS).map_err(|m| err(g.span(), m))?;
        gems.push(Gem { color: gem.color, position: p, radius: gem.radius });
    }
    let mut rooms: Vec<Room> = Vec::new();
    let mut room_names = BTreeSet::new();
    for (i, r) in raw.rooms.iter().enumerate() {
        let room = r.get_ref();
        if !room_names.insert(room.name.as_str()) {
            return Err(err(r.span(), format!("rooms[{i}]: a second room named `{}`", room.name)));
        }
        let area = check_rect(&format!("rooms[{i}]"), room.x, room.y, room.w, room.h, world, true)
            .map_err(|m| err(r.span(), m))?;
        rooms.push(Room { name: room.name.clone(), area });
    }
    Ok(Map::new(width, height, walls, gems, rooms))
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
    let limit = check("time_limit", *raw.time_limit.get_ref(), limits::TIME_LIMIT)
        .map_err(|m| err(raw.time_limit.span(), m))?;
    let observe_limit = *raw.observe_limit.get_ref();
    limits::check_count("observe_limit", observe_limit as u64, 0, MAX_AGENTS as u64)
        .map_err(|m| err(raw.observe_limit.span(), m))?;
    let d = GoalRules::default();
    let r = &raw.rules;
    let rule = |name: &str, v: &Option<Spanned<f64>>, range: limits::Range| -> Result<Option<f64>, ScenarioError> {
        v.as_ref()
            .map(|v| check(&format!("rules.{name}"), *v.get_ref(), range).map_err(|m| err(v.span(), m)))
            .transpose()
    };
    let hold = |s: f64| seconds_to_ticks(s).max(1) as u32;
    let rules = GoalRules {
        reach_distance: rule("reach_distance", &r.reach_distance, limits::DISTANCE)?.unwrap_or(d.reach_distance),
        isolate_distance: rule("isolate_distance", &r.isolate_distance, limits::DISTANCE)?
            .unwrap_or(d.isolate_distance),
        isolate_hold: rule("isolate_hold", &r.isolate_hold, limits::HOLD)?.map_or(d.isolate_hold, hold),
        socialize_distance: rule("socialize_distance", &r.socialize_distance, limits::DISTANCE)?
            .unwrap_or(d.socialize_distance),
        socialize_hold: rule("socialize_hold", &r.socialize_hold, limits::HOLD)?.map_or(d.socialize_hold, hold),
        personal_space: rule("personal_space", &r.personal_space, limits::DISTANCE)?.unwrap_or(d.personal_space),
    };
    // Counted before expanding, so a file of many entries is refused at once.
    if raw.agents.len() > MAX_AGENTS {
        let s = raw.agents[MAX_AGENTS].span();
        return Err(err(s, format!("agents: at most {MAX_AGENTS} entries, got {}", raw.agents.len())));
    }
    let world = (map.width, map.height);
    let mut agents: Vec<AgentSpec> = Vec::new();
    let mut names = BTreeSet::new();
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
            let target = match (kind, &a.target) {
                (GoalKind::Point, Some(t)) => {
                    let [x, y] = *t.get_ref();
                    let p = Vec2::new(x, y);
                    if !map.bounds().contains(p) {
                        return Err(err(
                            t.span(),
                            format!("{}: ({x}, {y}) is not a finite point inside the world", field("target")),
                        ));
                    }
                    Some(p)
                }
                (GoalKind::Point, None) => {
                    return Err(err(a.goal.span(), format!("{}: a point goal needs `target = [x, y]`", field("goal"))));
                }
                _ => None,
            };
            GoalSpec::Fixed(kind, target)
        };
        let radius = a.radius.as_ref().map_or(DEFAULT_RADIUS, |r| *r.get_ref());
        if !limits::RADIUS.contains(radius) {
            let s = a.radius.as_ref().map_or(span.clone(), |r| r.span());
            return Err(err(s, format!("{}: must be in (0, 100) pixels, got {radius}", field("radius"))));
        }
        let kinematics = match a.kinematics.as_ref().map(|k| (k.get_ref().as_str(), k.span())) {
            None | Some(("unicycle", _)) => Kinematics::Unicycle,
            Some(("grid", _)) => {
                let step = match &a.grid_step {
                    Some(g) => {
                        check(&field("grid_step"), *g.get_ref(), limits::GRID_STEP).map_err(|m| err(g.span(), m))?
                    }
                    None => 1.0,
                };
                Kinematics::Grid { step }
            }
            Some((other, s)) => {
                return Err(err(
                    s,
                    format!("{}: unknown kinematics `{other}`, expected unicycle or grid", field("kinematics")),
                ));
            }
        };
        let sp = a.spawn.get_ref();
        let spawn_span = a.spawn.span();
        let heading = match &sp.heading {
            Some(h) => {
                Some(check(&field("spawn.heading"), *h.get_ref(), limits::HEADING).map_err(|m| err(h.span(), m))?)
            }
            None => None,
        };
        let spawn = match (&sp.at, &sp.room, &sp.region) {
            (Some([x, y]), None, None) => {
                let pose = Pose::new(*x, *y, heading.unwrap_or(0.0));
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
                Spawn::Region { area, heading, room: Some(room.clone()) }
            }
            (None, None, Some(r)) => {
                let q = r.get_ref();
                let area = check_rect(&field("spawn.region"), q.x, q.y, q.w, q.h, world, true)
                    .map_err(|m| err(r.span(), m))?;
                Spawn::Region { area, heading, room: None }
            }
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
        if count == 0 || count as usize > MAX_AGENTS - agents.len() {
            let s = a.count.as_ref().map_or(span.clone(), |c| c.span());
            return Err(err(
                s,
                format!(
                    "{}: must be at least 1, and the scenario at most {MAX_AGENTS} agents in all, got {count}",
                    field("count")
                ),
            ));
        }
        let positive = |name: &str, v: &Option<Spanned<u64>>| -> Result<Option<u64>, ScenarioError> {
            v.as_ref()
                .map(|v| limits::check_count(&field(name), *v.get_ref(), 1, u64::MAX).map_err(|m| err(v.span(), m)))
                .transpose()
        };
        let init_fuel = positive("init_fuel", &a.init_fuel)?;
        let act_fuel = positive("act_fuel", &a.act_fuel)?;
        let memory_mib = match &a.memory_mib {
            Some(m) => Some(
                limits::check_count(&field("memory_mib"), u64::from(*m.get_ref()), 1, u64::from(limits::MAX_MEMORY_MIB))
                    .map_err(|e| err(m.span(), e))? as u32,
            ),
            None => None,
        };
        let base = a.name.clone().unwrap_or_else(|| format!("{}-{i}", a.kind));
        for k in 0..count {
            let name = if count == 1 { base.clone() } else { format!("{base}-{}", k + 1) };
            if !names.insert(name.clone()) {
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
                limits: Limits { init_fuel, act_fuel, memory_mib },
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
        observe_limit,
        rules,
        ghosts: raw.ghosts,
        agents,
    })
}
