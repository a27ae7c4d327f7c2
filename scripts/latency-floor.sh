#!/usr/bin/env bash
# The machine's own wake-up latency, the floor under r2rd's deadline: cyclictest (Debian's rt-tests) runs one
# SCHED_FIFO thread per CPU at the adaptation worker's priority (49, docs/daemon.md "Real time"), memory
# locked, each woken by a timer every millisecond, and this prints one Markdown row per CPU: wake-ups, the
# latency's p50 / p99 / p99.9 / max (µs, nearest rank over the histogram's 1 µs bins) and how many were
# later than 1 ms (daemon.adaptation.budget's default). A capture that finds r2rd's worker asleep waits for
# such a wake-up (the record's woke_us); a deployment that must keep the budget every time needs a machine
# whose max is well under it. Measured, never asserted: docs/performance.md#daemon quotes its rows.
#
#   scripts/latency-floor.sh [SECONDS] [idle|hog]
# e.g. scripts/latency-floor.sh 120 idle
#
# `hog`: one busy loop per core at niceness 0 beside it, as scripts/deadline-bench.sh's. Needs root (or
# CAP_SYS_NICE and a memlock limit) for SCHED_FIFO and mlockall.
set -euo pipefail
case ${1:-} in -h | --help) sed -n '2,14p' "$0"; exit 0 ;; esac
seconds=${1:-60} load=${2:-idle}
case $seconds in '' | *[!0-9]*) echo "latency-floor: SECONDS must be a whole number, got '$seconds'" >&2; exit 2 ;; esac
case $load in idle | hog) ;; *) echo "latency-floor: load is idle or hog, got '$load'" >&2; exit 2 ;; esac
command -v cyclictest >/dev/null || {
  echo "latency-floor: cyclictest not found: it is in Debian's rt-tests (scripts/setup.sh installs it)" >&2
  exit 1
}

hist=$(mktemp /tmp/r2r-latency-floor.XXXXXX)
hogs=()
cleanup() {
  for p in "${hogs[@]}"; do kill "$p" 2>/dev/null || true; done
  rm -f "$hist"
}
trap cleanup EXIT
if [ "$load" = hog ]; then
  for _ in $(seq "$(nproc)"); do
    sh -c 'while :; do :; done' &
    hogs+=($!)
  done
fi

load_before=$(cut -d' ' -f1-3 /proc/loadavg)
# -h 20000: 1 µs bins up to 20 ms (beyond: counted as overflows, reported). -q: only the summary at the end.
if ! cyclictest -m -p 49 -t "$(nproc)" -a -i 1000 -D "$seconds" -q -h 20000 --histfile="$hist" >/dev/null 2>"$hist.err"; then
  echo "latency-floor: cyclictest failed (SCHED_FIFO and mlockall need root or CAP_SYS_NICE + a memlock limit):" >&2
  cat "$hist.err" >&2
  rm -f "$hist.err"
  exit 1
fi
rm -f "$hist.err"
load_after=$(cut -d' ' -f1-3 /proc/loadavg)

python3 - "$hist" "$seconds" "$load" "$load_before" "$load_after" <<'PY'
import math, sys
hist, seconds, load, lb, la = sys.argv[1:]
rows, overflows = [], []
for line in open(hist):
    if line[:1].isdigit():
        rows.append([int(x) for x in line.split()])
    elif line.startswith("# Histogram Overflows:"):
        overflows = [int(x) for x in line.split(":")[1].split()]
print("| cpu | load | s | wake-ups | p50 µs | p99 µs | p99.9 µs | max µs | > 1 ms | load before → after |")
print("|---|---|---|---|---|---|---|---|---|---|")
for cpu in range(len(rows[0]) - 1):
    counts = [(r[0], r[cpu + 1]) for r in rows]
    over = overflows[cpu] if cpu < len(overflows) else 0
    total = sum(n for _, n in counts) + over
    def q(p):  # nearest rank; a rank among the overflows is "> 20000"
        rank, acc = max(1, math.ceil(p * total)), 0
        for us, n in counts:
            acc += n
            if acc >= rank:
                return str(us)
        return "> 20000"
    seen = [us for us, n in counts if n > 0]
    mx = "> 20000" if over else str(max(seen))
    late = sum(n for us, n in counts if us > 1000) + over
    print(f"| {cpu} | {load} | {seconds} | {total} | {q(.5)} | {q(.99)} | {q(.999)} | {mx} | "
          f"{late} ({100 * late / total:.3f} %) | {lb} → {la} |")
PY
