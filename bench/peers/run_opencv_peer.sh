#!/usr/bin/env bash
# The OpenCV tracking peer (docs/opencv.md, issue #8): builds the cv::rgbd odometry peer and the
# deeptam command, runs RgbdOdometry / RgbdICPOdometry / ICPOdometry frame to frame on 7-Scenes
# RedKitchen (default frames 400:599) at 320x240, and scores every trajectory, and the identity
# (no motion) baseline, with `deeptam eval traj`: drift = RMSE of the 1-second RPE translation.
#   bench/peers/run_opencv_peer.sh            # env: DEEPTAM_BUILD_DIR, DEEPTAM_DATA_DIR, FRAMES, OUT
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build=${DEEPTAM_BUILD_DIR:-$root/build/opencv-peer}
data=${DEEPTAM_DATA_DIR:-$root/../shared/data}
seq=$data/rgbd/7scenes_redkitchen_0000-0599
frames=${FRAMES:-400:599}
out=${OUT:-$build/opencv_peer}

if [[ ! -d $seq ]]; then
  echo "run_opencv_peer: $seq not found (set DEEPTAM_DATA_DIR)" >&2
  exit 1
fi
if [[ ! -f /usr/include/opencv4/opencv2/rgbd.hpp ]]; then
  bash "$root/scripts/install-deps.sh" --optional
fi
if [[ ! -f $build/CMakeCache.txt ]]; then
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
fi
nice -n 10 cmake --build "$build" -j"${JOBS:-2}" --target deeptam_opencv_odometry_peer deeptam_cli
mkdir -p "$out"
"$build/deeptam_opencv_odometry_peer" --sequence "$seq" --frames "$frames" --out "$out" | tee "$out/peer.log"

# figures quoted by issue #8 for frames 400:599 (m/s), shown next to ours for comparison
declare -A issue=([rgbd]=0.042 [rgbd_icp]=0.038 [icp]=0.073 [identity]=0.252)
declare -A cvname=([rgbd]=RgbdOdometry [rgbd_icp]=RgbdICPOdometry [icp]=ICPOdometry [identity]="identity (no motion)")
printf '\n%-22s %14s %12s %12s %10s\n' method "drift m/s" "issue #8" "ATE rmse m" "RPE 1f m"
for m in rgbd rgbd_icp icp identity; do
  "$build/deeptam" eval traj --gt "$seq/groundtruth.txt" --est "$out/$m.txt" --json > "$out/$m.eval.json"
  python3 - "$out/$m.eval.json" "${cvname[$m]}" "${issue[$m]}" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
print(f"{sys.argv[2]:<22} {r['drift_m_per_s']:14.4f} {sys.argv[3]:>12} "
      f"{r['ate']['trans_m']['rmse']:12.4f} {r['rpe_1frame']['trans_m']['rmse']:10.4f}")
PY
done
echo "trajectories and eval JSON: $out"
