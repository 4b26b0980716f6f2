#!/usr/bin/env bash
# One-shot set-up for moire_pcl: installs the Debian packages the project needs (when missing),
# then configures and builds everything in Release into ./build.
#   bash scripts/setup.sh            # install + configure + build
#   BUILD_DIR=out bash scripts/setup.sh
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}

PACKAGES=(cmake g++ clang libclang-rt-14-dev make pkg-config
          libpcl-dev libopencv-dev libopencv-contrib-dev libeigen3-dev libflann-dev
          libboost-all-dev libgtest-dev libgmock-dev libbenchmark-dev liboctomap-dev)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "[setup] installing: ${missing[*]}"
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || { echo "[setup] need root (or sudo) to install packages" >&2; exit 1; }
    SUDO="sudo"
  fi
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
else
  echo "[setup] all Debian packages present"
fi

cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release
cmake --build "$BUILD_DIR" -j"$(nproc)"
echo "[setup] built into $BUILD_DIR/ (apps in $BUILD_DIR/bin)"
