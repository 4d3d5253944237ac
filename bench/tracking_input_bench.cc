// Host time of a tracking frame's work outside the networks (lib/geometry/tracking_input.cc):
// the three levels' inputs (decimation, three keyframe renderings, 14 + 2 channel packing) at
// 320x240, one level per benchmark, single thread. host/perf_model prices this work on a board
// at the host's cycles per pixel (docs/performance-arm.md "Tracking inputs"); this benchmark is
// where those cycles come from; threads 2 runs the same work over a pool (its speed-up here). The
// keyframe is a slanted plane seen from a pose 2 cm and 1 deg off (every pixel renders).
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "deeptam/geometry/camera.h"
#include "deeptam/geometry/tracking_input.h"
#include "deeptam/thread_pool.h"

namespace {

using namespace deeptam;

// range(0): level; range(1): threads (1: no pool; the pool splits the level into four tasks).
void BM_TrackingInput(benchmark::State& state) {
  const int32_t level = static_cast<int32_t>(state.range(0));
  const int32_t threads = static_cast<int32_t>(state.range(1));
  WorkerPool pool;
  if (threads > 1 && pool.start(threads) != Status::kOk) {
    state.SkipWithError("pool");
    return;
  }
  const int32_t W = geometry::kCanonicalWidth, H = geometry::kCanonicalHeight;
  const size_t P = static_cast<size_t>(W) * H;
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> u8(0, 255);
  std::vector<uint8_t> key(3 * P), cur(3 * P);
  for (uint8_t& v : key) v = static_cast<uint8_t>(u8(rng));
  for (uint8_t& v : cur) v = static_cast<uint8_t>(u8(rng));
  std::vector<float> inv(P);
  for (int32_t y = 0; y < H; ++y) {
    for (int32_t x = 0; x < W; ++x) {
      inv[static_cast<size_t>(y) * W + static_cast<size_t>(x)] =
          0.4f + 0.001f * static_cast<float>(x);
    }
  }
  const geometry::ImageRef key_im{key.data(), geometry::ImageFormat::kRgbU8Hwc, W, H};
  const geometry::ImageRef cur_im{cur.data(), geometry::ImageFormat::kRgbU8Hwc, W, H};
  geometry::RelativePose guess;
  guess.r = Eigen::Vector3f(0.0f, 0.017f, 0.0f);
  guess.t = Eigen::Vector3f(0.02f, 0.0f, 0.0f);
  const size_t lp = P >> (2 * (3 - level));
  std::vector<float> flow(14 * lp), depth(2 * lp);
  const size_t scratch_bytes = geometry::tracking_input_scratch_bytes(W, H, level);
  std::vector<float> scratch(scratch_bytes / sizeof(float) + 1);
  for (auto _ : state) {
    if (geometry::build_tracking_input(key_im, inv.data(), cur_im, geometry::kCanonicalIntrinsics,
                                       guess, level, flow.data(), depth.data(), scratch.data(),
                                       scratch_bytes,
                                       threads > 1 ? &pool : nullptr) != Status::kOk) {
      state.SkipWithError("build_tracking_input failed");
      break;
    }
    benchmark::DoNotOptimize(flow.data());
  }
  state.counters["level_pixels"] = static_cast<double>(lp);
  state.counters["ns_per_level_pixel"] =
      benchmark::Counter(static_cast<double>(lp) * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

}  // namespace

BENCHMARK(BM_TrackingInput)
    ->ArgsProduct({{1, 2, 3}, {1, 2}})
    ->ArgNames({"level", "threads"})
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_MAIN();
