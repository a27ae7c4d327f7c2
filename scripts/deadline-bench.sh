#!/usr/bin/env bash
# Times r2rd's deadline: capture → next profile over N operations of one strategy on one plant at one rate,
# optionally under a CPU hog (one busy loop per core, at the same niceness as r2rd). Prints one Markdown row:
# p50 / p99 / max of the records' compute_us (capture → the profile the next operation plays, docs/daemon.md
# "Deadline") and of strategy_us (the strategy's turn), and the counters late / late_answers / deadline_missed;
# then a line that splits capture → the strategy's plan into the records' received_us, woke_us and turn_us pieces
# (save is off that path: it runs after the answer), and one that sorts the operations over 1 ms by cause.
# Measured, never asserted: docs/performance.md#daemon quotes its rows.
#
#   scripts/deadline-bench.sh STRATEGY sim|driver RATE_HZ OPERATIONS idle|hog [rt]
# e.g. scripts/deadline-bench.sh nelder_mead sim 200 10000 idle
#
# `rt`: daemon.realtime.enabled (plant thread and adaptation worker SCHED_FIFO; needs the rights, see
# docs/daemon.md). The state directory is on /dev/shm (fsync on, as shipped); the config is configs/r2rd.yaml
# with strategy.id, daemon.sim.rate (and realtime) set. r2rd, the driver and the hog run at the niceness
# R2R_BENCH_NICE (default 0); R2R_BUILD is the build directory (default build); R2R_BENCH_HOG_RUNNING=1 when the
# caller runs the hog itself; R2R_BENCH_SED one more sed expression for the config, R2R_BENCH_TAG a suffix of
# the run's name; R2R_BENCH_CPUS a CPU list (taskset -c) for r2rd and the driver, e.g. 0 to keep every hand-over on
# one processor (the hog stays one loop per core). Each run's files stay in
# /tmp/r2r-deadline-bench/<name>/ until the next run of that name.
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 5 ] || { sed -n '2,12p' "$0" >&2; exit 2; }
strategy=$1 plant=$2 rate=$3 ops=$4 load=$5 rt=${6:-}
build=${R2R_BUILD:-build} nice=${R2R_BENCH_NICE:-0}
export LD_LIBRARY_PATH="$build/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"  # a copied build tree finds its libr2r
case $plant in sim | driver) ;; *) echo "plant: sim or driver" >&2; exit 2 ;; esac
case $load in idle | hog) ;; *) echo "load: idle or hog" >&2; exit 2 ;; esac
case $rt in "" | rt) ;; *) echo "the 6th argument is rt or nothing" >&2; exit 2 ;; esac
name="$strategy-$plant-$rate-$load${rt:+-rt}${R2R_BENCH_TAG:-}"
work=/tmp/r2r-deadline-bench/$name
state=/dev/shm/r2r-deadline-bench-$name
rm -rf "$work" "$state"
mkdir -p "$work" "$state"
rt_enabled=false
[ -z "$rt" ] || rt_enabled=true
sed -e "s/^  id: nelder_mead .*/  id: $strategy/" -e "s/^    rate: 20 .*/    rate: $rate/" \
  -e "s/^    enabled: false .*/    enabled: $rt_enabled/" -e "${R2R_BENCH_SED:-s/^//}" configs/r2rd.yaml >"$work/r2rd.yaml"
grep -q "id: $strategy" "$work/r2rd.yaml" && grep -q "rate: $rate" "$work/r2rd.yaml" || {
  echo "deadline-bench: could not set strategy.id / daemon.sim.rate in $work/r2rd.yaml" >&2
  exit 1
}

hogs=()
stop_hogs() { for p in "${hogs[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap stop_hogs EXIT
# R2R_BENCH_HOG_RUNNING=1: the caller runs the hog for several runs side by side (one hog, not one per run).
if [ "$load" = hog ] && [ -z "${R2R_BENCH_HOG_RUNNING:-}" ]; then
  for _ in $(seq "$(nproc)"); do
    nice -n "$nice" sh -c 'while :; do :; done' &
    hogs+=($!)
  done
fi

pin=()
[ -z "${R2R_BENCH_CPUS:-}" ] || pin=(taskset -c "$R2R_BENCH_CPUS")

load_before=$(cut -d' ' -f1-3 /proc/loadavg)
t0=$(date +%s.%N)
args=(-c "$work/r2rd.yaml" --state-dir "$state" --socket "$work/c.sock" -n "$ops")
if [ "$plant" = sim ]; then
  "${pin[@]}" nice -n "$nice" "$build/bin/r2rd" "${args[@]}" 2>"$work/r2rd.log"
else
  "${pin[@]}" nice -n "$nice" "$build/bin/r2rd" "${args[@]}" --plant socket --driver-socket "$work/d.sock" 2>"$work/r2rd.log" &
  daemon=$!
  period=$(python3 -c "print(1.0 / $rate)")
  "${pin[@]}" nice -n "$nice" "$build/bin/r2r-fake-driver" -s "$work/d.sock" -c "$work/r2rd.yaml" -n "$ops" --period "$period" \
    2>"$work/driver.log"
  wait "$daemon"
fi
t1=$(date +%s.%N)
load_after=$(cut -d' ' -f1-3 /proc/loadavg)
stop_hogs

python3 - "$state/history" "$name" "$load_before" "$load_after" "$t0" "$t1" <<'PY'
import glob, json, math, sys
hist, name, lb, la, t0, t1 = sys.argv[1:]
recs = []
for f in sorted(glob.glob(hist + "/*.jsonl")):
    with open(f) as fh:
        recs += [json.loads(l) for l in fh if l.strip()]
def q(xs, p):  # nearest rank
    xs = sorted(xs)
    return xs[max(0, math.ceil(p * len(xs)) - 1)] if xs else float("nan")
c = [r["compute_us"] for r in recs if r.get("compute_us") is not None]
s = [r["strategy_us"] for r in recs if r.get("strategy_us") is not None]
late = sum(r["kind"] == "late" for r in recs)
late_answers = sum(bool(r.get("answer_late")) for r in recs)
missed = sum(r.get("compute_us") is None for r in recs)
print(f"| {name} | {len(recs)} | {q(c,.5):.0f} | {q(c,.99):.0f} | {max(c):.0f} | "
      f"{q(s,.5):.0f} / {q(s,.99):.0f} / {max(s) if s else float('nan'):.0f} | {late} | {late_answers} | "
      f"{sum(x > 1000 for x in c)} | {float(t1)-float(t0):.0f} s | {lb} → {la} |")
# Where capture → the strategy's plan went (the records' received_us and turn_us, p50 / p99 µs; turn_us only
# for the turns that ended within the budget).
pieces = [("received", [r["received_us"] for r in recs if r.get("received_us") is not None]),
          ("woke", [r["woke_us"] for r in recs if r.get("woke_us") is not None])]
turns = [r["turn_us"] for r in recs if r.get("turn_us")]
for k in ("begin", "wake", "tell", "best", "save", "ask", "seen", "plan"):
    pieces.append((k, [t[k] for t in turns if t.get(k) is not None]))
print("  split p50 / p99 µs: " + ", ".join(f"{k} {q(v,.5):.1f} / {q(v,.99):.1f}" for k, v in pieces if v))
# The operations over 1 ms by the piece that took more than half of each: a thread woken late (the worker at the
# capture, woke_us; the strategy's thread at its turn, turn_us.wake; the worker at the answer, turn_us.seen; the
# worker's timed wait for an answer that did not come, which ends at half the budget: the kernel's wake-up
# latency, scripts/latency-floor.sh), the worker's own computing (adapt_us), the strategy's calls (tell, best,
# ask), the worker still on earlier work at the capture (received_us without woke_us), or none of these.
over = [r for r in recs if r.get("compute_us") is not None and r["compute_us"] > 1000]
causes = {"worker woken": 0, "strategy thread woken": 0, "worker woken by the answer": 0,
          "worker's timed wait overran": 0, "worker computing": 0, "strategy's calls": 0, "worker busy": 0,
          "other": 0}
for r in over:
    half, t = 0.5 * r["compute_us"], r.get("turn_us") or {}
    waited = r["compute_us"] - (r.get("received_us") or 0) - (r.get("adapt_us") or 0)
    calls = sum(t.get(k) or 0 for k in ("tell", "best", "ask"))
    if (r.get("woke_us") or 0) > half: causes["worker woken"] += 1
    elif (t.get("wake") or 0) > half: causes["strategy thread woken"] += 1
    elif (t.get("seen") or 0) > half: causes["worker woken by the answer"] += 1
    elif r.get("answer_late") and waited > half: causes["worker's timed wait overran"] += 1
    elif (r.get("adapt_us") or 0) > half: causes["worker computing"] += 1
    elif calls > half: causes["strategy's calls"] += 1
    elif r.get("woke_us") is None and (r.get("received_us") or 0) > half: causes["worker busy"] += 1
    else: causes["other"] += 1
print(f"  over 1 ms: {len(over)}: " + ", ".join(f"{k} {v}" for k, v in causes.items() if v))
PY
grep -h "strategy turns:\|real time" "$work/r2rd.log" | sed 's/^[^]]*] */  r2rd: /' || true
