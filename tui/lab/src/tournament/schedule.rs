//! The episode list: which entrants play which seed in which slots, and how shards split it.
//!
//! An episode's seed derives from (master seed, scenario label, entrant slots, episode index) and
//! never from the entrant, so every entrant meets the same spawns, goals and background seeds:
//! comparisons are paired. Hashing labels rather than positions keeps a scenario's seeds stable
//! when other scenarios are added to the file.

use std::str::FromStr;

use sds_core::rng::{derive_seed, hash_str};
use sds_core::scenario::Scenario;

use sds_run::catalog::Loaded;

use super::config::{Mode, Prepared, ScenarioEntry, Tournament, slug};

/// One unit of work: one episode, played by one entrant (solo) or by all of them (shared).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unit {
    /// Index into `Tournament::scenarios`.
    pub scenario: usize,
    /// Episode index within the scenario.
    pub index: u64,
    /// Episode seed.
    pub seed: u64,
    /// (entrant index, position in the entry's `slots`) for each entrant in the episode.
    pub placement: Vec<(usize, usize)>,
    /// Stable id, unique in the tournament: `scenario/entrant/index` or `scenario/*/index`.
    pub id: String,
}

/// The seed of episode `index` of a scenario entry.
pub fn episode_seed(master: u64, entry: &ScenarioEntry, index: u64) -> u64 {
    derive_seed(master, &[hash_str(&entry.label), hash_str(&entry.slots.join("\u{1f}")), index])
}

/// Every episode of the tournament, in a fixed order: episode index outermost, so a partial run
/// covers all scenarios and entrants evenly.
pub fn schedule(plan: &Tournament) -> Vec<Unit> {
    let most = plan.scenarios.iter().map(|s| s.episodes).max().unwrap_or(0);
    let mut out = Vec::new();
    for index in 0..most {
        for (si, entry) in plan.scenarios.iter().enumerate() {
            if index >= entry.episodes {
                continue;
            }
            let seed = episode_seed(plan.seed, entry, index);
            match entry.mode {
                Mode::Solo => {
                    for (ei, e) in plan.entrants.iter().enumerate() {
                        let id = format!("{}/{}/{index}", entry.label, e.label);
                        out.push(Unit { scenario: si, index, seed, placement: vec![(ei, 0)], id });
                    }
                }
                Mode::Shared => {
                    // Rotation: entrant e takes slot (e + index) mod n, so over n episodes each
                    // entrant starts once from every slot.
                    let n = entry.slots.len();
                    let placement =
                        (0..plan.entrants.len()).map(|e| (e, (e + (index % n as u64) as usize) % n)).collect();
                    out.push(Unit { scenario: si, index, seed, placement, id: format!("{}/*/{index}", entry.label) });
                }
            }
        }
    }
    out
}

/// File-name-safe form of a unit id.
pub fn unit_slug(plan: &Tournament, unit: &Unit) -> String {
    let entry = &plan.scenarios[unit.scenario];
    let who = match entry.mode {
        Mode::Solo => slug(&plan.entrants[unit.placement[0].0].label),
        Mode::Shared => "shared".to_string(),
    };
    format!("{}.{who}.{:06}", slug(&entry.label), unit.index)
}

/// The scenario of a unit: the base scenario with each entrant in its slot, the rest as background.
pub fn scenario_for(prep: &Prepared, base: &Loaded, unit: &Unit) -> Scenario {
    let plan = &prep.plan;
    let entry = &plan.scenarios[unit.scenario];
    let mut s = base.scenario.clone();
    // One agent factory serves every scenario, so background `.wasm` kinds, relative to their
    // scenario file, are made relative to the working directory here.
    if let Some(dir) = &base.base {
        for spec in &mut s.agents {
            if spec.kind.ends_with(".wasm") || spec.kind.contains('/') {
                spec.kind = dir.join(&spec.kind).display().to_string();
            }
        }
    }
    for &(ei, pos) in &unit.placement {
        let e = &plan.entrants[ei];
        let name = &entry.slots[pos];
        // Slots were checked against the scenario when the file was parsed.
        if let Some(spec) = s.agents.iter_mut().find(|a| a.name == *name) {
            spec.kind = prep.resolved_kind(e);
            spec.params = e.params.clone();
            spec.assets = prep.resolved_assets(e);
            spec.human = false;
            let b = e.budgets;
            spec.limits.init_fuel = b.init_fuel.or(spec.limits.init_fuel);
            spec.limits.act_fuel = b.act_fuel.or(spec.limits.act_fuel);
            spec.limits.memory_mib = b.memory_mib.or(spec.limits.memory_mib);
        }
    }
    s
}

/// A slice of the schedule: shard `index` of `count` (0-based, as Slurm array and Kubernetes
/// indexed-job indices are).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    /// This shard, `0..count`.
    pub index: u64,
    /// Number of shards.
    pub count: u64,
}

impl Shard {
    /// The whole tournament.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// True when the unit at position `k` of the schedule belongs to this shard.
    pub fn owns(&self, k: usize) -> bool {
        k as u64 % self.count == self.index
    }
}

/// Why `--shard` did not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("shard `{0}`: expected I/N with 0 <= I < N, e.g. 0/4")]
pub struct ShardError(String);

impl FromStr for Shard {
    type Err = ShardError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || ShardError(s.to_string());
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) = (i.trim().parse::<u64>().map_err(|_| bad())?, n.trim().parse::<u64>().map_err(|_| bad())?);
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn plan(mode: &str) -> Tournament {
        let src = format!(
            "name = \"t\"\nseed = 5\nepisodes = 3\n[[entrants]]\nkind = \"a\"\n[[entrants]]\nkind = \"b\"\n[[scenarios]]\nscenario = \"crowded\"\nmode = \"{mode}\"\n[[scenarios]]\nscenario = \"mixed_rooms\"\nepisodes = 2\n"
        );
        super::super::config::parse(&src, "t.toml", Path::new(".")).unwrap().plan
    }

    #[test]
    fn every_entrant_gets_the_same_seeds() {
        let units = schedule(&plan("solo"));
        assert_eq!(units.len(), 3 * 2 + 2 * 2);
        for u in &units {
            let twin: Vec<&Unit> = units.iter().filter(|v| v.scenario == u.scenario && v.index == u.index).collect();
            assert!(twin.iter().all(|v| v.seed == u.seed));
        }
        let seeds: std::collections::BTreeSet<u64> = units.iter().map(|u| u.seed).collect();
        assert_eq!(seeds.len(), 5, "seeds differ across scenarios and indices");
        assert_eq!(units[0].id, "crowded/a/0");
    }

    #[test]
    fn shared_slots_rotate() {
        let units = schedule(&plan("shared"));
        let crowded: Vec<&Unit> = units.iter().filter(|u| u.scenario == 0).collect();
        let slots: Vec<Vec<(usize, usize)>> = crowded.iter().map(|u| u.placement.clone()).collect();
        assert_eq!(slots, vec![vec![(0, 0), (1, 1)], vec![(0, 1), (1, 0)], vec![(0, 0), (1, 1)]]);
        assert_eq!(crowded[1].id, "crowded/*/1");
    }

    #[test]
    fn shards_partition_the_schedule() {
        let n = schedule(&plan("solo")).len();
        let shards: Vec<Shard> = (0..3).map(|i| format!("{i}/3").parse().unwrap()).collect();
        for k in 0..n {
            assert_eq!(shards.iter().filter(|s| s.owns(k)).count(), 1);
        }
        for bad in ["3/3", "1", "a/2", "0/0"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }
}
