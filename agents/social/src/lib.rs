//! The bundled `social` agent: a scripted, human-like pedestrian for every goal kind.
//!
//! The logic lives in [`Brain`], over this crate's own plain types, so it runs natively
//! (tests, benchmarks) exactly as it runs inside the WebAssembly component; this file only
//! converts between those types and the SDK's.
//!
//! Scenario parameters: `debug = "off"` drops the planned-path overlay from every action.

pub mod avoid;
pub mod brain;
pub mod geom;
pub mod isolate;
pub mod persona;
pub mod rng;
pub mod route;
pub mod scene;
pub mod socialize;
pub mod steer;
pub mod stuck;

#[cfg(test)]
mod sim;

pub use brain::Brain;
pub use geom::{Rect, Vec2};
pub use scene::{Command, Gem, GemColor, Goal, GoalKind, LastMotion, MapInfo, Other, Pose, Rules, Setup, View};

use sds_sdk as sdk;

/// Most points the path overlay sends per tick; the interface allows 4096 in all.
const DEBUG_POINTS: usize = 64;

/// The `social` agent as the SDK sees it: a [`Brain`] plus the conversions.
pub struct Social {
    brain: Brain,
    grid_step: Option<f64>,
    debug: bool,
    others: Vec<Other>,
    /// Alternates grid moves while holding still, since the grid has no "stay" move.
    flip: bool,
}

impl sdk::Agent for Social {
    fn init(config: sdk::Config) -> Result<Self, String> {
        config.refuse_unknown_params(&["debug"])?;
        let debug = match config.param("debug") {
            None | Some("on") => true,
            Some("off") => false,
            Some(other) => return Err(format!("debug must be \"on\" or \"off\", not {other:?}")),
        };
        let grid_step = match config.kinematics {
            sdk::Kinematics::Unicycle => None,
            sdk::Kinematics::Grid(step) => Some(step),
        };
        Ok(Self { brain: Brain::new(&setup_from(&config)), grid_step, debug, others: Vec::new(), flip: false })
    }

    fn info(&self) -> sdk::AgentInfo {
        sdk::AgentInfo::new(
            "social",
            env!("CARGO_PKG_VERSION"),
            "a human-like pedestrian: routes through passages, anticipates others, keeps personal space",
        )
    }

    fn act(&mut self, obs: &sdk::Observation) -> sdk::Action {
        self.others.clear();
        self.others.extend(obs.others.iter().map(other_from));
        let cmd = self.brain.act(&View {
            tick: obs.tick,
            pose: pose_from(&obs.pose),
            goal: goal_from(&obs.goal),
            others: &self.others,
        });
        let action = match self.grid_step {
            None => sdk::Action::unicycle(cmd.v_p, cmd.v_r),
            Some(_) => sdk::Action::grid(self.grid_move()),
        };
        if self.debug {
            let points = self.brain.path().iter().take(DEBUG_POINTS).map(|p| sdk::Vec2 { x: p.x, y: p.y }).collect();
            action.with_debug("path", points)
        } else {
            action
        }
    }
}

impl Social {
    /// The axis move closest to the velocity the brain wants.
    fn grid_move(&mut self) -> sdk::GridMove {
        let v = self.brain.desired_velocity();
        if v.length() < 0.1 {
            self.flip = !self.flip;
            return if self.flip { sdk::GridMove::Left } else { sdk::GridMove::Right };
        }
        match (v.x.abs() >= v.y.abs(), v.x >= 0.0, v.y >= 0.0) {
            (true, true, _) => sdk::GridMove::Right,
            (true, false, _) => sdk::GridMove::Left,
            (false, _, true) => sdk::GridMove::Up,
            (false, _, false) => sdk::GridMove::Down,
        }
    }
}

sdk::export_agent!(Social);

fn vec(v: &sdk::Vec2) -> Vec2 {
    Vec2::new(v.x, v.y)
}

fn rect(r: &sdk::Rect) -> Rect {
    Rect { min: vec(&r.min), max: vec(&r.max) }
}

fn pose_from(p: &sdk::Pose) -> Pose {
    Pose::new(p.x, p.y, p.theta)
}

fn goal_from(g: &sdk::Goal) -> Goal {
    Goal { kind: g.kind.into(), target: g.target.as_ref().map(vec) }
}

fn other_from(o: &sdk::Other) -> Other {
    let last = o.last_action.as_ref().map(|m| match m {
        sdk::Motion::Unicycle(u) => LastMotion::Unicycle { v_p: u.v_p, v_r: u.v_r },
        sdk::Motion::Grid(g) => LastMotion::Grid(match g {
            sdk::GridMove::Up => Vec2::new(0.0, 1.0),
            sdk::GridMove::Down => Vec2::new(0.0, -1.0),
            sdk::GridMove::Left => Vec2::new(-1.0, 0.0),
            sdk::GridMove::Right => Vec2::new(1.0, 0.0),
        }),
    });
    Other { id: o.id, pose: pose_from(&o.pose), last, radius: o.radius, ghost: o.ghost }
}

/// Converts the SDK's configuration into the brain's [`Setup`].
pub fn setup_from(config: &sdk::Config) -> Setup {
    let m = &config.map;
    let r = &config.rules;
    Setup {
        radius: config.radius,
        goal: goal_from(&config.goal),
        map: MapInfo {
            width: m.width,
            height: m.height,
            walls: m.walls.iter().map(rect).collect(),
            gems: m.gems.iter().map(|g| Gem { color: g.color.into(), position: vec(&g.position) }).collect(),
        },
        rules: r.into(),
        seed: config.seed,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sds_sdk::Agent;

    fn v(x: f64, y: f64) -> sdk::Vec2 {
        sdk::Vec2 { x, y }
    }

    fn config(kinematics: sdk::Kinematics, params: &[(&str, &str)]) -> sdk::Config {
        let wall = |&[x, y, w, h]: &[f64; 4]| sdk::Rect { min: v(x, y), max: v(x + w, y + h) };
        sdk::Config {
            id: 0,
            name: "social-0".into(),
            kinematics,
            radius: 10.0,
            goal: sdk::Goal { kind: sdk::GoalKind::RedGem, target: None },
            map: sdk::StaticMap {
                width: 600.0,
                height: 600.0,
                walls: sdk::kernel::world::WALLS.iter().map(wall).collect(),
                gems: vec![sdk::Gem { color: sdk::GemColor::Red, position: v(520.0, 80.0), radius: 8.0 }],
                rooms: vec![],
            },
            rules: sdk::kernel::GoalRules::default().into(),
            params: params.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect(),
            seed: 7,
            assets: vec![],
            dt: 1.0 / 60.0,
            time_limit: 3600,
        }
    }

    fn observation(tick: u64, pose: sdk::Pose) -> sdk::Observation {
        sdk::Observation {
            tick,
            pose,
            last_action: None,
            goal: sdk::Goal { kind: sdk::GoalKind::RedGem, target: None },
            goal_progress: 0.0,
            others: vec![sdk::Other {
                id: 3,
                pose: sdk::Pose { x: 200.0, y: 450.0, theta: 0.0 },
                last_action: Some(sdk::Motion::Unicycle(sdk::UnicycleAction { v_p: 1.0, v_r: 0.0 })),
                radius: 10.0,
                ghost: true,
                goal: None,
            }],
            keys: vec![],
        }
    }

    /// Drives the agent through the SDK types for `ticks` ticks from the north room.
    fn check_glue(kinematics: sdk::Kinematics, params: &[(&str, &str)], ticks: u64) -> Vec<sdk::Action> {
        let mut agent = Social::init(config(kinematics, params)).expect("init refused");
        assert_eq!(agent.info().name, "social");
        let pose = sdk::Pose { x: 100.0, y: 450.0, theta: 0.0 };
        (0..ticks).map(|t| agent.act(&observation(t, pose))).collect()
    }

    #[test]
    fn unicycle_actions_are_in_range_with_a_path_overlay() {
        let actions = check_glue(sdk::Kinematics::Unicycle, &[], 30);
        for a in &actions {
            let (v_p, v_r) = a.as_unicycle().expect("unicycle action");
            assert!(v_p.abs() <= 2.0 && v_r.abs() <= 2.0);
            assert_eq!(a.debug.len(), 1);
            assert!(a.debug[0].points.len() <= DEBUG_POINTS);
        }
        // The route to the red gem leaves the north room through the east passage.
        let path = &actions[0].debug[0].points;
        assert!(path.iter().any(|p| (310.0..=360.0).contains(&p.x) && (290.0..=310.0).contains(&p.y)));
    }

    #[test]
    fn debug_off_sends_no_overlay() {
        let actions = check_glue(sdk::Kinematics::Unicycle, &[("debug", "off")], 5);
        assert!(actions.iter().all(|a| a.debug.is_empty()));
    }

    #[test]
    fn bad_debug_param_is_refused() {
        assert!(Social::init(config(sdk::Kinematics::Unicycle, &[("debug", "loud")])).is_err());
    }

    #[test]
    fn grid_kinematics_gets_grid_moves() {
        let actions = check_glue(sdk::Kinematics::Grid(1.0), &[], 5);
        assert!(actions.iter().all(|a| matches!(a.motion, sdk::Motion::Grid(_))));
    }
}
