#!/usr/bin/env bash
# The golden test's own test (ctest kiln_golden_selftest): on a copy of two references, tests/golden/run.sh
# must fail a changed reference (with a difference picture) and a missing one, and its update mode must
# restore both (texel for texel) so that the next run passes.
#   tests/golden/selftest.sh KILN OUT_DIR
set -u -o pipefail
kiln=$1
out=$2
here=$(cd "$(dirname "$0")" && pwd)
rm -rf "$out" && mkdir -p "$out/refs"
cp "$here/quad_sines_n.exr" "$here/rock_nos.png" "$out/refs/"
export KILN_GOLDEN_DIR=$out/refs KILN_GOLDEN_ONLY='^(quad_sines_n\.exr|rock_nos\.png)$'
fail() { echo "selftest: FAILED: $*"; exit 1; }

# A reference baked with another filter (sobel instead of central: up to ~0.55 deg) and a missing one.
"$kiln" bake --quiet --height analytic:sines --size 64 --filter sobel --normal-ts "$out/refs/quad_sines_n.exr" ||
  fail "the sobel bake failed"
rm "$out/refs/rock_nos.png"
log=$("$here/run.sh" "$kiln" "$out/run1")
code=$?
echo "$log"
[ $code -eq 1 ] || fail "run.sh exited $code on a changed and a missing reference, not 1"
grep -q "golden quad_sines_n.exr: FAILED (kiln compare exit 2" <<<"$log" || fail "the changed reference did not fail"
grep -q "golden rock_nos.png: FAILED: no reference" <<<"$log" || fail "the missing reference did not fail"
[ -s "$out/run1/quad_sines_n.exr.diff.png" ] || fail "no difference picture"

KILN_UPDATE_GOLDENS=1 "$here/run.sh" "$kiln" "$out/update" || fail "the update failed"
# Restored texel for texel (kiln compare's default: any difference fails). Not byte for byte: each file's
# kiln:record names its inputs relative to the file's own folder (docs/pipeline.md), and these copies
# live in another folder than tests/golden/.
"$kiln" compare "$out/refs/quad_sines_n.exr" "$here/quad_sines_n.exr" >/dev/null ||
  fail "the update did not restore quad_sines_n.exr"
"$kiln" compare "$out/refs/rock_nos.png" "$here/rock_nos.png" >/dev/null || fail "the update did not restore rock_nos.png"
"$here/run.sh" "$kiln" "$out/run2" || fail "run.sh fails after the update"
echo "selftest: passed"
