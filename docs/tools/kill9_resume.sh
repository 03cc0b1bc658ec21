#!/usr/bin/env bash
# Crash safety of `sds tournament` (issue 19): kill -9 a run at several points (the first kill on
# a fresh run, the others during --resume), finish it with --resume, and compare every output
# with an uninterrupted run. Usage: docs/tools/kill9_resume.sh DATA_DIR, where DATA_DIR holds the
# rooms val-1 and val-2 (docs/RESULTS.md says how to fill them); SDS overrides the binary.
set -u
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
SDS="${SDS:-$ROOT/target/release/sds}"
DATA="${1:?usage: kill9_resume.sh DATA_DIR}"
W="$(mktemp -d)"
T="$W/t.toml"
cat > "$T" <<TOML
name = "k9"
description = "kill -9 check"
seed = 7
episodes = 12
bootstrap = 500
plot_episodes = [0, 3]
replays = "entrants"
[[entrants]]
kind = "social"
[[entrants]]
kind = "rrt-mpc"
params = { preset = "social" }
[[scenarios]]
scenario = "$ROOT/scenarios/predictor_crossing.toml"
label = "val-1"
slots = ["robot"]
room = "val-1"
[[scenarios]]
scenario = "$ROOT/scenarios/predictor_crossing.toml"
label = "val-2"
slots = ["robot"]
room = "val-2"
TOML
# `exec`, so that `$!` below is the tournament itself and not a subshell around it.
run() { exec "$SDS" --data-dir "$DATA" tournament "$T" --jobs 2 --quiet "$@"; }
(run --out "$W/full") > /dev/null 2>&1 || { echo "the uninterrupted run failed"; exit 1; }
kills=0
resume=""
for delay in 0.7 2.3 4.1 1.3 6.5 3.2; do
  (run --out "$W/cut" $resume) > "$W/log" 2>&1 &
  pid=$!
  sleep "$delay"
  if kill -9 "$pid" 2>/dev/null; then
    kills=$((kills + 1))
    echo "killed after ${delay}s with $(wc -l < "$W/cut/results.jsonl" 2>/dev/null || echo 0) results lines"
  fi
  wait "$pid" 2>/dev/null
  resume="--resume"
done
(run --out "$W/cut" --resume) > "$W/log" 2>&1 || { echo "the final resume failed:"; cat "$W/log"; exit 1; }
echo "kills: $kills"
status=0
for f in summary.json summary.csv comparisons.csv; do
  if cmp -s "$W/full/$f" "$W/cut/$f"; then echo "$f identical"; else echo "$f DIFFERS"; status=1; fi
done
if diff <(sort "$W/full/results.jsonl") <(sort "$W/cut/results.jsonl") > /dev/null; then echo "results.jsonl identical (as a set of lines)"; else echo "results.jsonl DIFFERS"; status=1; fi
for d in plots replays; do
  if diff -r "$W/full/$d" "$W/cut/$d" > /dev/null; then echo "$d identical"; else echo "$d DIFFER"; status=1; fi
done
if [ $status = 0 ]; then rm -rf "$W"; else echo "outputs kept in $W"; fi
exit $status
