#!/usr/bin/env bash
# Runs the libFuzzer targets of fuzz/ for a bounded time each (CI: after the sanitizer jobs).
#   scripts/fuzz.sh [--seconds N] [--build-dir DIR] [TARGET...]
# N: seconds per target (default 60). DIR: a build configured with R2R_FUZZ=ON (default build-asan, the asan
# preset: ASan + UBSan + libFuzzer). TARGET: names of fuzz/corpus/<target> (default: all of them).
# Each target runs on a temporary copy of its corpus and regressions (the repo's stay small and unchanged).
# Prints a progress line every 10 s and per target the executions (libFuzzer's stat::number_of_executed_units)
# and exec/s. Fails if any target crashes, leaks, times out or runs out of memory; the reproducer is left in
# out/fuzz/<target>/ and named. To replay one: build/fuzz/fuzz_<target> out/fuzz/<target>/crash-...
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=60
build=build-asan
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --build-dir) build="$2"; shift 2 ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    -*) echo "fuzz.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    *) targets+=("$1"); shift ;;
  esac
done
case "$seconds" in ''|*[!0-9]*) echo "fuzz.sh: --seconds needs a whole number, got '$seconds'" >&2; exit 2 ;; esac
if [ ${#targets[@]} -eq 0 ]; then
  for d in fuzz/corpus/*/; do targets+=("$(basename "$d")"); done
fi
for t in "${targets[@]}"; do
  if [ ! -d "fuzz/corpus/$t" ]; then
    echo "fuzz.sh: no target '$t' (targets: $(ls fuzz/corpus | tr '\n' ' '))" >&2
    exit 2
  fi
  if [ ! -x "$build/fuzz/fuzz_$t" ]; then
    echo "fuzz.sh: $build/fuzz/fuzz_$t is not built. Configure with R2R_FUZZ=ON (clang), e.g." >&2
    echo "  cmake --preset asan && cmake --build --preset asan" >&2
    exit 2
  fi
done

# UBSan is built not to recover; make its reports carry a stack.
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
work="$(mktemp -d "${TMPDIR:-/tmp}/r2r-fuzz.XXXXXX")"
trap 'rm -rf "$work"' EXIT

stat() {  # stat NAME LOG: the value of libFuzzer's final "stat::NAME: value" line
  sed -n "s/^stat::$1: *\([0-9]*\).*/\1/p" "$2" | tail -n 1
}

failed=()
summary=()
start_all=$SECONDS
for t in "${targets[@]}"; do
  out="out/fuzz/$t"
  mkdir -p "$out" "$work/$t/corpus"
  cp -r "fuzz/corpus/$t/." "$work/$t/corpus/"
  if [ -d "fuzz/regressions/$t" ]; then
    find "fuzz/regressions/$t" -maxdepth 1 -type f ! -name README.md -exec cp {} "$work/$t/corpus/" \;
  fi
  log="$out/fuzz.log"
  echo "== $t: $seconds s ($build/fuzz/fuzz_$t, log $log)"
  started=$SECONDS
  "$build/fuzz/fuzz_$t" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=30 -print_final_stats=1 \
    -artifact_prefix="$out/" "$work/$t/corpus" >"$log" 2>&1 &
  pid=$!
  while kill -0 "$pid" 2>/dev/null; do
    for _ in 1 2 3 4 5 6 7 8 9 10; do
      sleep 1
      kill -0 "$pid" 2>/dev/null || break
    done
    if kill -0 "$pid" 2>/dev/null; then
      last="$(grep -a -o '^#[0-9]*.*exec/s: [0-9]*' "$log" | tail -n 1 || true)"
      echo "   $t: $((SECONDS - started)) s: ${last:-starting}"
    fi
  done
  rc=0
  wait "$pid" || rc=$?
  execs="$(stat number_of_executed_units "$log")"
  speed="$(stat average_exec_per_sec "$log")"
  if [ "$rc" -ne 0 ]; then
    artifacts="$(find "$out" -maxdepth 1 -type f \( -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' \
      -o -name 'oom-*' -o -name 'slow-unit-*' \) -newer "$work/$t" -print)"
    echo "!! $t FAILED (exit $rc) after $((SECONDS - started)) s, ${execs:-?} executions. Last lines of $log:"
    tail -n 40 "$log" | sed 's/^/   /'
    echo "!! reproducer(s): ${artifacts:-none written (see the log)}"
    echo "!! replay: $build/fuzz/fuzz_$t ${artifacts%%$'\n'*}"
    failed+=("$t")
    summary+=("$(printf '%-32s %-8s %12s %8s' "$t" FAILED "${execs:-?}" "${speed:-?}")")
  else
    echo "   $t: ok, ${execs:-?} executions, ${speed:-?} exec/s"
    summary+=("$(printf '%-32s %-8s %12s %8s' "$t" ok "${execs:-?}" "${speed:-?}")")
  fi
done

echo
printf '%-32s %-8s %12s %8s\n' target result executions exec/s
printf '%s\n' "${summary[@]}"
echo "fuzzing took $((SECONDS - start_all)) s"
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz.sh: ${#failed[@]} target(s) failed: ${failed[*]} (reproducers in out/fuzz/<target>/)" >&2
  exit 1
fi
