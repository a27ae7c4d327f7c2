#!/bin/sh
# The consistency verdict (`theta_inconsistent`, docs/strategies.md "Model adequacy") per plant, for
# docs/results/robustness/consistency.md: the robustness sweep's single-effect plants (configs/robustness.yaml,
# one magnitude each), the realistic bundle and the test plants' own stages (tests/support/out_of_class_plants.hpp),
# with the model of §3 and the extended model (θ10): devices 0..N-1 of seed 1, K operations, under `stops`.
#   cmake --build build --target r2r_consistency_cells
#   scripts/consistency-cells.sh [N] [K] [OUT] [STRATEGY] [CELLS]   (defaults 5, 300, out/consistency-cells,
#                                                                    nelder_mead, every cell)
set -eu
N=${1:-5}
K=${2:-300}
OUT=${3:-out/consistency-cells}
STRATEGY=${4:-nelder_mead}
CELLS=${5:-}
BIN=${R2R_BUILD:-build}/bin/r2r_consistency_cells
mkdir -p "$OUT"
cell() {  # name, the plant's extra line, the program's own-stage options
  case " $CELLS " in "  ") ;; *" $1 "*) ;; *) return 0 ;; esac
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
      echo "strategy: {id: $STRATEGY}"
      echo "model: {eddy: $model}"
    } > "$f"
    # shellcheck disable=SC2086
    "$BIN" "$f" "$N" "$K" "$1$suffix" $3 > "$OUT/$1$suffix.txt"
    tail -n 1 "$OUT/$1$suffix.txt"
  done
}
echo "| cell | N | K | v_c p50 (%) | NRMSE_z p50 (%) | J/J_noise p50 | J alarm | converged | abs dev θ5 / θ6 / θ8 p50 (%) | excess p50 | theta_inconsistent |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
cell baseline "" ""
cell noise_1mA_adc "sensor: {impact_sensor: true, current_sigma: 1.0e-3, adc: true}" ""
cell adc_12bit "sensor: {impact_sensor: true, adc: true, adc_bits: 12}" ""
cell eddy_0.05 "effects: {eddy: {epsilon: 0.05}}" ""
cell gap_0.05 "effects: {gap: {kappa: 0.05}}" ""
cell sensor_gain_1.02 "effects: {current_sensor: {gain: 1.02}}" ""
cell offset_2mA "effects: {current_sensor: {offset: 2.0e-3}}" ""
cell filter_20kHz "effects: {current_sensor: {cutoff: 20000}}" ""
cell delay_1 "effects: {current_sensor: {delay: 1}}" ""
cell drop_0.5V "effects: {driver: {drop: 0.5}}" ""
cell lag_5us "effects: {driver: {lag: 5.0e-6}}" ""
cell realistic "effects: {preset: realistic}" ""
cell own_two_pole "" "--poles 1.0e-5,1.0e-5"
cell own_two_pole_noisy "sensor: {impact_sensor: true, current_sigma: 1.0e-3, adc: true}" "--poles 1.0e-5,1.0e-5"
cell own_ringing "" "--ring 20000,0.3"
cell own_ringing_noisy "sensor: {impact_sensor: true, current_sigma: 1.0e-3, adc: true}" "--ring 20000,0.3"
cell own_saturating "" "--saturate 0.05"
