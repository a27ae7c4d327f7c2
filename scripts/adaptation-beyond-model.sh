#!/usr/bin/env bash
# The measurements of docs/results/robustness/report.md, "Adaptation beyond the model": the extended model (θ10)
# on eddy-current plants, and recovery after a step change of k_s. Each run is an `r2r-sim montecarlo` of a
# config written into OUT/configs (so every figure names the exact config it came from).
#   scripts/adaptation-beyond-model.sh [--devices N] [--threads T] BUILD_BIN OUT
# BUILD_BIN holds r2r-sim (e.g. build/bin). Resumable: a finished run is kept (montecarlo --resume).
set -euo pipefail
devices=100
threads=1
while [ $# -gt 2 ]; do
  case "$1" in
    --devices) devices=$2; shift 2 ;;
    --threads) threads=$2; shift 2 ;;
    *) echo "usage: $0 [--devices N] [--threads T] BUILD_BIN OUT" >&2; exit 2 ;;
  esac
done
[ $# -eq 2 ] || { echo "usage: $0 [--devices N] [--threads T] BUILD_BIN OUT" >&2; exit 2; }
sim="$1/r2r-sim"
out=$2
[ -x "$sim" ] || { echo "$0: no r2r-sim in $1" >&2; exit 2; }
mkdir -p "$out/configs"

# $1 name, $2 operations, $3 the plant.effects body (indented 4), $4 the strategies list (indented 2).
write_config() {
  cat > "$out/configs/$1.yaml" <<YAML
# Written by scripts/adaptation-beyond-model.sh.
mapping: stops
model:
  eddy: true
plant:
  effects:
$3
strategies:
$4
montecarlo:
  devices: $devices
  operations: $2
  seed: 1
  chunk_devices: 25
YAML
}

run() {
  local name=$1
  echo "== $name" >&2
  if [ -f "$out/$name/summary.json" ]; then echo "   (done before, kept)" >&2; return; fi
  local resume=()
  [ -d "$out/$name/records" ] && resume=(--resume)
  "$sim" montecarlo --config "$out/configs/$name.yaml" --out "$out/$name" --threads "$threads" --no-plot \
    "${resume[@]}"
}

for eps in 0.02 0.05 0.1; do
  effects="    eddy: {epsilon: $eps}"
  # ceres with θ10 (the default adapted list of the extended model), 30 operations. (ceres with the model of §3
  # on these plants fits a model that cannot match: ~0.2 s per operation, left to the robustness sweep.)
  write_config "ceres-eddy-$eps" 30 "$effects" "  - {id: ceres}"
  run "ceres-eddy-$eps"
  # Nelder–Mead (R2R-IM), 600 operations, with and without θ10.
  write_config "nm-eddy-$eps" 600 "$effects" "  - {id: nelder_mead}
  - {id: nelder_mead, adapted: [1, 2, 3, 4, 5, 6, 8, 9]}"
  run "nm-eddy-$eps"
done

# Recovery: k_s −3 % at operation 300 on the plant of §2 (θ10 fixed at 0: the model is exact before and after).
step='    drift:
      steps: [{operation: 300, parameter: k_s, relative: -0.03}]'
write_config recovery 600 "$step" "  - {id: ceres, adapted: [1, 2, 3, 4, 5, 6, 8, 9]}
  - {id: nelder_mead, adapted: [1, 2, 3, 4, 5, 6, 8, 9]}
  - {id: nelder_mead, adapted: [1, 2, 3, 4, 5, 6, 8, 9], options: {recheck_every: 20, restart_factor: 3, noise_sigma: 0}}
  - {id: nelder_mead, adapted: [1, 2, 3, 4, 5, 6, 8, 9], options: {recheck_every: 20, restart_factor: 10, noise_sigma: 0}}
  - {id: nelder_mead, adapted: [1, 2, 3, 4, 5, 6, 8, 9], options: {recheck_every: 20, restart_factor: 10, noise_sigma: 0, restart_step: 0.4}}
  - {id: nelder_mead, adapted: [1, 2, 3, 4, 5, 6, 8, 9], options: {recheck_every: 20, restart_factor: 10, noise_sigma: 0, restart_step: 0.2}}
  - {id: nelder_mead, adapted: [1, 2, 3, 4, 5, 6, 8, 9], options: {recheck_every: 20, restart_factor: 10, noise_sigma: 0, restart_step: 0.1}}"
run recovery

# Spurious restarts: Nelder–Mead with the change detector on unchanging devices under the paper-noise sensor
# (σ = 0.5 mA, 12-bit ADC), 600 operations each; the count is the 'restarts' line of its saved state.
here=$(cd "$(dirname "$0")/.." && pwd)
for case in paper:3 stops:3 paper:10; do
  mapping=${case%:*} factor=${case#*:}
  f="$out/spurious-restarts-$mapping-$factor.txt"
  [ -f "$f" ] && { echo "== spurious restarts, $mapping: done before, kept" >&2; continue; }
  echo "== spurious restarts, $mapping, restart_factor $factor ($devices devices)" >&2
  : > "$f.tmp"
  for ((i = 0; i < devices; i++)); do
    d="$out/spurious/$mapping-$factor-$i"
    "$sim" run --config "$here/configs/paper-noise.yaml" --mapping "$mapping" --seed 1 --device-index "$i" \
      --strategy nelder_mead --options "{recheck_every: 20, restart_factor: $factor, noise_sigma: 0.5e-3}" \
      --operations 600 --out "$d" --no-plot --quiet > /dev/null
    echo "$i $(sed -n 's/^restarts //p' "$d/strategy_state")" >> "$f.tmp"
  done
  mv "$f.tmp" "$f"
  awk -v m="$mapping $factor" '{n++; r += $2; if ($2 > 0) d++} END {printf "   %s: %d restarts on %d of %d devices\n", m, r, d, n}' "$f" >&2
done
echo "done: $out" >&2
