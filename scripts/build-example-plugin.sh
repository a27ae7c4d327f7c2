#!/usr/bin/env bash
# Builds the out-of-tree example strategy plugin against an *installed* r2r, as a third party would:
#   1. cmake --install <build> --prefix <work>/prefix                  (all of r2r: libr2r, SDK, r2rd, tools, plugins)
#   2. configure sdk/examples/strategy_example with -DCMAKE_PREFIX_PATH=<work>/prefix in <work>/build, with no
#      build type given (the example defaults it)
#   3. build it: <work>/build/plugins/r2r_strategy_coordinate_search.so
#   4. cmake --install <work>/build, with no prefix given: the plugin goes to the plugin directory of the r2r
#      found, <work>/prefix/lib/<triplet>/r2r/plugins
# scripts/install-test.sh then checks the installed tree. Usage:
#   scripts/build-example-plugin.sh [build-dir (default: build)] [work-dir (default: <build>/example-plugin)]
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source_dir="$(dirname "$here")"
build_dir="$(cd "${1:-$source_dir/build}" && pwd)"
work_dir="${2:-$build_dir/example-plugin}"

rm -rf "$work_dir"
mkdir -p "$work_dir"
generator=()
if command -v ninja >/dev/null 2>&1; then generator=(-G Ninja); fi

cmake --install "$build_dir" --prefix "$work_dir/prefix" >"$work_dir/install.log"
cmake -S "$source_dir/sdk/examples/strategy_example" -B "$work_dir/build" "${generator[@]}" \
      -DCMAKE_PREFIX_PATH="$work_dir/prefix"
cmake --build "$work_dir/build" -j 2
cmake --install "$work_dir/build"

plugin="$work_dir/build/plugins/r2r_strategy_coordinate_search.so"
test -f "$plugin"
echo "built $plugin"
