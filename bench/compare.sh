#!/usr/bin/env bash
# compare.sh: `kiln compare --angle` on two 2048^2 normal maps (docs/benchmarks.md, "kiln compare"), whole
# processes, with the difference each run measured printed beside its time:
#   1. two different maps (the same analytic height baked with the central and the sobel filter, half ZIP
#      EXR): every texel decoded and compared;
#   2. a map against a copy of itself: the byte-identical fast path;
#   3. case 1 with --diff (the 8-bit difference picture written too).
# Each case runs `--runs` times (default 3), the cases interleaved; wall and CPU (user + system) seconds.
#
#   bench/compare.sh [--size N] [--runs N] [--out DIR] [--kiln PATH]
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(dirname "$here")"
out="bench-out/compare"
kiln="$root/build/release/kiln"
size=2048
runs=3
while [[ $# -gt 0 ]]; do
  case "$1" in
    --size) size="$2"; shift 2 ;;
    --runs) runs="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --kiln) kiln="$2"; shift 2 ;;
    -h|--help) sed -n '2,11p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "error: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
[[ -x "$kiln" ]] || { echo "error: $kiln: not an executable; build kiln first" >&2; exit 2; }
mkdir -p "$out"

"$kiln" bake --quiet --height analytic:sines --size "$size" --height-scale 0.3 --filter central --normal-ts "$out/a.exr"
"$kiln" bake --quiet --height analytic:sines --size "$size" --height-scale 0.3 --filter sobel --normal-ts "$out/b.exr"
cp "$out/a.exr" "$out/a_copy.exr"

# "WALL CPU" seconds of one process; its report is left in $out/last.json.
timed() {
  local TIMEFORMAT="%R %U %S" code=0
  { time "$kiln" compare "$@" --report "$out/last.json" > /dev/null 2>&1 || code=$?; } 2> "$out/.time"
  if [[ $code -gt 2 ]]; then echo "error: kiln compare $* exited $code" >&2; exit 1; fi
  tail -n 1 "$out/.time" | awk '{ printf "%.3f %.3f", $1, $2 + $3 }'
}
figures() {
  python3 -c 'import json,sys; r=json.load(open(sys.argv[1])); e=r["error"]
print("%s; mean %.5f deg, p99 %.5f deg, max %.5f deg; %d texels over --fail; identical bytes %s" % (r["verdict"],
      e["mean"], e["p99"], e["max"], r["over_fail"]["texels"], r["identical_bytes"]))' "$out/last.json"
}

echo "kiln compare --angle --fail 0.5, ${size}x${size} half ZIP EXR; load average: $(cut -d' ' -f1-3 /proc/loadavg)"
printf '%-28s %4s %8s %8s  %s\n' case run wall_s cpu_s "measured"
for ((k = 1; k <= runs; ++k)); do
  read -r w c <<< "$(timed "$out/a.exr" "$out/b.exr" --angle --fail 0.5)"
  printf '%-28s %4d %8s %8s  %s\n' "central vs sobel" "$k" "$w" "$c" "$(figures)"
  read -r w c <<< "$(timed "$out/a.exr" "$out/a_copy.exr" --angle --fail 0.5)"
  printf '%-28s %4d %8s %8s  %s\n' "identical bytes" "$k" "$w" "$c" "$(figures)"
  read -r w c <<< "$(timed "$out/a.exr" "$out/b.exr" --angle --fail 0.5 --diff "$out/diff.png")"
  printf '%-28s %4d %8s %8s  %s\n' "central vs sobel, --diff" "$k" "$w" "$c" "$(figures)"
done
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
