#!/usr/bin/env bash
# The board build end to end (issue #23): `deeptam run` of the cross-built command under qemu
# must write the same bytes as the x86 build: trajectory.txt and every keyframe depth map and
# preview (OUT/keyframes/*.png). summary.json is not compared (it holds timings). Modes:
#   tracking  --tracking-only on 7-Scenes RedKitchen frames FRAMES
#   mapping   --mapping-only --poses gt on the same frames
#   sample    the full loop (tracking and mapping) on SAMPLE_FRAMES (default 10) frames that the
#             host renders (deeptam render, 320x240, 1 fps: 3 keyframes, 2 of them mapped; no
#             data needed: the CI form)
# tracking and mapping are SKIPPED (reported, exit 0) when the data is absent (DEEPTAM_DATA_DIR,
# default ../shared/data).
# Usage: scripts/cross-run.sh [aarch64|armhf] [tracking] [mapping] [sample]
#        (default: aarch64 tracking mapping)
# env: FRAMES (default 400:449), BUILD (host tree, default build/host-release),
#      CROSS_BUILD (default build/<preset>), QEMU_CPU (default max / cortex-a15), JOBS
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/lib/qemu_root.sh
ARCH=${1:-aarch64}
shift || true
MODES=("$@")
((${#MODES[@]})) || MODES=(tracking mapping)
FRAMES=${FRAMES:-400:449}
BUILD=${BUILD:-build/host-release}
CROSS_BUILD=${CROSS_BUILD:-build/$ARCH}
JOBS=${JOBS:-$(nproc)}
DATA=${DEEPTAM_DATA_DIR:-../shared/data}
SEQ=$DATA/rgbd/7scenes_redkitchen_0000-0599
case "$ARCH" in
  aarch64) QEMU=(qemu-aarch64 -L "$(qemu_root aarch64-linux-gnu)" -cpu "${QEMU_CPU:-max}") ;;
  armhf) QEMU=(qemu-arm -L "$(qemu_root arm-linux-gnueabihf)" -cpu "${QEMU_CPU:-cortex-a15}") ;;
  *) echo "cross-run: unknown architecture '$ARCH' (aarch64 or armhf)"; exit 2 ;;
esac
[[ -f $BUILD/build.ninja ]] || cmake --preset host-release -B "$BUILD" >/dev/null
[[ -f $CROSS_BUILD/build.ninja ]] || cmake --preset "$ARCH" -B "$CROSS_BUILD" >/dev/null
cmake --build "$BUILD" -j "$JOBS" --target deeptam_cli >/dev/null
cmake --build "$CROSS_BUILD" -j "$JOBS" --target deeptam_cli >/dev/null
WORK=$CROSS_BUILD/cross-run
rm -rf "$WORK" && mkdir -p "$WORK"
status=0
for mode in "${MODES[@]}"; do
  seq=$SEQ
  case "$mode" in
    tracking) args=(--frames "$FRAMES" --tracking-only) ;;
    mapping) args=(--frames "$FRAMES" --mapping-only --poses gt) ;;
    sample)
      args=()
      seq=$WORK/sample/scene_0000
      "$BUILD/deeptam" render --out "$WORK/sample" --scenes 1 --frames "${SAMPLE_FRAMES:-10}" \
        --size 320x240 --fps 1 --seed 23 >/dev/null ;;
    *) echo "cross-run: unknown mode '$mode' (tracking, mapping or sample)"; exit 2 ;;
  esac
  if [[ ! -f $seq/rgb.txt ]]; then
    echo "cross-run: $mode SKIPPED ($seq not found; set DEEPTAM_DATA_DIR)"
    continue
  fi
  for side in x86 "$ARCH"; do
    cmd=("$BUILD/deeptam")
    [[ $side == x86 ]] || cmd=("${QEMU[@]}" "$CROSS_BUILD/deeptam")
    t0=$(date +%s)
    "${cmd[@]}" run --sequence "$seq" "${args[@]}" --quiet \
      --out "$WORK/$mode.$side" >"$WORK/$mode.$side.log" 2>&1 ||
      { echo "cross-run: $side $mode failed:"; cat "$WORK/$mode.$side.log"; exit 1; }
    echo "$mode $side: $(tail -1 "$WORK/$mode.$side.log" | cut -c1-100) ($(($(date +%s) - t0)) s)"
  done
  a=$WORK/$mode.x86 b=$WORK/$mode.$ARCH
  files=$(cd "$a" && find . -type f ! -name summary.json | sort)
  if [[ $files != "$(cd "$b" && find . -type f ! -name summary.json | sort)" ]]; then
    echo "cross-run: $mode: the two runs wrote different files"; status=1; continue
  fi
  n=0 differ=0
  for f in $files; do
    n=$((n + 1))
    cmp -s "$a/$f" "$b/$f" || { echo "  differs: $f"; differ=$((differ + 1)); }
  done
  if ((differ)); then
    echo "cross-run: $mode: $differ of $n files differ ($ARCH vs x86)"; status=1
  else
    echo "cross-run: $mode: $n files byte-identical ($ARCH vs x86; sha256 of their sha256 list $(cd "$a" && sha256sum $files | sha256sum | cut -c1-16))"
  fi
done
exit $status
