#!/usr/bin/env bash
# solid.sh: solid-texture benchmarks (docs/benchmarks.md, "Solid textures"), each a whole kiln process:
#   0. the machine's yardstick: a 256^3 volume of one octave of noise, samples per second
#   1. 6-octave marble samples/s: a 256^3 volume's device time (timestamps) -> samples per second, and
#      as a fraction of the yardstick's
#   2. a 256^3 6-octave marble volume, float uncompressed EXR: device seconds and whole process
#   3. a 2048^2 atlas of 6-octave turbulence on a UV sphere vs Blender 3.4's Emit bake of a Noise Texture
#      (detail 6), both float uncompressed EXR, whole processes (wall and CPU seconds), and the same atlas
#      bake with the cheapest pattern (ramp): the floor under any pattern
#   4. the issue's marble atlas (--colors marble --samples 4) with kiln's default options (padding 16, half
#      zip) at 2048^2, with --big at 8192^2 too: whole process, its largest memory (max RSS) and the
#      file's error against kiln's double CPU evaluation
# Each kiln figure is the fastest of 3 runs after one that fills Mesa's shader cache (wall, CPU and
# device time each their own minimum; 4 at 8192^2: one run); Blender's the fastest of 2.
#
#   bench/solid.sh [--quick] [--big] [--no-blender] [--out DIR] [--kiln PATH]
set -euo pipefail
shopt -s inherit_errexit  # a failed run inside $(...) stops the script too

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(dirname "$here")"
out="bench-out/solid"
kiln="$root/build/release/kiln"
blender="${BLENDER:-blender}"
size=2048
res=256
with_blender=1
big=0
while [[ $# -gt 0 ]]; do
  case "$1" in
    --quick) size=512; res=128; shift ;;
    --big) big=1; shift ;;
    --no-blender) with_blender=0; shift ;;
    --out) out="$2"; shift 2 ;;
    --kiln) kiln="$2"; shift 2 ;;
    -h|--help) sed -n '2,14p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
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

# The CPU under lavapipe: its family and model name the microarchitecture where a VM's model name does
# not (AMD family 23 model 1 is Zen 1, with 128-bit AVX2 units: about half a later core's llvmpipe speed).
cpu=$(awk -F': *' '/^model name/ && !n { n = $2 } /^cpu family/ && !f { f = $2 } /^model\t/ && !m { m = $2 }
  END { printf "%s (family %s model %s)", n, f, m }' /proc/cpuinfo)
echo "machine: $(nproc) cores of $cpu, $("$kiln" devices | sed -n 1p), load $(cut -d' ' -f1-3 /proc/loadavg)"
echo "Mesa shader cache: ${MESA_SHADER_CACHE_DIR:-default} (warm after the first run of each pattern)"

# The fastest of `runs` timed runs (after one that compiles the pipeline into Mesa's cache): this VM's
# speed drifts by tens of percent from minute to minute, and the minimum is the figure least disturbed by
# other load. Blender gets the same treatment (the fastest of two).
runs=3
min_of() { tr ' ' '\n' | sort -g | head -n 1; }

# 0-2: volumes over [0, 4]^3 of pattern "$@": sets dev (fastest device seconds), wall, cpu, err.
volume() {
  local devs="" walls="" cpus="" run t
  for run in cold $(seq "$runs"); do
    rm -f "$out/volume.exr"
    t=$(timed "$kiln" bake --force --volume "$out/volume.exr" --volume-res "$res" --bounds 0,0,0,4,4,4 "$@" \
        --format float --compression none --report "$out/volume.json" --quiet)
    [[ $run == cold ]] && continue
    devs+=" $(json "$out/volume.json" "[s for s in r['stages'] if s['name']=='volume'][0]['device_seconds']")"
    walls+=" ${t% *}"; cpus+=" ${t#* }"
  done
  dev=$(echo $devs | min_of); wall=$(echo $walls | min_of); cpu=$(echo $cpus | min_of)
  err=$(json "$out/volume.json" "r['outputs'][0]['error']['max_abs']")
}
# 0: the machine's yardstick, one octave of noise (the issue puts its 50 M samples/s marble target beside
# "one octave of noise runs at about 280 M samples/s there": a target of 0.18 of that rate).
volume --pattern noise --frequency 4
noise_rate=$(awk -v d="$dev" -v n="$res" 'BEGIN { printf "%.1f", n * n * n / d / 1e6 }')
awk -v d="$dev" -v n="$res" -v k="$runs" -v q="$noise_rate" -v e="$err" 'BEGIN {
  printf "noise %d^3, 1 octave (fastest of %d): device %.3f s = %s M samples/s (the issue'"'"'s machine: about 280); max |err| %s\n", n, k, d, q, e }'
# 1 + 2: the marble volume.
volume --pattern marble --frequency 4 --amplitude 3 --octaves 6
awk -v d="$dev" -v n="$res" -v w="$wall" -v c="$cpu" -v e="$err" -v k="$runs" -v q="$noise_rate" 'BEGIN {
  printf "marble %d^3, 6 octaves (fastest of %d): device %.3f s = %.1f M samples/s, %.2f of the noise rate (the target: 50 / 280 = 0.18); whole process %s s wall, %s s CPU; max |err| %s\n",
         n, k, d, n * n * n / d / 1e6, n * n * n / d / 1e6 / q, w, c, e }'

# 3: the atlas against Blender.
sphere="$out/sphere.glb"
if [[ ! -f "$sphere" ]]; then
  "$blender" -b --factory-startup --python-exit-code 1 --python "$here/blender/bake_normal.py" -- --make-sphere "$sphere" >> "$log" 2>&1
fi
# The fastest run by wall time, with its CPU time.
fastest() { sort -g | head -n 1; }
# "WALL CPU" of the fastest of `runs` atlas bakes of pattern $1 (more options after it), after a cold one.
atlas() {
  local pattern="$1" kilns="" run t
  shift
  for run in cold $(seq "$runs"); do
    rm -f "$out/kiln_$pattern.exr"  # every timed run writes a new file, as Blender's below
    t=$(timed "$kiln" bake --force --mesh "$sphere" --solid "$out/kiln_$pattern.exr" --pattern "$pattern" "$@" \
        --size "$size" --format float --compression none --padding 0 --report "$out/atlas.json" --quiet)
    [[ $run == cold ]] || kilns+="$t"$'\n'
  done
  printf '%s' "$kilns" | fastest
}
tk=$(atlas turbulence --frequency 4 --octaves 6)
echo "kiln atlas ${size}^2 turbulence, 6 octaves, float uncompressed EXR (fastest of $runs): $tk (wall CPU seconds)"
# The same bake with the cheapest pattern (one multiply and a floor a sample): what the process, the
# device, the raster and the write cost before any noise.
tf=$(atlas ramp)
echo "kiln atlas ${size}^2 ramp (the floor: the cheapest pattern), same options (fastest of $runs): $tf (wall CPU seconds)"
if [[ $with_blender == 1 ]]; then
  blenders=""
  for run in 1 2; do
    rm -f "$out/blender_noise.exr"
    t=$(timed "$blender" -b --factory-startup --python-exit-code 1 --python "$here/blender/bake_noise.py" -- --mesh "$sphere" \
        --size "$size" --samples 1 --out "$out/blender_noise.exr")
    blenders+="$t"$'\n'
  done
  tb=$(printf '%s' "$blenders" | fastest)
  echo "Blender 3.4 Emit bake of Noise Texture detail 6, ${size}^2, 1 sample, float uncompressed EXR (fastest of 2): $tb (wall CPU seconds)"
  awk -v k="$tk" -v b="$tb" -v f="$tf" 'BEGIN { split(k, a, " "); split(b, c, " "); split(f, r, " ");
    printf "kiln is %.1fx faster (wall), %.1fx (CPU); 20x would be %.3f s wall, the ramp floor is %.1fx\n",
           c[1] / a[1], c[2] / a[2], c[1] / 20, c[1] / r[1] }'
fi

# 4: the issue's marble atlas with the default options: "WALL CPU MAXRSS_MB" of the fastest of `n` runs
# at size $1 (after a cold one), and the file's error.
issue_atlas() {
  local n="$2" best="" run t
  for run in cold $(seq "$n"); do
    rm -f "$out/kiln_marble_$1.exr"
    /usr/bin/time -f "%e %U %S %M" -o "$out/.time" "$kiln" bake --force --mesh "$sphere" --solid "$out/kiln_marble_$1.exr" \
      --pattern marble --frequency 4 --amplitude 3 --octaves 6 --colors marble --samples 4 --size "$1" \
      --report "$out/marble_atlas.json" --quiet >> "$log" 2>&1 || { echo "error: the ${1}^2 marble atlas failed (see $log)" >&2; return 1; }
    [[ $run == cold ]] && continue
    t=$(awk '{ printf "%.2f %.2f %.0f", $1, $2 + $3, $4 / 1024 }' "$out/.time")
    best+="$t"$'\n'
  done
  printf '%s' "$best" | sort -g | head -n 1
}
for s in "$size" $([[ $big == 1 ]] && echo 8192); do
  k=$([[ $s == 8192 ]] && echo 1 || echo "$runs")
  t=$(issue_atlas "$s" "$k")
  e=$(json "$out/marble_atlas.json" "r['outputs'][0]['error']['file_max_abs']")
  echo "kiln atlas ${s}^2 marble, --colors marble --samples 4, default options (fastest of $k): $t (wall CPU seconds, max RSS MB); file max |err| $e"
done
