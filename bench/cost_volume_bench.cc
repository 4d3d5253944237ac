// deeptam_mapping_bench: the cost row of every reduced cost-volume configuration (labels
// 32/16/8 × full/half resolution, fixed band, 10 frames): label-pixels, MAC-equivalent
// operations, scratch bytes and ms of the fixed-point fast path (into the int8 network input,
// with the row kernel the default kernel table picks) and of the float32 reference. Single
// thread. On AVX2 builds BM_CostVolumeS8Old times the pre-#25 fast path (bench/cost_volume_old/)
// in the same binary. Google Benchmark; `--rows` prints only the table of docs/mapping.md (best
// of three timed runs of each configuration).
#include <benchmark/benchmark.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <random>
#include <string>
#include <vector>

#include "deeptam/dispatch.h"
#include "deeptam/geometry/camera.h"
#include "deeptam/geometry/rotation.h"
#include "deeptam/mapping/cost_volume.h"
#if DEEPTAM_BENCH_OLD_COST_VOLUME
#include "bench/cost_volume_old/cost_volume_old.h"
#endif

namespace {

using namespace deeptam;           // NOLINT(google-build-using-namespace): benchmark file
using namespace deeptam::mapping;  // NOLINT(google-build-using-namespace)

constexpr int kFrames = 10;

struct Inputs {
  std::vector<std::vector<uint8_t>> images;  // [0] = keyframe
  std::vector<CostVolumeFrame> frames;
  Inputs() {
    std::mt19937 rng(3);
    std::uniform_int_distribution<int> u(0, 255);
    std::uniform_real_distribution<float> p(-1, 1);
    for (int i = 0; i <= kFrames; ++i) {
      std::vector<uint8_t> img(320 * 240 * 3);
      for (uint8_t& v : img) v = static_cast<uint8_t>(u(rng));
      images.push_back(std::move(img));
    }
    for (int i = 1; i <= kFrames; ++i) {
      CostVolumeFrame f;
      f.rgb = images[static_cast<size_t>(i)].data();
      const Eigen::Vector3f aa = Eigen::Vector3f(p(rng), p(rng), p(rng)) * 0.03f;
      f.R = geometry::angle_axis_to_rotation_matrix(aa);
      f.t = Eigen::Vector3f(p(rng), p(rng), p(rng)) * 0.1f;
      frames.push_back(f);
    }
  }
};

const Inputs& inputs() {
  static const Inputs in;
  return in;
}

struct Aligned {
  explicit Aligned(size_t n) : v(n + 64) {}
  void* data() {
    return reinterpret_cast<void*>((reinterpret_cast<uintptr_t>(v.data()) + 63) / 64 * 64);
  }
  std::vector<uint8_t> v;
};

CostVolumeConfig config(int labels, bool half) {
  CostVolumeConfig c;
  c.labels = labels;
  c.resolution = half ? CostVolumeResolution::kHalf : CostVolumeResolution::kFull;
  c.frames = kFrames;
  return c;
}

// Runs the fast path once into a freshly prepared int8 input tensor.
struct FastRunner {
  CostVolumeConfig c;
  CostVolumeQuant q;
  std::vector<float> scale;
  std::vector<int32_t> zp;
  std::vector<int8_t> tensor;
  TensorView out;
  Aligned scratch;
  explicit FastRunner(const CostVolumeConfig& cfg)
      : c(cfg),
        scale(static_cast<size_t>(3 + cfg.labels), 0.001f),
        zp(static_cast<size_t>(3 + cfg.labels), -128),
        tensor(static_cast<size_t>((3 + cfg.labels) * cfg.cv_width() * cfg.cv_height())),
        scratch(cost_volume_scratch_bytes(cfg)) {
    QuantParams qp{scale.data(), zp.data(), 3 + c.labels, 3};
    if (cost_volume_prepare_s8(c, qp, 3 + c.labels, 3, true, &q) != Status::kOk) std::abort();
    cost_volume_select_kernel(default_kernels(), EngineOptions{}, &q);
    out.data = tensor.data();
    out.dtype = DType::kS8;
    out.h = c.cv_height(), out.w = c.cv_width(), out.c = 3 + c.labels, out.pixel_stride = out.c;
    out.quant = qp;
  }
  void run() {
    const Inputs& in = inputs();
    if (cost_volume_s8(c, q, geometry::kCanonicalIntrinsics, in.images[0].data(), in.frames.data(),
                       kFrames, nullptr, out, scratch.data(),
                       cost_volume_scratch_bytes(c)) != Status::kOk) {
      std::abort();
    }
  }
};

#if DEEPTAM_BENCH_OLD_COST_VOLUME
// The pre-#25 fast path on the same inputs and quantization.
struct OldRunner {
  FastRunner f;
  Aligned scratch;
  explicit OldRunner(const CostVolumeConfig& cfg)
      : f(cfg), scratch(bench_old::old_cost_volume_scratch_bytes(cfg)) {}
  void run() {
    const Inputs& in = inputs();
    if (bench_old::old_cost_volume_s8(f.c, f.q, geometry::kCanonicalIntrinsics, in.images[0].data(),
                                      in.frames.data(), kFrames, f.out,
                                      scratch.data()) != Status::kOk) {
      std::abort();
    }
  }
};
#endif

struct FloatRunner {
  CostVolumeConfig c;
  std::vector<float> C;
  Aligned scratch;
  explicit FloatRunner(const CostVolumeConfig& cfg)
      : c(cfg),
        C(static_cast<size_t>(cfg.labels * cfg.cv_width() * cfg.cv_height())),
        scratch(cost_volume_f32_scratch_bytes(cfg)) {}
  void run() {
    const Inputs& in = inputs();
    if (cost_volume_f32(c, geometry::kCanonicalIntrinsics, in.images[0].data(), in.frames.data(),
                        kFrames, nullptr, C.data(), nullptr, scratch.data(),
                        cost_volume_f32_scratch_bytes(c)) != Status::kOk) {
      std::abort();
    }
  }
};

void BM_CostVolumeS8(benchmark::State& state) {
  FastRunner r(config(static_cast<int>(state.range(0)), state.range(1) != 0));
  for (auto _ : state) r.run();
  const CostVolumeOps ops = cost_volume_ops(r.c, kFrames);
  state.counters["label_px"] = static_cast<double>(ops.label_pixels);
  state.counters["MACeq"] = static_cast<double>(ops.mac_equivalent);
  state.counters["scratch"] = static_cast<double>(cost_volume_scratch_bytes(r.c));
}
#if DEEPTAM_BENCH_OLD_COST_VOLUME
void BM_CostVolumeS8Old(benchmark::State& state) {
  OldRunner r(config(static_cast<int>(state.range(0)), state.range(1) != 0));
  for (auto _ : state) r.run();
}
BENCHMARK(BM_CostVolumeS8Old)->ArgsProduct({{32, 16, 8}, {0, 1}})->Unit(benchmark::kMillisecond);
#endif
void BM_CostVolumeF32(benchmark::State& state) {
  FloatRunner r(config(static_cast<int>(state.range(0)), state.range(1) != 0));
  for (auto _ : state) r.run();
  state.counters["scratch"] = static_cast<double>(cost_volume_f32_scratch_bytes(r.c));
}
BENCHMARK(BM_CostVolumeS8)->ArgsProduct({{32, 16, 8}, {0, 1}})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CostVolumeF32)->ArgsProduct({{32, 16, 8}, {0, 1}})->Unit(benchmark::kMillisecond);

// Thread CPU ms (the host is shared: wall time counts other processes), best of `reps`.
double thread_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

template <typename R>
double ms_of(R* r, int reps) {
  double best = 1e30;
  for (int i = 0; i < reps; ++i) {
    const double t0 = thread_ms();
    r->run();
    best = std::min(best, thread_ms() - t0);
  }
  return best;
}

void print_rows(int reps) {
  std::printf(
      "| labels | resolution | frames | label-pixels | MAC-eq (M) | fast scratch (bytes) | "
      "fast ms | pre-#25 fast ms | float scratch (bytes) | float ms |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
  for (const int labels : {32, 16, 8})
    for (const bool half : {false, true}) {
      const CostVolumeConfig c = config(labels, half);
      FastRunner fr(c);
      FloatRunner flr(c);
      const CostVolumeOps ops = cost_volume_ops(c, kFrames);
      char old_ms[32] = "-";
#if DEEPTAM_BENCH_OLD_COST_VOLUME
      OldRunner old(c);
      std::snprintf(old_ms, sizeof old_ms, "%.1f", ms_of(&old, reps));
#endif
      std::printf("| %d | %s %dx%d | %d | %lld | %.1f | %zu | %.1f | %s | %zu | %.1f |\n", labels,
                  half ? "half" : "full", c.cv_width(), c.cv_height(), kFrames,
                  static_cast<long long>(ops.label_pixels),
                  static_cast<double>(ops.mac_equivalent) / 1e6, cost_volume_scratch_bytes(c),
                  ms_of(&fr, reps), old_ms, cost_volume_f32_scratch_bytes(c), ms_of(&flr, reps));
    }
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--rows") == 0) {
      print_rows(3);
      return 0;
    }
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
