#!/usr/bin/env bash
# Installs the Debian packages libblend needs. Idempotent: when everything is
# already installed it prints one line and touches nothing.
# Usage (as root, or with sudo available): scripts/setup.sh
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build ccache pkg-config lld
  libopenmesh-dev libeigen3-dev libsuitesparse-dev libceres-dev libopenexr-dev
  libgtest-dev libgmock-dev libbenchmark-dev libbenchmark-tools
  libnanoflann-dev nlohmann-json3-dev libcli11-dev libssl-dev
  libcgal-dev libpng-dev libopenblas-pthread-dev
  python3-dev pybind11-dev python3-numpy python3-scipy python3-pytest python3-matplotlib
  libjs-three libstb-dev fonts-dejavu-core chromium snakemake
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} packages already installed"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
    echo "setup: need root (or sudo) to install: ${missing[*]}" >&2
    exit 1
  fi
fi
echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "setup: done"
