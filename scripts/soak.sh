#!/usr/bin/env bash
# Soak (issue #11): 10,000 synthetic frames (rendered on the fly, 320x240) through the int8 full
# loop (tracking + keyframe policy + mapping, lib/system), with random-weight networks
# calibrated and quantized at start-up. Samples VmRSS every SAMPLE frames and checks: no RSS
# growth after WARMUP frames beyond MAX_GROWTH_KIB, no heap allocation inside feed_frame(),
# intact guard zones around the arena (no overrun), no non-finite pose or mapped depth.
# Benchmark-style, not a ctest (tests/reliability/reliability_driver.cc, docs/reliability.md).
# Usage: scripts/soak.sh [driver options, e.g. --width 0.25 --labels 32 --resolution full]
#        env: BUILD (default build/host-release), FRAMES (10000), SAMPLE (500), WARMUP (1000),
#        MAX_GROWTH_KIB (1024), JOBS
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build/host-release}
JOBS=${JOBS:-$(nproc)}
[[ -f $BUILD/build.ninja ]] || cmake --preset host-release -B "$BUILD" >/dev/null
cmake --build "$BUILD" -j "$JOBS" --target reliability_driver >/dev/null
exec "$BUILD/tests/reliability/reliability_driver" soak --frames "${FRAMES:-10000}" \
  --sample-every "${SAMPLE:-500}" --warmup "${WARMUP:-1000}" \
  --max-growth-kib "${MAX_GROWTH_KIB:-1024}" "$@"
