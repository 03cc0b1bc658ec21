//! `sds agent check`: load a component, run it for a few ticks in a small world, report faults.

use std::fmt;
use std::path::Path;

use sds_core::agent::{AgentConfig, AgentFault, AgentInfo, Controller, Observation, OtherView};
use sds_core::dynamics::{Action, DT, Kinematics, Pose, Vec2, free_motion};
use sds_core::goal::{Goal, GoalKind, GoalRules};
use sds_core::map::{Gem, GemColor, Map, Rect, Room};

use crate::controller::{Limits, LogLine};
use crate::error::HostError;
use crate::host::{Host, HostConfig};

/// What `check_agent` runs.
#[derive(Debug, Clone)]
pub struct CheckOptions {
    /// Ticks to run after init.
    pub ticks: u64,
    /// Budgets for the agent.
    pub limits: Limits,
    /// Scenario parameters handed to the agent.
    pub params: Vec<(String, String)>,
    /// Seed handed to the agent.
    pub seed: u64,
}

impl Default for CheckOptions {
    fn default() -> Self {
        Self { ticks: 120, limits: Limits::default(), params: Vec::new(), seed: 1 }
    }
}

/// The result of checking an agent, in plain data; `Display` prints it for the CLI.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckReport {
    /// Name the agent was loaded under.
    pub agent: String,
    /// SHA-256 of the component.
    pub hash: String,
    /// Interface the component was built against, if it says.
    pub interface_version: Option<String>,
    /// Interface this host speaks.
    pub host_interface_version: &'static str,
    /// What the agent said about itself, if init succeeded.
    pub info: Option<AgentInfo>,
    /// Fuel used by instantiation plus init.
    pub init_fuel: Option<u64>,
    /// Ticks completed without a fault.
    pub ticks_run: u64,
    /// Largest fuel of one act call.
    pub max_act_fuel: u64,
    /// Mean fuel per act call.
    pub mean_act_fuel: f64,
    /// Where the agent ended up.
    pub final_pose: Pose,
    /// The fault, with the tick it happened at (`None` for init).
    pub fault: Option<(Option<u64>, AgentFault)>,
    /// Everything the agent logged.
    pub log: Vec<LogLine>,
}

impl CheckReport {
    /// True when the agent ran every tick without a fault.
    pub fn passed(&self) -> bool {
        self.fault.is_none()
    }
}

impl fmt::Display for CheckReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "agent:     {}", self.agent)?;
        writeln!(f, "sha256:    {}", self.hash)?;
        writeln!(
            f,
            "interface: {} (host speaks {})",
            self.interface_version.as_deref().unwrap_or("unknown"),
            self.host_interface_version
        )?;
        if let Some(info) = &self.info {
            writeln!(f, "info:      {} {} - {}", info.name, info.version, info.description)?;
        }
        if let Some(fuel) = self.init_fuel {
            writeln!(f, "init fuel: {fuel}")?;
        }
        writeln!(
            f,
            "ran:       {} ticks, act fuel mean {:.0}, max {}",
            self.ticks_run, self.mean_act_fuel, self.max_act_fuel
        )?;
        writeln!(
            f,
            "pose:      ({:.1}, {:.1}) heading {:.1}",
            self.final_pose.x, self.final_pose.y, self.final_pose.theta
        )?;
        for line in &self.log {
            let tick = line.tick.map(|t| format!("tick {t}")).unwrap_or_default();
            writeln!(f, "log:       [{:?}] {tick} {}", line.level, line.message)?;
        }
        match &self.fault {
            None => writeln!(f, "result:    ok"),
            Some((tick, fault)) => {
                let at = tick.map(|t| format!(" at tick {t}")).unwrap_or_default();
                writeln!(f, "result:    fault{at}: {:?}: {}", fault.kind, fault.message)
            }
        }
    }
}

/// The small world of the check: a 600 x 400 room, a blue gem, two standing neighbours.
fn check_world(options: &CheckOptions) -> (AgentConfig, Vec<OtherView>) {
    let gem = Gem { color: GemColor::Blue, position: Vec2::new(500.0, 300.0), radius: 10.0 };
    let map = Map::new(
        600.0,
        400.0,
        vec![Rect::from_xywh(280.0, 0.0, 40.0, 120.0)],
        vec![gem],
        vec![Room { name: "hall".to_owned(), area: Rect::from_xywh(0.0, 0.0, 600.0, 400.0) }],
    );
    let config = AgentConfig {
        id: 0,
        name: "checked".to_owned(),
        kinematics: Kinematics::Unicycle,
        radius: 10.0,
        goal: Goal { kind: GoalKind::BlueGem, target: Some(gem.position) },
        map,
        rules: GoalRules::default(),
        params: options.params.clone(),
        seed: options.seed,
        assets: Vec::new(),
        dt: DT,
        time_limit: options.ticks,
    };
    let others = [(1, 300.0, 250.0), (2, 150.0, 320.0)]
        .into_iter()
        .map(|(id, x, y)| OtherView {
            id,
            pose: Pose::new(x, y, 0.0),
            last_action: Some(Action::STOP),
            radius: 10.0,
            ghost: false,
            goal: None,
        })
        .collect();
    (config, others)
}

/// Loads `path` in a cache-less host and runs it; a load error is an `Err`, a fault is reported.
pub fn check_agent(path: &Path, options: &CheckOptions) -> Result<CheckReport, HostError> {
    check_agent_with(&Host::new(HostConfig::default())?, path, options)
}

/// [`check_agent`] in the given host, whose compile cache then serves the check.
pub fn check_agent_with(host: &Host, path: &Path, options: &CheckOptions) -> Result<CheckReport, HostError> {
    let plugin = host.load_file(path)?;
    let mut controller = plugin.controller(options.limits);
    let (config, others) = check_world(options);
    let mut report = CheckReport {
        agent: plugin.name().to_owned(),
        hash: plugin.hash().to_owned(),
        interface_version: plugin.interface_version().map(str::to_owned),
        host_interface_version: crate::INTERFACE_VERSION,
        info: None,
        init_fuel: None,
        ticks_run: 0,
        max_act_fuel: 0,
        mean_act_fuel: 0.0,
        final_pose: Pose::new(100.0, 100.0, 0.0),
        fault: None,
        log: Vec::new(),
    };
    let init = controller.init(&config);
    report.init_fuel = controller.init_fuel_used();
    match init {
        Ok(info) => report.info = Some(info),
        Err(fault) => {
            report.fault = Some((None, fault));
            report.log = controller.drain_log();
            return Ok(report);
        }
    }
    let mut pose = report.final_pose;
    let mut last_action = None;
    let mut total_fuel = 0u64;
    for tick in 0..options.ticks {
        let observation = Observation {
            tick,
            pose,
            last_action,
            goal: config.goal,
            goal_progress: 0.0,
            others: others.clone(),
            keys: Vec::new(),
        };
        match controller.act(&observation) {
            Ok(out) => {
                let fuel = out.fuel.unwrap_or(0);
                total_fuel += fuel;
                report.max_act_fuel = report.max_act_fuel.max(fuel);
                let (delta, theta) = free_motion(pose, out.action, config.kinematics);
                let moved = config.map.move_disc(pose.position(), config.radius, delta);
                pose = Pose::new(moved.end.x, moved.end.y, theta);
                last_action = Some(out.action);
                report.ticks_run = tick + 1;
            }
            Err(fault) => {
                report.fault = Some((Some(tick), fault));
                break;
            }
        }
    }
    if report.fault.is_none() {
        controller.end_episode(sds_core::agent::Outcome::Timeout);
    }
    if report.ticks_run > 0 {
        report.mean_act_fuel = total_fuel as f64 / report.ticks_run as f64;
    }
    report.final_pose = pose;
    report.log = controller.drain_log();
    Ok(report)
}
