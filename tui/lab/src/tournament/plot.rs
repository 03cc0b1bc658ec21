//! The tournament's charts: the metrics of the leaderboard as bars with their intervals, and
//! trajectory plots in the style of the paper's Fig. 3 (walls, ghosts' paths in colour, the
//! entrant's path in black), drawn by the lab's one plotting module.

use sds_core::map::Map;
use sds_core::recording::Recording;

use super::report::{ALL, Row, Summary};
use super::stats::Interval;
use crate::plot::{self, Bar, BarPanel, PlotError, Track, TrajectoryPlot};

struct Panel {
    title: &'static str,
    rate: bool,
    get: fn(&Row) -> &Interval,
}

const PANELS: [Panel; 9] = [
    Panel { title: "success rate", rate: true, get: |r| &r.success_rate },
    Panel { title: "runs with a collision", rate: true, get: |r| &r.collision_rate },
    Panel { title: "runs where a contact began", rate: true, get: |r| &r.started_contact_rate },
    Panel { title: "runs where it closed in (at fault)", rate: true, get: |r| &r.at_fault_rate },
    Panel { title: "personal-space compliance", rate: true, get: |r| &r.personal_space_compliance },
    Panel { title: "time to goal (s)", rate: false, get: |r| &r.time_to_goal },
    Panel { title: "path length (px)", rate: false, get: |r| &r.path_length },
    Panel { title: "closest approach (px)", rate: false, get: |r| &r.min_distance },
    Panel { title: "time in personal space (s)", rate: false, get: |r| &r.personal_space_time },
];

/// Bar chart of the leaderboard: one panel per metric, scenarios along x, a bar per entrant with
/// its 95% interval as a whisker.
pub fn bar_chart(s: &Summary) -> Result<String, PlotError> {
    let mut scenarios: Vec<&str> = Vec::new();
    let mut entrants: Vec<&str> = Vec::new();
    for r in &s.leaderboard {
        if !scenarios.contains(&r.scenario.as_str()) {
            scenarios.push(&r.scenario);
        }
        if !entrants.contains(&r.entrant.as_str()) {
            entrants.push(&r.entrant);
        }
    }
    let panels: Vec<BarPanel<'_>> = PANELS
        .iter()
        .map(|p| BarPanel {
            title: p.title,
            rate: p.rate,
            bars: scenarios
                .iter()
                .map(|scen| {
                    entrants
                        .iter()
                        .map(|ent| {
                            let r = s.leaderboard.iter().find(|r| r.scenario == *scen && r.entrant == *ent)?;
                            let e = (p.get)(r);
                            Some(Bar { mean: e.mean, lo: e.lo, hi: e.hi })
                        })
                        .collect()
                })
                .collect(),
        })
        .collect();
    let note = scenarios.contains(&ALL).then_some("\"all\" pools every scenario's episodes");
    plot::bars(&format!("{} — 95% bootstrap intervals", s.name), &scenarios, &entrants, &panels, note)
}

fn path_points(rec: &Recording, last_tick: u64) -> Vec<(f64, f64)> {
    rec.frames
        .iter()
        .enumerate()
        .take_while(|(k, _)| rec.start_tick + *k as u64 <= last_tick)
        .map(|(_, f)| (f.pose.x, f.pose.y))
        .collect()
}

/// What a trajectory plot shows.
pub struct Trajectory<'a> {
    /// The map.
    pub map: &'a Map,
    /// Title line.
    pub title: String,
    /// Ghosts of the episode, drawn in colour.
    pub ghosts: &'a [std::sync::Arc<Recording>],
    /// Other live agents, drawn dashed in colour.
    pub others: Vec<&'a Recording>,
    /// The entrant, drawn in black.
    pub agent: &'a Recording,
    /// Last tick of the episode.
    pub ticks: u64,
}

/// A Fig. 3-style trajectory plot; y grows upwards as in the simulator.
pub fn trajectory(t: &Trajectory<'_>) -> Result<String, PlotError> {
    let m = t.map;
    let ghosts = t.ghosts.iter().map(|g| Track { points: path_points(g, t.ticks), dashed: false });
    let others = t.others.iter().map(|o| Track { points: path_points(o, t.ticks), dashed: true });
    plot::trajectory(&TrajectoryPlot {
        title: &t.title,
        width: m.width,
        height: m.height,
        walls: m.walls.iter().map(|w| ((w.min.x, w.min.y), (w.max.x, w.max.y))).collect(),
        gems: m.gems.iter().map(|g| ((g.position.x, g.position.y), g.radius, g.color.name())).collect(),
        others: ghosts.chain(others).collect(),
        subject: path_points(t.agent, t.ticks),
        radius: t.agent.agent.radius,
        target: t.agent.agent.goal.target.map(|p| (p.x, p.y)),
    })
}
