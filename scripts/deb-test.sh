#!/usr/bin/env bash
# The board package in a root of its own (issue #23, docs/boards.md): builds the .deb of a cross
# preset, downloads exactly the Debian packages its Depends names (and theirs, recursively: what
# apt would install on the board; first alternative of an "a | b"), unpacks them and the .deb
# with dpkg-deb -x into an empty ROOT, checks that every shared library the command needs is in
# ROOT, then runs under qemu -L ROOT:
#   deeptam --version; deeptam info on a shipped model; deeptam run on the bundled sequence.
# Usage: scripts/deb-test.sh [aarch64|armhf]   (default aarch64)
# env: BUILD (default build/<preset>), HOST_BUILD (default build/host-release), JOBS
set -euo pipefail
cd "$(dirname "$0")/.."
PRESET=${1:-aarch64}
case "$PRESET" in
  aarch64) ARCH=arm64 TRIPLET=aarch64-linux-gnu QEMU=(qemu-aarch64 -cpu max) ;;
  armhf) ARCH=armhf TRIPLET=arm-linux-gnueabihf QEMU=(qemu-arm -cpu cortex-a15) ;;
  *) echo "deb-test: unknown preset '$PRESET' (aarch64 or armhf)"; exit 2 ;;
esac
BUILD=${BUILD:-build/$PRESET}
JOBS=${JOBS:-$(nproc)}
HOST_BUILD=${HOST_BUILD:-build/host-release}
[[ -f $BUILD/build.ninja ]] || cmake --preset "$PRESET" -B "$BUILD" >/dev/null
# The packaged sample sequence is rendered by the host's command (seconds; minutes under qemu).
[[ -f $HOST_BUILD/build.ninja ]] || cmake --preset host-release -B "$HOST_BUILD" >/dev/null
cmake --build "$HOST_BUILD" -j "$JOBS" --target deeptam_cli >/dev/null
cmake "$BUILD" -DDEEPTAM_SAMPLE_RENDERER="$PWD/$HOST_BUILD/deeptam" >/dev/null
# What the package installs (the tests and examples are not part of it).
cmake --build "$BUILD" -j "$JOBS" --target deeptam_cli deeptam deeptam_capture_v4l2 \
  $(grep -q '^build ports/capture/libcamera/libdeeptam_capture_libcamera.a' "$BUILD/build.ninja" &&
    echo deeptam_capture_libcamera) >/dev/null
rm -rf "$BUILD/packages"
(cd "$BUILD" && cpack -G DEB >cpack.log 2>&1) || { tail -30 "$BUILD/cpack.log"; exit 1; }
DEB=$(ls "$BUILD"/packages/deeptam_*_"$ARCH".deb)
echo "deb-test: $DEB ($(stat -c %s "$DEB") bytes)"
dpkg-deb -f "$DEB" Package Version Architecture Depends Installed-Size
WORK=$BUILD/deb-test
ROOT=$WORK/root
rm -rf "$WORK" && mkdir -p "$ROOT" "$WORK/debs"
# The dependency closure: Depends and Pre-Depends of the package, then of each dependency.
deps=$(python3 - "$ARCH" "$(dpkg-deb -f "$DEB" Depends)" <<'PY'
import re, subprocess, sys
arch, top = sys.argv[1], sys.argv[2]
def names(field):
    out = []
    for group in filter(None, (g.strip() for g in field.split(","))):
        first = group.split("|")[0].strip()          # the first alternative
        out.append(re.split(r"[\s(:]", first)[0])
    return out
seen, todo = {}, names(top)
while todo:
    p = todo.pop()
    if p in seen:
        continue
    info = subprocess.run(["apt-cache", "show", "--no-all-versions", f"{p}:{arch}"],
                          capture_output=True, text=True).stdout
    if not info:  # arch: all packages have no :ARCH entry
        info = subprocess.run(["apt-cache", "show", "--no-all-versions", p],
                              capture_output=True, text=True).stdout
    if not info:
        sys.exit(f"deb-test: no Debian package '{p}' for {arch}")
    fields = dict(re.findall(r"^([A-Za-z-]+): (.*)$", info, re.M))
    seen[p] = p if fields.get("Architecture") == "all" else f"{p}:{arch}"
    todo += names(fields.get("Pre-Depends", "")) + names(fields.get("Depends", ""))
print("\n".join(sorted(seen.values())))
PY
)
echo "deb-test: $(wc -l <<<"$deps") packages in the dependency closure: $(tr '\n' ' ' <<<"$deps")"
(cd "$WORK/debs" && apt-get download -qq $deps)
for d in "$WORK"/debs/*.deb "$DEB"; do dpkg-deb -x "$d" "$ROOT"; done
echo "deb-test: ROOT holds $(find "$ROOT" -type f | wc -l) files, $(du -sh "$ROOT" | cut -f1)"
# Every DT_NEEDED of the command, recursively, must be a file in ROOT (qemu would otherwise fall
# back to the host's multiarch copies and hide a missing dependency).
need=(usr/bin/deeptam) checked=" " missing=0
while ((${#need[@]})); do
  f=${need[0]}
  need=("${need[@]:1}")
  for lib in $(readelf -d "$ROOT/$f" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p'); do
    [[ $checked == *" $lib "* ]] && continue
    checked+="$lib "
    found=""
    for dir in lib/$TRIPLET usr/lib/$TRIPLET lib usr/lib; do
      [[ -e $ROOT/$dir/$lib ]] && { found=$dir/$lib; break; }
    done
    if [[ -z $found ]]; then echo "deb-test: $lib (needed by $f) is not in ROOT"; missing=1
    else need+=("$found"); fi
  done
done
((missing == 0)) || exit 1
echo "deb-test: all $(wc -w <<<"$checked") shared libraries the command needs are in ROOT"
run() { echo "\$ ${QEMU[*]} -L ROOT $*"; "${QEMU[@]}" -L "$ROOT" "$@"; }
run "$ROOT/usr/bin/deeptam" --version
run "$ROOT/usr/bin/deeptam" info "$ROOT/usr/share/deeptam/models/deeptam-edge/int8/tracking1.dtq" \
  >"$WORK/info.txt"
head -8 "$WORK/info.txt"; echo "... ($(wc -l <"$WORK/info.txt") lines)"
run "$ROOT/usr/bin/deeptam" run --sequence "$ROOT/usr/share/deeptam/samples/scene_0000" --quiet \
  --out "$WORK/run"
[[ $(grep -vc '^#' "$WORK/run/trajectory.txt") -eq 12 ]] || { echo "deb-test: expected 12 poses"; exit 1; }
echo "deb-test: passed ($DEB)"
