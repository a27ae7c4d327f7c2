#!/bin/sh
# The held-segment check (docs/results/robustness/held-check.md) on the robustness sweep's single-effect cells and
# the realistic bundle (configs/robustness.yaml's plants, one magnitude each), Nelder–Mead under `stops`, with the
# model of §3 and with the extended model (θ10): devices 0..N-1 of seed 1, K operations.
#   scripts/held-check-cells.sh [N] [K] [OUT]      (defaults 5, 300, out/held-cells)
set -eu
N=${1:-5}
K=${2:-300}
OUT=${3:-out/held-cells}
BIN=${R2R_BUILD:-build}/bin/r2r_held_cells
mkdir -p "$OUT"
cell() {  # name, the plant's extra line
  for model in false true; do
    suffix=""
    [ "$model" = true ] && suffix="+theta10"
    f="$OUT/$1$suffix.yaml"
    sensor="  sensor: {impact_sensor: true}"
    case "$2" in sensor:*) sensor="" ;; esac
    {
      echo "device: {seed: 1}"
      echo "mapping: stops"
      echo "plant:"
      echo "  integrator: fast"
      [ -n "$sensor" ] && echo "$sensor"
      [ -n "$2" ] && echo "  $2"
      echo "strategy: {id: nelder_mead}"
      echo "model: {eddy: $model}"
      echo "adequacy: {held: true}"
    } > "$f"
    "$BIN" "$f" "$N" "$K" "$1$suffix" > "$OUT/$1$suffix.txt"
    tail -n 1 "$OUT/$1$suffix.txt"
  done
}
echo "| cell | N | K | v_c p50 (%) | NRMSE_z p50 (%) | J/J_noise p50 | J alarm | held F p50 | model_unexplained |"
echo "|---|---|---|---|---|---|---|---|---|"
cell baseline ""
cell eddy_0.05 "effects: {eddy: {epsilon: 0.05}}"
cell gap_0.05 "effects: {gap: {kappa: 0.05}}"
cell sensor_gain_1.02 "effects: {current_sensor: {gain: 1.02}}"
cell offset_2mA "effects: {current_sensor: {offset: 2.0e-3}}"
cell noise_1mA "sensor: {impact_sensor: true, current_sigma: 1.0e-3}"
cell adc_12bit "sensor: {impact_sensor: true, adc: true, adc_bits: 12}"
cell filter_50kHz "effects: {current_sensor: {cutoff: 50000}}"
cell filter_20kHz "effects: {current_sensor: {cutoff: 20000}}"
cell delay_1 "effects: {current_sensor: {delay: 1}}"
cell driver_gain_0.98 "effects: {driver: {gain: 0.98}}"
cell drop_0.5V "effects: {driver: {drop: 0.5}}"
cell lag_5us "effects: {driver: {lag: 5.0e-6}}"
cell restitution_0.3 "contact: {restitution: 0.3}"
cell realistic "effects: {preset: realistic}"
