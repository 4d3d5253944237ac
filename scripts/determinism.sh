#!/usr/bin/env bash
# Determinism (issue #11): the int8 full loop (tracking + mapping, lib/system) on one synthetic
# sequence must write bit-identical trajectories and keyframe depth maps on every kernel path:
# reference, sse41, avx2, avx512vnni natively (paths this CPU lacks are listed as n/a), and the
# aarch64 build's reference, neon, neon_dot under qemu-aarch64 (-cpu max). Outputs are compared
# by sha256 (tests/reliability/reliability_driver.cc writes them; docs/reliability.md).
# Each path runs at 1 thread, and the default path (no DEEPTAM_ISA) of each architecture also at
# 2, 3 and 4 threads (the engine's pool and the cost volumes): every row must be identical.
# Then the loop with background mapping (--exercise-mapping 1 --background-lag 2: keyframes made
# and mapped on their own thread and pool, active 2 frames later) at 1-4 threads natively and 2
# and 4 under qemu: a second group of rows, identical among themselves.
# Usage: scripts/determinism.sh        env: BUILD (host tree, default build/host-release),
#        ARM_BUILD (default build/aarch64), FRAMES (default 40), JOBS
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build/host-release}
ARM_BUILD=${ARM_BUILD:-build/aarch64}
FRAMES=${FRAMES:-40}
JOBS=${JOBS:-$(nproc)}
WORK=$BUILD/determinism
[[ -f $BUILD/build.ninja ]] || cmake --preset host-release -B "$BUILD" >/dev/null
[[ -f $ARM_BUILD/build.ninja ]] || cmake --preset aarch64 -B "$ARM_BUILD" >/dev/null
cmake --build "$BUILD" -j "$JOBS" --target reliability_driver >/dev/null
cmake --build "$ARM_BUILD" -j "$JOBS" --target reliability_driver >/dev/null
HOST=$BUILD/tests/reliability/reliability_driver
ARM=$ARM_BUILD/tests/reliability/reliability_driver
rm -rf "$WORK"
mkdir -p "$WORK"
"$HOST" prepare --out "$WORK/data" --frames "$FRAMES"

declare -A TRAJ DEPTH
ref=""
status=0
printf '\n%-8s %-10s %-7s %-16s %-16s %-4s %s\n' arch path threads trajectory_sha256 depth_sha256 kfs note
row() {  # arch isa threads command...   (isa "default": no DEEPTAM_ISA)
  local arch=$1 isa=$2 threads=$3; shift 3
  local out=$WORK/out_${arch}_${isa}_t$threads$SUFFIX log=$WORK/${arch}_${isa}_t$threads$SUFFIX.log
  local env=(env)
  [[ $isa == default ]] || env=(env DEEPTAM_ISA="$isa")
  if ! "${env[@]}" "$@" run --data "$WORK/data" --out "$out" --threads "$threads" "${EXTRA[@]}" >"$log" 2>&1; then
    if grep -q "DEEPTAM_ISA" "$log"; then
      printf '%-8s %-10s %-7s %-16s %-16s %-4s %s\n' "$arch" "$isa" "$threads" n/a n/a - "$(tail -1 "$log" | cut -c1-90)"
      return
    fi
    echo "run failed ($arch $isa):"; cat "$log"; status=1; return
  fi
  local t d n
  t=$(sha256sum <"$out/trajectory.txt" | cut -c1-16)
  d=$(cd "$out/keyframes" && sha256sum -- * | sha256sum | cut -c1-16)
  n=$(ls "$out/keyframes" | wc -l)
  printf '%-8s %-10s %-7s %-16s %-16s %-4s %s\n' "$arch" "$isa" "$threads" "$t" "$d" "$n" "$(sed -n 's/.*first conv kernel \([^;]*\);.*/\1/p' "$log")"
  if [[ -z $ref ]]; then ref="$t $d"; refname="$arch/$isa/$threads"; refout=$out
  elif [[ "$t $d" != "$ref" ]]; then
    echo "MISMATCH: $arch/$isa/$threads threads differs from $refname"; status=1
    diff <(cut -d' ' -f1-13 "$refout/trajectory.txt") \
         <(cut -d' ' -f1-13 "$out/trajectory.txt") | head -4 || true
  fi
}
EXTRA=() SUFFIX=""
for isa in reference sse41 avx2 avx512vnni; do row x86_64 "$isa" 1 "$HOST"; done
for t in 2 3 4; do row x86_64 default "$t" "$HOST"; done
source scripts/lib/qemu_root.sh
QEMU=(qemu-aarch64 -L "$(qemu_root aarch64-linux-gnu)" -cpu max)
for isa in reference neon neon_dot; do row aarch64 "$isa" 1 "${QEMU[@]}" "$ARM"; done
for t in 2 3 4; do row aarch64 default "$t" "${QEMU[@]}" "$ARM"; done
echo "background mapping (--exercise-mapping 1 --background-lag 2: keyframes made and mapped):"
EXTRA=(--exercise-mapping 1 --background-lag 2) SUFFIX=_bg ref=""
for t in 1 2 3 4; do row x86_64 default "$t" "$HOST"; done
for t in 2 4; do row aarch64 default "$t" "${QEMU[@]}" "$ARM"; done
echo
sed -n 1p "$WORK/x86_64_reference_t1.log"
if ((status == 0)); then echo "all identical"; else echo "NOT identical"; fi
exit $status
