#!/usr/bin/env bash
# The cluster path on a real Slurm: installs Debian's slurm-wlm and munge, starts a single-node cluster on this
# machine (munged, slurmctld, slurmd; everything under a temporary directory), and runs a small sharded Monte Carlo
# through scripts/r2r-sim-array.sbatch:
#   - shards 0, 2, 3 of 4 as one array job, shard 1 as another, which holds after its first chunks;
#   - the merge as a job that depends on both (afterok);
#   - `r2r-sim merge` refuses the set while shard 1 is incomplete (exit 5, naming it);
#   - shard 1 gets SIGTERM (scancel --signal=TERM --full), requeues itself and completes with --resume;
#   - the merge job then runs, and its outputs equal those of a single-process run byte for byte;
#   - a tiny robustness sweep (r2r-sim robustness) in 2 shards and its merge job: the same bytes as a single run.
# Every wait is for an event (a line in a log, a number of record files, a job state); the time limits only stop
# a hung cluster. Every daemon is stopped by its PID on exit, on failure too.
#
# Needs root and a built tree (R2R_SIM, default build/bin/r2r-sim). Where the machine cannot run a cluster (not
# root, no package archive), it says why and skips with exit 0; anything else that goes wrong is a failure.
# R2R_SLURM_KEEP=1 keeps the temporary directory (logs, outputs).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
r2r_sim="${R2R_SIM:-$root/build/bin/r2r-sim}"
start=$SECONDS

say() { echo "slurm-test: $*"; }
skip() {
  say "SKIPPED, not tested: $*"
  exit 0
}
fail() {
  say "FAILED: $*" >&2
  exit 1
}
step() { say "[$((SECONDS - start)) s] $*"; }

# --- what the machine must offer ---------------------------------------------------------------------------------
[ "$(id -u)" -eq 0 ] || skip "not root: slurmd must run as root to start jobs (SlurmdUser=root), and the packages must be installed"
[ -x "$r2r_sim" ] || fail "$r2r_sim is not built (build the tree first: scripts/test.sh)"

packages=(slurm-wlm munge)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  step "installing ${missing[*]}"
  # The packages' scripts would start the system's own munged/slurmd services: this test runs its own.
  made_policy=0
  if [ ! -e /usr/sbin/policy-rc.d ]; then
    printf '#!/bin/sh\nexit 101\n' >/usr/sbin/policy-rc.d && chmod +x /usr/sbin/policy-rc.d && made_policy=1
  fi
  installed=1
  apt_log=$(mktemp)
  { apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"; } \
    >"$apt_log" 2>&1 || installed=0
  [ "$made_policy" -eq 1 ] && rm -f /usr/sbin/policy-rc.d
  if [ "$installed" -eq 0 ]; then
    tail -5 "$apt_log"
    rm -f "$apt_log"
    skip "apt-get cannot install ${missing[*]} (log above)"
  fi
  rm -f "$apt_log"
fi
node_line=$(slurmd -C 2>&1 | head -1) || skip "slurmd -C cannot read this machine's hardware: $node_line"
case "$node_line" in NodeName=*) ;; *) skip "slurmd -C cannot read this machine's hardware: $node_line" ;; esac
node=${node_line#NodeName=}
node=${node%% *}
step "slurm $(slurmd -V | cut -d' ' -f2), munge $(munged --version 2>&1 | cut -d' ' -f1 | cut -d- -f2); this node: ${node_line#NodeName=}"

# --- the cluster -------------------------------------------------------------------------------------------------
T=$(mktemp -d /tmp/r2r-slurm-test.XXXXXX)
chmod 755 "$T"  # munged wants its socket's directories searchable by everyone
mkdir -p "$T/munge" "$T/run" "$T/state" "$T/spool" "$T/log" "$T/jobs" "$T/mc"
chmod 700 "$T/munge"
chmod 755 "$T/run"
conf=$T/slurm.conf
pids=()

# Whether process $1 runs (an exited child of this shell stays a zombie until it is waited for).
running() {
  local state
  state=$(awk '{ print $3 }' "/proc/$1/stat" 2>/dev/null) || return 1
  [ -n "$state" ] && [ "$state" != Z ]
}

teardown() {
  local rc=$?
  trap - EXIT INT TERM
  set +e
  if [ -n "${SLURM_CONF:-}" ] && [ ${#pids[@]} -gt 0 ]; then
    local jobs
    jobs=$(squeue -h -o %A 2>/dev/null | sort -u)
    if [ -n "$jobs" ]; then
      say "teardown: cancelling jobs $(echo $jobs)"
      # shellcheck disable=SC2086
      scancel $jobs
      for _ in $(seq 1 150); do [ -z "$(squeue -h -o %A 2>/dev/null)" ] && break; sleep 0.2; done
    fi
  fi
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do kill -TERM "${pids[i]}" 2>/dev/null; done
  for pid in "${pids[@]}"; do
    for _ in $(seq 1 100); do running "$pid" || break; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null
    wait "$pid" 2>/dev/null
  done
  # Whatever is left of this cluster (a job step's slurmstepd, a task) carries this cluster's SLURM_CONF, which
  # this shell's own environment (as /proc shows it) and the commands below do not.
  unset SLURM_CONF
  local entry pid vars var
  for entry in /proc/[0-9]*; do
    pid=${entry#/proc/}
    [ "$pid" = $$ ] && continue
    mapfile -d '' vars 2>/dev/null <"$entry/environ" || continue  # builtins only: no process per entry
    for var in "${vars[@]}"; do
      [ "$var" = "SLURM_CONF=$conf" ] || continue
      say "teardown: stopping leftover process $pid ($(cat "$entry/comm" 2>/dev/null))"
      kill -KILL "$pid" 2>/dev/null
      break
    done
  done
  if [ "$rc" -ne 0 ]; then
    for f in "$T"/log/*.log "$T"/jobs/*.out; do
      [ -f "$f" ] && { echo "--- $f (last lines)"; tail -15 "$f"; }
    done
  fi
  if [ "${R2R_SLURM_KEEP:-0}" = 1 ]; then say "kept $T"; else rm -rf "$T"; fi
  say "stopped; $((SECONDS - start)) s in all"
  exit "$rc"
}
trap teardown EXIT
trap 'exit 130' INT TERM

# Two free TCP ports for slurmctld and slurmd.
free_port() {
  local p
  for p in "$@"; do
    if [ -z "$(ss -Hltn "( sport = :$p )" 2>/dev/null)" ]; then echo "$p"; return 0; fi
  done
  return 1
}
ctld_port=$(free_port 6817 16817 26817 36817) || fail "none of the ports 6817 16817 26817 36817 is free"
slurmd_port=$(free_port 6818 16818 26818 36818) || fail "none of the ports 6818 16818 26818 36818 is free"

mungekey --create --keyfile="$T/munge/munge.key"
cat >"$conf" <<EOF
# A single-node test cluster (scripts/slurm-test.sh): no cgroups (proctrack/linuxproc, task/none), root runs
# everything, all state under $T.
ClusterName=r2rtest
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
# cred_expire is also how long a requeued job waits before it may start again (default 120 s).
AuthInfo=socket=$T/run/munge.socket,cred_expire=5
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/run/slurmctld.pid
SlurmdPidFile=$T/run/slurmd.pid
SlurmctldLogFile=$T/log/slurmctld.log
SlurmdLogFile=$T/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
DefMemPerCPU=1000
SchedulerType=sched/backfill
# Look at pending jobs every 2 s rather than 30 s (backfill) and 60 s (main loop): a requeued task starts soon.
SchedulerParameters=bf_interval=1,sched_interval=2
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
ReturnToService=2
MinJobAge=600
$node_line NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$conf

munged -F --key-file="$T/munge/munge.key" --socket="$T/run/munge.socket" --pid-file="$T/run/munged.pid" \
  --log-file="$T/log/munged.log" --seed-file="$T/munge/munged.seed" >"$T/log/munged.out" 2>&1 &
pids+=($!)
for _ in $(seq 1 100); do [ -S "$T/run/munge.socket" ] && break; sleep 0.1; done
munge -S "$T/run/munge.socket" -n | unmunge -S "$T/run/munge.socket" >/dev/null ||
  fail "munged does not answer (log: $(tail -2 "$T/log/munged.log"))"
slurmctld -D -f "$conf" >"$T/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$conf" -N "$node" >"$T/log/slurmd.out" 2>&1 &
pids+=($!)

# Polls `$@` every 0.2 s until it succeeds; `limit` seconds only guard against a hung cluster.
wait_for() {
  local what=$1 limit=$2 t0=$SECONDS
  shift 2
  until "$@"; do
    ((SECONDS - t0 < limit)) || fail "gave up after $limit s waiting for $what"
    for pid in "${pids[@]}"; do running "$pid" || fail "a daemon (pid $pid) died waiting for $what"; done
    sleep 0.2
  done
}
node_idle() { [ "$(sinfo -h -n "$node" -o %t 2>/dev/null)" = idle ]; }
wait_for "node $node to be idle" 60 node_idle
step "cluster up: slurmctld pid ${pids[1]} on port $ctld_port, slurmd pid ${pids[2]} on port $slurmd_port, munged pid ${pids[0]}"
sinfo -N -o "%N %c %m %t %P"

# --- the run -----------------------------------------------------------------------------------------------------
# 4 shards x 10 devices x 50 operations, both strategies; chunks of 8 devices (2 of each shard), so shard 1's first
# chunk of both strategies is its first 4 work units.
cfg=$T/mc.yaml
{
  cat configs/nominal.yaml
  printf '\nmontecarlo:\n  devices: 40\n  operations: 50\n  seed: 1\n  chunk_devices: 8\n'
} >"$cfg"
"$r2r_sim" montecarlo --config "$cfg" --out "$T/single" >"$T/log/single.out" 2>&1 ||
  fail "the single-process run failed: $(cat "$T/log/single.out")"
step "single-process run: $(grep -m1 'units run' "$T/log/single.out")"

# Field $2 of job $1 (scontrol's one line per job or array task; for an array, every task's value).
job_field() { scontrol -o show job "$1" 2>/dev/null | tr ' ' '\n' | sed -n "s/^$2=//p"; }
# Whether every task of job $1 completed; a task that ended otherwise fails the test at once.
all_completed() {
  local states
  states=$(job_field "$1" JobState)
  if echo "$states" | grep -qxE 'FAILED|CANCELLED|TIMEOUT|NODE_FAIL|OUT_OF_MEMORY|BOOT_FAIL|DEADLINE'; then
    fail "job $1 ended $(echo $states): $(tail -5 "$T"/jobs/*"$1"*.out)"
  fi
  [ -n "$states" ] && ! echo "$states" | grep -qvx COMPLETED
}

export R2R_SIM=$r2r_sim R2R_SHARDS=4
submit=(sbatch --parsable --chdir="$T/jobs" --output="$T/jobs/%x-%A_%a.out" --cpus-per-task=1 --mem-per-cpu=500M)
array=$("${submit[@]}" --array=0,2,3 scripts/r2r-sim-array.sbatch montecarlo "$cfg" "$T/mc")
held=$("${submit[@]}" --array=1 scripts/r2r-sim-array.sbatch montecarlo "$cfg" "$T/mc" --hold-after-devices 4)
dirs=("$T/mc/shard-0" "$T/mc/shard-1" "$T/mc/shard-2" "$T/mc/shard-3")
merge=$(sbatch --parsable --chdir="$T/jobs" --output="$T/jobs/merge-%j.out" --cpus-per-task=1 --mem=2G \
  --job-name=r2r-merge --dependency="afterok:$array:$held" --wrap "$r2r_sim merge --out $T/mc/results ${dirs[*]}")
step "submitted: shards 0,2,3 as array job $array, shard 1 as job ${held}_1, merge as job $merge (afterok:$array:$held)"

held_log="$T/jobs/r2r-sim-${held}_1.out"
chunks() { find "$T/mc/shard-1/records" -name 'chunk-*.rec' 2>/dev/null | wc -l; }
holding() { grep -q "holding after 4 work units" "$held_log" 2>/dev/null && [ "$(chunks)" -eq 2 ]; }
wait_for "shard 1 to hold after its first chunk" 120 holding
step "shard 1 holds mid-run with $(chunks) chunk files (its first chunk of each strategy)"
wait_for "shards 0, 2, 3 to complete" 300 all_completed "$array"
step "shards 0, 2, 3 completed; the merge job is $(job_field "$merge" JobState) ($(job_field "$merge" Reason))"
[ "$(job_field "$merge" JobState)" = PENDING ] || fail "the merge job did not wait for shard 1"

rc=0
"$r2r_sim" merge --out "$T/mc/early" "${dirs[@]}" >"$T/log/early-merge.out" 2>&1 || rc=$?
[ "$rc" -eq 5 ] || fail "merge of the incomplete set exited $rc, expected 5: $(cat "$T/log/early-merge.out")"
grep -q "shard 1/4): not complete; 2 of 10 devices of 'r2r_im', 2 of 10 devices of 'r2r_dm' recorded" \
  "$T/log/early-merge.out" || fail "merge of the incomplete set does not name shard 1: $(cat "$T/log/early-merge.out")"
[ ! -e "$T/mc/early/report.md" ] || fail "merge of the incomplete set wrote a report"
step "r2r-sim merge refuses the incomplete set (exit 5):"
sed 's/^/    /' "$T/log/early-merge.out"

scancel --signal=TERM --full "${held}_1"
step "sent SIGTERM to job ${held}_1 (scancel --signal=TERM --full)"
requeued() { [ "$(job_field "${held}_1" Restarts)" = 1 ]; }
wait_for "shard 1 to requeue itself" 60 requeued
step "shard 1 requeued itself: $(job_field "${held}_1" JobState) ($(job_field "${held}_1" Reason)), restarts 1"
wait_for "shard 1 to complete after its requeue" 300 all_completed "${held}_1"
grep -q "run 2): complete" "$held_log" || fail "shard 1 did not complete in its second run"
step "shard 1 completed in its second run: $(grep 'units run' "$held_log" | tail -1)"
merge_done() { [ "$(job_field "$merge" JobState)" != PENDING ] && [ "$(job_field "$merge" JobState)" != RUNNING ]; }
wait_for "the merge job to end" 300 merge_done
[ "$(job_field "$merge" JobState)" = COMPLETED ] && [ "$(job_field "$merge" ExitCode)" = 0:0 ] ||
  fail "the merge job ended $(job_field "$merge" JobState), exit $(job_field "$merge" ExitCode): $(cat "$T/jobs/merge-$merge.out")"
step "the merge job completed: $(grep '^merge:' "$T/jobs/merge-$merge.out")"

# --- the result --------------------------------------------------------------------------------------------------
diff -r -x records -x manifest.json "$T/single" "$T/mc/results" >"$T/log/diff.out" ||
  fail "the merged outputs differ from the single-process run: $(head -20 "$T/log/diff.out")"
compared=$(cd "$T/mc/results" && find . -type f | sort)
[ "$(echo "$compared" | wc -l)" -ge 8 ] || fail "too few merged outputs: $compared"
step "merged outputs identical to the single-process run, byte for byte: $(echo $compared)"

# --- the robustness sweep as an array ------------------------------------------------------------------------------
# A tiny sweep (the baseline and one effect x two strategies, 6 devices x 20 operations, chunks of 2 devices) in 2
# shards through the same array script, the merge as a job afterok; its outputs must equal a single run's.
rcfg=$T/robustness.yaml
cat >"$rcfg" <<'EOF'
mapping: stops
robustness:
  devices: 6
  operations: 20
  seed: 1
  chunk_devices: 2
  effects:
    - {name: eddy, key: plant.effects.eddy.epsilon, values: [0.05]}
  strategies:
    - {label: nelder_mead, strategy: {id: nelder_mead}}
    - {label: r2r_dm, strategy: {id: r2r_dm}}
  comparisons:
    - {im: nelder_mead, dm: r2r_dm}
EOF
"$r2r_sim" robustness --config "$rcfg" --out "$T/rob-single" >"$T/log/rob-single.out" 2>&1 ||
  fail "the single-process robustness run failed: $(cat "$T/log/rob-single.out")"
step "single-process robustness run: $(grep -m1 '^robustness: 4 cells' "$T/log/rob-single.out")"
rob_array=$(R2R_SHARDS=2 "${submit[@]}" --array=0-1 scripts/r2r-sim-array.sbatch robustness "$rcfg" "$T/rob")
rob_merge=$(sbatch --parsable --chdir="$T/jobs" --output="$T/jobs/rob-merge-%j.out" --cpus-per-task=1 --mem=2G \
  --job-name=r2r-rob-merge --dependency="afterok:$rob_array" \
  --wrap "$r2r_sim merge --out $T/rob/results $T/rob/shard-0 $T/rob/shard-1")
step "submitted: the robustness sweep's 2 shards as array job $rob_array, its merge as job $rob_merge"
wait_for "the robustness shards to complete" 300 all_completed "$rob_array"
rob_merge_done() { [ "$(job_field "$rob_merge" JobState)" != PENDING ] && [ "$(job_field "$rob_merge" JobState)" != RUNNING ]; }
wait_for "the robustness merge job to end" 300 rob_merge_done
[ "$(job_field "$rob_merge" JobState)" = COMPLETED ] && [ "$(job_field "$rob_merge" ExitCode)" = 0:0 ] ||
  fail "the robustness merge job ended $(job_field "$rob_merge" JobState): $(cat "$T/jobs/rob-merge-$rob_merge.out")"
diff -r -x records -x manifest.json "$T/rob-single" "$T/rob/results" >"$T/log/rob-diff.out" ||
  fail "the merged robustness outputs differ from the single-process run: $(head -20 "$T/log/rob-diff.out")"
rob_compared=$(cd "$T/rob/results" && find . -type f | sort)
[ "$(echo "$rob_compared" | wc -l)" -ge 10 ] || fail "too few merged robustness outputs: $rob_compared"
step "merged robustness outputs identical to the single-process run, byte for byte: $(echo $rob_compared)"

echo "--- the log of shard 1 (job ${held}_1)"
sed 's/^/    /' "$held_log"
echo "--- the jobs (scontrol show job)"
scontrol -o show job | awk '{ printf "   "; for (i = 1; i <= NF; i++)
  if ($i ~ /^(JobId|ArrayJobId|ArrayTaskId|JobName|JobState|Restarts|ExitCode)=/) printf " %s", $i; print "" }'
say "every check passed in $((SECONDS - start)) s"
