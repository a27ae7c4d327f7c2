#!/usr/bin/env bash
# Regenerates the generated seed corpora of fuzz/ from a build (default build/):
#   fuzz/corpus/driver_protocol/            one valid frame of each type (fuzz_seed_driver_protocol)
#   fuzz/corpus/state_file/<id>_after_<n>   real state files of r2rd runs of n = 0, 1, 30 operations with each
#                                           first-party strategy
#   fuzz/corpus/strategy_state_<id>/after_<n>  the strategy's save_state bytes from those files
# Usage: fuzz/make_seeds.sh [BUILD_DIR]   (needs r2rd, the plugins and fuzz_seed_driver_protocol built there)
set -euo pipefail
cd "$(dirname "$0")/.."
build="${1:-build}"
"$build/fuzz/fuzz_seed_driver_protocol" fuzz/corpus/driver_protocol

work="$(mktemp -d "${TMPDIR:-/tmp}/r2r-seeds.XXXXXX")"
trap 'rm -rf "$work"' EXIT
mkdir -p fuzz/corpus/state_file
for id in nelder_mead r2r_dm nlopt ceres subspace; do
  mkdir -p "fuzz/corpus/strategy_state_$id"
  sed -e "s/^  id: nelder_mead .*/  id: $id/" -e 's/^    fsync: true .*/    fsync: false/' \
    -e 's/^    trigger: periodic .*/    trigger: continuous/' configs/r2rd.yaml >"$work/$id.yaml"
  for n in 0 1 30; do
    dir="$work/$id-$n"
    if [ "$n" -eq 0 ]; then
      # No operation: the state file r2rd writes at start-up; it stops (SIGTERM) once it listens.
      "$build/bin/r2rd" --config "$work/$id.yaml" --state-dir "$dir" --socket "$dir/control.sock" \
        --trigger manual --log-level warn &
      pid=$!
      for _ in $(seq 100); do [ -S "$dir/control.sock" ] && break; sleep 0.1; done
      kill -TERM "$pid"
      wait "$pid"
    else
      "$build/bin/r2rd" --config "$work/$id.yaml" --state-dir "$dir" --socket "$dir/control.sock" \
        --operations "$n" --log-level warn
    fi
    cp "$dir/state" "fuzz/corpus/state_file/${id}_after_$n"
    # The state file: one header line, then JSON; strategy_state is text or hex (daemon/src/state_store.cpp).
    python3 - "$dir/state" "fuzz/corpus/strategy_state_$id/after_$n" <<'PY'
import json, sys
raw = open(sys.argv[1], "rb").read()
state = json.loads(raw[raw.index(b"\n") + 1:])["strategy_state"]
data = state["bytes"].encode() if state["encoding"] == "text" else bytes.fromhex(state["bytes"])
open(sys.argv[2], "wb").write(data)
PY
    echo "$id after $n operations: $(wc -c <"fuzz/corpus/state_file/${id}_after_$n") byte state file," \
      "$(wc -c <"fuzz/corpus/strategy_state_$id/after_$n") byte strategy state"
  done
done
