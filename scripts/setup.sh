#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Installs (only if missing) the Debian 12 packages hil-bridge builds and tests with.
# Safe to run twice. Needs root (or sudo) only when something is missing.
# Usage: scripts/setup.sh [--build]   (--build: only what building needs, e.g. docker/Dockerfile)
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config clang libclang-rt-14-dev clang-format-14 clang-tidy-14
  libeigen3-dev libboost-dev libspdlog-dev libfmt-dev libtomlplusplus-dev
  libcli11-dev nlohmann-json3-dev libgtest-dev libgmock-dev libbenchmark-dev
  libssl-dev zlib1g-dev i2c-tools libi2c-dev python3 python3-smbus python3-smbus2 tshark musl-tools
  libcomedi-dev python3-comedilib
  crossbuild-essential-arm64 qemu-user-static
  slurmctld slurmd slurm-client munge parallel python3-yaml chromium
)
if [[ ${1:-} == --build ]]; then
  PACKAGES=(
    build-essential cmake pkg-config libeigen3-dev libboost-dev libspdlog-dev libfmt-dev
    libtomlplusplus-dev libcli11-dev nlohmann-json3-dev libgtest-dev libgmock-dev libssl-dev
    zlib1g-dev musl-tools libcomedi-dev
  )
fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

# Node.js and npm install the report's plotting library (web/package-lock.json) at build time:
# Debian's nodejs and npm, unless a node with its npm is already there (NodeSource's nodejs
# package carries npm itself and conflicts with Debian's).
if ! command -v npm >/dev/null 2>&1; then
  missing+=(nodejs npm)
fi

if ((${#missing[@]} == 0)); then
  echo "setup: all ${#PACKAGES[@]} packages present"
  exit 0
fi

echo "setup: installing ${missing[*]}"
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
# tshark asks whether non-root users may capture; answer once, non-interactively.
echo "wireshark-common wireshark-common/install-setuid boolean false" | $SUDO debconf-set-selections
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
