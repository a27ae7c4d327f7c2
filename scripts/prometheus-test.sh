#!/usr/bin/env bash
# The metrics endpoint against a real Prometheus (Debian's prometheus package, installed here when missing):
#   - two r2rd on the simulated relay (manual trigger), each with daemon.metrics.listen on a free loopback port;
#   - `promtool check metrics` on the text each serves;
#   - a Prometheus started on loopback with both as targets (scrape interval 1 s);
#   - each r2rd operates a different number of operations (r2rctl operate), then Prometheus's HTTP query API must
#     return, per instance, the durable operation count and the alarm state that `r2rctl status --json` reports.
# Every wait is for an event (a ready line, a query result); the time limits only stop a hung run. Every process
# is stopped by its PID on exit, on failure too.
#
# Usage: scripts/prometheus-test.sh [BUILD_DIR]  (default build). Skips with exit 0, saying why, where the package
# cannot be installed (not root and not installed). R2R_PROMETHEUS_KEEP=1 keeps the temporary directory.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
build="${1:-build}"
r2rd="$root/$build/bin/r2rd"
r2rctl="$root/$build/bin/r2rctl"
start=$SECONDS

say() { echo "prometheus-test: $*"; }
skip() {
  say "SKIPPED, not tested: $*"
  exit 0
}
fail() {
  say "FAILED: $*" >&2
  exit 1
}
step() { say "[$((SECONDS - start)) s] $*"; }

[ -x "$r2rd" ] && [ -x "$r2rctl" ] || fail "$r2rd or $r2rctl is not built (build the tree first: scripts/test.sh)"
if ! command -v prometheus >/dev/null || ! command -v promtool >/dev/null; then
  [ "$(id -u)" -eq 0 ] || skip "prometheus is not installed and this is not root"
  step "installing prometheus"
  # The package's scripts would start the system's own Prometheus service: this test runs its own.
  made_policy=0
  if [ ! -e /usr/sbin/policy-rc.d ]; then
    printf '#!/bin/sh\nexit 101\n' >/usr/sbin/policy-rc.d && chmod +x /usr/sbin/policy-rc.d && made_policy=1
  fi
  apt_log=$(mktemp)
  installed=1
  { apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends prometheus; } \
    >"$apt_log" 2>&1 || installed=0
  [ "$made_policy" -eq 1 ] && rm -f /usr/sbin/policy-rc.d
  if [ "$installed" -eq 0 ]; then
    tail -5 "$apt_log"
    rm -f "$apt_log"
    skip "apt-get cannot install prometheus (log above)"
  fi
  rm -f "$apt_log"
fi
step "$(prometheus --version 2>&1 | head -1)"

T=$(mktemp -d /tmp/r2r-prometheus-test.XXXXXX)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  if [ "${R2R_PROMETHEUS_KEEP:-0}" = 1 ]; then say "kept $T"; else rm -rf "$T"; fi
}
trap cleanup EXIT

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }

# --- two r2rd ------------------------------------------------------------------------------------------------------
ports=()
for name in a b; do
  port=$(free_port)
  ports+=("$port")
  python3 - "$root/configs/r2rd.yaml" "$T/$name.yaml" "$port" <<'PY'
import sys
text = open(sys.argv[1]).read()
text = text.replace("trigger: periodic", "trigger: manual").replace("fsync: true", "fsync: false")
text = text.replace("    # listen: 127.0.0.1:9464", "    listen: 127.0.0.1:" + sys.argv[3])
assert "listen: 127.0.0.1:" + sys.argv[3] in text
open(sys.argv[2], "w").write(text)
PY
  "$r2rd" --config "$T/$name.yaml" --state-dir "$T/$name" --socket "$T/$name.sock" >"$T/$name.out" 2>"$T/$name.err" &
  pids+=($!)
done
for name in a b; do
  for _ in $(seq 300); do grep -q " ready: " "$T/$name.err" && break; sleep 0.1; done
  grep -q " ready: " "$T/$name.err" || fail "r2rd $name did not start: $(tail -3 "$T/$name.err")"
done
step "r2rd a on 127.0.0.1:${ports[0]}, b on 127.0.0.1:${ports[1]}"

# --- promtool on what each serves ----------------------------------------------------------------------------------
"$r2rctl" --socket "$T/a.sock" operate -n 3 >/dev/null
# The served text is at most daemon.metrics.interval old: wait for the 3 operations to show.
for _ in $(seq 100); do
  curl -fsS "http://127.0.0.1:${ports[0]}/metrics" 2>/dev/null | grep -q '^r2r_operations_durable 3$' && break
  sleep 0.1
done
for i in 0 1; do
  curl -fsS "http://127.0.0.1:${ports[$i]}/metrics" >"$T/metrics-$i.txt" || fail "GET /metrics of port ${ports[$i]}"
  promtool check metrics <"$T/metrics-$i.txt" >"$T/promtool-$i.txt" 2>&1 ||
    fail "promtool check metrics: $(cat "$T/promtool-$i.txt")"
  [ -s "$T/promtool-$i.txt" ] && fail "promtool check metrics warns: $(cat "$T/promtool-$i.txt")"
done
grep -q '^r2r_operations_durable 3$' "$T/metrics-0.txt" || fail "r2rd a does not serve r2r_operations_durable 3"
code=$(curl -s -o /dev/null -w '%{http_code}' "http://127.0.0.1:${ports[0]}/other")
[ "$code" = 404 ] || fail "GET /other answered $code, expected 404"
step "promtool check metrics: clean on both; /other is 404"

# --- Prometheus ----------------------------------------------------------------------------------------------------
pport=$(free_port)
cat >"$T/prometheus.yml" <<YML
global:
  scrape_interval: 1s
  scrape_timeout: 1s
scrape_configs:
  - job_name: r2rd
    static_configs:
      - targets: ['127.0.0.1:${ports[0]}']
        labels: {relay: a}
      - targets: ['127.0.0.1:${ports[1]}']
        labels: {relay: b}
YML
promtool check config "$T/prometheus.yml" >/dev/null || fail "promtool check config"
prometheus --config.file="$T/prometheus.yml" --storage.tsdb.path="$T/tsdb" --web.listen-address="127.0.0.1:$pport" \
  >"$T/prometheus.log" 2>&1 &
pids+=($!)

"$r2rctl" --socket "$T/a.sock" operate -n 17 >/dev/null
"$r2rctl" --socket "$T/b.sock" operate -n 8 >/dev/null

# The value Prometheus has for QUERY (one series), or "" while it has none.
query() {
  curl -fsS --get "http://127.0.0.1:$pport/api/v1/query" --data-urlencode "query=$1" 2>/dev/null |
    python3 -c 'import json,sys; r=json.load(sys.stdin)["data"]["result"]; print(r[0]["value"][1] if len(r)==1 else "")' \
      2>/dev/null || true
}
for name in a b; do
  want=$("$r2rctl" --socket "$T/$name.sock" status --json | python3 -c 'import json,sys; s=json.load(sys.stdin); print(s["operations"]["durable"], int(s["alarm"]["active"]))')
  ops=${want% *}
  alarm=${want#* }
  got=""
  for _ in $(seq 300); do
    got=$(query "r2r_operations_durable{relay=\"$name\"}")
    [ "$got" = "$ops" ] && break
    sleep 0.1
  done
  [ "$got" = "$ops" ] || fail "Prometheus has r2r_operations_durable{relay=$name} '$got', r2rctl status says $ops ($(tail -3 "$T/prometheus.log"))"
  got_alarm=$(query "r2r_alarm{relay=\"$name\"}")
  [ "$got_alarm" = "$alarm" ] || fail "Prometheus has r2r_alarm{relay=$name} '$got_alarm', r2rctl status says $alarm"
  planned=$(query "r2r_operations_total{relay=\"$name\",kind=\"planned\"}")
  [ -n "$planned" ] || fail "Prometheus has no r2r_operations_total{kind=planned} of $name"
  step "relay $name: Prometheus and r2rctl status agree: $ops operations durable, alarm $alarm ($planned planned)"
done
up=$(query 'count(up{job="r2rd"} == 1)')
[ "$up" = 2 ] || fail "Prometheus sees $up r2rd targets up, expected 2"

for i in 0 1; do kill -TERM "${pids[$i]}"; done
for i in 0 1; do wait "${pids[$i]}" || fail "r2rd exited $? on SIGTERM"; done
say "ok ($((SECONDS - start)) s)"
