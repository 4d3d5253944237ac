#!/usr/bin/env bash
# Thread speed-up of the full loop (issue #25 acceptance 3), old (1 thread) and new (N threads)
# alternated in one run: `deeptam run` on 7-Scenes redkitchen with the shipped model, R times
# each, medians of summary.json's wall_ms_per_tracking_frame and wall_ms_per_keyframe_mapping,
# and a byte comparison of trajectory.txt and the keyframe depth maps across thread counts; then
# the tracking inputs alone (bench/tracking_input_bench.cc, per level, 1 and 2 threads in one
# run, medians of REPEATS): the pool speed-up host/perf_model's tracking_input_share() assumes.
# Usage: scripts/bench_threads.sh        env: BUILD (default build/host-release), THREADS (2),
#        FRAMES (400:459), REPEATS (3), SEQ (../shared/data/rgbd/7scenes_redkitchen_0000-0599)
# Wall time: on a machine shared with other work the figures are noisy (say so when quoting).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build/host-release}
THREADS=${THREADS:-2}
FRAMES=${FRAMES:-400:459}
REPEATS=${REPEATS:-3}
SEQ=${SEQ:-../shared/data/rgbd/7scenes_redkitchen_0000-0599}
BIN=$BUILD/deeptam
WORK=$BUILD/bench-threads
[[ -x $BIN ]] || { echo "build $BIN first (cmake --build --preset host-release)"; exit 2; }
[[ -d $SEQ ]] || { echo "no sequence at $SEQ"; exit 2; }
rm -rf "$WORK" && mkdir -p "$WORK"
for r in $(seq 1 "$REPEATS"); do
  for t in 1 "$THREADS"; do
    "$BIN" run --sequence "$SEQ" --frames "$FRAMES" --threads "$t" --quiet --out "$WORK/r${r}_t$t" >/dev/null
  done
done
status=0
for r in $(seq 1 "$REPEATS"); do
  cmp -s "$WORK/r1_t1/trajectory.txt" "$WORK/r${r}_t$THREADS/trajectory.txt" || { echo "trajectory differs (run $r)"; status=1; }
  diff -rq "$WORK/r1_t1/keyframes" "$WORK/r${r}_t$THREADS/keyframes" >/dev/null || { echo "keyframes differ (run $r)"; status=1; }
done
python3 - "$WORK" "$REPEATS" "$THREADS" <<'EOF'
import json, statistics, sys
work, repeats, threads = sys.argv[1], int(sys.argv[2]), sys.argv[3]
def med(t, key):
    return statistics.median(json.load(open(f"{work}/r{r}_t{t}/summary.json"))[key]
                             for r in range(1, repeats + 1))
for key in ("wall_ms_per_tracking_frame", "wall_ms_per_keyframe_mapping"):
    a, b = med("1", key), med(threads, key)
    print(f"{key}: 1 thread {a:.1f} ms, {threads} threads {b:.1f} ms: {a / b:.2f}x")
EOF
((status == 0)) && echo "outputs identical for 1 and $THREADS threads"
TI=$BUILD/bench/deeptam_tracking_input_bench
if [[ -x $TI ]]; then
  "$TI" --benchmark_repetitions="$REPEATS" --benchmark_report_aggregates_only=true \
    --benchmark_format=json 2>/dev/null | python3 -c '
import json, sys
rows = {b["run_name"]: b["real_time"] for b in json.load(sys.stdin)["benchmarks"]
        if b.get("aggregate_name") == "median"}
for level in (1, 2, 3):
    a = rows.get(f"BM_TrackingInput/level:{level}/threads:1/real_time")
    b = rows.get(f"BM_TrackingInput/level:{level}/threads:2/real_time")
    if a and b:
        print(f"tracking input level {level}: 1 thread {a / 1e3:.2f} ms, 2 threads {b / 1e3:.2f} ms: {a / b:.2f}x")
'
fi
exit $status
