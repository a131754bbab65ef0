#!/usr/bin/env bash
# instructions.sh: instructions executed, not seconds. Runs the same bake under Valgrind's callgrind with
# each kiln executable (lavapipe on one thread: LP_NUM_THREADS=1) and prints the instructions of the
# JIT-compiled shaders (the code callgrind finds in no file) and of the whole process, with each
# executable's ratio to the first. The counts do not drift with the machine (interleaved timings here
# vary by +-15 % from one run to the next: bench/ab.sh), so a change of 1 % in a shader's work shows; they
# do not weigh memory stalls, so confirm a gain in time before calling it one (docs/benchmarks.md,
# "Instructions, not seconds"). Slow: about 50x a plain run (a 1024², 100k-triangle, 4-sample bake
# takes ~50 s a binary). Needs valgrind (scripts/install-deps.sh --bench installs it).
#
#   bench/instructions.sh "BAKE ARGS" KILN_A [KILN_B ...]
#   e.g. bench/instructions.sh "--mesh bench-out/big_sphere.glb --height h1024.exr --height-scale 0.3 \
#          --samples 4 --normal-ts /tmp/n.exr" build/release/kiln /some/dir/kiln-old
set -euo pipefail
[[ $# -ge 2 ]] || { sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
command -v valgrind >/dev/null || { echo "error: valgrind is not installed (scripts/install-deps.sh --bench)" >&2; exit 2; }
args="$1"
shift
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
i=0
for k in "$@"; do
  [[ -x "$k" ]] || { echo "error: $k: not an executable" >&2; exit 2; }
  # One run first, outside valgrind, so that the counted run finds its pipelines in Mesa's shader cache
  # (else LLVM's compile is counted too, as host code).
  # shellcheck disable=SC2086
  "$k" bake --force $args --quiet
  # shellcheck disable=SC2086
  LP_NUM_THREADS=1 valgrind --tool=callgrind --smc-check=all-non-file --callgrind-out-file="$work/out.$i" \
    "$k" bake --force $args --quiet > "$work/log.$i" 2>&1 || { cat "$work/log.$i" >&2; exit 1; }
  callgrind_annotate --threshold=100 "$work/out.$i" > "$work/annotated.$i"
  echo "$k" > "$work/name.$i"
  i=$((i + 1))
done
python3 - "$work" "$i" <<'PY'
import re, sys
work, n = sys.argv[1], int(sys.argv[2])
rows = []
for i in range(n):
    name = open(f"{work}/name.{i}").read().strip()
    total = shader = 0
    for line in open(f"{work}/annotated.{i}"):
        m = re.match(r"\s*([\d,]+) \(\s*[\d.]+%\)\s+(.*)", line)
        if not m:
            continue
        count, what = int(m.group(1).replace(",", "")), m.group(2)
        if "PROGRAM TOTALS" in what:
            total = count
        elif what.startswith("???:") and what.endswith("[???]"):  # code in no file: the JIT-compiled shaders
            shader += count
    rows.append((name, shader, total))
base = rows[0]
for k, (name, shader, total) in enumerate(rows):
    line = f"{name}: shaders {shader / 1e6:,.1f} M instructions, whole process {total / 1e6:,.1f} M"
    if k > 0 and base[1] > 0:
        line += f"; against the first: shaders x{shader / base[1]:.4f}, host {(total - shader) / 1e6 - (base[2] - base[1]) / 1e6:+,.1f} M"
    print(line)
PY
