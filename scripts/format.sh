#!/usr/bin/env bash
# clang-format (the repository's .clang-format) over every C/C++ file of the product and its tests:
# lib/ ports/ host/ cli/ quant/ bench/ examples/ python/ tests/ (tracked files only).
# Usage: scripts/format.sh            rewrite the files in place
#        scripts/format.sh --check    change nothing; list each file that differs with its count of
#                                     changed lines, exit 1 if any does (the lint stage of test.sh)
#        scripts/format.sh [--check] FILE...   only these files
# env: CLANG_FORMAT (default clang-format-14: another version formats some constructs differently),
#      JOBS (default nproc)
set -euo pipefail
cd "$(dirname "$0")/.."
CLANG_FORMAT=${CLANG_FORMAT:-clang-format-14}
JOBS=${JOBS:-$(nproc)}
command -v "$CLANG_FORMAT" >/dev/null || { echo "format.sh: $CLANG_FORMAT not found (scripts/install-deps.sh)"; exit 2; }
check=0
if [[ ${1:-} == --check ]]; then check=1; shift; fi
if (($#)); then
  files=("$@")
else
  mapfile -t files < <(git ls-files -- lib ports host cli quant bench examples python tests |
                         grep -E '\.(h|hpp|c|cc|cpp)$')
fi
((${#files[@]})) || { echo "format.sh: no files"; exit 0; }

if ((check == 0)); then
  printf '%s\0' "${files[@]}" | xargs -0 -P "$JOBS" -n 16 "$CLANG_FORMAT" -i --style=file
  echo "format.sh: formatted ${#files[@]} files"
  exit 0
fi

# One line per file that would change: "<changed lines> <file>".
# shellcheck disable=SC2016
report=$(printf '%s\0' "${files[@]}" | xargs -0 -P "$JOBS" -n 1 sh -c '
  n=$("$0" --style=file "$1" | diff -U0 "$1" - | grep -c "^-[^-]" || true)
  [ "$n" -gt 0 ] && echo "$n $1" || true' "$CLANG_FORMAT" | sort -k2)
if [[ -z $report ]]; then
  echo "format.sh: ${#files[@]} files, all formatted"
  exit 0
fi
echo "$report"
awk -v total="${#files[@]}" '{n += $1; f++} END {
  printf "format.sh: %d of %d files differ from .clang-format (%d lines); scripts/format.sh fixes them\n", f, total, n}' <<<"$report"
exit 1
