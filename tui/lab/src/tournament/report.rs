//! The report: leaderboard and pairwise comparisons computed from results lines, as a terminal
//! table, `summary.json`, `summary.csv` and `comparisons.csv`.
//!
//! Everything here is a function of the plan and the set of lines, taken in schedule order, so a
//! summary does not depend on `--jobs`, on completion order, on resuming or on sharding.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use crate::error::{Context, Result};
use sds_core::agent::Outcome;
use sds_core::rng::{derive_seed, hash_str};
use sds_core::stats::proportion_ci;
use serde::Serialize;

use sds_run::run::grid;

use super::config::Tournament;
use super::results::{EntrantResult, EpisodeLine, SocialMetrics};
use super::schedule::schedule;
use super::stats::{Interval, McNemar, PairedDiff, bootstrap_mean, mcnemar, paired_bootstrap};

/// `format` of `summary.json`.
pub const SUMMARY_FORMAT: &str = "sds-tournament-summary";
/// Its version.
pub const SUMMARY_VERSION: u32 = 1;
/// Label of the rows pooled over all scenarios.
pub const ALL: &str = "all";

/// Episodes counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Progress {
    /// Episodes in the whole schedule.
    pub expected: usize,
    /// Episodes with a result.
    pub done: usize,
    /// Episodes whose scenario could not be spawned (counted for no entrant).
    pub spawn_failed: usize,
}

/// One leaderboard row: an entrant on a scenario (or on all of them).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// Scenario label, or [`ALL`].
    pub scenario: String,
    /// Rank within the scenario, by success rate then time to goal.
    pub rank: usize,
    /// Entrant label.
    pub entrant: String,
    /// Agent kind.
    pub kind: String,
    /// Episodes counted.
    pub episodes: usize,
    /// Share of runs reaching the goal.
    pub success_rate: Interval,
    /// Wilson 95% interval of the success rate, which stays honest at 0% and 100%.
    pub success_wilson: [f64; 2],
    /// Share of runs with at least one contact with an agent or ghost.
    pub collision_rate: Interval,
    /// Share of runs ended by a collision.
    pub collision_end_rate: Interval,
    /// Share of runs that timed out.
    pub timeout_rate: Interval,
    /// Share of runs that faulted.
    pub fault_rate: Interval,
    /// Seconds to goal, successful runs.
    pub time_to_goal: Interval,
    /// Pixels travelled.
    pub path_length: Interval,
    /// Closest approach to anyone, pixels (runs where someone was around).
    pub min_distance: Interval,
    /// Seconds with someone inside personal space.
    pub personal_space_time: Interval,
    /// Contact onsets with agents and ghosts per run.
    pub contacts: Interval,
    /// Share of runs in which the entrant itself closed in on someone (the at-fault contact rate).
    pub at_fault_rate: Interval,
    /// At-fault contact onsets per run.
    pub at_fault_contacts: Interval,
    /// Contact onsets where the other closed in, per run.
    pub other_contacts: Interval,
    /// Share of runs in which a contact began after the start, whoever closed in (a contact
    /// present from the tick one of the two appeared does not count; see `at_spawn_contacts`).
    pub started_contact_rate: Interval,
    /// Contacts present from the tick one of the two appeared (nobody closed in), per run.
    pub at_spawn_contacts: Interval,
    /// Smallest time to collision, seconds (runs ever on a collision course).
    pub min_ttc: Interval,
    /// Share of running time with nobody inside personal space.
    pub personal_space_compliance: Interval,
    /// Needless turning, degrees per 100 px.
    pub path_irregularity: Interval,
    /// Mean jerk, px/s³.
    pub mean_jerk: Interval,
    /// WASM fuel per run (metered runs only).
    pub fuel: Interval,
}

/// A paired comparison of two entrants on the episodes both played.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Scenario label, or [`ALL`].
    pub scenario: String,
    /// First entrant.
    pub a: String,
    /// Second entrant.
    pub b: String,
    /// McNemar's test on success.
    pub success: McNemar,
    /// Time to goal, A minus B, on pairs where both succeeded.
    pub time_to_goal: PairedDiff,
    /// McNemar's test on "touched someone" (a live agent or a ghost).
    pub contact: McNemar,
    /// McNemar's test on "closed in on someone" (an at-fault contact).
    pub at_fault: McNemar,
    /// McNemar's test on "a contact began after the start" (`Row::started_contact_rate`).
    pub started_contact: McNemar,
    /// Closest approach, A minus B, px, on pairs where both met someone.
    pub min_distance: PairedDiff,
    /// Time inside personal space, A minus B, seconds.
    pub personal_space: PairedDiff,
}

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// [`SUMMARY_FORMAT`].
    pub format: &'static str,
    /// [`SUMMARY_VERSION`].
    pub version: u32,
    /// Tournament name.
    pub name: String,
    /// Master seed.
    pub seed: u64,
    /// Bootstrap resamples per interval.
    pub bootstrap: u32,
    /// Episode counts.
    pub episodes: Progress,
    /// True when every scheduled episode has a result.
    pub complete: bool,
    /// Leaderboard, scenario by scenario, then pooled.
    pub leaderboard: Vec<Row>,
    /// Pairwise comparisons, scenario by scenario, then pooled.
    pub comparisons: Vec<Comparison>,
}

/// The lines in schedule order, one per unit id; ids outside the schedule are an error.
pub fn in_schedule_order<'a>(plan: &Tournament, lines: &'a [EpisodeLine]) -> Result<Vec<&'a EpisodeLine>> {
    let order: BTreeMap<String, usize> = schedule(plan).into_iter().enumerate().map(|(k, u)| (u.id, k)).collect();
    let mut by_pos: BTreeMap<usize, &EpisodeLine> = BTreeMap::new();
    for l in lines {
        let k =
            *order.get(&l.id).with_context(|| format!("episode `{}` is not in tournament `{}`", l.id, plan.name))?;
        by_pos.insert(k, l);
    }
    Ok(by_pos.into_values().collect())
}

/// (scenario label, episode index, result) of every entrant run, in schedule order.
type Runs<'a> = Vec<(&'a str, u64, &'a EntrantResult)>;

fn rate(runs: &[&EntrantResult], f: impl Fn(&EntrantResult) -> bool, b: u32, seed: u64) -> Interval {
    let xs: Vec<f64> = runs.iter().map(|r| if f(r) { 1.0 } else { 0.0 }).collect();
    bootstrap_mean(&xs, b, seed)
}

/// A rate over the runs that carry social metrics (lines written before them have none).
fn social_rate(runs: &[&EntrantResult], f: impl Fn(&SocialMetrics) -> bool, b: u32, seed: u64) -> Interval {
    let xs: Vec<f64> = runs.iter().filter_map(|r| r.social.as_ref()).map(|m| if f(m) { 1.0 } else { 0.0 }).collect();
    bootstrap_mean(&xs, b, seed)
}

fn row(plan: &Tournament, scenario: &str, entrant: usize, runs: &[&EntrantResult]) -> Row {
    let e = &plan.entrants[entrant];
    let b = plan.bootstrap;
    let seed = |metric: &str| {
        derive_seed(plan.seed, &[hash_str("bootstrap"), hash_str(scenario), hash_str(&e.label), hash_str(metric)])
    };
    let mean = |metric: &str, f: &dyn Fn(&EntrantResult) -> Option<f64>| {
        bootstrap_mean(&runs.iter().filter_map(|r| f(r)).collect::<Vec<f64>>(), b, seed(metric))
    };
    let successes = runs.iter().filter(|r| r.outcome == Outcome::Success).count();
    let w = proportion_ci(successes, runs.len());
    Row {
        scenario: scenario.to_string(),
        rank: 0,
        entrant: e.label.clone(),
        kind: e.kind.clone(),
        episodes: runs.len(),
        success_rate: rate(runs, |r| r.outcome == Outcome::Success, b, seed("success")),
        success_wilson: [w.lo, w.hi],
        collision_rate: rate(runs, |r| r.collisions.agent + r.collisions.ghost > 0, b, seed("collision")),
        collision_end_rate: rate(runs, |r| r.outcome == Outcome::Collision, b, seed("collision_end")),
        timeout_rate: rate(runs, |r| r.outcome == Outcome::Timeout, b, seed("timeout")),
        fault_rate: rate(runs, |r| r.outcome == Outcome::Fault, b, seed("fault")),
        time_to_goal: mean("time_to_goal", &|r| r.time_to_goal),
        path_length: mean("path_length", &|r| Some(r.path_length)),
        min_distance: mean("min_distance", &|r| r.min_distance),
        personal_space_time: mean("personal_space_time", &|r| Some(r.personal_space_time)),
        contacts: mean("contacts", &|r| Some(f64::from(r.collisions.agent + r.collisions.ghost))),
        at_fault_rate: social_rate(runs, |m| m.at_fault > 0, b, seed("at_fault")),
        at_fault_contacts: mean("at_fault_contacts", &|r| r.social.map(|m| f64::from(m.at_fault))),
        other_contacts: mean("other_contacts", &|r| r.social.map(|m| f64::from(m.other_closed_in + m.standing))),
        started_contact_rate: social_rate(runs, |m| m.started() > 0, b, seed("started_contact")),
        at_spawn_contacts: mean("at_spawn_contacts", &|r| r.social.map(|m| f64::from(m.at_spawn))),
        min_ttc: mean("min_ttc", &|r| r.social.and_then(|m| m.min_ttc)),
        personal_space_compliance: mean("personal_space_compliance", &|r| {
            r.social.map(|m| m.personal_space_compliance)
        }),
        path_irregularity: mean("path_irregularity", &|r| r.social.map(|m| m.path_irregularity)),
        mean_jerk: mean("mean_jerk", &|r| r.social.and_then(|m| m.mean_jerk)),
        fuel: mean("fuel", &|r| r.fuel.map(|f| f as f64)),
    }
}

/// Higher success first, then faster, then file order; NaN (no data) sorts last.
fn rank(rows: &mut [Row], order: &[String]) {
    let key = |x: f64, flip: bool| {
        if x.is_nan() {
            f64::INFINITY
        } else if flip {
            -x
        } else {
            x
        }
    };
    rows.sort_by(|a, b| {
        key(a.success_rate.mean, true)
            .total_cmp(&key(b.success_rate.mean, true))
            .then(key(a.time_to_goal.mean, false).total_cmp(&key(b.time_to_goal.mean, false)))
            .then(order.iter().position(|l| *l == a.entrant).cmp(&order.iter().position(|l| *l == b.entrant)))
    });
    for (k, r) in rows.iter_mut().enumerate() {
        r.rank = k + 1;
    }
}

fn compare(plan: &Tournament, scenario: &str, a: usize, b: usize, runs: &Runs<'_>) -> Comparison {
    let (la, lb) = (&plan.entrants[a].label, &plan.entrants[b].label);
    let of = |label: &str| -> BTreeMap<(&str, u64), &EntrantResult> {
        runs.iter().filter(|(_, _, r)| r.entrant == label).map(|&(s, i, r)| ((s, i), r)).collect()
    };
    let (ra, rb) = (of(la), of(lb));
    let paired: Vec<(&EntrantResult, &EntrantResult)> =
        ra.iter().filter_map(|(k, x)| rb.get(k).map(|y| (*x, *y))).collect();
    let success: Vec<(bool, bool)> =
        paired.iter().map(|(x, y)| (x.outcome == Outcome::Success, y.outcome == Outcome::Success)).collect();
    let diffs: Vec<f64> = paired.iter().filter_map(|(x, y)| Some(x.time_to_goal? - y.time_to_goal?)).collect();
    let touched = |r: &EntrantResult| r.collisions.agent + r.collisions.ghost > 0;
    let contact: Vec<(bool, bool)> = paired.iter().map(|(x, y)| (touched(x), touched(y))).collect();
    let at_fault: Vec<(bool, bool)> =
        paired.iter().filter_map(|(x, y)| Some((x.social?.at_fault > 0, y.social?.at_fault > 0))).collect();
    let started: Vec<(bool, bool)> =
        paired.iter().filter_map(|(x, y)| Some((x.social?.started() > 0, y.social?.started() > 0))).collect();
    let closest: Vec<f64> = paired.iter().filter_map(|(x, y)| Some(x.min_distance? - y.min_distance?)).collect();
    let space: Vec<f64> = paired.iter().map(|(x, y)| x.personal_space_time - y.personal_space_time).collect();
    let seed = |metric: &str| {
        derive_seed(plan.seed, &[hash_str("paired"), hash_str(scenario), hash_str(la), hash_str(lb), hash_str(metric)])
    };
    Comparison {
        scenario: scenario.to_string(),
        a: la.clone(),
        b: lb.clone(),
        success: mcnemar(&success),
        // The time-to-goal stream keeps its original seed, so earlier results reproduce.
        time_to_goal: paired_bootstrap(
            &diffs,
            plan.bootstrap,
            derive_seed(plan.seed, &[hash_str("paired"), hash_str(scenario), hash_str(la), hash_str(lb)]),
        ),
        contact: mcnemar(&contact),
        at_fault: mcnemar(&at_fault),
        started_contact: mcnemar(&started),
        min_distance: paired_bootstrap(&closest, plan.bootstrap, seed("min_distance")),
        personal_space: paired_bootstrap(&space, plan.bootstrap, seed("personal_space")),
    }
}

/// Computes the summary of whatever lines exist (a partial run gives a partial summary).
pub fn summarize(plan: &Tournament, lines: &[EpisodeLine]) -> Result<Summary> {
    let ordered = in_schedule_order(plan, lines)?;
    let all: Runs<'_> =
        ordered.iter().flat_map(|l| l.entrants.iter().map(move |r| (l.scenario.as_str(), l.episode, r))).collect();
    let order: Vec<String> = plan.entrants.iter().map(|e| e.label.clone()).collect();
    let mut groups: Vec<(String, Runs<'_>)> = plan
        .scenarios
        .iter()
        .map(|s| (s.label.clone(), all.iter().filter(|(l, _, _)| *l == s.label).copied().collect()))
        .collect();
    if plan.scenarios.len() > 1 {
        groups.push((ALL.to_string(), all.clone()));
    }
    let mut leaderboard = Vec::new();
    let mut comparisons = Vec::new();
    for (scenario, runs) in &groups {
        let mut rows: Vec<Row> = (0..plan.entrants.len())
            .map(|e| {
                let mine: Vec<&EntrantResult> =
                    runs.iter().filter(|(_, _, r)| r.entrant == plan.entrants[e].label).map(|(_, _, r)| *r).collect();
                row(plan, scenario, e, &mine)
            })
            .collect();
        rank(&mut rows, &order);
        leaderboard.extend(rows);
        for a in 0..plan.entrants.len() {
            for b in a + 1..plan.entrants.len() {
                comparisons.push(compare(plan, scenario, a, b, runs));
            }
        }
    }
    let expected = schedule(plan).len();
    let spawn_failed = ordered.iter().filter(|l| l.spawn_error.is_some()).count();
    Ok(Summary {
        format: SUMMARY_FORMAT,
        version: SUMMARY_VERSION,
        name: plan.name.clone(),
        seed: plan.seed,
        bootstrap: plan.bootstrap,
        episodes: Progress { expected, done: ordered.len(), spawn_failed },
        complete: ordered.len() == expected,
        leaderboard,
        comparisons,
    })
}

fn pct(e: &Interval) -> String {
    match (e.mean.is_nan(), e.lo.is_finite()) {
        (true, _) => "-".into(),
        (false, false) => format!("{:.0}%", 100.0 * e.mean),
        (false, true) => format!("{:.0}% [{:.0}-{:.0}]", 100.0 * e.mean, 100.0 * e.lo, 100.0 * e.hi),
    }
}

fn num(e: &Interval, digits: usize) -> String {
    match (e.mean.is_nan(), e.lo.is_finite()) {
        (true, _) => "-".into(),
        (false, false) => format!("{:.*}", digits, e.mean),
        (false, true) => format!("{:.*} [{:.*}-{:.*}]", digits, e.mean, digits, e.lo, digits, e.hi),
    }
}

fn p_value(p: f64) -> String {
    match p {
        p if p.is_nan() => "-".into(),
        p if p < 0.001 => "<0.001".into(),
        p => format!("{p:.3}"),
    }
}

/// The leaderboard and comparisons as terminal tables.
pub fn table(s: &Summary) -> String {
    let headers = [
        "scenario",
        "#",
        "entrant",
        "n",
        "success",
        "collided",
        "contact began",
        "at fault",
        "timeout",
        "fault",
        "time to goal s",
        "path px",
        "closest px",
        "personal space s",
        "min ttc s",
    ];
    let rows: Vec<Vec<String>> = s
        .leaderboard
        .iter()
        .map(|r| {
            vec![
                r.scenario.clone(),
                r.rank.to_string(),
                r.entrant.clone(),
                r.episodes.to_string(),
                pct(&r.success_rate),
                pct(&r.collision_rate),
                pct(&r.started_contact_rate),
                pct(&r.at_fault_rate),
                pct(&r.timeout_rate),
                pct(&r.fault_rate),
                num(&r.time_to_goal, 1),
                num(&r.path_length, 0),
                num(&r.min_distance, 1),
                num(&r.personal_space_time, 1),
                num(&r.min_ttc, 2),
            ]
        })
        .collect();
    let mut out = grid(&headers, &rows);
    if !s.comparisons.is_empty() {
        let headers = [
            "scenario",
            "a vs b",
            "pairs",
            "only a / only b",
            "mcnemar p",
            "mid-p",
            "time to goal a-b s",
            "pairs",
            "p",
        ];
        let rows: Vec<Vec<String>> = s
            .comparisons
            .iter()
            .map(|c| {
                let t = &c.time_to_goal;
                let diff = paired_cell(t, 2);
                vec![
                    c.scenario.clone(),
                    format!("{} vs {}", c.a, c.b),
                    c.success.pairs.to_string(),
                    format!("{} / {}", c.success.a_only, c.success.b_only),
                    p_value(c.success.p_exact),
                    p_value(c.success.p_mid),
                    diff,
                    t.n.to_string(),
                    p_value(t.p),
                ]
            })
            .collect();
        out.push('\n');
        out.push_str(&grid(&headers, &rows));
        let headers = [
            "scenario",
            "a vs b",
            "touched only a / only b",
            "mcnemar p",
            "contact began only a / only b",
            "mcnemar p",
            "at fault only a / only b",
            "mcnemar p",
            "closest a-b px",
            "p",
            "personal space a-b s",
            "p",
        ];
        let rows: Vec<Vec<String>> = s
            .comparisons
            .iter()
            .map(|c| {
                vec![
                    c.scenario.clone(),
                    format!("{} vs {}", c.a, c.b),
                    format!("{} / {}", c.contact.a_only, c.contact.b_only),
                    p_value(c.contact.p_exact),
                    format!("{} / {}", c.started_contact.a_only, c.started_contact.b_only),
                    p_value(c.started_contact.p_exact),
                    format!("{} / {}", c.at_fault.a_only, c.at_fault.b_only),
                    p_value(c.at_fault.p_exact),
                    paired_cell(&c.min_distance, 1),
                    p_value(c.min_distance.p),
                    paired_cell(&c.personal_space, 2),
                    p_value(c.personal_space.p),
                ]
            })
            .collect();
        out.push('\n');
        out.push_str(&grid(&headers, &rows));
    }
    let _ = writeln!(
        out,
        "\n{} of {} episode(s){}, seed {}; 95% percentile-bootstrap intervals ({} resamples); McNemar on paired success and on paired contact, paired bootstrap with a sign-flip p on differences",
        s.episodes.done,
        s.episodes.expected,
        if s.episodes.spawn_failed > 0 {
            format!(" ({} could not spawn)", s.episodes.spawn_failed)
        } else {
            String::new()
        },
        s.seed,
        s.bootstrap
    );
    out
}

/// A paired difference with its interval, or `-` without pairs.
fn paired_cell(t: &PairedDiff, digits: usize) -> String {
    match (t.mean.is_nan(), t.lo.is_finite()) {
        (true, _) => "-".to_string(),
        (false, false) => format!("{:+.digits$}", t.mean),
        (false, true) => format!("{:+.digits$} [{:+.digits$} {:+.digits$}]", t.mean, t.lo, t.hi),
    }
}

fn cell(x: f64) -> String {
    if x.is_finite() { format!("{x}") } else { String::new() }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
}

/// Reads one estimate off a leaderboard row.
type Getter = fn(&Row) -> &Interval;

/// `summary.csv`: one leaderboard row per line; each metric as `m`, `m_lo`, `m_hi`, `m_n`.
pub fn csv(s: &Summary) -> String {
    let metrics: [(&str, Getter); 20] = [
        ("success_rate", |r| &r.success_rate),
        ("collision_rate", |r| &r.collision_rate),
        ("collision_end_rate", |r| &r.collision_end_rate),
        ("timeout_rate", |r| &r.timeout_rate),
        ("fault_rate", |r| &r.fault_rate),
        ("time_to_goal", |r| &r.time_to_goal),
        ("path_length", |r| &r.path_length),
        ("min_distance", |r| &r.min_distance),
        ("personal_space_time", |r| &r.personal_space_time),
        ("contacts", |r| &r.contacts),
        ("fuel", |r| &r.fuel),
        ("at_fault_rate", |r| &r.at_fault_rate),
        ("at_fault_contacts", |r| &r.at_fault_contacts),
        ("other_contacts", |r| &r.other_contacts),
        ("min_ttc", |r| &r.min_ttc),
        ("personal_space_compliance", |r| &r.personal_space_compliance),
        ("path_irregularity", |r| &r.path_irregularity),
        ("mean_jerk", |r| &r.mean_jerk),
        ("started_contact_rate", |r| &r.started_contact_rate),
        ("at_spawn_contacts", |r| &r.at_spawn_contacts),
    ];
    let mut out = String::from("scenario,rank,entrant,kind,episodes");
    for (m, _) in &metrics {
        let _ = write!(out, ",{m},{m}_lo,{m}_hi,{m}_n");
    }
    out.push_str(",success_wilson_lo,success_wilson_hi\n");
    for r in &s.leaderboard {
        let _ = write!(
            out,
            "{},{},{},{},{}",
            csv_field(&r.scenario),
            r.rank,
            csv_field(&r.entrant),
            csv_field(&r.kind),
            r.episodes
        );
        for (_, f) in &metrics {
            let e = f(r);
            let _ = write!(out, ",{},{},{},{}", cell(e.mean), cell(e.lo), cell(e.hi), e.n);
        }
        let _ = writeln!(out, ",{},{}", cell(r.success_wilson[0]), cell(r.success_wilson[1]));
    }
    out
}

/// `comparisons.csv`: one pairwise comparison per line.
pub fn comparisons_csv(s: &Summary) -> String {
    let mut out = String::from(
        "scenario,a,b,pairs,a_only,b_only,mcnemar_p_exact,mcnemar_p_mid,time_to_goal_diff,time_to_goal_diff_lo,time_to_goal_diff_hi,time_to_goal_pairs,time_to_goal_p,contact_a_only,contact_b_only,contact_p_exact,min_distance_diff,min_distance_diff_lo,min_distance_diff_hi,min_distance_pairs,min_distance_p,personal_space_diff,personal_space_diff_lo,personal_space_diff_hi,personal_space_p,at_fault_a_only,at_fault_b_only,at_fault_p_exact,started_contact_a_only,started_contact_b_only,started_contact_p_exact\n",
    );
    for c in &s.comparisons {
        let (m, t) = (&c.success, &c.time_to_goal);
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            csv_field(&c.scenario),
            csv_field(&c.a),
            csv_field(&c.b),
            m.pairs,
            m.a_only,
            m.b_only,
            cell(m.p_exact),
            cell(m.p_mid),
            cell(t.mean),
            cell(t.lo),
            cell(t.hi),
            t.n,
            cell(t.p),
            c.contact.a_only,
            c.contact.b_only,
            cell(c.contact.p_exact),
            cell(c.min_distance.mean),
            cell(c.min_distance.lo),
            cell(c.min_distance.hi),
            c.min_distance.n,
            cell(c.min_distance.p),
            cell(c.personal_space.mean),
            cell(c.personal_space.lo),
            cell(c.personal_space.hi),
            cell(c.personal_space.p),
            c.at_fault.a_only,
            c.at_fault.b_only,
            cell(c.at_fault.p_exact),
            c.started_contact.a_only,
            c.started_contact.b_only,
            cell(c.started_contact.p_exact)
        );
    }
    out
}

/// Writes `summary.json`, `summary.csv`, `comparisons.csv` and `plots/metrics.svg` into `dir`.
pub fn write(dir: &Path, s: &Summary) -> Result<()> {
    let w = |name: &str, text: &str| {
        let path = dir.join(name);
        sds_run::store::write_atomic(&path, text.as_bytes()).with_context(|| format!("writing {}", path.display()))
    };
    w("summary.json", &(serde_json::to_string_pretty(s)? + "\n"))?;
    w("summary.csv", &csv(s))?;
    w("comparisons.csv", &comparisons_csv(s))?;
    std::fs::create_dir_all(dir.join("plots")).with_context(|| format!("creating {}/plots", dir.display()))?;
    w("plots/metrics.svg", &super::plot::bar_chart(s)?)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tournament::results::{Contacts, LINE_FORMAT, VERSION};
    use sds_core::goal::GoalKind;

    fn plan() -> Tournament {
        let entrants: Vec<serde_json::Value> = ["a", "b"]
            .map(|l| {
                serde_json::json!({ "label": l, "kind": "k", "params": [], "assets": [],
                    "budgets": { "init_fuel": null, "act_fuel": null, "memory_mib": null } })
            })
            .into();
        serde_json::from_value(serde_json::json!({
            "name": "t", "description": "", "seed": 7, "bootstrap": 200, "plot_episodes": [],
            "replays": "none",
            "entrants": entrants,
            "scenarios": [{ "label": "s", "scenario": "s.toml", "room": "", "slots": ["robot"],
                            "mode": "solo", "episodes": 4 }]
        }))
        .unwrap()
    }

    /// A run whose contacts split as (at fault, other, standing, at spawn).
    fn run(entrant: &str, (at_fault, other_closed_in, standing, at_spawn): (u32, u32, u32, u32)) -> EntrantResult {
        EntrantResult {
            entrant: entrant.into(),
            kind: "k".into(),
            slot: "robot".into(),
            goal: GoalKind::GreenGem,
            outcome: Outcome::Success,
            time_to_goal: Some(5.0),
            time: 5.0,
            path_length: 400.0,
            collisions: Contacts { wall: 0, agent: 0, ghost: at_fault + other_closed_in + standing + at_spawn },
            min_distance: Some(18.0),
            personal_space_time: 0.0,
            social: Some(SocialMetrics {
                at_fault,
                other_closed_in,
                standing,
                at_spawn,
                min_ttc: None,
                personal_space_compliance: 1.0,
                path_irregularity: 0.0,
                mean_jerk: None,
            }),
            fuel: None,
            fault: None,
            replay: None,
        }
    }

    #[test]
    fn a_contact_present_at_spawn_touches_but_begins_no_contact() {
        let plan = plan();
        let splits = [
            ((0, 0, 0, 1), (0, 0, 0, 0)),
            ((0, 0, 1, 1), (0, 0, 0, 1)),
            ((0, 1, 0, 0), (0, 0, 0, 0)),
            ((0, 0, 0, 0), (1, 0, 0, 0)),
        ];
        let lines: Vec<EpisodeLine> = schedule(&plan)
            .into_iter()
            .filter(|u| u.index < 4)
            .map(|u| {
                let (a, b) = splits[u.index as usize];
                let (label, split) = if u.placement[0].0 == 0 { ("a", a) } else { ("b", b) };
                EpisodeLine {
                    format: LINE_FORMAT.into(),
                    version: VERSION,
                    id: u.id,
                    scenario: "s".into(),
                    episode: u.index,
                    seed: u.seed,
                    ghost_room: None,
                    ghosts: 0,
                    ticks: 300,
                    spawn_error: None,
                    entrants: vec![run(label, split)],
                }
            })
            .collect();
        let s = summarize(&plan, &lines).unwrap();
        let row = |l: &str| s.leaderboard.iter().find(|r| r.entrant == l).unwrap();
        assert_eq!((row("a").collision_rate.mean, row("a").started_contact_rate.mean), (0.75, 0.5));
        assert_eq!((row("b").collision_rate.mean, row("b").started_contact_rate.mean), (0.5, 0.25));
        assert_eq!((row("a").at_spawn_contacts.mean, row("b").at_spawn_contacts.mean), (0.5, 0.25));
        let c = &s.comparisons[0];
        assert_eq!((c.contact.a_only, c.contact.b_only), (2, 1));
        assert_eq!((c.started_contact.a_only, c.started_contact.b_only), (2, 1));
        assert!(csv(&s).lines().next().unwrap().ends_with("started_contact_rate_n,at_spawn_contacts,at_spawn_contacts_lo,at_spawn_contacts_hi,at_spawn_contacts_n,success_wilson_lo,success_wilson_hi"));
        assert!(comparisons_csv(&s).lines().nth(1).unwrap().ends_with(",2,1,1"), "{}", comparisons_csv(&s));
        let t = table(&s);
        assert!(t.contains("contact began only a / only b"), "{t}");
    }
}
