#!/usr/bin/env bash
# Golden tests (docs/ci.md): rebakes every reference in tests/golden/ with the kiln under test and compares
# the new file with the committed one by `kiln compare`, with the thresholds given beside each below.
#   tests/golden/run.sh KILN OUT_DIR        compare; exit 1 if any reference fails (or is missing)
#   KILN_UPDATE_GOLDENS=1 tests/golden/run.sh KILN OUT_DIR
#                                           rewrite the references that changed (scripts/update-goldens.sh)
#   KILN_GOLDEN_DIR=DIR: references in DIR instead of tests/golden/ (tests/golden/selftest.sh)
#   KILN_GOLDEN_ONLY=REGEX: only the references whose names match
# Each bake, its comparison report (NAME.json) and, when it does not match, a difference picture
# (NAME.diff.png, full brightness at the --fail threshold) are left in OUT_DIR for a CI job to upload.
set -u -o pipefail

if [ $# -ne 2 ]; then
  echo "usage: $0 KILN OUT_DIR" >&2
  exit 2
fi
kiln=$1
out=$2
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
golden=${KILN_GOLDEN_DIR:-$here}
only=${KILN_GOLDEN_ONLY:-}
samples=$root/samples
update=${KILN_UPDATE_GOLDENS:-0}
[ "$update" = 0 ] && update=
mkdir -p "$out"

failed=0
# golden NAME "COMPARE OPTIONS" BAKE ARGUMENTS... (@OUT@ is the new file)
golden() {
  local name=$1 options=$2
  shift 2
  if [ -n "$only" ] && ! [[ $name =~ $only ]]; then return; fi
  local new=$out/$name ref=$golden/$name
  local args=() a
  for a in "$@"; do args+=("${a//@OUT@/$new}"); done
  rm -f "$new" "$out/$name.json" "$out/$name.diff.png"
  if ! "$kiln" bake --quiet "${args[@]}" >"$out/$name.bake.log" 2>&1; then
    echo "golden $name: FAILED: the bake failed:"
    sed 's/^/    /' "$out/$name.bake.log"
    failed=1
    return
  fi
  if [ -n "$update" ]; then
    if [ -f "$ref" ] && cmp -s "$new" "$ref"; then
      echo "golden $name: unchanged"
    else
      cp "$new" "$ref"
      echo "golden $name: updated ($(stat -c %s "$ref") bytes)"
    fi
    return
  fi
  if [ ! -f "$ref" ]; then
    echo "golden $name: FAILED: no reference $ref; run scripts/update-goldens.sh and commit it"
    failed=1
    return
  fi
  # shellcheck disable=SC2086  # the options are words
  "$kiln" compare "$new" "$ref" $options --report "$out/$name.json" >"$out/$name.log" 2>&1
  local code=$?
  if [ $code -ge 2 ]; then
    "$kiln" compare "$new" "$ref" $options --diff "$out/$name.diff.png" >"$out/$name.log" 2>&1
  fi
  case $code in
    0) echo "golden $name: match ($options)" ;;
    1) echo "golden $name: warning, within the thresholds ($options):"; sed 's/^/    /' "$out/$name.log" ;;
    *) echo "golden $name: FAILED (kiln compare exit $code; $options); difference picture $out/$name.diff.png:"
       sed 's/^/    /' "$out/$name.log"
       failed=1 ;;
  esac
}

# Normal maps, --angle in degrees. A different Vulkan driver may round a float result differently
# (GLSL's normalize, inversesqrt and division carry a few ulp of error; compilers may fuse
# multiply-adds): about 1e-5 deg in the float normal, visible in the file only where a stored value
# lands next to a half-float rounding boundary and moves one half step (at most ~0.03 deg; a 16-bit PNG
# step is ~0.002 deg). --fail 0.25 allows several such steps on any texel; a real regression (another
# filter, a sign, a texel shift, a tangent change) moves normals by tenths of a degree to tens of
# degrees. --warn 0.001 reports any change at all, without failing.
angle="--angle --fail 0.25 --warn 0.001"
golden quad_sines_n.exr "$angle" --height analytic:sines --size 64 --normal-ts @OUT@
golden quad_bumps_sobel_dx_n.png "$angle" --height analytic:bumps --size 64 --height-scale 0.1 --filter sobel \
  --normal-y down --normal-ts @OUT@
golden rock_n.exr "$angle" --mesh "$samples/rock.glb" --height "$samples/rock_h.png" --height-scale 0.03 --size 64 \
  --samples 4 --normal-ts @OUT@
golden rock_nos.png "$angle" --mesh "$samples/rock.glb" --height "$samples/rock_h.png" --height-scale 0.03 --size 64 \
  --normal-os @OUT@
# A solid texture, per channel. GLSL's sin and cos may be off by 2^-11 on [-pi, pi] (Vulkan's precision
# table), which moves a colour by ~1e-3; --fail 0.01 is 2.5/255.
golden volume_marble.exr "--fail 0.01 --warn 1e-6" --volume @OUT@ --volume-res 16x16x4 --pattern marble \
  --frequency 4 --amplitude 3 --octaves 4 --colors marble

if [ -n "$update" ]; then
  echo "references in $golden rewritten where they changed: review with git diff --stat and commit them"
  exit 0
fi
exit $failed
