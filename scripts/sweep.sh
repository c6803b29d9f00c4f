#!/usr/bin/env bash
# The placement sweep over the shared real meshes (docs/sweep.md): a relief
# disk cut from beast.obj and from the repaired ogre.obj, at 20% of each
# base's diagonal, over six bases at 10 positions each. Prints every case,
# the success rate per base and overall, and the mean per-stage seconds.
# Usage: scripts/sweep.sh [OUT_DIR] [extra blend sweep options...]
set -euo pipefail
cd "$(dirname "$0")/.."
data=${BLEND_DATA:-../shared/data}
out=${1:-build/sweep}
shift || true
scripts/build.sh blend >/dev/null
blend=build/experiments/blend
mkdir -p "$out"
"$blend" -q generate blade --out "$out/blade.obj"
"$blend" -q repair "$data/ogre.obj" --out "$out/ogre-repaired.obj"
"$blend" sweep \
  --base "$data/cheburashka.obj" --base "$data/homer.obj" --base "$data/decimated-knight.off" \
  --base "$data/fandisk.obj" --base "$data/bumpy-cube.obj" --base "$out/blade.obj" \
  --source "$data/beast.obj" --source "$out/ogre-repaired.obj" \
  --cut-radius 0.08 --positions 10 --size 0.2 --report "$out/sweep.json" "$@"
