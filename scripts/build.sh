#!/usr/bin/env bash
# Configures and builds libblend (Release) into ./build.
# Usage: scripts/build.sh [TARGET...]   (no target: everything — libraries,
# the blend program, tests and benchmarks)
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc 2>/dev/null || echo 2)
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
if [ $# -eq 0 ]; then
  cmake --build build -j"$jobs"
else
  args=()
  for t in "$@"; do args+=(--target "$t"); done
  cmake --build build -j"$jobs" "${args[@]}"
fi
