#!/usr/bin/env bash
# The main job (README command 1): installs what is missing, builds host-release, and runs the
# embedded default -- the shipped deeptam-edge int8 model (models/deeptam-edge/, model card
# there) -- on a generated sequence (deeptam render: exact depth and poses), tracking with
# ground-truth-depth keyframes. Prints speed (deeptam run) and accuracy against the ground truth
# (deeptam eval traj), beside the no-motion baseline and the float32 model. When the shared
# 7-Scenes sequence is present (DEEPTAM_DATA_DIR, default ../shared/data) it also runs there.
# Finally the inference-core round trip (deeptam demo: arena sizing, int8 vs float32 SQNR).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake --preset host-release >/dev/null
cmake --build --preset host-release -j "${JOBS:-$(nproc)}" --target deeptam_cli
B=build/host-release
DT=$B/deeptam
OUT=$B/demo
mkdir -p "$OUT"

# A generated sequence: 1 scene, 150 frames at 30 Hz, handheld motion, sensor-like depth.
SEQ=$OUT/sequence
if [ ! -f "$SEQ/scene_0000/groundtruth.txt" ]; then
  "$DT" render --out "$SEQ" --scenes 1 --frames 150 --size 320x240 --seed 11 --fps 30 \
    --trajectory handheld --quiet > "$OUT/render.log"
fi

track() {  # $1 sequence, $2 label, $3.. extra run options
  local seq=$1 label=$2
  shift 2
  "$DT" run --tracking-only --sequence "$seq" --out "$OUT/$label" --quiet "$@"
  "$DT" eval traj --gt "$seq/groundtruth.txt" --est "$OUT/$label/trajectory.txt" --json \
    > "$OUT/$label/eval.json"
  python3 - "$OUT/$label" "$label" <<'EOF'
import json, sys
d, label = sys.argv[1], sys.argv[2]
s, e = json.load(open(d + '/summary.json')), json.load(open(d + '/eval.json'))
ms = s['ms_per_frame']['track']
print('%-12s drift %.3f m/s  ATE %.3f m  tracking %6.2f ms/frame  (%d frames, %d keyframes, '
      'tracking levels %s, arena %d bytes)' % (label, e['drift_m_per_s'], e['ate']['trans_m']['rmse'], ms,
      s['frames'], s['keyframes'], s.get('tracking_levels', '?'), s['arena_bytes']))
EOF
}

echo "== deeptam-edge on a generated sequence ($SEQ/scene_0000) =="
track "$SEQ/scene_0000" edge-int8 --model deeptam-edge --precision int8
track "$SEQ/scene_0000" edge-float --model deeptam-edge --precision float
# The no-motion baseline: every frame at the first pose.
awk '!/^#/ { if (p == "") p = $2" "$3" "$4" "$5" "$6" "$7" "$8; print $1" "p }' \
  "$SEQ/scene_0000/groundtruth.txt" > "$OUT/identity.txt"
"$DT" eval traj --gt "$SEQ/scene_0000/groundtruth.txt" --est "$OUT/identity.txt" --json |
  python3 -c "import json,sys; e=json.load(sys.stdin); print('%-12s drift %.3f m/s  ATE %.3f m' % ('identity', e['drift_m_per_s'], e['ate']['trans_m']['rmse']))"

DATA=${DEEPTAM_DATA_DIR:-../shared/data}
KIT=$DATA/rgbd/7scenes_redkitchen_0000-0599
if [ -d "$KIT" ]; then
  echo "== deeptam-edge on 7-Scenes redkitchen frames 400-599 (real Kinect data) =="
  track "$KIT" kitchen-int8 --model deeptam-edge --precision int8 --frames 400:599
fi

echo "== inference core round trip =="
"$DT" demo --out "$OUT/core"
