#!/usr/bin/env bash
# params.sh: what a new pattern parameter costs a solid atlas bake (docs/benchmarks.md, "Parameters
# pushed"): the 2048² turbulence atlas of bench/solid.sh's sphere (default options otherwise), first with
# --frequency 4 to warm Mesa's shader cache, then five bakes each with a frequency no earlier bake used
# (a new pipeline to compile, were the parameters specialization constants), then --frequency 4 again
# (warm), each a whole process, for each executable given (default build/release/kiln), alternating.
# With --volume, the issue's fog volume instead (128x128x64 over 0,0,0,4,4,2, 5-octave turbulence, the
# default half ZIP EXR); its column plan depends on the frequency, so the first new value may compile
# (4 and 4.x differ in which octaves load their gradients once a block), the later ones should not.
#
#   bench/params.sh [--mesh SPHERE.glb | --volume] [KILN ...]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(dirname "$here")"
mesh="$root/bench-out/solid/sphere.glb"
volume=0
if [[ "${1:-}" == --mesh ]]; then mesh="$2"; shift 2; fi
if [[ "${1:-}" == --volume ]]; then volume=1; shift; fi
[[ $volume == 1 || -f "$mesh" ]] ||
  { echo "error: $mesh: no such mesh (bench/solid.sh makes it with Blender, or pass --mesh)" >&2; exit 2; }
kilns=("$@")
[[ ${#kilns[@]} -gt 0 ]] || kilns=("$root/build/release/kiln")
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
bake() {  # KILN FREQUENCY -> wall seconds of the whole process
  local TIMEFORMAT="%R"
  if [[ $volume == 1 ]]; then
    { time "$1" bake --force --volume "$work/fog.exr" --volume-res 128x128x64 --bounds 0,0,0,4,4,2 \
        --pattern turbulence --octaves 5 --frequency "$2" --quiet; } 2>&1
  else
    { time "$1" bake --force --mesh "$mesh" --solid "$work/atlas.exr" --pattern turbulence --frequency "$2" \
        --octaves 6 --size 2048 --quiet; } 2>&1
  fi
}
echo "CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), MESA_SHADER_CACHE_DIR=${MESA_SHADER_CACHE_DIR:-default}"
for k in "${kilns[@]}"; do bake "$k" 4 > /dev/null; done
# Frequencies no earlier run of this script used: the time of day in them.
base=$(date +%s)
for i in 1 2 3 4 5; do
  f="4.$((base % 100000))$i"
  for k in "${kilns[@]}"; do echo "$k new --frequency $f: $(bake "$k" "$f") s"; done
done
for k in "${kilns[@]}"; do echo "$k --frequency 4 again (warm): $(bake "$k" 4) s"; done
