#!/usr/bin/env bash
# The libcamera frame source (ports/capture/libcamera) against a current libcamera, not only
# Debian bookworm's 0.0.3 (issue #23; boards' distributions ship newer ones, Raspberry Pi OS
# its own fork). libcamera is not built: meson configures the checkout and generates its
# headers (version.h, formats.h, control_ids.h, property_ids.h), pkg-config finds the
# uninstalled libcamera.pc, and the project compiles the adapter and the libcamera test
# against them with its usual flags and -Werror. Nothing of libcamera enters the repository.
# Usage: LIBCAMERA_SRC=/path/to/libcamera scripts/libcamera-current.sh
#        (a git checkout; SKIPPED without one). meson, ply, jinja2 and pyyaml come from PyPI
#        into a virtual environment under build/ when meson is not on PATH.
set -euo pipefail
cd "$(dirname "$0")/.."
JOBS=${JOBS:-$(nproc)}
if [[ -z ${LIBCAMERA_SRC:-} || ! -f ${LIBCAMERA_SRC}/meson.build ]]; then
  echo "libcamera-current: SKIPPED (set LIBCAMERA_SRC to a libcamera checkout," \
       "git clone https://git.libcamera.org/libcamera/libcamera.git)"
  exit 0
fi
WORK=$PWD/build/libcamera-current
mkdir -p "$WORK"
if ! command -v meson >/dev/null; then
  [[ -x $WORK/venv/bin/meson ]] || { python3 -m venv "$WORK/venv" &&
    "$WORK/venv/bin/pip" install -q meson ply jinja2 pyyaml; }
  export PATH=$WORK/venv/bin:$PATH
fi
rm -rf "$WORK/meson"
# Only the library's configuration: no pipelines, IPAs, applications or optional dependencies.
meson setup "$WORK/meson" "$LIBCAMERA_SRC" -Dpipelines=[] -Dipas=[] -Dcam=disabled \
  -Dqcam=disabled -Dgstreamer=disabled -Dv4l2=false -Dlc-compliance=disabled -Dtest=false \
  -Ddocumentation=disabled -Dpycamera=disabled -Dtracing=disabled -Dudev=disabled \
  -Dlibdw=disabled -Dlibunwind=disabled >"$WORK/meson-setup.log" 2>&1 ||
  { tail -30 "$WORK/meson-setup.log"; exit 1; }
ninja -C "$WORK/meson" include/libcamera/formats.h include/libcamera/control_ids.h \
  include/libcamera/property_ids.h >/dev/null
export PKG_CONFIG_PATH=$WORK/meson/meson-uninstalled
version=$(pkg-config --modversion libcamera)
echo "libcamera-current: libcamera $version ($(git -C "$LIBCAMERA_SRC" describe --tags 2>/dev/null || echo no git))"
cmake -S . -B "$WORK/deeptam" -G Ninja -DCMAKE_BUILD_TYPE=Release -DDEEPTAM_WERROR=ON \
  -DDEEPTAM_WITH_LIBCAMERA=ON -DDEEPTAM_BUILD_TOOLS=OFF -DDEEPTAM_BUILD_EXAMPLES=OFF \
  >"$WORK/cmake.log" || { cat "$WORK/cmake.log"; exit 1; }
grep -F "libcamera frame source: ON (libcamera $version)" "$WORK/cmake.log"
# The adapter's and the test's objects (compiled, not linked: libcamera itself is not built).
cmake --build "$WORK/deeptam" -j "$JOBS" --target \
  ports/capture/libcamera/CMakeFiles/deeptam_capture_libcamera.dir/libcamera_source.cc.o \
  tests/CMakeFiles/libcamera_test.dir/capture/libcamera_test.cc.o
echo "libcamera-current: ports/capture/libcamera and tests/capture/libcamera_test.cc compile against libcamera $version"
