#!/usr/bin/env bash
# Configures and builds libblend (Release) into ./build.
# Usage: scripts/build.sh [TARGET...]   (no target: everything — libraries,
# the blend program, tests and benchmarks)
# Ninja when installed (scripts/setup.sh installs it): it compiles the
# sources of a library while the libraries it depends on still build, which
# make does not; an existing build folder keeps the generator it has.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc 2>/dev/null || echo 2)
generator=()
if [ ! -f build/CMakeCache.txt ] && command -v ninja >/dev/null 2>&1; then
  generator=(-G Ninja)
fi
cmake -S . -B build "${generator[@]}" -DCMAKE_BUILD_TYPE=Release >/dev/null
if [ $# -eq 0 ]; then
  cmake --build build -j"$jobs"
else
  args=()
  for t in "$@"; do args+=(--target "$t"); done
  cmake --build build -j"$jobs" "${args[@]}"
fi
