#!/usr/bin/env bash
# preview.sh: the raster preview and `kiln check` (docs/benchmarks.md, "Raster preview and kiln check"),
# each a whole kiln process, run `--runs` times back to back:
#   1. kiln preview --mode lit of a ~99k-triangle UV sphere at 1920x1080 (target <= 1 s), and --mode
#      displaced of the same mesh and height (the subdivided truth, within the default 1M-triangle budget)
#   2. kiln check of a 2048^2 map baked by kiln on that sphere (target <= 2 s), with its 4 views and without
#      (--views 0), printed beside its error figures
#
#   bench/preview.sh [--quick] [--runs N] [--out DIR] [--kiln PATH]
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(dirname "$here")"
out="bench-out/preview"
kiln="$root/build/release/kiln"
rings=158
size=2048
runs=3
while [[ $# -gt 0 ]]; do
  case "$1" in
    --quick) rings=40; size=512; runs=1; shift ;;
    --runs) runs="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --kiln) kiln="$2"; shift 2 ;;
    -h|--help) sed -n '2,9p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "error: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
[[ -x "$kiln" ]] || { echo "error: $kiln: not an executable; build kiln first" >&2; exit 2; }
mkdir -p "$out"
log="$out/log.txt"
: > "$log"

# "WALL CPU" seconds of a whole process (CPU = user + system: the figure to trust on shared cores).
timed() {
  local TIMEFORMAT="%R %U %S"
  { time "$@" >> "$log" 2>&1; } 2> "$out/.time" || { echo "error: failed: $* (see $log)" >&2; return 1; }
  tail -n 1 "$out/.time" | awk '{ printf "%.2f %.2f", $1, $2 + $3 }'
}
json() { python3 -c "import json,sys; r=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }

mesh="$out/sphere.glb"
python3 "$here/uv_sphere.py" "$mesh" "$rings" >> "$log"
"$kiln" analytic sines --size "$size" -o "$out/h.exr" >> "$log"
"$kiln" bake --mesh "$mesh" --height "$out/h.exr" --height-scale 0.05 --normal-ts "$out/n.exr" --quiet >> "$log"
triangles=$("$kiln" inspect --mesh "$mesh" --json | python3 -c "import json,sys; print(json.load(sys.stdin)['triangles'])")

echo "load average: $(cut -d' ' -f1-3 /proc/loadavg); Mesa shader cache: ${MESA_SHADER_CACHE_DIR:-default (~/.cache)}"
echo "mesh: $triangles triangles; maps ${size}x${size}"
printf "%-34s %8s %8s %12s  %s\n" "case" "wall s" "CPU s" "device ms" "figures"
for run in $(seq "$runs"); do
  for mode in lit displaced; do
    t=$(timed "$kiln" preview --mesh "$mesh" --normal-ts "$out/n.exr" --height "$out/h.exr" --mode "$mode" \
        --size 1920x1080 -o "$out/$mode.png")
    line=$(grep "^$out/$mode.png" "$log" | tail -n 1)
    device=$(sed -n 's/.*render \([0-9.]*\) ms (device).*/\1/p' <<< "$line")
    tris=$(sed -n 's/.*, \([0-9]*\) triangles (mesh.*/\1/p' <<< "$line")
    printf "%-34s %8s %8s %12s  %s\n" "preview $mode 1920x1080" ${t} "$device" "$tris triangles drawn"
  done
  for views in 4 0; do
    t=$(timed "$kiln" check --mesh "$mesh" --normal-ts "$out/n.exr" --height "$out/h.exr" --views "$views" \
        --report "$out/check$views.json")
    r="$out/check$views.json"
    figures=$(json "$r" "'mean %.4f p99 %.4f max %.4f deg, views %.4f, texels %.2f s, views %.2f s, pass %s' % (r['texels']['mean_deg'], r['texels']['p99_deg'], r['texels']['max_deg'], r['views_mean_abs'], r['texels']['seconds'], r['views_seconds'], r['pass'])")
    printf "%-34s %8s %8s %12s  %s\n" "check ${size}^2, --views $views" ${t} "-" "$figures"
  done
done
