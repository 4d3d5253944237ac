#!/usr/bin/env bash
# The int8 calibration set of the shipped models (issue #20, scope 4: calibrate on the whole
# training mix, not one sequence): 7-Scenes redkitchen 0-199 (training frames) and one rendered
# sequence per depth-sensor model and motion profile of the training mix, from training seeds
# (90,000 on; the generalization suite renders from 7,000,000, its selection sets from 8,000,000).
#
#   scripts/calibration_mix.sh [OUT]      # renders once into OUT (default build/calibration_mix)
#
# Prints the --calib arguments of `deeptam quantize --model-dir` (models/deeptam-edge/README.md).
set -euo pipefail
cd "$(dirname "$0")/.."
DT=${DEEPTAM_BIN:-build/host-release/deeptam}
OUT=${1:-build/calibration_mix}
DATA=${DEEPTAM_DATA_DIR:-../shared/data}
FRAMES=24
SENSORS=(exact structured-light tof active-stereo)
# name and deeptam render options per motion (as train/tracking_data.MOTIONS and the suite)
MOTIONS=(mixed handheld fast rotation)
motion_opts() {
  case $1 in
    mixed) echo "--trajectory mixed --fps 10" ;;
    handheld) echo "--trajectory handheld --fps 30 --max-speed 1 --max-angular 60" ;;
    fast) echo "--trajectory handheld --fps 30 --max-speed 3 --max-angular 150 --exact-limits --motion-blur 0.5" ;;
    rotation) echo "--trajectory rotation --fps 30 --max-angular 60 --exact-limits" ;;
  esac
}
[ -x "$DT" ] || { echo "calibration_mix.sh: $DT is not built (cmake --build --preset host-release)" >&2; exit 1; }
mkdir -p "$OUT"
args=("$DATA/rgbd/7scenes_redkitchen_0000-0599:0:199")
for si in "${!SENSORS[@]}"; do
  for mi in "${!MOTIONS[@]}"; do
    s=${SENSORS[$si]} m=${MOTIONS[$mi]}
    d=$OUT/${s}_${m}
    if [ ! -f "$d/scene_0000/groundtruth.txt" ]; then
      # shellcheck disable=SC2046
      "$DT" render --out "$d" --scenes 1 --frames $FRAMES --size 320x240 --seed $((90000 + 10 * si + mi)) \
        --sensor "$s" --quiet $(motion_opts "$m") > "$d.log" 2>&1
    fi
    args+=("$d/scene_0000")
  done
done
echo "${args[@]}"
