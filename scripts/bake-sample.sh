#!/usr/bin/env bash
# The README's first command: installs what is missing, builds kiln (release preset) and bakes the
# bundled sample height map onto the bundled sample mesh: tangent-space (16-bit PNG) and object-space
# (EXR) normal maps, the mesh with MikkTSpace tangents and the map as its normalTexture, and a JSON report.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release
mkdir -p out
build/release/kiln bake --mesh samples/rock.glb --height samples/rock_h.png --height-scale 0.02 \
  --filter central6 --normal-ts out/rock_n.png --normal-os out/rock_nos.exr --samples 4 --mesh-out out/rock_baked.glb \
  --report out/rock_n.json
echo "kiln: report in out/rock_n.json; open out/rock_baked.glb in any glTF viewer to see the map"
