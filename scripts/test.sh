#!/usr/bin/env bash
# The README's second command (and CI's, through .ci/run): installs what is missing, builds kiln and
# its tests with warnings as errors, and runs the whole suite (labels unit, gpu, cli; the gpu and cli
# tests run with the Vulkan validation layer on and fail on any message); then builds the asan preset
# (AddressSanitizer + UndefinedBehaviorSanitizer) and runs the suite again under it.
#   scripts/test.sh              everything
#   scripts/test.sh --no-asan    the optimised build only
set -euo pipefail
cd "$(dirname "$0")/.."
asan=1
if [ "${1:-}" = "--no-asan" ]; then asan=0; shift; fi
scripts/install-deps.sh
cmake --preset ci >/dev/null
cmake --build --preset ci
ctest --preset ci "$@"
if [ "$asan" = 1 ]; then
  cmake --preset asan >/dev/null
  cmake --build --preset asan
  ctest --preset asan "$@"
fi
