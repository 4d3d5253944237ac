#!/usr/bin/env bash
# clang-tidy (the repository's .clang-tidy) over the translation units of lib/ and ports/, read
# from the compile commands of a configured build (default build/host-release). Fails when any
# check reports a warning; prints each one.
# Usage: scripts/tidy.sh [FILE.cc...]
# env: BUILD (default build/host-release), CLANG_TIDY (default clang-tidy-14), JOBS (default nproc),
#      DEEPTAM_TIDY=changed: only the lib/ and ports/ .cc files changed against DEEPTAM_TIDY_BASE
#      (default main), committed or not, and those that include a changed header directly.
# A whole run (87 files; the Eigen-heavy ones take longest) is 72 s on two idle cores.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build/host-release}
CLANG_TIDY=${CLANG_TIDY:-clang-tidy-14}
JOBS=${JOBS:-$(nproc)}
command -v "$CLANG_TIDY" >/dev/null || { echo "tidy.sh: $CLANG_TIDY not found (scripts/install-deps.sh)"; exit 2; }
[[ -f $BUILD/compile_commands.json ]] || { echo "tidy.sh: no $BUILD/compile_commands.json (cmake --preset host-release)"; exit 2; }
root=$(pwd)
mapfile -t all < <(python3 -c '
import json, sys
root = sys.argv[2] + "/"
for e in json.load(open(sys.argv[1])):
    f = e["file"]
    if f.startswith(root + "lib/") or f.startswith(root + "ports/"):
        print(f[len(root):])' "$BUILD/compile_commands.json" "$root" | sort -u)
if (($#)); then
  files=("$@")
elif [[ ${DEEPTAM_TIDY:-all} == changed ]]; then
  base=${DEEPTAM_TIDY_BASE:-main}
  mapfile -t changed < <({ git diff --name-only "$base"...HEAD; git diff --name-only HEAD; } | sort -u)
  # A changed header brings in the lib/ and ports/ files that include it (by its include path).
  users=()
  for h in "${changed[@]}"; do
    [[ $h == *.h && -f $h ]] || continue
    inc=${h#lib/include/}
    mapfile -t -O "${#users[@]}" users < <(grep -lF "#include \"$inc\"" "${all[@]}" || true)
  done
  mapfile -t files < <(comm -12 <(printf '%s\n' "${all[@]}") \
                                <(printf '%s\n' "${changed[@]}" "${users[@]}" | sort -u))
else
  files=("${all[@]}")
fi
if ((${#files[@]} == 0)); then echo "tidy.sh: no lib/ or ports/ file to check"; exit 0; fi
start=$(date +%s)
out=$(printf '%s\0' "${files[@]}" | xargs -0 -P "$JOBS" -n 1 "$CLANG_TIDY" -p "$BUILD" --quiet 2>/dev/null || true)
# A header's warning comes once per TU that includes it: each is printed once.
found=$(grep -E ': (warning|error): ' <<<"$out" | sed "s|^$root/||" | sort -u || true)
[[ -z $found ]] || echo "$found"
n=$(grep -c . <<<"$found" || true)
echo "tidy.sh: ${#files[@]} files, $n warning(s), $(($(date +%s) - start)) s"
((n == 0))
