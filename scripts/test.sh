#!/usr/bin/env bash
# Installs what is missing (scripts/setup.sh), configures, builds and runs the whole test suite.
# R2R_PRESET selects the CMake preset (default: "default"; CI uses "ci", where warnings are errors).
set -euo pipefail
cd "$(dirname "$0")/.."
preset="${R2R_PRESET:-default}"
scripts/setup.sh
cmake --preset "$preset"
cmake --build --preset "$preset"
ctest --preset "$preset"
