#!/usr/bin/env bash
# pipelines.sh: what creating the compute pipelines costs each kind of bake, per executable
# (docs/benchmarks.md, "Optimized SPIR-V"). The driver translates a pipeline's SPIR-V at every creation,
# in every process, whatever its shader cache holds; the report's `pipelines.seconds` is that host time.
# Runs each bake (small sizes: creating a pipeline costs about the same at any size) ROUNDS times per
# executable, the executables alternating, after one warm-up run each that fills Mesa's shader cache, and
# prints per bake and executable the median pipeline seconds and the median whole-process wall seconds.
#
#   bench/pipelines.sh [--rounds N] KILN [KILN ...]      (default: 5 rounds; KILN defaults to build/release/kiln)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
rounds=5
if [[ "${1:-}" == --rounds ]]; then rounds="$2"; shift 2; fi
[[ "${1:-}" == -h || "${1:-}" == --help ]] && { sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'; exit 0; }
[[ $# -ge 1 ]] || set -- "$here/build/release/kiln"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
python3 "$here/bench/uv_sphere.py" "$work/sphere.glb" 31 >/dev/null
rock="$here/samples/rock.glb"

# name|bake arguments (outputs under $work)
cases=(
  "mesh normals (samples/rock.glb, tangent space)|--mesh $rock --height $here/samples/rock_h.png --height-scale 0.02 --normal-ts $work/n.exr --size 256"
  "unit-quad normals (analytic:sines)|--height analytic:sines --size 256 --normal-ts $work/q.exr"
  "frames|--mesh $rock --frames $work/f.exr --size 256"
  "solid atlas, ramp, padding 8|--mesh $work/sphere.glb --solid $work/r.exr --pattern ramp --size 256 --padding 8"
  "solid atlas, turbulence 6 octaves|--mesh $work/sphere.glb --solid $work/t.exr --pattern turbulence --octaves 6 --size 256"
  "solid volume, marble 6 octaves|--volume $work/v.exr --volume-res 32 --bounds 0,0,0,4,4,4 --pattern marble --octaves 6"
)

run() {  # kiln args...: prints "pipeline_seconds wall_seconds"
  local kiln="$1" start end
  shift
  start=$(date +%s.%N)
  # shellcheck disable=SC2068
  "$kiln" bake --force $@ --report "$work/report.json" --quiet
  end=$(date +%s.%N)
  python3 -c 'import json, sys
r = json.load(open(sys.argv[1]))
print(r.get("pipelines", {}).get("seconds", 0.0), float(sys.argv[3]) - float(sys.argv[2]))' "$work/report.json" "$start" "$end"
}
median() { sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }

echo "machine: $(nproc) cores, $("$1" devices | sed -n 1p)"
for c in "${cases[@]}"; do
  name="${c%%|*}"
  args="${c#*|}"
  for k in "$@"; do run "$k" $args > /dev/null; done  # warm Mesa's shader cache
  : > "$work/runs.txt"
  for _ in $(seq "$rounds"); do
    for k in "$@"; do echo "$k $(run "$k" $args)" >> "$work/runs.txt"; done
  done
  echo "$name:"
  for k in "$@"; do
    p=$(awk -v k="$k" '$1 == k { print $2 }' "$work/runs.txt" | median)
    w=$(awk -v k="$k" '$1 == k { print $3 }' "$work/runs.txt" | median)
    printf '  %-40s pipelines %.1f ms, whole process %.3f s (medians of %d)\n' "$k" "$(echo "$p * 1000" | bc -l)" "$w" "$rounds"
  done
done
