//! One-to-one conversions between `sds_core` types and the WIT types of the bindings.

use sds_core::agent::{self as core, AgentConfig, AgentInfo, Observation, Outcome};
use sds_core::dynamics::{Action, GridMove, Kinematics, Pose, Vec2};
use sds_core::goal::{Goal, GoalKind, GoalRules};
use sds_core::map::{Gem, GemColor, Map, Rect, Room};

use crate::bindings::types as w;

fn vec2(v: Vec2) -> w::Vec2 {
    w::Vec2 { x: v.x, y: v.y }
}

fn pose(p: Pose) -> w::Pose {
    w::Pose { x: p.x, y: p.y, theta: p.theta }
}

fn rect(r: &Rect) -> w::Rect {
    w::Rect { min: vec2(r.min), max: vec2(r.max) }
}

fn grid_move(m: GridMove) -> w::GridMove {
    match m {
        GridMove::Up => w::GridMove::Up,
        GridMove::Down => w::GridMove::Down,
        GridMove::Left => w::GridMove::Left,
        GridMove::Right => w::GridMove::Right,
    }
}

fn kinematics(k: Kinematics) -> w::Kinematics {
    match k {
        Kinematics::Unicycle => w::Kinematics::Unicycle,
        Kinematics::Grid { step } => w::Kinematics::Grid(step),
    }
}

fn action(a: Action) -> w::Motion {
    match a {
        Action::Unicycle { v_p, v_r } => w::Motion::Unicycle(w::UnicycleAction { v_p, v_r }),
        Action::Grid(m) => w::Motion::Grid(grid_move(m)),
    }
}

fn goal_kind(k: GoalKind) -> w::GoalKind {
    match k {
        GoalKind::BlueGem => w::GoalKind::BlueGem,
        GoalKind::GreenGem => w::GoalKind::GreenGem,
        GoalKind::RedGem => w::GoalKind::RedGem,
        GoalKind::Isolate => w::GoalKind::Isolate,
        GoalKind::Socialize => w::GoalKind::Socialize,
        GoalKind::Point => w::GoalKind::Point,
    }
}

fn goal(g: &Goal) -> w::Goal {
    w::Goal { kind: goal_kind(g.kind), target: g.target.map(vec2) }
}

fn gem(g: &Gem) -> w::Gem {
    w::Gem {
        color: match g.color {
            GemColor::Blue => w::GemColor::Blue,
            GemColor::Green => w::GemColor::Green,
            GemColor::Red => w::GemColor::Red,
        },
        position: vec2(g.position),
        radius: g.radius,
    }
}

fn room(r: &Room) -> w::Room {
    w::Room { name: r.name.clone(), area: rect(&r.area) }
}

fn map(m: &Map) -> w::StaticMap {
    w::StaticMap {
        width: m.width,
        height: m.height,
        walls: m.walls.iter().map(rect).collect(),
        gems: m.gems.iter().map(gem).collect(),
        rooms: m.rooms.iter().map(room).collect(),
    }
}

fn rules(r: &GoalRules) -> w::GoalRules {
    w::GoalRules {
        reach_distance: r.reach_distance,
        isolate_distance: r.isolate_distance,
        isolate_hold: r.isolate_hold,
        socialize_distance: r.socialize_distance,
        socialize_hold: r.socialize_hold,
        personal_space: r.personal_space,
    }
}

/// The init config as the guest sees it.
pub fn config(c: &AgentConfig) -> w::Config {
    w::Config {
        id: c.id,
        name: c.name.clone(),
        kinematics: kinematics(c.kinematics),
        radius: c.radius,
        goal: goal(&c.goal),
        map: map(&c.map),
        rules: rules(&c.rules),
        params: c.params.clone(),
        seed: c.seed,
        assets: c.assets.iter().map(|a| w::Asset { name: a.name.clone(), data: a.data.clone() }).collect(),
        dt: c.dt,
        time_limit: c.time_limit,
    }
}

fn key_event(k: &core::KeyEvent) -> w::KeyEvent {
    w::KeyEvent {
        key: match k.key {
            core::Key::Up => w::Key::Up,
            core::Key::Down => w::Key::Down,
            core::Key::Left => w::Key::Left,
            core::Key::Right => w::Key::Right,
            core::Key::Space => w::Key::Space,
            core::Key::Char(c) => w::Key::Char(c),
        },
        action: match k.action {
            core::KeyAction::Press => w::KeyAction::Press,
            core::KeyAction::Repeat => w::KeyAction::Repeat,
            core::KeyAction::Release => w::KeyAction::Release,
        },
    }
}

/// The observation as the guest sees it.
pub fn observation(o: &Observation) -> w::Observation {
    w::Observation {
        tick: o.tick,
        pose: pose(o.pose),
        last_action: o.last_action.map(action),
        goal: goal(&o.goal),
        goal_progress: o.goal_progress,
        others: o
            .others
            .iter()
            .map(|other| w::Other {
                id: other.id,
                pose: pose(other.pose),
                last_action: other.last_action.map(action),
                radius: other.radius,
                ghost: other.ghost,
                goal: other.goal.map(goal_kind),
            })
            .collect(),
        keys: o.keys.iter().map(key_event).collect(),
    }
}

/// The guest's motion as a core action (not yet validated).
pub fn motion(m: &w::Motion) -> Action {
    match *m {
        w::Motion::Unicycle(w::UnicycleAction { v_p, v_r }) => Action::Unicycle { v_p, v_r },
        w::Motion::Grid(g) => Action::Grid(match g {
            w::GridMove::Up => GridMove::Up,
            w::GridMove::Down => GridMove::Down,
            w::GridMove::Left => GridMove::Left,
            w::GridMove::Right => GridMove::Right,
        }),
    }
}

/// A guest polyline as a core polyline.
pub fn polyline(p: &w::Polyline) -> core::Polyline {
    core::Polyline { label: p.label.clone(), points: p.points.iter().map(|v| Vec2::new(v.x, v.y)).collect() }
}

/// The guest's self-description.
pub fn info(i: w::AgentInfo) -> AgentInfo {
    AgentInfo { name: i.name, version: i.version, description: i.description }
}

/// The outcome as the guest sees it.
pub fn outcome(o: Outcome) -> w::Outcome {
    match o {
        Outcome::Success => w::Outcome::Success,
        Outcome::Collision => w::Outcome::Collision,
        Outcome::Timeout => w::Outcome::Timeout,
        Outcome::Fault => w::Outcome::Fault,
    }
}
