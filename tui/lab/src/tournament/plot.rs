//! SVG plots: a bar chart of the main metrics with their intervals, and trajectory plots in the
//! style of the paper's Fig. 3 (walls, ghosts' paths in colour, the entrant's path in black).
//!
//! Hand-written SVG: a few rectangles and polylines do not justify a plotting dependency.

use std::fmt::Write as _;

use sds_core::map::Map;
use sds_core::recording::Recording;

use super::report::{ALL, Row, Summary};
use super::stats::Interval;

/// Colours for entrants and ghosts (Okabe-Ito, distinguishable with colour-blindness).
const PALETTE: [&str; 8] = ["#0072B2", "#E69F00", "#009E73", "#CC79A7", "#56B4E9", "#D55E00", "#F0E442", "#999999"];

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// A round axis maximum at or above `x`.
fn nice_max(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let step = 10f64.powf(x.log10().floor());
    [1.0, 2.0, 2.5, 5.0, 10.0].iter().map(|m| m * step).find(|&v| v >= x).unwrap_or(10.0 * step)
}

struct Panel {
    title: &'static str,
    rate: bool,
    get: fn(&Row) -> &Interval,
}

const PANELS: [Panel; 8] = [
    Panel { title: "success rate", rate: true, get: |r| &r.success_rate },
    Panel { title: "runs with a collision", rate: true, get: |r| &r.collision_rate },
    Panel { title: "runs where it closed in (at fault)", rate: true, get: |r| &r.at_fault_rate },
    Panel { title: "personal-space compliance", rate: true, get: |r| &r.personal_space_compliance },
    Panel { title: "time to goal (s)", rate: false, get: |r| &r.time_to_goal },
    Panel { title: "path length (px)", rate: false, get: |r| &r.path_length },
    Panel { title: "closest approach (px)", rate: false, get: |r| &r.min_distance },
    Panel { title: "time in personal space (s)", rate: false, get: |r| &r.personal_space_time },
];

/// Bar chart of the leaderboard: one panel per metric, scenarios along x, a bar per entrant with
/// its 95% interval as a whisker.
pub fn bar_chart(s: &Summary) -> String {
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
    let (pw, ph, cols) = (440.0, 250.0, 2usize);
    let rows = PANELS.len().div_ceil(cols);
    let legend_h = 28.0 + 18.0 * entrants.len().div_ceil(4) as f64;
    let (w, h) = (pw * cols as f64 + 20.0, ph * rows as f64 + legend_h + 10.0);
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="11">"#
    );
    let _ = writeln!(out, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    let _ = writeln!(
        out,
        r#"<text x="10" y="18" font-size="14" font-weight="bold">{} — 95% bootstrap intervals</text>"#,
        esc(&s.name)
    );
    for (k, e) in entrants.iter().enumerate() {
        let (x, y) = (10.0 + 210.0 * (k % 4) as f64, 30.0 + 18.0 * (k / 4) as f64);
        let _ = writeln!(
            out,
            r#"<rect x="{x}" y="{y}" width="12" height="12" fill="{}"/><text x="{}" y="{}">{}</text>"#,
            PALETTE[k % PALETTE.len()],
            x + 16.0,
            y + 10.0,
            esc(e)
        );
    }
    for (pi, panel) in PANELS.iter().enumerate() {
        let (ox, oy) = (10.0 + pw * (pi % cols) as f64, legend_h + ph * (pi / cols) as f64);
        let (left, top, pwid, phei) = (ox + 50.0, oy + 22.0, pw - 70.0, ph - 62.0);
        let value = |r: &Row| {
            let e = (panel.get)(r);
            if e.hi.is_finite() { e.hi } else { e.mean }
        };
        let top_value = if panel.rate {
            1.0
        } else {
            nice_max(s.leaderboard.iter().map(value).filter(|v| v.is_finite()).fold(0.0, f64::max))
        };
        let y_of = |v: f64| top + phei - phei * (v / top_value).clamp(0.0, 1.0);
        let _ = writeln!(out, r#"<text x="{left}" y="{}" font-weight="bold">{}</text>"#, oy + 14.0, panel.title);
        for t in 0..=4 {
            let v = top_value * f64::from(t) / 4.0;
            let y = y_of(v);
            let label = if panel.rate { format!("{:.0}%", 100.0 * v) } else { format!("{v}") };
            let _ = writeln!(
                out,
                "<line x1=\"{left}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" stroke=\"#ddd\"/><text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{label}</text>",
                left + pwid,
                left - 4.0,
                y + 4.0
            );
        }
        let group_w = pwid / scenarios.len().max(1) as f64;
        let bar_w = (group_w * 0.8 / entrants.len().max(1) as f64).min(40.0);
        for (si, scen) in scenarios.iter().enumerate() {
            let gx = left + group_w * si as f64 + (group_w - bar_w * entrants.len() as f64) / 2.0;
            let _ = writeln!(
                out,
                r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
                left + group_w * (si as f64 + 0.5),
                top + phei + 14.0,
                esc(scen)
            );
            for (ei, ent) in entrants.iter().enumerate() {
                let Some(r) = s.leaderboard.iter().find(|r| r.scenario == *scen && r.entrant == *ent) else {
                    continue;
                };
                let e = (panel.get)(r);
                if e.mean.is_nan() {
                    continue;
                }
                let x = gx + bar_w * ei as f64;
                let y = y_of(e.mean);
                let _ = writeln!(
                    out,
                    r#"<rect x="{x:.1}" y="{y:.1}" width="{:.1}" height="{:.1}" fill="{}"><title>{}: {} = {:.3} (n = {})</title></rect>"#,
                    bar_w * 0.9,
                    top + phei - y,
                    PALETTE[ei % PALETTE.len()],
                    esc(ent),
                    panel.title,
                    e.mean,
                    e.n
                );
                if e.lo.is_finite() && e.hi.is_finite() {
                    let cx = x + bar_w * 0.45;
                    let (y0, y1) = (y_of(e.lo), y_of(e.hi));
                    let _ = writeln!(
                        out,
                        "<path d=\"M{cx:.1} {y0:.1}V{y1:.1}M{:.1} {y0:.1}H{:.1}M{:.1} {y1:.1}H{:.1}\" stroke=\"#222\" fill=\"none\"/>",
                        cx - 3.0,
                        cx + 3.0,
                        cx - 3.0,
                        cx + 3.0
                    );
                }
            }
        }
        let _ = writeln!(
            out,
            "<line x1=\"{left}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"#444\"/>",
            top + phei,
            left + pwid,
            top + phei
        );
    }
    if scenarios.contains(&ALL) {
        let _ = writeln!(
            out,
            "<text x=\"10\" y=\"{:.1}\" fill=\"#666\">\"all\" pools every scenario's episodes</text>",
            h - 4.0
        );
    }
    out.push_str("</svg>\n");
    out
}

fn path_points(map: &Map, rec: &Recording, last_tick: u64) -> String {
    let mut pts = String::new();
    for (k, f) in rec.frames.iter().enumerate() {
        if rec.start_tick + k as u64 > last_tick {
            break;
        }
        let _ = write!(pts, "{:.1},{:.1} ", f.pose.x, map.height - f.pose.y);
    }
    pts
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
pub fn trajectory(t: &Trajectory<'_>) -> String {
    let m = t.map;
    let pad = 10.0;
    let (w, h) = (m.width + 2.0 * pad, m.height + 2.0 * pad + 24.0);
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(out, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    let _ = writeln!(out, r#"<text x="{pad}" y="16">{}</text>"#, esc(&t.title));
    let _ = writeln!(out, r#"<g transform="translate({pad} {})">"#, pad + 24.0);
    let _ = writeln!(out, "<rect width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#333\"/>", m.width, m.height);
    for wall in &m.walls {
        let _ = writeln!(
            out,
            "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"#555\"/>",
            wall.min.x,
            m.height - wall.max.y,
            wall.width(),
            wall.height()
        );
    }
    for gem in &m.gems {
        let _ = writeln!(
            out,
            r#"<circle cx="{}" cy="{}" r="{}" fill="{}" opacity="0.7"/>"#,
            gem.position.x,
            m.height - gem.position.y,
            gem.radius,
            gem.color.name()
        );
    }
    for (k, g) in t.ghosts.iter().enumerate() {
        let _ = writeln!(
            out,
            r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="1.2" opacity="0.75"/>"#,
            path_points(m, g, t.ticks),
            PALETTE[k % PALETTE.len()]
        );
    }
    for (k, o) in t.others.iter().enumerate() {
        let _ = writeln!(
            out,
            r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="1.2" stroke-dasharray="4 3"/>"#,
            path_points(m, o, t.ticks),
            PALETTE[(k + 3) % PALETTE.len()]
        );
    }
    let a = t.agent;
    let _ = writeln!(
        out,
        r#"<polyline points="{}" fill="none" stroke="black" stroke-width="2.5"/>"#,
        path_points(m, a, t.ticks)
    );
    if let (Some(first), Some(last)) = (a.frames.first(), a.frames.last()) {
        let _ = writeln!(
            out,
            r#"<circle cx="{:.1}" cy="{:.1}" r="{}" fill="white" stroke="black" stroke-width="2"/>"#,
            first.pose.x,
            m.height - first.pose.y,
            a.agent.radius
        );
        let _ = writeln!(
            out,
            r#"<circle cx="{:.1}" cy="{:.1}" r="{}" fill="black"/>"#,
            last.pose.x,
            m.height - last.pose.y,
            a.agent.radius
        );
    }
    if let Some(target) = a.agent.goal.target {
        let (x, y) = (target.x, m.height - target.y);
        let _ = writeln!(
            out,
            r#"<path d="M{} {}L{} {}M{} {}L{} {}" stroke="black" stroke-width="2"/>"#,
            x - 7.0,
            y - 7.0,
            x + 7.0,
            y + 7.0,
            x - 7.0,
            y + 7.0,
            x + 7.0,
            y - 7.0
        );
    }
    out.push_str("</g>\n</svg>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_maxima_are_round() {
        assert_eq!(nice_max(0.7), 1.0);
        assert_eq!(nice_max(13.0), 20.0);
        assert_eq!(nice_max(230.0), 250.0);
        assert_eq!(nice_max(f64::NAN), 1.0);
    }
}
