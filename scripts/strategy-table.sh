#!/usr/bin/env bash
# The strategy comparison of docs/strategies.md: every first-party strategy on Monte Carlo devices 0..N-1 of seed S
# under both mappings, K operations each with `r2r-sim run`, and each device's 30 V activation with
# `r2r-sim uncontrolled` (the reference of v_c), then one Markdown table on stdout.
#
# Usage: scripts/strategy-table.sh [-b BUILD_DIR] [-o WORK_DIR] [-n DEVICES] [-k OPERATIONS] [-s SEED] [-j JOBS]
#   -b  build tree with bin/r2r-sim and lib/r2r/plugins      (default: build)
#   -o  where the runs are written (kept: re-running reuses   (default: BUILD_DIR/strategy-table)
#       every run whose summary.json exists; delete it to redo)
#   -n  number of devices (0..N-1)                            (default: 20)
#   -k  operations per run                                    (default: 600)
#   -s  device seed S (case study §8)                         (default: 1)
#   -j  runs in parallel                                      (default: 2)
# Needs python3 (standard library only) for the aggregation.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source_dir="$(dirname "$here")"
build_dir="$source_dir/build"
work_dir=""
devices=20
operations=600
seed=1
jobs=2
while getopts "b:o:n:k:s:j:h" opt; do
  case "$opt" in
    b) build_dir="$OPTARG" ;;
    o) work_dir="$OPTARG" ;;
    n) devices="$OPTARG" ;;
    k) operations="$OPTARG" ;;
    s) seed="$OPTARG" ;;
    j) jobs="$OPTARG" ;;
    h) sed -n '2,13p' "$0"; exit 0 ;;
    *) sed -n '2,13p' "$0" >&2; exit 2 ;;
  esac
done
work_dir="${work_dir:-$build_dir/strategy-table}"
sim="$build_dir/bin/r2r-sim"
config="$source_dir/configs/nominal.yaml"
[ -x "$sim" ] || { echo "strategy-table: $sim not found (build the r2r-sim target)" >&2; exit 2; }
command -v python3 >/dev/null || { echo "strategy-table: python3 is needed for the aggregation" >&2; exit 2; }

# id|label|options: the strategies of the table (label = the directory and the row name).
strategies=(
  "nelder_mead|nelder_mead|{}"
  "r2r_dm|r2r_dm|{}"
  "ceres|ceres|{}"
  "ceres|ceres propose: twin|{propose: twin}"
  "subspace|subspace|{}"
  "nlopt|nlopt LN_SBPLX|{algorithm: LN_SBPLX}"
)

# One job per line: kind, mapping, strategy id, device, options, output directory (tab-separated). Runs whose
# summary.json exists are not redone.
do_job() {
  local kind mapping id device options out
  IFS=$'\t' read -r kind mapping id device options out <<<"$1"
  if [ "$kind" = uncontrolled ]; then
    "$sim" uncontrolled --config "$config" --seed "$seed" --device-index "$device" --no-plot --out "$out"
  else
    "$sim" run --config "$config" --strategy "$id" --mapping "$mapping" --seed "$seed" --device-index "$device" \
      --operations "$operations" --options "$options" --quiet --no-plot --out "$out"
  fi >/dev/null || { echo "strategy-table: failed: $kind $mapping $id device $device" >&2; return 1; }
}
export -f do_job
export sim config seed operations

jobs_file="$(mktemp)"
trap 'rm -f "$jobs_file"' EXIT
for ((i = 0; i < devices; ++i)); do
  out="$work_dir/uncontrolled/$i"
  [ -f "$out/summary.json" ] || printf 'uncontrolled\t-\t-\t%s\t-\t%s\0' "$i" "$out" >>"$jobs_file"
done
for mapping in paper stops; do
  for s in "${strategies[@]}"; do
    IFS='|' read -r id label options <<<"$s"
    for ((i = 0; i < devices; ++i)); do
      dir="${label// /_}"
      out="$work_dir/$mapping/${dir//:/}/$i"
      [ -f "$out/summary.json" ] || printf 'run\t%s\t%s\t%s\t%s\t%s\0' "$mapping" "$id" "$i" "$options" "$out" >>"$jobs_file"
    done
  done
done
echo "strategy-table: $(tr -cd '\0' <"$jobs_file" | wc -c) runs to do in $work_dir ($jobs in parallel)" >&2
xargs -0 -r -P "$jobs" -I{} bash -c 'do_job "$1"' _ {} <"$jobs_file"

python3 - "$work_dir" "$devices" "$operations" "${strategies[@]}" <<'PY'
import csv, json, math, os, statistics, sys

work, devices, K = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
labels = [s.split('|')[1] for s in sys.argv[4:]]
NRMSE_OK, VC_OK = 0.01, 0.05  # NRMSE_z <= 1 %, v_c <= 5 % of the device's own 30 V activation

def num(x):
    return float(x) if x != '' else math.inf  # an empty field (no impact, not closed) ranks as +inf

def med(v):
    return statistics.median(v) if v else math.nan

def fmt(x, spec):
    return '–' if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)

v30 = []
for i in range(devices):
    with open(f'{work}/uncontrolled/{i}/summary.json') as f:
        v30.append(json.load(f)['v_c'])

print(f'| mapping | strategy | reach NRMSE_z ≤ 1 % and v_c ≤ 5 % | median operations to reach | '
      f'NRMSE_z at {K} | v_c / v_c,30V at {K} | J at {K} [A²·s] | ask+tell per operation: mean / first / max |')
print('|---|---|---|---|---|---|---|---|')
for mapping in ('paper', 'stops'):
    for label in labels:
        reached, last_n, last_v, last_J, total_s, first_s, max_s, ops = [], [], [], [], 0.0, [], 0.0, 0
        for i in range(devices):
            d = f'{work}/{mapping}/{label.replace(" ", "_").replace(":", "")}/{i}'
            with open(f'{d}/operations.csv') as f:
                rows = list(csv.DictReader(f))
            with open(f'{d}/summary.json') as f:
                s = json.load(f)
            hit = next((int(r['k']) for r in rows
                        if num(r['nrmse_z']) <= NRMSE_OK and num(r['v_c']) <= VC_OK * v30[i]), None)
            if hit is not None:
                reached.append(hit)
            last = rows[-1]
            last_n.append(num(last['nrmse_z']))
            last_v.append(num(last['v_c']) / v30[i])
            last_J.append(num(last['J']))
            t = s['strategy_seconds']
            total_s += t['total']
            ops += s['operations']
            first_s.append(t['first'])
            max_s = max(max_s, t['max'])
        mean_ms = 1e3 * total_s / ops
        print(f'| {mapping} | {label} | {len(reached)}/{devices} | {fmt(med(reached) if reached else None, ".0f")} | '
              f'{fmt(med(last_n), ".2e")} | {fmt(100 * med(last_v), ".2g")} % | {fmt(med(last_J), ".2e")} | '
              f'{mean_ms:.3g} / {1e3 * med(first_s):.3g} / {1e3 * max_s:.3g} ms |')

# Second table: how soon each strategy's J reaches the level R2R-IM (nelder_mead) has at operation 300, the median
# of its operations 281..300 on the same device (the comparison of tests/strategies/subspace_test.cpp).
if K >= 300:
    def rows_of(mapping, label, i):
        with open(f'{work}/{mapping}/{label.replace(" ", "_").replace(":", "")}/{i}/operations.csv') as f:
            return list(csv.DictReader(f))
    print()
    print("| mapping | strategy | J reaches nelder_mead's operation-300 level | median operation it does |")
    print('|---|---|---|---|')
    for mapping in ('paper', 'stops'):
        levels = [statistics.median(num(r['J']) for r in rows_of(mapping, 'nelder_mead', i)[280:300])
                  for i in range(devices)]
        for label in labels:
            hits = []
            for i in range(devices):
                hit = next((int(r['k']) for r in rows_of(mapping, label, i) if num(r['J']) <= levels[i]), None)
                if hit is not None:
                    hits.append(hit)
            print(f'| {mapping} | {label} | {len(hits)}/{devices} | {fmt(med(hits) if hits else None, ".0f")} |')

print()
print(f'{devices} devices of the seed, {K} operations per run; v_c,30V: median '
      f'{statistics.median(v30):.3f} m/s over the devices. "first": the median over devices of operation 1\'s '
      f'ask+tell time; "max": the slowest operation of any run.')
PY
