#!/usr/bin/env bash
# The long runs that do not fit CI's 30 minutes (README): every preset's build and tests, the
# whole suite under ASan+UBSan, and long fuzzing (DEEPTAM_FUZZ_RUNS executions per target).
# Usage: scripts/long-tests.sh [presets] [asan-full] [fuzz-long]   (default: all)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
JOBS=${JOBS:-$(nproc)}
RUNS=${DEEPTAM_FUZZ_RUNS:-1000000}
STAGES=("$@")
((${#STAGES[@]})) || STAGES=(presets asan-full fuzz-long)
start=$(date +%s)
stage() { echo; echo "=== $1 ($(($(date +%s) - start)) s elapsed) ==="; }
for s in "${STAGES[@]}"; do
  case "$s" in
    presets)
      for p in host-debug x86-avx512-ci armhf; do
        stage "preset $p: build + tests"
        cmake --preset "$p" >/dev/null
        cmake --build --preset "$p" -j "$JOBS"
        ctest --preset "$p" -j "$JOBS"
      done
      ;;
    asan-full)
      stage "host-asan: the whole suite under ASan+UBSan"
      cmake --preset host-asan >/dev/null
      cmake --build --preset host-asan -j "$JOBS"
      ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
        ctest --test-dir build/host-asan -j "$JOBS" --output-on-failure
      ;;
    fuzz-long)
      stage "fuzz: $RUNS executions per target"
      cmake --preset fuzz >/dev/null
      cmake --build --preset fuzz -j "$JOBS" --target deeptam_fuzzers
      for f in build/fuzz/tests/fuzz/*_fuzz; do
        name=$(basename "$f")
        corpus=tests/fuzz/corpus/$name
        work=build/fuzz/long_corpus/$name
        mkdir -p "$work"
        echo "--- $name"
        "$f" -runs="$RUNS" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 "$work" \
          $( [[ -d $corpus ]] && echo "$corpus") 2>&1 | grep -E "^(#[0-9]+ +DONE|stat::number_of_executed_units|Done)" || true
      done
      ;;
    *) echo "unknown stage $s (presets asan-full fuzz-long)"; exit 2 ;;
  esac
done
stage "long tests done"
