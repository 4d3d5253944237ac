#!/usr/bin/env bash
# Makes models/deeptam-full/float/ (float32 .dtq, not committed: 76 MB) from committed weights and
# checks it against models/deeptam-full/float.sha256. models/deeptam-full/README.md explains.
#
#   scripts/make-full-float.sh [BUILD_DIR]      (default build/host-release; needs its deeptam CLI)
#
# Every network is deeptam-edge's width-0.5 network (models/_training/, fp16) widened to width 1.0
# by train/widen.py: function-preserving, fixed seed, so the same bytes on every machine.
# train.widen needs Debian's python3-torch (scripts/install-deps.sh --optional).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build/host-release}
CLI=$BUILD/deeptam
PY=/usr/bin/python3
OUT=models/deeptam-full/float
WORK=build/deeptam-full             # widened fp16 npz; paths are relative: the .dtq records them
[[ -x $CLI ]] || { echo "make-full-float.sh: no $CLI (build first: cmake --preset host-release && cmake --build build/host-release)" >&2; exit 1; }
$PY -c 'import torch' 2>/dev/null || { echo "make-full-float.sh: $PY has no torch (apt-get install python3-torch, or scripts/install-deps.sh --optional)" >&2; exit 1; }
mkdir -p "$OUT" "$WORK"

T=models/_training
widen() {   # arch, narrow npz
  echo "widen $1 <- $2"
  OMP_NUM_THREADS=2 $PY -m train.widen --arch "$1" --npz "$2" --out "$WORK/$1.npz" > /dev/null
}
widen tracking1 $T/tracking_l1_w0.5_ft/debiased/tracking1.npz
widen tracking2 $T/tracking_l2_w0.5/debiased/tracking2.npz
widen tracking3 $T/tracking_l3_w0.5/best/tracking3.npz
widen mapping_fb $T/mapping_fb_w0.5_L32/mapping_fb.npz      # 32 labels, converted at 320x240

for a in tracking1 tracking2 tracking3 mapping_fb; do
  "$CLI" convert $WORK/$a.npz --arch $a --width 1.0 --out $OUT/$a.dtq
done
sha256sum -c models/deeptam-full/float.sha256
echo "make-full-float.sh: $OUT is ready (deeptam run --model deeptam-full --precision float)"
