#!/usr/bin/env bash
# The README's first command: installs what is missing, builds kiln (release preset) and bakes the
# bundled sample height map into a tangent-space normal map, with a JSON report.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release
mkdir -p out
build/release/kiln bake --height samples/rock_h.png --normal-ts out/rock_n.exr \
  --height-scale 0.02 --filter sobel --normal-y down --report out/rock_n.json
echo "kiln: report in out/rock_n.json"
