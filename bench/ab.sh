#!/usr/bin/env bash
# ab.sh: two (or more) kiln executables run alternately, back to back, so that they see the same machine
# (these VMs drift by tens of percent within minutes: docs/benchmarks.md, "One pass instead of two").
# Prints, per executable, the minimum and median of the device seconds and the whole-process wall time,
# and for the second and later ones the median (and range) of their ratio to the first's run of the same
# round, which the machine's drift mostly cancels out of.
#
#   bench/ab.sh N frames KILN_A KILN_B ...          `kiln bench --only frames`: the 4096², 100k-triangle
#                                                   grid's device time (the first "uv raster" row)
#   bench/ab.sh N bake "BAKE ARGS" KILN_A KILN_B ...  `kiln bake --force BAKE ARGS --report`: the device
#                                                   seconds of the stage that ran on the device
#                                                   (mesh_normal, uv_raster, solid, volume or height_normal)
# AB_FRESH=PATH removes PATH (the bake's output) before each bake, so that no run pays for freeing the
# previous run's file inside rename. Keep a copy of the older executable (e.g. cp build/release/kiln /some/dir/kiln-old) before rebuilding.
set -euo pipefail
[[ $# -ge 3 ]] || { sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
n="$1"; mode="$2"; shift 2
args=""
if [[ "$mode" == bake ]]; then args="$1"; shift; fi
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
for _ in $(seq "$n"); do
  for k in "$@"; do
    start=$(date +%s.%N)
    if [[ "$mode" == frames ]]; then
      device=$("$k" bench --only frames --out "$work/bench" 2>&1 | grep -E "uv raster.*tris 100% covered" |
               sed -E 's/.*device timestamps ([0-9.]+) s.*/\1/')
    else
      [[ -n "${AB_FRESH:-}" ]] && rm -f "$AB_FRESH"
      start=$(date +%s.%N)
      # shellcheck disable=SC2086
      "$k" bake --force $args --report "$work/report.json" --quiet
      end=$(date +%s.%N)
      device=$(python3 -c 'import json, sys
j = json.load(open(sys.argv[1]))
print(next(s["device_seconds"] for s in j["stages"] if s["ran"] and s["name"] in ("mesh_normal", "uv_raster", "solid", "volume", "height_normal")))' "$work/report.json")
    fi
    [[ "$mode" == frames ]] && end=$(date +%s.%N)
    echo "$k $device $(echo "$end - $start" | bc -l)" >> "$work/runs.txt"
  done
done
python3 - "$work/runs.txt" <<'PY'
import collections, sys
runs = collections.defaultdict(list)
order = []
for line in open(sys.argv[1]):
    k, device, wall = line.split()
    if k not in runs: order.append(k)
    runs[k].append((float(device), float(wall)))
med = lambda v: sorted(v)[len(v) // 2]
base = runs[order[0]]
for k in order:
    v = runs[k]
    d, w = [r[0] for r in v], [r[1] for r in v]
    line = f"{k}: device min {min(d):.3f} median {med(d):.3f} s; wall min {min(w):.3f} median {med(w):.3f} s ({len(v)} runs)"
    if k != order[0]:
        # Per round against the first executable's run of that round: the drift of the machine cancels.
        rd = [a[0] / b[0] for a, b in zip(v, base)]
        rw = [a[1] / b[1] for a, b in zip(v, base)]
        line += f"; per round against the first: device x{med(rd):.3f} ({min(rd):.3f}..{max(rd):.3f}), wall x{med(rw):.3f} ({min(rw):.3f}..{max(rw):.3f})"
    print(line)
PY
