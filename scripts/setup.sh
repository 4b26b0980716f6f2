#!/usr/bin/env bash
# One-shot set-up for moire_pcl: installs the Debian packages the project needs (when missing),
# then configures and builds everything in Release into ./build.
#   bash scripts/setup.sh            # install + configure + build
#   BUILD_DIR=out bash scripts/setup.sh
#   MOIRE_WITH_ROS=1 bash scripts/setup.sh   # also Debian's ROS 1 and the ROS component (docs/ros.md)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}

PACKAGES=(cmake g++ clang libclang-rt-14-dev make pkg-config
          libpcl-dev libopencv-dev libopencv-contrib-dev libeigen3-dev libflann-dev
          libboost-all-dev libgtest-dev libgmock-dev libbenchmark-dev liboctomap-dev)
# Opt-in: the ROS 1 libraries the component builds on (72 new packages on this image, about 45 s)
# and the two tools its tests use when present (rosbag info, rosmaster: 14 more, 20 s);
# the build then requires them (MOIRE_PCL_WITH_ROS=ON) instead of skipping the component.
CMAKE_ROS=()
if [ "${MOIRE_WITH_ROS:-0}" = 1 ]; then
  PACKAGES+=(libroscpp-dev librosbag-storage-dev libsensor-msgs-dev libtf2-msgs-dev libpcl-conversions-dev
             python3-rosbag python3-rosmaster)
  CMAKE_ROS=(-DMOIRE_PCL_WITH_ROS=ON)
fi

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

cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release "${CMAKE_ROS[@]}"
cmake --build "$BUILD_DIR" -j"$(nproc)"
echo "[setup] built into $BUILD_DIR/ (apps in $BUILD_DIR/bin)"
