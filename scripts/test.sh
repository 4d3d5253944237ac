#!/usr/bin/env bash
# The test command (README, .ci/run): installs what is missing, then builds and runs
#   1. host-release: the whole suite (ctest), then the int8 full loop at 1-4 threads (identical)
#   2. host-asan: core, kernel and weight-loader tests under AddressSanitizer + UndefinedBehaviorSanitizer
#      (clang; the same build holds the fuzzers of stage 4, so the library is compiled once for both)
#   3. aarch64: core + kernel tests cross-compiled and run under qemu-aarch64 (-cpu max), then
#      the ARM kernel test again under -cpu cortex-a53 (plain NEON, no dot product), the
#      end-to-end loop at 1-4 threads under qemu (mapping inside the frame and in the background;
#      identical outputs per pair), and the board build's short
#      form: the cross-built deeptam command, the V4L2 capture test and one `deeptam run` compared
#      with x86 byte for byte
#   4. fuzz: every libFuzzer target for DEEPTAM_FUZZ_SECONDS (default 10 s each; 6 targets, ~1 min)
#   0. lint (first, it is the quickest to fail; under 2 min on 2 idle cores): scripts/format.sh --check,
#      clang-tidy with the repository's .clang-tidy on lib/ and ports/ (DEEPTAM_TIDY=changed: only
#      the files changed against DEEPTAM_TIDY_BASE, default main), and the tree checks of
#      tests/repo (layering, include guards, function size and one-copy helpers)
# Stages can be chosen: scripts/test.sh lint release asan aarch64 fuzz (default: all).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
source scripts/lib/qemu_root.sh
JOBS=${JOBS:-$(nproc)}
STAGES=("$@")
((${#STAGES[@]})) || STAGES=(lint release asan aarch64 fuzz)
export DEEPTAM_FUZZ_SECONDS=${DEEPTAM_FUZZ_SECONDS:-10}
start=$(date +%s)
stage() { echo; echo "=== $1 ($(($(date +%s) - start)) s elapsed) ==="; }

for s in "${STAGES[@]}"; do
  case "$s" in
    lint)
      stage "lint: clang-format, clang-tidy (lib/, ports/), tree checks (tests/repo)"
      # Every check runs, so one run lists all that fail; the stage fails if any did.
      failed=()
      bash scripts/format.sh --check || failed+=(format)
      cmake --preset host-release >/dev/null  # compile_commands.json for clang-tidy
      bash scripts/tidy.sh || failed+=(clang-tidy)
      for t in layering include_guard function_length; do
        { python3 "tests/repo/${t}_test.py" --self-test >/dev/null &&
          python3 "tests/repo/${t}_test.py" .; } || failed+=("$t")
      done
      ((${#failed[@]} == 0)) || { echo "lint: failed: ${failed[*]}"; exit 1; }
      ;;
    release)
      stage "host-release: build + full test suite"
      cmake --preset host-release >/dev/null
      cmake --build --preset host-release -j "$JOBS"
      ctest --preset host-release -j "$JOBS"
      # The int8 full loop (12 rendered frames, random-weight models) at 1, 2, 3 and 4 threads:
      # trajectory and keyframe depth byte-identical (scripts/determinism.sh does every path).
      e2e=build/host-release/e2e-threads
      rm -rf "$e2e" && mkdir -p "$e2e"
      drv=build/host-release/tests/reliability/reliability_driver
      "$drv" prepare --out "$e2e/data" --frames 12
      # Then with keyframes made and mapped (--exercise-mapping), inside feed_frame and on the
      # background mapping thread (--background-lag 2: tracking and mapping pools split the threads).
      for v in default mapping background; do
        case $v in
          default) opts=() ;;
          mapping) opts=(--exercise-mapping 1) ;;
          background) opts=(--exercise-mapping 1 --background-lag 2) ;;
        esac
        for t in 1 2 3 4; do
          "$drv" run --data "$e2e/data" --out "$e2e/${v}_t$t" --threads "$t" "${opts[@]}"
          cmp "$e2e/${v}_t1/trajectory.txt" "$e2e/${v}_t$t/trajectory.txt"
          diff -r "$e2e/${v}_t1/keyframes" "$e2e/${v}_t$t/keyframes"
        done
      done
      echo "host e2e: trajectory and keyframes identical for 1, 2, 3 and 4 threads (default," \
        "mapping, background mapping)"
      ;;
    asan)
      stage "host-asan: core, kernel and weight-loader tests under ASan+UBSan"
      cmake --preset host-asan >/dev/null
      targets=$( (find tests/core tests/kernels -name '*_test.cc'; ls tests/quant/*reader*_test.cc \
                  tests/quant/tf_checkpoint_test.cc 2>/dev/null || true) | xargs -n1 basename | sed 's/\.cc$//' | sort -u)
      cmake --build --preset host-asan -j "$JOBS" --target $targets
      ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
        ctest --preset host-asan -j "$JOBS"
      ;;
    aarch64)
      stage "aarch64: core and kernel tests and one end-to-end run under qemu-aarch64"
      cmake --preset aarch64 >/dev/null
      targets=$(find tests/core tests/kernels -name '*_test.cc' -exec basename {} .cc \; | sort)
      cmake --build --preset aarch64 -j "$JOBS" --target $targets
      ctest --preset aarch64 -j "$JOBS"
      # The same ARM kernel test binary on a core without the dot product (docs/style.md 3 item 11):
      # ctest ran it under -cpu max (neon_dot chosen); cortex-a53 must pick the plain NEON paths.
      qemu-aarch64 -L "$(qemu_root aarch64-linux-gnu)" -cpu cortex-a53 build/aarch64/tests/arm_kernels_test \
        --gtest_brief=1
      # The renderer draws the same scenes and frames as on x86-64 (its hash is pinned there) and
      # its portable math gives the same bits (docs/boards.md).
      cmake --build --preset aarch64 -j "$JOBS" --target portable_math_test renderer_options_test
      qemu-aarch64 -L "$(qemu_root aarch64-linux-gnu)" build/aarch64/tests/portable_math_test --gtest_brief=1
      qemu-aarch64 -L "$(qemu_root aarch64-linux-gnu)" build/aarch64/tests/renderer_options_test \
        --gtest_brief=1 --gtest_filter='SyntheticRenderOptions.DefaultOutputUnchanged'
      # One end-to-end run on the board's code path: the full loop (int8 tracking and mapping,
      # random-weight models) over 12 rendered frames, prepared on the host, run under qemu
      # (tests/reliability/reliability_driver; it fails on any error or a damaged arena guard).
      cmake --preset host-release >/dev/null
      cmake --build --preset host-release -j "$JOBS" --target reliability_driver
      cmake --build --preset aarch64 -j "$JOBS" --target reliability_driver
      e2e=build/aarch64/e2e
      rm -rf "$e2e" && mkdir -p "$e2e"
      build/host-release/tests/reliability/reliability_driver prepare --out "$e2e/data" --frames 12
      # Keyframes are made and mapped (--exercise-mapping): inside feed_frame at 1 and 3 threads,
      # on the background mapping thread at 2 and 4 (tracking and mapping pools split them); each
      # pair byte-identical. (The host stage runs all three variants at every count.)
      # timeout: a qemu whose guest pthread_create hangs (seen on one dev host) fails, not stalls.
      for run in "mapping 1" "mapping 3" "background 2" "background 4"; do
        read -r v t <<<"$run"
        opts=(--exercise-mapping 1)
        [[ $v == background ]] && opts+=(--background-lag 2)
        timeout 900 qemu-aarch64 -L "$(qemu_root aarch64-linux-gnu)" -cpu max build/aarch64/tests/reliability/reliability_driver \
          run --data "$e2e/data" --out "$e2e/${v}_t$t" --threads "$t" "${opts[@]}"
        [[ $(wc -l <"$e2e/${v}_t$t/trajectory.txt") -eq 12 ]] || { echo "e2e: expected 12 poses"; exit 1; }
      done
      for v in mapping:1:3 background:2:4; do
        IFS=: read -r name a b <<<"$v"
        cmp "$e2e/${name}_t$a/trajectory.txt" "$e2e/${name}_t$b/trajectory.txt"
        diff -r "$e2e/${name}_t$a/keyframes" "$e2e/${name}_t$b/keyframes"
      done
      echo "aarch64 e2e: trajectory and keyframes identical for 1 and 3 threads (mapping) and 2" \
        "and 4 (background mapping)"
      # The board build (docs/boards.md): the cross-built command and the capture test with the
      # simulated V4L2 driver under qemu, and one `deeptam run` (full loop, shipped int8 model,
      # frames rendered on the host) byte-identical to the x86 build's (scripts/cross-run.sh;
      # the 7-Scenes comparisons and the .deb test are in scripts/long-tests.sh board).
      cmake --build --preset aarch64 -j "$JOBS" --target deeptam_cli v4l2_test
      qemu-aarch64 -L "$(qemu_root aarch64-linux-gnu)" -cpu max build/aarch64/tests/v4l2_test --gtest_brief=1
      cmake --build --preset host-release -j "$JOBS" --target deeptam_cli
      bash scripts/cross-run.sh aarch64 sample
      ;;
    fuzz)
      stage "fuzz: libFuzzer targets, ${DEEPTAM_FUZZ_SECONDS} s each"
      cmake --preset host-asan -DDEEPTAM_FUZZ_SECONDS="$DEEPTAM_FUZZ_SECONDS" >/dev/null
      cmake --build --preset host-asan -j "$JOBS" --target deeptam_fuzzers
      ctest --preset fuzz -j "$JOBS"  # one fuzzer per core: the same seconds of fuzzing each
      ;;
    *) echo "unknown stage $s (lint release asan aarch64 fuzz)"; exit 2 ;;
  esac
done
stage "all stages passed"
