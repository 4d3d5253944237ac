// Frames per second of the synthetic renderer at 320x240 with the default options, and with
// each optional effect.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <memory>

#include "host/synthetic/synthetic_source.h"

namespace {

using deeptam::synthetic::Frame;
using deeptam::synthetic::SyntheticConfig;
using deeptam::synthetic::SyntheticSource;

// range(0): threads; range(1): 0 = default options, 1 = --motion-blur 0.5 (5 samples),
// 2 = --ao, 3 = --supersample 2 (the cost of each optional effect).
void BM_Render(benchmark::State& state) {
  SyntheticConfig cfg;
  const int64_t effect = state.range(1);
  if (effect == 1) cfg.render.motion_blur = 0.5f;
  if (effect == 2) cfg.render.ao = true;
  if (effect == 3) cfg.render.supersample = 2;
  cfg.seed = 1;
  cfg.scenes = 8;
  cfg.frames = 64;
  cfg.threads = static_cast<int>(state.range(0));
  SyntheticSource src;
  if (src.open(cfg) != deeptam::Status::kOk) {
    state.SkipWithError("open failed");
    return;
  }
  const size_t n = static_cast<size_t>(cfg.width) * static_cast<size_t>(cfg.height);
  auto rgb = std::make_unique<uint8_t[]>(n * 3);
  auto depth = std::make_unique<float[]>(n);
  Frame f;
  f.rgb = rgb.get();
  f.depth = depth.get();
  // Build every scene once outside the timing; then cycle frames within scene 0..7.
  int scene = 0, index = 0;
  for (auto _ : state) {
    state.PauseTiming();
    if (index == cfg.frames) {
      index = 0;
      scene = (scene + 1) % cfg.scenes;
    }
    const bool switching = src.current_scene() != scene;
    if (switching) (void)src.load_scene(scene);
    state.ResumeTiming();
    if (src.render(scene, index, &f) != deeptam::Status::kOk) state.SkipWithError("render failed");
    benchmark::DoNotOptimize(rgb[n / 2]);
    ++index;
  }
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

}  // namespace

BENCHMARK(BM_Render)
    ->Args({1, 0})
    ->Args({2, 0})
    ->Args({2, 1})
    ->Args({2, 2})
    ->Args({2, 3})
    ->ArgNames({"threads", "effect"})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
