#!/usr/bin/env bash
# Sets up, builds and runs the demo (blend demo) into ./out/demo.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
scripts/build.sh
./build/experiments/blend demo --out out/demo "$@"
