#!/usr/bin/env bash
# The README's second command (and CI's, through .ci/run): installs what is missing, builds kiln and
# its tests with warnings as errors, and runs the whole suite (labels unit, gpu, cli; the gpu and cli
# tests run with the Vulkan validation layer on and fail on any message).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake --preset ci >/dev/null
cmake --build --preset ci
ctest --preset ci "$@"
