#!/usr/bin/env bash
# Does a scrape flood slow r2rd's operation loop? Two runs of r2rd on the simulated relay (configs/r2rd.yaml,
# 20 operations/s, 400 operations, the metrics endpoint on), the first without scrapes, the second with 50
# scrapes/s of /metrics; prints each run's capture -> next profile line (p50, p99, max) and the scrape count.
# Usage: scripts/metrics-scrape-bench.sh [BUILD_DIR] (default build). docs/daemon.md ("Metrics") has a result.
set -euo pipefail
cd "$(dirname "$0")/.."
bin="$PWD/${1:-build}/bin"
T=$(mktemp -d /tmp/r2r-scrape-bench.XXXXXX)
trap 'rm -rf "$T"' EXIT
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
sed -e 's/fsync: true/fsync: false/' -e "s|    # listen: 127.0.0.1:9464|    listen: 127.0.0.1:$port|" \
  configs/r2rd.yaml >"$T/c.yaml"
for mode in none flood; do
  "$bin/r2rd" --config "$T/c.yaml" --state-dir "$T/s-$mode" --socket "$T/$mode.sock" --operations 400 \
    2>"$T/$mode.err" &
  pid=$!
  if [ "$mode" = flood ]; then
    python3 - "$port" "$pid" <<'PY' &
import os, sys, time, urllib.request
port, pid = int(sys.argv[1]), int(sys.argv[2])
time.sleep(1)
n, t0 = 0, time.time()
while True:
    try:
        os.kill(pid, 0)
    except OSError:
        break
    try:
        urllib.request.urlopen(f"http://127.0.0.1:{port}/metrics", timeout=2).read()
        n += 1
    except Exception:
        pass
    time.sleep(max(0.0, t0 + n / 50.0 - time.time()))
print(f"{n} scrapes in {time.time() - t0:.1f} s")
PY
  fi
  wait "$pid"
  wait
  echo "$mode: $(grep -o 'capture -> next profile over .*max [0-9]* us' "$T/$mode.err" | head -1)"
done
