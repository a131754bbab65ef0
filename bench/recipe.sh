#!/usr/bin/env bash
# One recipe of N small assets (256², a 2024-triangle UV sphere each, tangent-space normal map as half ZIP
# EXR) against N separate `kiln bake` processes, and a rerun of the recipe with nothing changed
# (docs/pipeline.md, "Measured"). Prints wall and user+sys CPU seconds, the speed-up, and the bakes'
# error figures from both reports side by side; checks that both ways write the same bytes.
#   bench/recipe.sh [KILN] [N] [JOBS]     (defaults: build/release/kiln, 100, 2)
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
kiln="$(realpath "${1:-$here/build/release/kiln}")"
n="${2:-100}"
jobs="${3:-2}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/assets" "$work/recipe_out" "$work/proc_out" "$work/reports"
python3 "$here/bench/uv_sphere.py" "$work/sphere.glb" 23 >/dev/null
"$kiln" analytic sines --size 256 -o "$work/h.png"
{
  echo "[defaults]"
  echo "height-scale = 0.05"
  for i in $(seq 1 "$n"); do
    cp "$work/sphere.glb" "$work/assets/m$i.glb"
    cp "$work/h.png" "$work/assets/h$i.png"
    printf '\n[[bake]]\nname = "a%d"\nmesh = "assets/m%d.glb"\nheight = "assets/h%d.png"\nnormal-ts = "recipe_out/n%d.exr"\n' \
      "$i" "$i" "$i" "$i"
  done
} >"$work/assets.toml"

# user+sys CPU and wall seconds of a command, "wall cpu"
timed() {
  local TIMEFORMAT='%R %U %S' t
  t=$( { time "$@" >/dev/null 2>&1; } 2>&1 | tail -1)
  awk '{printf "%.3f %.3f\n", $1, $2 + $3}' <<<"$t"
}
recipe() { "$kiln" bake --recipe "$work/assets.toml" --jobs "$jobs" --force --quiet --report "$work/recipe.json"; }
processes() {
  for i in $(seq 1 "$n"); do
    "$kiln" bake --mesh "$work/assets/m$i.glb" --height "$work/assets/h$i.png" --height-scale 0.05 \
      --normal-ts "$work/proc_out/n$i.exr" --force --quiet --report "$work/reports/r$i.json"
  done
}
rerun() { "$kiln" bake --recipe "$work/assets.toml" --jobs "$jobs" --quiet; }

export -f recipe processes rerun
export kiln work n jobs
recipe >/dev/null  # warm the shader cache and the page cache
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"
for round in 1 2; do
  read -r rw rc < <(timed bash -c recipe)
  read -r pw pc < <(timed bash -c processes)
  read -r nw nc < <(timed bash -c rerun)
  printf 'round %d: recipe %s s wall (%s s cpu); %d processes %s s wall (%s s cpu); speed-up %.1fx wall, %.1fx cpu; no-change rerun %s s wall (%s s cpu)\n' \
    "$round" "$rw" "$rc" "$n" "$pw" "$pc" "$(echo "$pw / $rw" | bc -l)" "$(echo "$pc / $rc" | bc -l)" "$nw" "$nc"
done
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"
same=0
for i in $(seq 1 "$n"); do cmp -s "$work/recipe_out/n$i.exr" "$work/proc_out/n$i.exr" && same=$((same + 1)); done
echo "identical files: $same of $n"
python3 - "$work" "$n" <<'PY'
import json, sys
work, n = sys.argv[1], int(sys.argv[2])
recipe = {b["name"]: b for b in json.load(open(f"{work}/recipe.json"))["bakes"]}
def figures(report):
    o = report["outputs"][0]["error"]
    return o["file_loss"]["p99_deg"], o["discretization"]["mean_deg"]
worst = 0.0
print("asset   recipe: loss p99, discr mean   processes: loss p99, discr mean")
for i in range(1, n + 1):
    a = figures(recipe[f"a{i}"]["report"])
    b = figures(json.load(open(f"{work}/reports/r{i}.json")))
    worst = max(worst, abs(a[0] - b[0]), abs(a[1] - b[1]))
    if i <= 3 or i == n:
        print(f"a{i:<6} {a[0]:.6f} {a[1]:.6f}            {b[0]:.6f} {b[1]:.6f}")
print(f"largest difference between the two ways: {worst:.3g} deg")
r = json.load(open(f"{work}/recipe.json"))
print(f"recipe: device set-up {r['device_seconds']:.3f} s, {r['pipelines_compiled']} pipelines compiled in {r['pipeline_seconds']:.3f} s for {n} bakes")
stages = {}
for b in r["bakes"]:
    for s in b["report"]["stages"]:
        stages[s["name"]] = stages.get(s["name"], 0.0) + s["seconds"]
print("recipe stage seconds summed over bakes: " + ", ".join(f"{k} {v:.3f}" for k, v in stages.items() if v > 0))
PY
