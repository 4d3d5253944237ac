#!/usr/bin/env bash
# The weights the DeepTAM authors published, as a deeptam-edge model (docs/weights.md "The
# published weights"):
#   1. gets deeptam_tracker_weights.tgz and deeptam_mapper_weights.tgz (downloaded from the
#      authors' server, or taken from --from DIR when the machine is offline),
#   2. checks them: the expected members (snapshot-300000 / snapshot-800000 .index + .data), no
#      absolute or '..' paths, and the SHA-256 sums if --sha256 FILE is given (the reader then
#      checks every tensor's CRC32C while converting),
#   3. converts tracking (all three levels from the one checkpoint) and the three mapping networks
#      with `deeptam convert --from tf-checkpoint` into OUT/float,
#   4. quantizes them with `deeptam quantize --model-dir`, calibrated on a sequence, into OUT/int8,
#   5. writes OUT/README.md, a model card stub (sources, checksums, commands).
# Then `deeptam run --model deeptam-original` uses OUT/int8 (OUT = models/deeptam-original).
#
# Usage: scripts/get-original-weights.sh [--from DIR] [--sha256 FILE] [--calib SEQ[:A:B]]
#            [--out DIR] [--deeptam PATH] [--work DIR]
set -euo pipefail

URL_BASE=https://lmb.informatik.uni-freiburg.de/people/zhouh/deeptam
TRACKER=deeptam_tracker_weights
MAPPER=deeptam_mapper_weights
TRACKER_CKPT=snapshot-300000
MAPPER_CKPT=snapshot-800000

root=$(cd "$(dirname "$0")/.." && pwd)
data_dir=${DEEPTAM_DATA_DIR:-$root/../shared/data}
from="" sha_file="" out="$root/models/deeptam-original" work=""
calib="$data_dir/rgbd/7scenes_redkitchen_0000-0599:0:99"
deeptam="$root/build/host-release/deeptam"

die() { echo "get-original-weights: $*" >&2; exit 1; }
usage() { sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'; }

while (($#)); do
  case "$1" in
    --from) from=${2:?--from needs a folder}; shift 2 ;;
    --sha256) sha_file=${2:?--sha256 needs a file}; shift 2 ;;
    --calib) calib=${2:?--calib needs a sequence}; shift 2 ;;
    --out) out=${2:?--out needs a folder}; shift 2 ;;
    --deeptam) deeptam=${2:?--deeptam needs a path}; shift 2 ;;
    --work) work=${2:?--work needs a folder}; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) usage >&2; die "unknown argument '$1'" ;;
  esac
done
[[ -x "$deeptam" ]] || die "no deeptam program at $deeptam (build it, or pass --deeptam PATH)"
work=${work:-$out/download}
mkdir -p "$work" "$out"

# 1. The tarballs.
for t in $TRACKER $MAPPER; do
  dest="$work/$t.tgz"
  if [[ -n "$from" ]]; then
    [[ -f "$from/$t.tgz" ]] || die "--from $from has no $t.tgz"
    [[ "$(cd "$from" && pwd)/$t.tgz" -ef "$dest" ]] || cp "$from/$t.tgz" "$dest"
  elif [[ ! -f "$dest" ]]; then
    echo "get-original-weights: downloading $URL_BASE/$t.tgz"
    if command -v curl >/dev/null; then
      curl -fL --retry 2 -o "$dest.part" "$URL_BASE/$t.tgz" ||
        die "download of $t.tgz failed (offline? fetch it elsewhere and pass --from DIR)"
    elif command -v wget >/dev/null; then
      wget -O "$dest.part" "$URL_BASE/$t.tgz" ||
        die "download of $t.tgz failed (offline? fetch it elsewhere and pass --from DIR)"
    else
      die "neither curl nor wget is installed (or pass --from DIR)"
    fi
    mv "$dest.part" "$dest"
  fi
done

# 2. Checks: checksums when given, the members, safe paths.
if [[ -n "$sha_file" ]]; then
  (cd "$work" && sha256sum --check --strict --ignore-missing "$(realpath "$sha_file")") ||
    die "SHA-256 mismatch (see above)"
fi
check_members() {  # tarball top-folder checkpoint
  local list
  list=$(tar -tzf "$1") || die "$1 is not a readable .tgz"
  if grep -qE '(^/|(^|/)\.\.(/|$))' <<<"$list"; then die "$1 holds absolute or '..' paths"; fi
  for ext in index data-00000-of-00001; do
    grep -qx "$2/$3.$ext" <<<"$list" || die "$1 has no $2/$3.$ext (not the published layout)"
  done
}
check_members "$work/$TRACKER.tgz" $TRACKER $TRACKER_CKPT
check_members "$work/$MAPPER.tgz" $MAPPER $MAPPER_CKPT
tar -xzf "$work/$TRACKER.tgz" -C "$work"
tar -xzf "$work/$MAPPER.tgz" -C "$work"

# 3. Conversion (every tensor's CRC32C is verified by the checkpoint reader).
rm -rf "$out/float" "$out/int8"
"$deeptam" convert --from tf-checkpoint "$work/$TRACKER/$TRACKER_CKPT" --arch tracking --out "$out/float"
for arch in mapping_fb mapping_nb mapping_refine; do
  "$deeptam" convert --from tf-checkpoint "$work/$MAPPER/$MAPPER_CKPT" --arch $arch --out "$out/float/$arch.dtq"
done

# 4. Quantization, calibrated through the float pipeline on the sequence.
"$deeptam" quantize --model-dir "$out/float" --calib "$calib" --out "$out/int8"

# 5. Model card stub.
sums=$(cd "$work" && sha256sum $TRACKER.tgz $MAPPER.tgz)
cat >"$out/README.md" <<EOF
# deeptam-original

The weights the DeepTAM authors published (Zhou, Ummenhofer, Brox, ECCV 2018;
github.com/lmb-freiburg/deeptam, tracking/weights and mapping/weights/download_weights.sh),
converted and quantized by \`scripts/get-original-weights.sh\` on $(date -u +%Y-%m-%d). This file is
a stub written by the script: add the validation figures when you have them
(\`deeptam run --model deeptam-original\`, then \`deeptam eval traj\`; docs/validation.md).

* Sources: \`$URL_BASE/$TRACKER.tgz\` ($TRACKER/$TRACKER_CKPT: net_F1..net_M3) and
  \`$URL_BASE/$MAPPER.tgz\` ($MAPPER/$MAPPER_CKPT: net_D_fb, net_D_iter_D_refine,
  .../net_D_single_refine)$( [[ -n "$from" ]] && echo ", taken from \`$from\`" ).
* SHA-256 of the tarballs as used:

\`\`\`
$sums
\`\`\`

* float/: \`deeptam convert --from tf-checkpoint\` (width 1.0, 32 labels, tracking at 80x60,
  160x120, 320x240, mapping at 320x240). The optimizer state in the snapshots is ignored.
* int8/: \`deeptam quantize --model-dir float --calib $calib --out int8\`.
* Licence: the original code is GPL-3.0. The weights are the authors'; check their terms before
  you redistribute them. This folder is not committed to the repository.
EOF
echo "get-original-weights: $out/float and $out/int8 written; model card $out/README.md"
