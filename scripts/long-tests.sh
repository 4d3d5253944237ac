#!/usr/bin/env bash
# The long runs that do not fit CI's 30 minutes (README, docs/reliability.md):
#   presets      every preset's build and tests
#   asan-full    the whole suite (all labels) under ASan+UBSan
#   valgrind     the core label's test programs under valgrind memcheck (host-debug tree)
#   tsan         ThreadSanitizer (clang, build/tsan): the engine's pool and the background
#                mapping thread (engine_test, deeptam_system_test), and the int8 full loop of the
#                reliability driver at 3 and 4 threads, inside the frame and in the background
#   soak         scripts/soak.sh: 10,000 synthetic frames through the int8 full loop (RSS, arena
#                guards, heap use in feed_frame, non-finite poses)
#   determinism  scripts/determinism.sh: int8 full-loop outputs hashed on every ISA path
#                (x86 natively, aarch64 under qemu)
#   fuzz-long    DEEPTAM_FUZZ_RUNS executions per fuzz target (FUZZ_TARGETS="a_fuzz b_fuzz": only those)
#   kill         tests/reliability/kill_test.py: 50 SIGKILLs at random moments of `deeptam run`
#                (tracking-only and full loop); every file left parses, every trajectory is a
#                prefix of the uninterrupted run's (CI runs 8 kills: ctest reliability.kill_run)
#   long-label   the tests labelled long (host-release-long preset): scripts/get-original-weights.sh
#                offline on tarballs laid out like the published ones, then deeptam run on the model
#   board        the board build (issue #23, docs/boards.md): both cross presets built whole
#                (command, examples, V4L2, tests); the capture tests under qemu; for aarch64 and
#                armhf `deeptam run --tracking-only` and `--mapping-only --poses gt` on 7-Scenes
#                400-449 and the full loop on a rendered sequence, byte-identical to x86
#                (scripts/cross-run.sh); the arm64 .deb in a root of only its dependencies
#                (scripts/deb-test.sh); the amd64 .deb built; the libcamera source against a
#                current libcamera (scripts/libcamera-current.sh, needs LIBCAMERA_SRC). Hours
#                on 2 cores (qemu runs the int8 networks about 25x slower than the host).
# Usage: scripts/long-tests.sh [presets] [asan-full] [valgrind] [tsan] [soak] [determinism]
#        [fuzz-long] [kill] [long-label] [board]
#        (default: all)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
JOBS=${JOBS:-$(nproc)}
RUNS=${DEEPTAM_FUZZ_RUNS:-1000000}
STAGES=("$@")
((${#STAGES[@]})) || STAGES=(presets asan-full valgrind tsan soak determinism fuzz-long kill long-label board)
start=$(date +%s)
stage() { echo; echo "=== $1 ($(($(date +%s) - start)) s elapsed) ==="; }
for s in "${STAGES[@]}"; do
  case "$s" in
    long-label)
      stage "host-release: the tests labelled long"
      cmake --preset host-release >/dev/null
      cmake --build --preset host-release -j "$JOBS"
      ctest --preset host-release-long
      ;;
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
    tsan)
      stage "ThreadSanitizer: thread pool, background mapping, the full loop at 3-4 threads"
      cmake --preset host-asan -B build/tsan -DDEEPTAM_SANITIZE=thread -DDEEPTAM_BUILD_FUZZERS=OFF >/dev/null
      cmake --build build/tsan -j "$JOBS" --target engine_test deeptam_system_test reliability_driver
      export TSAN_OPTIONS=halt_on_error=1
      build/tsan/tests/engine_test --gtest_filter='BackgroundThread*:EngineThreads*' --gtest_brief=1
      build/tsan/tests/deeptam_system_test --gtest_filter='SystemBackground.*' --gtest_brief=1
      cmake --preset host-release >/dev/null
      cmake --build --preset host-release -j "$JOBS" --target reliability_driver
      t=build/tsan/tsan-e2e
      rm -rf "$t" && mkdir -p "$t"
      build/host-release/tests/reliability/reliability_driver prepare --out "$t/data" --frames 12
      build/tsan/tests/reliability/reliability_driver run --data "$t/data" --out "$t/mapping" \
        --threads 3 --exercise-mapping 1
      build/tsan/tests/reliability/reliability_driver run --data "$t/data" --out "$t/background" \
        --threads 4 --exercise-mapping 1 --background-lag 2
      unset TSAN_OPTIONS
      ;;
    valgrind)
      stage "valgrind memcheck: the core tests (host-debug)"
      cmake --preset host-debug >/dev/null
      core=()
      for src in tests/core/*_test.cc; do core+=("$(basename "$src" .cc)"); done
      cmake --build --preset host-debug -j "$JOBS" --target "${core[@]}"
      for t in "${core[@]}"; do
        echo "--- $t"
        # Definite and indirect leaks count as errors; the summary lines are quoted. valgrind's
        # malloc replaces tests/support/alloc_counter's hooks, so the heap-counting tests are
        # left out here (they run in every other tree); death tests' children crash on purpose.
        rc=0
        valgrind --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite,indirect \
          --track-origins=yes "build/host-debug/tests/$t" --gtest_brief=1 \
          --gtest_filter='-*NoHeapAllocation*' 2>&1 |
          { grep -E "ERROR SUMMARY|definitely lost|indirectly lost|All heap blocks|PASSED|FAILED" || true; } ||
          rc=$?
        echo "$t: valgrind exit $rc"
        ((rc == 0)) || exit 1
      done
      ;;
    kill)
      stage "kill: 50 random SIGKILLs of deeptam run"
      cmake --preset host-release >/dev/null
      cmake --build --preset host-release -j "$JOBS" --target deeptam_cli
      python3 tests/reliability/kill_test.py --cli build/host-release/deeptam --kills 50
      ;;
    soak)
      stage "soak: scripts/soak.sh"
      bash scripts/soak.sh
      ;;
    determinism)
      stage "determinism: scripts/determinism.sh"
      bash scripts/determinism.sh
      ;;
    fuzz-long)
      stage "fuzz: $RUNS executions per target"
      cmake --preset host-asan >/dev/null
      cmake --build --preset host-asan -j "$JOBS" --target deeptam_fuzzers
      for f in build/host-asan/tests/fuzz/*_fuzz; do
        name=$(basename "$f")
        [[ -z ${FUZZ_TARGETS:-} || " $FUZZ_TARGETS " == *" $name "* ]] || continue
        work=build/host-asan/long_corpus/$name
        mkdir -p "$work"
        # Seeds: the committed corpus and the CTest run's corpus (tf_index_fuzz's seeds are the
        # checkpoint fixtures that tests/fuzz/CMakeLists.txt copies there).
        seeds=()
        for d in "tests/fuzz/corpus/$name" "build/host-asan/tests/fuzz/${name}_corpus" \
                 "build/host-asan/tests/fuzz/${name%_fuzz}_corpus"; do
          [[ -d $d ]] && seeds+=("$d")
        done
        echo "--- $name (seeds: ${seeds[*]:-none})"
        # The full log is kept; a crash, leak or timeout makes the fuzzer exit non-zero and
        # fails the stage (its reproducer is build/host-asan/long_corpus/NAME-crash-*).
        log=build/host-asan/long_corpus/$name.log
        rc=0
        "$f" -runs="$RUNS" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
          -artifact_prefix="build/host-asan/long_corpus/$name-" "$work" "${seeds[@]}" >"$log" 2>&1 || rc=$?
        grep -E "^(#[0-9]+[[:space:]]+DONE|stat::(number_of_executed_units|average_exec_per_sec|peak_rss_mb))" "$log" || true
        echo "$name: exit $rc"
        ((rc == 0)) || { tail -30 "$log"; exit 1; }
      done
      ;;
    board)
      for p in aarch64 armhf; do
        stage "board: preset $p, the whole build and the capture tests under qemu"
        cmake --preset "$p" >/dev/null
        cmake --build --preset "$p" -j "$JOBS"
        ctest --test-dir "build/$p" -j "$JOBS" -L capture --output-on-failure
        stage "board: $p deeptam run vs x86 (7-Scenes 400-449, rendered sample)"
        bash scripts/cross-run.sh "$p" tracking mapping sample
      done
      stage "board: the arm64 .deb in a root of its dependencies"
      bash scripts/deb-test.sh aarch64
      stage "board: the armhf and amd64 .deb"
      cmake --preset host-release >/dev/null
      cmake --build --preset host-release -j "$JOBS"
      (cd build/host-release && cpack -G DEB >/dev/null) && ls -l build/host-release/packages/*.deb
      cmake build/armhf -DDEEPTAM_SAMPLE_RENDERER="$PWD/build/host-release/deeptam" >/dev/null
      (cd build/armhf && cpack -G DEB >/dev/null) && ls -l build/armhf/packages/*.deb
      stage "board: the libcamera source against a current libcamera"
      bash scripts/libcamera-current.sh
      ;;
    *) echo "unknown stage $s (presets asan-full valgrind soak determinism fuzz-long kill long-label board)"; exit 2 ;;
  esac
done
stage "long tests done"
