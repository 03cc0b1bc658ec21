#!/usr/bin/env bash
# Tournaments on a real Slurm (issue 18): install Slurm and munge from the distribution's packages
# (Debian/Ubuntu, as root), start a one-node cluster on this machine (munged, slurmctld, slurmd,
# all private to a temporary directory, no systemd, no cgroups, no accounting database), submit a
# small tournament as a job array with the recipe of docs/TOURNAMENTS.md ("Slurm job array"),
# merge the shards in a dependent job, and compare summary.json, summary.csv and comparisons.csv
# byte for byte with a single-machine run of the same file. Then again with one task cancelled
# mid-run (scancel) and one task's sds killed with -9, each resubmitted alone with
# `sbatch --array=K`: the merge must again be byte-identical, and each shard's results.jsonl must
# hold exactly its share of the plan, every episode once.
#
# Usage: docs/tools/slurm_local.sh     (as root; exits non-zero on any difference)
#   SDS=path/to/sds        the binary (default $CARGO_TARGET_DIR/release/sds, the build of the README's
#                          two commands, else target/release/sds; it is hard-linked or copied first,
#                          so a rebuild during the run does not change it)
#   EPISODES=48            episodes per entrant (2 entrants, 1 scenario; 4 shards)
#   KEEP=1                 keep the work directory (it is kept anyway on failure)
# Daemons run at nice 10 (jobs inherit it) and every task uses one CPU, so a busy machine stays usable.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
SDS_SRC="${SDS:-${CARGO_TARGET_DIR:-$ROOT/target}/release/sds}"
EPISODES="${EPISODES:-48}"
N=4
W="$(mktemp -d /tmp/sds-slurm.XXXXXX)"
T0=$EPOCHREALTIME
declare -a TIMES=()
now() { awk -v a="$T0" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.1f", b - a }'; }
say() { echo "[$(now)s] $*"; }
# lap NAME START: record the wall time since START (an $EPOCHREALTIME value)
lap() { TIMES+=("$(awk -v n="$1" -v a="$2" -v b="$EPOCHREALTIME" 'BEGIN { printf "%-44s %7.1f s", n, b - a }')"); }
die() { say "FAIL: $*"; exit 1; }

MUNGE_PID="" CTLD_PID="" SLURMD_PID="" JOBS=""
cleanup() {
  local rc=$?
  set +e
  if [ -n "$CTLD_PID" ]; then
    for j in $JOBS; do scancel "$j" 2>/dev/null; done
    for _ in $(seq 1 60); do [ -z "$(squeue -h 2>/dev/null)" ] && break; sleep 0.5; done
  fi
  for p in $SLURMD_PID $CTLD_PID $MUNGE_PID; do kill -TERM "$p" 2>/dev/null; done
  for p in $SLURMD_PID $CTLD_PID $MUNGE_PID; do
    for _ in $(seq 1 40); do kill -0 "$p" 2>/dev/null || break; sleep 0.25; done
    kill -0 "$p" 2>/dev/null && kill -KILL "$p" 2>/dev/null
    wait "$p" 2>/dev/null
  done
  [ -n "$SLURMD_PID$CTLD_PID$MUNGE_PID" ] && say "daemons stopped"
  echo
  echo "timings (wall):"
  for t in "${TIMES[@]}"; do echo "  $t"; done
  echo "  total                                        $(now) s"
  if [ "$rc" -eq 0 ] && [ -z "${KEEP:-}" ]; then rm -rf "$W"; else echo "work directory kept: $W"; fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

[ "$(id -u)" -eq 0 ] || die "run as root (installs packages and starts daemons)"
[ -x "$SDS_SRC" ] || die "no sds binary at $SDS_SRC (build it, or set SDS)"
for c in jq awk; do command -v "$c" >/dev/null || die "needs $c (apt-get install $c)"; done

# 1. Packages.
t=$EPOCHREALTIME
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null \
   || ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
  say "installing slurm-wlm and munge"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q > "$W/apt.log" 2>&1
  apt-get install -y -q --no-install-recommends slurm-wlm munge >> "$W/apt.log" 2>&1 \
    || { tail -20 "$W/apt.log"; die "apt-get install failed"; }
fi
lap "install (0 when already installed)" "$t"
say "$(slurmctld -V), $(munged -V 2>&1 | head -1)"

# 2. A one-node cluster, every file in $W.
t=$EPOCHREALTIME
mkdir -p "$W"/{bin,etc,munge,munge-run,state,spool,log,sds-data}
# munged wants its key private and its socket's directories searchable by everyone.
chmod 700 "$W/munge"
chmod 755 "$W" "$W/munge-run"
ln "$SDS_SRC" "$W/bin/sds" 2>/dev/null || cp "$SDS_SRC" "$W/bin/sds"
export PATH="$W/bin:$PATH"
mungekey --create --keyfile="$W/munge/munge.key" 2>/dev/null \
  || { dd if=/dev/urandom of="$W/munge/munge.key" bs=1024 count=1 status=none; chmod 600 "$W/munge/munge.key"; }
SOCK="$W/munge-run/munge.sock"
munged --foreground --socket="$SOCK" --key-file="$W/munge/munge.key" --pid-file="$W/munge/munged.pid" \
  --seed-file="$W/munge/munged.seed" --log-file="$W/log/munged.log" > "$W/log/munged.out" 2>&1 &
MUNGE_PID=$!
for _ in $(seq 1 50); do [ -S "$SOCK" ] && break; sleep 0.1; done
munge -n -S "$SOCK" | unmunge -S "$SOCK" > /dev/null \
  || { cat "$W/log/munged.out" "$W/log/munged.log" 2>/dev/null; die "munged does not answer"; }

HOST="$(hostname -s)"
CPUS="$(nproc)"
# slurmd -C prints this machine's topology; keep its sockets/cores/threads but CPUs = nproc.
TOPO="$(slurmd -C | head -1 | tr ' ' '\n' | grep -E '^(SocketsPerBoard|CoresPerSocket|ThreadsPerCore)=' | tr '\n' ' ')"
export SLURM_CONF="$W/etc/slurm.conf"
cat > "$SLURM_CONF" <<CONF
ClusterName=sdslocal
SlurmctldHost=$HOST
SlurmUser=root
SlurmdUser=root
SlurmctldPort=${SLURMCTLD_PORT:-6817}
SlurmdPort=${SLURMD_PORT:-6818}
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$SOCK
StateSaveLocation=$W/state
SlurmdSpoolDir=$W/spool
SlurmctldPidFile=$W/slurmctld.pid
SlurmdPidFile=$W/slurmd.pid
SlurmctldLogFile=$W/log/slurmctld.log
SlurmdLogFile=$W/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
KillWait=5
MailProg=/bin/true
MinJobAge=600
NodeName=$HOST CPUs=$CPUS ${TOPO}State=UNKNOWN
PartitionName=local Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
CONF
slurmctld -D -c > "$W/log/slurmctld.out" 2>&1 &
CTLD_PID=$!
for _ in $(seq 1 60); do scontrol ping 2>/dev/null | grep -q UP && break; sleep 0.5; done
scontrol ping | grep -q UP || { tail -20 "$W/log/slurmctld.log"; die "slurmctld did not come up"; }
# nice 10: the tasks that slurmd starts inherit it.
nice -n 10 slurmd -D > "$W/log/slurmd.out" 2>&1 &
SLURMD_PID=$!
state=""
for _ in $(seq 1 120); do
  state="$(sinfo -h -N -o %t 2>/dev/null | head -1)"
  [ "$state" = idle ] && break
  kill -0 "$SLURMD_PID" 2>/dev/null || { cat "$W/log/slurmd.out"; tail -20 "$W/log/slurmd.log"; die "slurmd exited"; }
  sleep 0.5
done
[ "$state" = idle ] || { tail -20 "$W/log/slurmd.log"; die "node is '$state', not idle"; }
lap "cluster start (munged, slurmctld, slurmd)" "$t"
say "cluster up: $(sinfo -h -N -o '%N %t cpus=%c')"

# 3. The tournament file and the array script (the recipe of docs/TOURNAMENTS.md, with N = 4).
cd "$W"
cat > paper.toml <<TOML
name = "slurm-local"
description = "one-node Slurm check (docs/tools/slurm_local.sh)"
seed = 11
episodes = $EPISODES
bootstrap = 500
plot_episodes = [0, 5]
replays = "none"

[[entrants]]
kind = "greedy"

[[entrants]]
kind = "social"

[[scenarios]]
scenario = "paper_fig3"
room = ""
TOML
cat > paper.sbatch <<SBATCH
#!/bin/bash
#SBATCH --job-name=sds-paper
#SBATCH --array=0-$((N - 1))
#SBATCH --cpus-per-task=1
#SBATCH --time=00:30:00
#SBATCH --requeue
#SBATCH --output=$W/log/%x-%A_%a.out
set -euo pipefail
N=$N
OUT=\$SCRATCH/sds-paper/shard-\$SLURM_ARRAY_TASK_ID
# --resume makes a requeued or restarted task continue where it stopped.
sds --data-dir "\$SCRATCH/sds-data" tournament paper.toml \\
    --shard "\$SLURM_ARRAY_TASK_ID/\$N" --jobs "\$SLURM_CPUS_PER_TASK" --out "\$OUT" --resume --quiet
SBATCH

# submit VAR ARGS...: sbatch ARGS, the job id into VAR (and into JOBS, cancelled on exit)
submit() { local v="$1" j; shift; j="$(sbatch --parsable "$@")" || die "sbatch $* failed"; j="${j%%;*}"; JOBS="$JOBS $j"; printf -v "$v" %s "$j"; }
# wait_gone JOB...: until squeue lists none of them
wait_gone() {
  local j
  for _ in $(seq 1 2400); do
    local left=0
    for j in "$@"; do [ -n "$(squeue -h -j "$j" 2>/dev/null)" ] && left=1; done
    [ "$left" = 0 ] && return 0
    sleep 0.5
  done
  die "jobs $* still queued after 20 minutes"
}
# states JOB: "<task> <state> <exit code>" for every task of an array (or the job)
states() { scontrol -o show job "$1" | sed -E 's/.*ArrayTaskId=([^ ]*).*JobState=([^ ]*).*ExitCode=([^ ]*).*/\1 \2 \3/; t; s/.*JobState=([^ ]*).*ExitCode=([^ ]*).*/- \1 \2/'; }
expect_completed() { # JOB WHAT
  local bad; bad="$(states "$1" | awk '$2 != "COMPLETED"')"
  [ -z "$bad" ] || { states "$1"; die "$2: not every task COMPLETED"; }
}

# 4. The single-machine run of the same file.
t=$EPOCHREALTIME
nice -n 10 sds --data-dir "$W/sds-data" tournament paper.toml --out single --jobs 1 --quiet > log/single.out 2>&1 \
  || { cat log/single.out; die "single-machine run failed"; }
lap "single machine, --jobs 1" "$t"
TOTAL="$(jq '.episodes.expected' single/summary.json)"
[ "$(jq '.episodes.done' single/summary.json)" = "$TOTAL" ] || die "single run incomplete"
say "single run: $TOTAL episodes"

status=0
# check DIR LABEL (DIR holds shard-K and merged): merged == single byte for byte, and every shard holds exactly its share
check() {
  local d="$1" what="$2" k f want got
  for f in summary.json summary.csv comparisons.csv; do
    if cmp -s "single/$f" "$d/merged/$f"; then say "$what: $f byte-identical"; else say "$what: $f DIFFERS"; status=1; fi
  done
  if diff <(sort single/results.jsonl) <(sort "$d/merged/results.jsonl") > /dev/null; then
    say "$what: merged results.jsonl = single results.jsonl (as a set of lines)"
  else say "$what: merged results.jsonl DIFFERS"; status=1; fi
  local ids="$W/ids-${what// /}"
  : > "$ids"
  for k in $(seq 0 $((N - 1))); do
    f="$d/shard-$k/results.jsonl"
    want=$(( (TOTAL - k + N - 1) / N ))            # episodes i < TOTAL with i mod N = k
    got="$(wc -l < "$f")"
    if ! jq -e . "$f" > /dev/null 2>&1; then say "$what: shard $k has a malformed line"; status=1; fi
    if [ "$got" != "$want" ] || [ -n "$(tail -c1 "$f")" ]; then
      say "$what: shard $k has $got lines, plan says $want"; status=1
    else say "$what: shard $k: $got lines = plan"; fi
    jq -r .id "$f" >> "$ids"
  done
  local dup; dup="$(sort "$ids" | uniq -d | wc -l)"
  if [ "$dup" = 0 ] && diff <(sort "$ids") <(jq -r .id single/results.jsonl | sort) > /dev/null; then
    say "$what: $(wc -l < "$ids") episode ids over the shards, none twice, none missing"
  else say "$what: ids differ from the single run ($dup duplicated)"; status=1; fi
  [ "$(jq '.episodes.done' "$d/merged/summary.json")" = "$TOTAL" ] || { say "$what: merged summary not complete"; status=1; }
}

# 5. Round 1: the array, and the merge as a job that depends on it (the recipe's two sbatch calls).
t=$EPOCHREALTIME
export SCRATCH="$W/r1"; mkdir -p "$SCRATCH/sds-data"
submit J1 paper.sbatch
submit M1 --dependency=afterok:"$J1" --output="$W/log/merge1.out" --wrap \
  'sds tournament merge $SCRATCH/sds-paper/shard-* --out $SCRATCH/sds-paper/merged'
say "round 1: array job $J1 (tasks 0-$((N - 1))), merge job $M1 after it"
wait_gone "$J1" "$M1"
lap "round 1: array of $N + dependent merge" "$t"
expect_completed "$J1" "round 1 array"
expect_completed "$M1" "round 1 merge"
check "$SCRATCH/sds-paper" "round 1"

# 6. Round 2: kill -9 the sds of task 1 and scancel task 2, each after its first results, then
# resubmit each index alone; the merge waits on the resubmissions.
t=$EPOCHREALTIME
export SCRATCH="$W/r2"; mkdir -p "$SCRATCH/sds-data"
submit J2 paper.sbatch
submit M2 --dependency=afterok:"$J2" --output="$W/log/merge2-never.out" --wrap \
  'sds tournament merge $SCRATCH/sds-paper/shard-* --out $SCRATCH/sds-paper/merged'
say "round 2: array job $J2, merge job $M2 after it"
# lines_of K: complete lines in shard K so far
lines_of() { wc -l 2>/dev/null < "$SCRATCH/sds-paper/shard-$1/results.jsonl" || echo 0; }
kill_when_started() { # K HOW
  local k="$1" how="$2" want=$(( (TOTAL - $1 + N - 1) / N )) pid=""
  for _ in $(seq 1 6000); do [ "$(lines_of "$k")" -ge 2 ] && break; sleep 0.05; done
  if [ "$how" = kill9 ]; then
    pid="$(pgrep -f -- "tournament paper.toml --shard $k/$N .*--out $SCRATCH/sds-paper/shard-$k " || true)"
    [ -n "$pid" ] || die "no sds process for task $k to kill"
    kill -9 $pid
    say "round 2: kill -9 sds (pid $pid) of task ${J2}_$k at $(lines_of "$k")/$want lines"
  else
    scancel "${J2}_$k"
    say "round 2: scancel ${J2}_$k at $(lines_of "$k")/$want lines"
  fi
}
kill_when_started 1 kill9
kill_when_started 2 scancel
wait_gone "$J2"
states "$J2" | sed 's/^/    task /'
for k in 1 2; do
  want=$(( (TOTAL - k + N - 1) / N ))
  got="$(lines_of "$k")"
  [ "$got" -lt "$want" ] || die "task $k finished ($got lines) before it was killed; raise EPISODES"
  say "round 2: shard $k stopped with $got of $want lines$( [ -n "$(tail -c1 "$SCRATCH/sds-paper/shard-$k/results.jsonl")" ] && echo ' and a partial last line')"
done
# afterok on an array whose task failed is never satisfied: the merge job would wait forever.
for _ in $(seq 1 40); do
  reason="$(scontrol -o show job "$M2" 2>/dev/null | grep -o 'Reason=[^ ]*' || true)"
  [ "$reason" = Reason=DependencyNeverSatisfied ] && break
  sleep 0.5
done
say "round 2: merge job $M2 after the failed array: ${reason:-gone}"
scancel "$M2" 2>/dev/null || true
submit R1 --array=1 paper.sbatch
submit R2 --array=2 paper.sbatch
submit M3 --dependency=afterok:"$R1":"$R2" --output="$W/log/merge2.out" --wrap \
  'sds tournament merge $SCRATCH/sds-paper/shard-* --out $SCRATCH/sds-paper/merged'
say "round 2: resubmitted --array=1 as $R1 and --array=2 as $R2, merge job $M3 after them"
wait_gone "$R1" "$R2" "$M3"
lap "round 2: array, 2 kills, 2 resubmits, merge" "$t"
expect_completed "$R1" "round 2 resubmission of task 1"
expect_completed "$R2" "round 2 resubmission of task 2"
expect_completed "$M3" "round 2 merge"
check "$SCRATCH/sds-paper" "round 2"

if [ "$status" = 0 ]; then say "OK: both merges byte-identical to the single run"; else say "FAIL: see above"; fi
exit "$status"
