#!/usr/bin/env bash
# Reruns a sample of the commands behind docs/RESULTS.md and writes what they print and save into
# OUT, one file per figure, so two builds can be compared byte for byte:
#   docs/tools/figures.sh SDS_BINARY OUT_DIR
# `tui/tests/it/figures.rs` runs it with the binary under test and compares OUT with
# tests/data/figures/, which this script wrote with the binary before the crate split (issue 17).
# Only agents whose code the split did not touch are sampled (greedy, social, the shipped DQN,
# constant velocity on ETH/UCY); every command is seeded and runs in about a minute in all.
set -euo pipefail
sds=$(realpath "$1")
out=$(mkdir -p "$2" && realpath "$2")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$(dirname "$0")/../.."
d="$work/data"

# Fig. 3 setting (RESULTS.md "Fig. 3"): a room of 10 social players, then greedy among them.
"$sds" --data-dir "$d" rooms generate --room paper_fig3 --scenario paper_fig3 --players 10 > "$out/fig3-room.txt"
"$sds" --data-dir "$d" rooms list > "$out/rooms-list.txt"
"$sds" --data-dir "$d" run paper_fig3 --episodes 20 --seed 1 --agent robot=greedy --json "$out/fig3-greedy.json" \
  > "$out/fig3-greedy.txt"

# The DQN (RESULTS.md "At walking speed"): the shipped weights in the room it was trained among.
"$sds" --data-dir "$d" rooms generate --scenario paper_fig5 --room paper_fig5 --players 8 --seed 0 --clear-of-start \
  > "$out/fig5-room.txt"
"$sds" --data-dir "$d" run paper_fig5 --episodes 3 --seed 0 --json "$out/fig5-dqn.json" > "$out/fig5-dqn.txt"

# A tournament of the scripted agents, summary and CSVs (RESULTS.md's tables come from these files).
"$sds" --data-dir "$d" tournament scenarios/tournaments/bench.toml --jobs 2 --quiet --out "$work/bench" \
  > "$out/bench-table.txt"
cp "$work/bench/summary.json" "$out/bench-summary.json"
cp "$work/bench/summary.csv" "$out/bench-summary.csv"

# The ETH/UCY benchmark with constant velocity (RESULTS.md "Real people").
"$sds" eval ethucy --cv-only --out "$work/ethucy" > /dev/null
cp "$work/ethucy/results.md" "$out/ethucy-cv.md"

# Paths differ between runs; everything else must not.
sed -i "s#$work#WORK#g" "$out"/*
