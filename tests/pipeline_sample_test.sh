#!/usr/bin/env bash
# samples/pipeline driven by Ninja: a first build bakes everything; touching one input rebakes exactly
# the bakes that read it (their depfiles say so); then nothing is left to do.
#   tests/pipeline_sample_test.sh KILN_EXE SOURCE_DIR
set -euo pipefail
kiln=$1 source=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir "$work/in put"  # a space in every input path: the depfiles must escape it
cp "$source/samples/rock.glb" "$source/samples/rock_h.png" "$work/in put/"
cmake -S "$source/samples/pipeline" -B "$work/build" -G Ninja -DKILN_EXE="$kiln" -DKILN_SAMPLES_DIR="$work/in put" \
      -DKILN_SIZE=64 >/dev/null

# The bakes Ninja ran, sorted, one per line.
ran() { ninja -C "$work/build" | sed -n 's/^\[[0-9]*\/[0-9]*\] kiln: //p' | sort | tr '\n' ' '; }
expect() {
  if [ "$1" != "$2" ]; then echo "FAIL: $3: ran '$1', expected '$2'" >&2; exit 1; fi
  echo "ok: $3: $1"
}

expect "$(ran)" "quad_normals rock_frames rock_normals " "first build"
expect "$(ran)" "" "second build"
touch "$work/in put/rock_h.png"
expect "$(ran)" "quad_normals rock_normals " "after touching rock_h.png"
touch "$work/in put/rock.glb"
expect "$(ran)" "rock_frames rock_normals " "after touching rock.glb"
expect "$(ran)" "" "then"
ninja -C "$work/build" -n -d explain 2>&1 | grep -q "no work to do" || { echo "FAIL: ninja -n still has work" >&2; exit 1; }
grep -q 'in\\ put/rock_h.png' "$work/build/rock_normals.d" || { echo "FAIL: depfile lacks the escaped height" >&2; exit 1; }
echo "ok: nothing left to do"
