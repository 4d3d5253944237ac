#!/usr/bin/env bash
# Installs the Debian packages deeptam-edge needs (idempotent: only missing ones, apt-get update
# only when something is missing). Run as root or with sudo.
set -euo pipefail
PACKAGES=(
  cmake ninja-build g++ clang libclang-rt-14-dev
  libeigen3-dev libcli11-dev nlohmann-json3-dev libgtest-dev googletest libbenchmark-dev
  libpng-dev libjpeg-dev zlib1g-dev libsnappy-dev libcamera-dev
  g++-aarch64-linux-gnu g++-arm-linux-gnueabihf qemu-user
  python3 python3-dev python3-numpy python3-torch pybind11-dev python3-pybind11 dpkg-dev
)
# The board builds (presets aarch64, armhf; docs/boards.md): the target's libraries from
# Debian's multiarch packages next to the host's (Multi-Arch: same; apt brings host copies that
# are older to the same version, and removes nothing).
CROSS_ARCHS=(arm64 armhf)
# (libcamera-dev:arm64 too only for -DDEEPTAM_WITH_LIBCAMERA=ON: the presets leave it out.)
CROSS_PACKAGES=(libpng-dev libjpeg62-turbo-dev zlib1g-dev libsnappy-dev)
for a in "${CROSS_ARCHS[@]}"; do
  for p in "${CROSS_PACKAGES[@]}"; do PACKAGES+=("$p:$a"); done
done
# Optional (docs/opencv.md): the cv::Mat adapter (OpenCV core) and the cv::rgbd tracking peer
# (contrib). The build and the tests do not need them; `install-deps.sh --optional` (or
# DEEPTAM_OPTIONAL_DEPS=1) adds them.
OPTIONAL_PACKAGES=(libopencv-core-dev libopencv-contrib-dev)
if [[ ${1:-} == --optional || ${DEEPTAM_OPTIONAL_DEPS:-0} == 1 ]]; then
  PACKAGES+=("${OPTIONAL_PACKAGES[@]}")
fi
SUDO=""
[[ $(id -u) -ne 0 ]] && SUDO="sudo"
foreign=$(dpkg --print-foreign-architectures)
for a in "${CROSS_ARCHS[@]}"; do
  if ! grep -qx "$a" <<<"$foreign"; then
    echo "install-deps: adding the architecture $a (dpkg --add-architecture)"
    $SUDO dpkg --add-architecture "$a"
  fi
done
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "install-deps: installing ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "install-deps: all ${#PACKAGES[@]} packages present"
fi
