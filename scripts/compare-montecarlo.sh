#!/usr/bin/env bash
# Figures (a)-(c) of strategies taken from different Monte Carlo runs on one set of axes, e.g. R2R-IM under the
# `paper` and the `stops` mapping on the same devices (docs/results/stops-vs-paper):
#
#   scripts/compare-montecarlo.sh OUT NAME=RUN_DIR/LABEL [NAME=RUN_DIR/LABEL ...]
#   scripts/compare-montecarlo.sh cmp paper_im=runs/paper/r2r_im stops_im=runs/stops/r2r_im
#
# Writes OUT/fig_{a_v_c,b_nrmse_z,c_t_c_error}.{png,svg} with tools/plot/mc_bands.gp (the script r2r-sim uses).
# NAME becomes the legend: letters, digits, '_' and '-' only. The runs must be comparable: the same N, K, seed S
# (the same devices and noise), the same device selection and the same plant (RUN_DIR/summary.json's "plant"
# when it has one, else the config's plant section in RUN_DIR/manifest.json); otherwise nothing is drawn (exit 2).
set -euo pipefail
if [ $# -lt 2 ]; then
  sed -n '2,12p' "$0" >&2
  exit 2
fi
here="$(cd "$(dirname "$0")/.." && pwd)"
script="$here/tools/plot/mc_bands.gp"
out="$1"
shift
data="$(mktemp -d)"
trap 'rm -rf "$data"' EXIT
labels=""
for spec in "$@"; do
  name="${spec%%=*}"
  src="${spec#*=}"
  if ! [[ "$name" =~ ^[A-Za-z0-9_-]+$ ]] || [ ! -f "$src/percentiles.csv" ]; then
    echo "compare-montecarlo: '$spec' is not NAME=DIR with DIR/percentiles.csv" >&2
    exit 2
  fi
  mkdir -p "$data/$name"
  cp "$src/percentiles.csv" "$data/$name/"
  labels="${labels:+$labels }$name"
done

# Same N, K, S, selection and plant in every run, or a refusal naming what differs.
runs=()
for spec in "$@"; do runs+=("$(dirname "${spec#*=}")"); done
python3 - "${runs[@]}" <<'PY' || exit 2
import json, os, sys

def plant(run):
    summary = json.load(open(os.path.join(run, "summary.json")))
    if "plant" in summary:
        return summary["plant"]
    # The config's top-level plant: block, comments and blank lines dropped.
    text = json.load(open(os.path.join(run, "manifest.json")))["config_text"]
    lines, inside = [], False
    for line in text.splitlines():
        code = line.split("#", 1)[0].rstrip()
        if not code:
            continue
        if not code[0].isspace():
            inside = code.startswith("plant:")
        if inside:
            lines.append(code)
    return "\n".join(lines)

def describe(run):
    try:
        s = json.load(open(os.path.join(run, "summary.json")))
        return {"N (devices)": s["devices"], "K (operations)": s["operations"], "seed": s["seed"],
                "device selection": s.get("device_index"), "plant": plant(run)}
    except (OSError, KeyError, ValueError) as e:
        sys.exit("compare-montecarlo: %s is not a montecarlo result directory (%s)" % (run, e))

first = describe(sys.argv[1])
bad = []
for run in sys.argv[2:]:
    other = describe(run)
    for key, value in first.items():
        if other[key] != value:
            shown = lambda v: repr(v) if key != "plant" else "\n    " + str(v).replace("\n", "\n    ")
            bad.append("%s: %s in %s, %s in %s" % (key, shown(value), sys.argv[1], shown(other[key]), run))
if bad:
    sys.exit("compare-montecarlo: these runs are not comparable (different devices, noise or plant):\n  " +
             "\n  ".join(bad))
PY
mkdir -p "$out"

# The y range of COLUMN_p10..p90 times SCALE over every file (finite values; positive ones on a log axis),
# padded, printed with a decimal point as gnuplot's number parser needs.
range() {
  awk -F, -v col="$1" -v scale="$2" -v logy="$3" '
    FNR == 1 { n = 0; for (i = 1; i <= NF; i++) if (index($i, col "_p") == 1) use[++n] = i; next }
    { for (j = 1; j <= n; j++) { v = $(use[j]); if (v == "" || v ~ /inf|nan/) continue; v *= scale
        if (logy && v <= 0) continue; if (!seen || v < lo) lo = v; if (!seen || v > hi) hi = v; seen = 1 } }
    END { if (!seen) { lo = logy ? 1e-6 : -1; hi = 1 }
          if (logy) { lo /= 1.5; hi *= 1.5 } else { p = (hi > lo) ? 0.05 * (hi - lo) : 1e-9; lo -= p; hi += p }
          printf "%.6e %.6e\n", lo, hi }' "$data"/*/percentiles.csv
}

plot() {  # stem column scale log hline ylabel title hline_title
  for term in png svg; do
    gnuplot -c "$script" "$out/$1.$term" "$term" "$data" "$labels" "$2 $3 $4 $(range "$2" "$3" "$4")" "$5" "$6" "$7" "$8"
  done
}
plot fig_a_v_c v_c 1.0 1 none "v_c [m/s]" "(a) impact speed v_c" none
plot fig_b_nrmse_z nrmse_z 1.0 1 none "NRMSE_z [1]" "(b) position tracking NRMSE_z" none
plot fig_c_t_c_error t_c_error 1000.0 0 0.0 "t_c - t_ref [ms]" "(c) impact-time error t_c - t_ref" "t_c = t_ref"
echo "compare-montecarlo: wrote $out/fig_{a_v_c,b_nrmse_z,c_t_c_error}.{png,svg}"
