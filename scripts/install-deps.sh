#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Installs every build and test dependency of rigcal on Debian 12 with apt-get.
# Idempotent: packages already present are left as they are.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git clang-format
  libopencv-dev libopencv-contrib-dev
  libeigen3-dev libceres-dev
  libturbojpeg0-dev zlib1g-dev
  googletest libgtest-dev libgmock-dev libbenchmark-dev
  nlohmann-json3-dev libcli11-dev libspdlog-dev libfmt-dev
  libsystemd-dev systemd
  libcamera-dev libcamera-ipa
  qemu-system-x86 busybox-static cpio kmod xz-utils
  python3
  libyaml-cpp-dev python3-mrcal python3-numpy dpkg-dev binutils gdb
  libcpp-httplib-dev libssl-dev
  chromium
  clang libclang-rt-14-dev
  libinih-dev libpng-dev libgoogle-glog-dev
  pybind11-dev python3-dev python3-pytest python3-opencv
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
