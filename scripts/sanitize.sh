#!/usr/bin/env bash
# Builds and tests r2r under the sanitizers, with the CMake presets of the same names:
#   asan  AddressSanitizer + LeakSanitizer + UndefinedBehaviorSanitizer, the whole test suite (build-asan/)
#   tsan  ThreadSanitizer, the tests labelled "daemon" or "threads" (build-tsan/)
#   all   both, asan first (the default)
# Each step is configure + build + ctest; the script prints each command and how long it took. Idempotent:
# reruns reuse the build directories.
#
# A sanitizer report fails the run twice over: the reporting process exits with code 86 (the presets'
# *SAN_OPTIONS), which fails its test, and every report is also written under <build>/sanitizer-reports/, so
# that one in a child process whose exit status a test does not look at (a daemon killed on purpose, say)
# still fails the run. The reports are printed at the end.
set -euo pipefail
cd "$(dirname "$0")/.."

usage() { echo "usage: scripts/sanitize.sh [asan|tsan|all]" >&2; exit 2; }
[ $# -le 1 ] || usage
case "${1:-all}" in
  asan) jobs=(asan) ;;
  tsan) jobs=(tsan) ;;
  all) jobs=(asan tsan) ;;
  *) usage ;;
esac

# The presets use clang 14 from Debian (scripts/setup.sh installs it).
if ! command -v clang++-14 >/dev/null; then
  echo "sanitize: clang++-14 not found; run scripts/setup.sh" >&2
  exit 1
fi

# Runs a command, printing it and its duration.
step() {
  echo "sanitize: \$ $*"
  local t0=$SECONDS rc=0
  "$@" || rc=$?
  echo "sanitize: ($*) took $((SECONDS - t0)) s, exit $rc"
  return $rc
}

failed=()
for job in "${jobs[@]}"; do
  t0=$SECONDS
  reports="build-$job/sanitizer-reports"
  rc=0
  step cmake --preset "$job" || rc=$?
  [ $rc -ne 0 ] || step cmake --build --preset "$job" || rc=$?
  if [ $rc -eq 0 ]; then
    # Reports of earlier runs are not this run's.
    rm -rf "$reports"
    mkdir -p "$reports"
    step ctest --preset "$job" || rc=$?
    if [ -n "$(ls -A "$reports")" ]; then
      echo "sanitize: $job: sanitizer reports in $reports:" >&2
      for f in "$reports"/*; do
        echo "---- $f" >&2
        cat "$f" >&2
      done
      rc=1
    fi
  fi
  echo "sanitize: $job took $((SECONDS - t0)) s in all (exit $rc)"
  [ $rc -eq 0 ] || failed+=("$job")
done

if [ ${#failed[@]} -ne 0 ]; then
  echo "sanitize: FAILED: ${failed[*]}" >&2
  exit 1
fi
echo "sanitize: ${jobs[*]}: clean"
