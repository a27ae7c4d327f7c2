#!/bin/sh
# Flux actuation beside voltage actuation (docs/results/robustness/flux.md): Monte Carlo runs of the `stops`
# mapping on the plant of §2, with eddy currents (ε = 0.05), under the realistic bundle of §11, and with one
# effect of the robustness sweep at a time (gap curvature κ = 0.05, sensor offset 2 mA, driver lag 5 µs), for
# nelder_mead (N devices, K operations) and ceres (fewer devices and operations: it refits every operation
# outside the model class), each in both actuation modes; then the table of p50/p90 v_c rel. and NRMSE_z at K.
# Runs whose summary.json exists in OUT are kept. CELLS (environment) chooses the cells, default all six.
#   scripts/flux-vs-voltage.sh [BIN [OUT [N_NM K_NM N_CERES K_CERES]]]
set -eu
BIN=${1:-build/bin}
OUT=${2:-out/flux-vs-voltage}
N_NM=${3:-20}; K_NM=${4:-600}; N_CERES=${5:-5}; K_CERES=${6:-30}
mkdir -p "$OUT/configs"
cell_yaml() {  # cell -> the plant section
  case $1 in
    plant2) printf 'plant:\n  integrator: fast\n' ;;
    eddy) printf 'plant:\n  integrator: fast\n  effects:\n    eddy: {epsilon: 0.05}\n' ;;
    bundle) printf 'plant:\n  integrator: fast\n  effects:\n    preset: realistic\n' ;;
    gap) printf 'plant:\n  integrator: fast\n  effects:\n    gap: {kappa: 0.05}\n' ;;
    offset) printf 'plant:\n  integrator: fast\n  effects:\n    current_sensor: {offset: 0.002}\n' ;;
    lag) printf 'plant:\n  integrator: fast\n  effects:\n    driver: {lag: 5.0e-6}\n' ;;
    *) echo "flux-vs-voltage: unknown cell $1" >&2; exit 2 ;;
  esac
}
CELLS=${CELLS:-plant2 eddy bundle gap offset lag}
for cell in $CELLS; do
  for act in voltage flux; do
    for s in nelder_mead ceres; do
      if [ "$s" = ceres ]; then n=$N_CERES; k=$K_CERES; else n=$N_NM; k=$K_NM; fi
      cfg="$OUT/configs/$cell-$act-$s.yaml"
      { printf 'mapping: stops\nactuation: %s\n' "$act"; cell_yaml "$cell"
        printf 'strategies:\n  - {id: %s}\nmontecarlo:\n  devices: %s\n  operations: %s\n  seed: 1\n  threads: 1\n' \
          "$s" "$n" "$k"; } > "$cfg"
      [ -f "$OUT/$cell-$act-$s/summary.json" ] ||
        nice -n 5 "$BIN/r2r-sim" montecarlo --config "$cfg" --out "$OUT/$cell-$act-$s" --no-plot > "$OUT/$cell-$act-$s.log" 2>&1
    done
  done
done
python3 - "$OUT" $CELLS <<'PY'
import csv, glob, json, os, sys
out, cells = sys.argv[1], sys.argv[2:]
pct = lambda x: f"{100 * float(x):.3g} %"
print("| cell | strategy | N, K | actuation | v_c rel. p50 | v_c rel. p90 | NRMSE_z p50 | NRMSE_z p90 | clipped at K |")
print("|---|---|---|---|---|---|---|---|---|")
for cell in cells:
    for s in ("nelder_mead", "ceres"):
        for act in ("voltage", "flux"):
            d = os.path.join(out, f"{cell}-{act}-{s}")
            summary = json.load(open(os.path.join(d, "summary.json")))
            r = list(csv.DictReader(open(glob.glob(os.path.join(d, "*", "percentiles.csv"))[0])))[-1]
            n = summary["devices"] if isinstance(summary["devices"], int) else len(summary["devices"])
            print(f"| {cell} | {s} | {n}, {r['k']} | {act} | {pct(r['v_c_rel_p50'])} | {pct(r['v_c_rel_p90'])} | "
                  f"{pct(r['nrmse_z_p50'])} | {pct(r['nrmse_z_p90'])} | {r.get('clipped', '')} |")
PY
