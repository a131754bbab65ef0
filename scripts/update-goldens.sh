#!/usr/bin/env bash
# Rewrites the golden references in tests/golden/ with the kiln of build/release (or $KILN), after a
# change that is meant to change kiln's output (docs/ci.md). Review the result with `git diff --stat`
# and `kiln compare` before committing it.
set -eu
cd "$(dirname "$0")/.."
kiln=${KILN:-build/release/kiln}
if [ ! -x "$kiln" ]; then
  echo "error: $kiln: no kiln executable; build it (cmake --preset release && cmake --build --preset release) or set KILN" >&2
  exit 2
fi
KILN_UPDATE_GOLDENS=1 tests/golden/run.sh "$kiln" build/golden-update
