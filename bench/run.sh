#!/usr/bin/env bash
# Builds kiln (release preset) and runs its benchmark suite: `bench/run.sh [--quick|--full] [--out DIR]`.
# Prints run time and error side by side; writes DIR/bench.json and DIR/bench.csv (docs/benchmarks.md).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh --bench
cmake --preset release >/dev/null
cmake --build --preset release
exec build/release/kiln bench "$@"
