#!/usr/bin/env bash
# Sets up, builds the blend program (only what it needs) and runs the demo
# (blend demo) into ./out/demo.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
scripts/build.sh blend
./build/experiments/blend demo --out out/demo "$@"
