#!/usr/bin/env bash
# vs_blender.sh: kiln against Blender 3.4 Cycles on the same mesh, the same height, the same kind of file
# (uncompressed float EXR), each timed as a whole process and measured by `kiln eval` against the
# analytic truth (docs/benchmarks.md, "kiln vs Blender").
#
#   bench/vs_blender.sh [--size N] [--quick] [--height-scale S] [--out DIR] [--kiln PATH]
#
#   --size N          texels per side (default 2048)
#   --quick           1024 texels, 1 sample only
#   --height-scale S  world units per unit of height on the unit-radius sphere (default 0.003); kiln's
#                     --height-scale and Blender's Bump Distance (the same quantity: measured)
#   --out DIR         scratch folder (default bench-out/vs-blender)
#   --kiln PATH       the kiln executable (default build/release/kiln)
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(dirname "$here")"
size=2048
samples_list="1 4 16"
scale=0.003
out="bench-out/vs-blender"
kiln="$root/build/release/kiln"
blender="${BLENDER:-blender}"

while [[ $# -gt 0 ]]; do
  case "$1" in
    --size) size="$2"; shift 2 ;;
    --quick) size=1024; samples_list="1"; shift ;;
    --height-scale) scale="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --kiln) kiln="$2"; shift 2 ;;
    -h|--help) sed -n '2,15p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "error: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done

[[ -x "$kiln" ]] || { echo "error: $kiln: not an executable; build kiln first (cmake --build build/release)" >&2; exit 2; }
command -v "$blender" > /dev/null || { echo "error: blender not found (set BLENDER=...)" >&2; exit 2; }
mkdir -p "$out"
log="$out/log.txt"
: > "$log"
rm -f "$out/decode.txt"

# Whole-process wall time and CPU time (user + system) of a command, in seconds: "WALL CPU". Its output
# goes to the log. CPU time is the figure to trust when other work shares the cores.
wall() {
  local TIMEFORMAT="%R %U %S" t
  { time "$@" >> "$log" 2>&1; } 2> "$out/.time" || { echo "error: failed: $* (see $log)" >&2; return 1; }
  t=$(tail -n 1 "$out/.time")
  echo "$t" | awk '{ printf "%.2f %.2f", $1, $2 + $3 }'
}

# "mean p99 max" of `kiln eval --json` with the given extra options.
figures() {
  "$kiln" eval --json "$@" 2>> "$log" | python3 -c \
    'import json, sys; j = json.load(sys.stdin); print("%.4f %.4f %.4f" % (j["mean_deg"], j["p99_deg"], j["max_deg"]))'
}

bake_py="$here/blender/bake_normal.py"
run_blender() { "$blender" -b --factory-startup --python-exit-code 1 --python "$bake_py" -- "$@"; }

echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'); $("$blender" --version 2>/dev/null | head -n 1)" >&2
# The inputs (not timed): the sphere, exported by Blender, and the height images kiln writes.
run_blender --make-sphere "$out/sphere.glb" >> "$log" 2>&1
for case in sines sines-hf; do
  "$kiln" analytic "$case" --size "$size" --compression none -o "$out/h_$case.exr"
done

# Does this kiln bake normal maps on meshes yet? (kiln 0.1 refuses --mesh with --normal-ts.)
kiln_mesh=0
if "$kiln" bake --force --mesh "$out/sphere.glb" --height "$out/h_sines.exr" --height-scale "$scale" \
     --normal-ts "$out/kiln_probe.exr" --format float --compression none --quiet >> "$log" 2>&1; then
  kiln_mesh=1  # also warms Mesa's shader cache, so the timed runs below start warm
fi

rows=()
row() { rows+=("$(printf '%-14s %7s %6s %-9s %8s %8s %9s %9s %9s' "$@")"); }

for case in sines sines-hf; do
  truth=(--mesh "$out/sphere.glb" --height "analytic:$case" --height-scale "$scale")
  for s in $samples_list; do
    map="$out/blender_${case}_s$s.exr"
    rm -f "$map"  # every timed run writes a new file (replacing one frees its blocks inside rename)
    t=$(wall run_blender --mesh "$out/sphere.glb" --height "$out/h_$case.exr" --distance "$scale" \
          --size "$size" --samples "$s" --out "$map")
    # Blender's decode: green up, bitangent per pixel (cross(N, T) of the interpolated frame).
    row blender "$s" "$size" "$case" $t $(figures "${truth[@]}" --normal-ts "$map" --bitangent pixel --normal-y up)
    if [[ "$s" == 1 ]]; then
      for decode in "vertex up" "pixel down" "vertex down"; do
        set -- $decode
        echo "decode check: blender $case 1 sample, bitangent $1, normal-y $2: mean p99 max =" \
             $(figures "${truth[@]}" --normal-ts "$map" --bitangent "$1" --normal-y "$2") >> "$out/decode.txt"
      done
    fi
    if [[ $kiln_mesh == 1 ]]; then
      # kiln with its default filter and with the 6th-order stencil made for high-frequency heights.
      for filter in central central6; do
        map="$out/kiln_${case}_${filter}_s$s.exr"
        rm -f "$map"
        if t=$(wall "$kiln" bake --force --mesh "$out/sphere.glb" --height "$out/h_$case.exr" --height-scale "$scale" \
                 --normal-ts "$map" --size "${size}x$size" --samples "$s" --filter "$filter" --format float \
                 --compression none --padding 0 --quiet); then  # --padding 0: Blender's margin 0
          row "kiln/$filter" "$s" "$size" "$case" $t $(figures "${truth[@]}" --normal-ts "$map")
        else
          row "kiln/$filter" "$s" "$size" "$case" n/a n/a - - -
        fi
      done
    fi
  done
done
[[ $kiln_mesh == 1 ]] || echo "note: this kiln does not bake normal maps on meshes yet (kiln bake --mesh ... --normal-ts refused); Blender rows only" >&2

# Blender's conventions, where they show: a coarse sphere (8 segments, 6 rings: the corner frames differ
# a lot inside a triangle, so the bitangent rule matters) with the smooth `sines` at 1024, 1 sample.
run_blender --make-sphere "$out/coarse.glb" --segments 8 --rings 6 >> "$log" 2>&1
"$kiln" analytic sines --size 1024 --compression none -o "$out/h_coarse.exr"
run_blender --mesh "$out/coarse.glb" --height "$out/h_coarse.exr" --distance 0.05 --size 1024 --samples 1 \
  --out "$out/blender_coarse.exr" >> "$log" 2>&1
conventions=()
for decode in "pixel up" "vertex up" "pixel down"; do
  set -- $decode
  conventions+=("conventions: blender coarse sphere, Distance 0.05, decoded with bitangent $1, normal-y $2, height scale 0.05: mean p99 max = $(figures --mesh "$out/coarse.glb" --height analytic:sines --height-scale 0.05 --normal-ts "$out/blender_coarse.exr" --bitangent "$1" --normal-y "$2")")
done
for s in 0.045 0.055; do
  conventions+=("conventions: the same, bitangent pixel, normal-y up, height scale $s: mean p99 max = $(figures --mesh "$out/coarse.glb" --height analytic:sines --height-scale "$s" --normal-ts "$out/blender_coarse.exr" --bitangent pixel)")
done

printf '%-14s %7s %6s %-9s %8s %8s %9s %9s %9s\n' tool samples size case "wall s" "cpu s" "mean deg" "p99 deg" "max deg"
printf '%s\n' "${rows[@]}"
[[ -f "$out/decode.txt" ]] && cat "$out/decode.txt" && rm "$out/decode.txt"
printf '%s\n' "${conventions[@]}"
echo "load average at the end: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "height scale $scale on a unit-radius UV sphere (64 segments, 32 rings, 3968 triangles); maps: float RGB EXR, uncompressed; log: $log"
