// deeptam_kernels_bench: per DeepTAM layer shape (conv2d / tconv2d / fc of the graphs that
// quant/deeptam_graphs.h builds), single thread, every s8 kernel of the default table that this
// host runs (reference included), through Google Benchmark. After the run a table prints, per
// layer: MACs, ms (best repetition), GMAC/s, % of the vpdpbusd peak measured at start-up, and the
// ratio against the reference; for fc also GB/s of weights against memcpy on the same bytes.
//
//   deeptam_kernels_bench [--nets=tracking3,mapping_fb] [--reference=0] [google benchmark flags]
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "deeptam/dispatch.h"
#include "deeptam/kernel_abi.h"
#include "deeptam/model.h"
#include "quant/deeptam_graphs.h"

namespace deeptam {
namespace bench {

#if DEEPTAM_BENCH_HAVE_AVX512VNNI
double vnni_peak_gmacs();
#endif

namespace {

struct AlignedBuf {
  std::unique_ptr<uint8_t, void (*)(void*)> p{nullptr, std::free};
  size_t n = 0;
  explicit AlignedBuf(size_t bytes) : n(bytes) {
    p.reset(static_cast<uint8_t*>(std::aligned_alloc(64, (bytes + 63) / 64 * 64 + 64)));
  }
  uint8_t* data() { return p.get(); }
};

struct Layer {
  std::string net, name;
  OpType op = OpType::kInvalid;
  int32_t attrs[kMaxOpAttrs] = {};
  TensorView x, w, b, rq, y;
  int64_t macs = 0;
  size_t weight_bytes = 0;
  // Owned data.
  std::unique_ptr<AlignedBuf> xb, wb, bb, rqb, yb;
  float x_scale = 0.02f, y_scale = 0.05f;
  int32_t x_zp = -3, y_zp = 5;
  KernelCall call() const {
    static thread_local TensorView in[4], out[1];
    in[0] = x;
    in[1] = w;
    in[2] = b;
    in[3] = rq;
    out[0] = y;
    KernelCall c;
    c.inputs = in;
    c.num_inputs = 4;
    c.outputs = out;
    c.num_outputs = 1;
    c.attrs = attrs;
    return c;
  }
};

struct Result {
  double best_ms = 1e30;
};

std::vector<std::unique_ptr<Layer>> g_layers;
std::map<std::string, std::map<std::string, Result>> g_results;  // layer key -> kernel -> result
double g_peak = 0.0;

std::string key_of(const Layer& l) { return l.net + "/" + l.name; }

TensorView make_view(DType t, int n, int h, int w, int c, AlignedBuf* buf) {
  TensorView v;
  v.data = buf->data();
  v.dtype = t;
  v.n = n;
  v.h = h;
  v.w = w;
  v.c = c;
  v.pixel_stride = c;
  return v;
}

void fill_random(AlignedBuf* b, std::mt19937* rng, int lo, int hi) {
  std::uniform_int_distribution<int> d(lo, hi);
  for (size_t i = 0; i < b->n; ++i) b->data()[i] = static_cast<uint8_t>(static_cast<int8_t>(d(*rng)));
}

bool collect(const std::string& arch) {
  quant::NetConfig cfg;
  cfg.arch = arch;
  quant::DtqWriter writer;
  std::string error;
  if (quant::build_network(cfg, quant::zero_weights(), &writer, &error) != Status::kOk) {
    std::fprintf(stderr, "%s: %s\n", arch.c_str(), error.c_str());
    return false;
  }
  static std::vector<std::unique_ptr<quant::ModelBlob>> blobs;
  static std::vector<std::unique_ptr<ModelView>> models;
  blobs.push_back(std::make_unique<quant::ModelBlob>());
  if (blobs.back()->assign(writer, &error) != Status::kOk) return false;
  models.push_back(std::make_unique<ModelView>());
  ModelView& m = *models.back();
  if (ModelView::parse(blobs.back()->data(), blobs.back()->size(), &m) != Status::kOk) return false;
  std::mt19937 rng(42);
  for (int32_t i = 0; i < m.num_ops(); ++i) {
    const OpInfo op = m.op(i);
    if (op.type != OpType::kConv2d && op.type != OpType::kTConv2d &&
        op.type != OpType::kFullyConnected) {
      continue;
    }
    auto l = std::make_unique<Layer>();
    l->net = arch;
    l->name = op.name;
    l->op = op.type;
    for (int a = 0; a < kMaxOpAttrs; ++a) l->attrs[a] = op.attrs[a];
    const TensorView xv = m.tensor(op.inputs[0]).view();
    const TensorView wv = m.tensor(op.inputs[1]).view();
    const TensorView yv = m.tensor(op.outputs[0]).view();
    const int cout = op.type == OpType::kFullyConnected ? yv.c : wv.n;
    l->xb = std::make_unique<AlignedBuf>(static_cast<size_t>(xv.elements()));
    l->wb = std::make_unique<AlignedBuf>(static_cast<size_t>(wv.elements()));
    l->bb = std::make_unique<AlignedBuf>(static_cast<size_t>(cout) * 4);
    l->rqb = std::make_unique<AlignedBuf>(static_cast<size_t>(cout) * 16);
    l->yb = std::make_unique<AlignedBuf>(static_cast<size_t>(yv.elements()));
    fill_random(l->xb.get(), &rng, -128, 127);
    fill_random(l->wb.get(), &rng, -127, 127);
    l->x = make_view(DType::kS8, xv.n, xv.h, xv.w, xv.c, l->xb.get());
    l->w = make_view(DType::kS8, wv.n, wv.h, wv.w, wv.c, l->wb.get());
    l->b = make_view(DType::kS32, 1, 1, 1, cout, l->bb.get());
    l->rq = make_view(DType::kS32, 1, 1, cout, 4, l->rqb.get());
    l->y = make_view(DType::kS8, yv.n, yv.h, yv.w, yv.c, l->yb.get());
    l->x.quant = QuantParams{&l->x_scale, &l->x_zp, 1, 0};
    l->y.quant = QuantParams{&l->y_scale, &l->y_zp, 1, 0};
    int32_t* bias = reinterpret_cast<int32_t*>(l->bb->data());
    int32_t* rq = reinterpret_cast<int32_t*>(l->rqb->data());
    std::uniform_int_distribution<int32_t> bd(-5000, 5000), md(1 << 30, 0x7fffffff);
    for (int o = 0; o < cout; ++o) {
      bias[o] = bd(rng);
      rq[4 * o] = md(rng);
      rq[4 * o + 1] = -12;
      rq[4 * o + 2] = md(rng);
      rq[4 * o + 3] = -15;
    }
    l->weight_bytes = static_cast<size_t>(wv.elements());
    if (op.type == OpType::kConv2d) {
      l->macs = yv.elements() * wv.h * wv.w * wv.c;
    } else if (op.type == OpType::kTConv2d) {
      // Taps that land inside the output (exact count of the gather form).
      int64_t taps_h = 0, taps_w = 0;
      const int sh = l->attrs[0], sw = l->attrs[1], pt = l->attrs[2], pl = l->attrs[4];
      for (int oy = 0; oy < yv.h; ++oy)
        for (int u = 0; u < wv.h; ++u) {
          const int t = oy + pt - u;
          taps_h += (t >= 0 && t % sh == 0 && t / sh < xv.h) ? 1 : 0;
        }
      for (int ox = 0; ox < yv.w; ++ox)
        for (int v = 0; v < wv.w; ++v) {
          const int t = ox + pl - v;
          taps_w += (t >= 0 && t % sw == 0 && t / sw < xv.w) ? 1 : 0;
        }
      l->macs = taps_h * taps_w * wv.n * wv.c;
    } else {
      l->macs = wv.elements();
    }
    g_layers.push_back(std::move(l));
  }
  return true;
}

void run_kernel(benchmark::State& state, const Layer* l, const KernelEntry* k) {
  const KernelCall plan = l->call();
  const size_t ws = k->workspace(plan);
  AlignedBuf wsb(ws + 64);
  KernelCall call = l->call();
  call.workspace = ws ? wsb.data() : nullptr;
  call.workspace_bytes = ws;
  if (k->run(call) != Status::kOk) {
    state.SkipWithError("kernel failed");
    return;
  }
  int64_t iters = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (auto _ : state) {
    benchmark::DoNotOptimize(k->run(call));
    benchmark::ClobberMemory();
    ++iters;
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double ms = s * 1e3 / static_cast<double>(iters);
  Result& r = g_results[key_of(*l)][k->name];
  r.best_ms = std::min(r.best_ms, ms);
  state.counters["GMACs"] = static_cast<double>(l->macs) / (ms * 1e6);
  if (g_peak > 0) state.counters["pct_peak"] = 100.0 * static_cast<double>(l->macs) / (ms * 1e6) / g_peak;
  state.counters["ws_KiB"] = static_cast<double>(ws) / 1024.0;
}

double memcpy_gbs(size_t bytes) {
  std::vector<uint8_t> a(bytes, 1), b(bytes, 2);
  double best = 0;
  for (int rep = 0; rep < 20; ++rep) {
    const auto t0 = std::chrono::steady_clock::now();
    std::memcpy(b.data(), a.data(), bytes);
    benchmark::ClobberMemory();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    best = std::max(best, 2.0 * static_cast<double>(bytes) / s * 1e-9);  // read + write
    std::swap(a, b);
  }
  return best;
}

void print_tables(bool with_reference) {
  std::printf("\nvpdpbusd zmm peak (measured, 1 thread): %.1f GMAC/s\n", g_peak);
  std::string net;
  std::vector<const Layer*> rows;
  auto flush = [&]() {
    if (rows.empty()) return;
    int64_t total = 0;
    for (const Layer* l : rows) total += l->macs;
    std::vector<const Layer*> sorted(rows);
    std::sort(sorted.begin(), sorted.end(), [](const Layer* a, const Layer* b) { return a->macs > b->macs; });
    std::map<const Layer*, bool> main;
    int64_t acc = 0;
    for (const Layer* l : sorted) {
      if (acc >= total * 8 / 10) break;
      main[l] = true;
      acc += l->macs;
    }
    std::printf("\n## %s (%.3f GMAC in conv/tconv/fc; * = layers making 80%% of the MACs)\n\n",
                net.c_str(), static_cast<double>(total) * 1e-9);
    std::printf("| layer | op | in HxWxC | k | s | cout | MMAC | kernel | ms | GMAC/s | %% peak | x ref |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    double log_sum = 0, main_log = 0, total_ms_best = 0, total_ms_ref = 0;
    int n_ratio = 0, n_main = 0;
    for (const Layer* l : rows) {
      const auto& res = g_results[key_of(*l)];
      double ref_ms = 0;
      for (const auto& kv : res)
        if (kv.first.find("reference") != std::string::npos) ref_ms = kv.second.best_ms;
      double best = 1e30;
      for (const auto& kv : res) {
        const double g = static_cast<double>(l->macs) / (kv.second.best_ms * 1e6);
        const bool is_ref = kv.first.find("reference") != std::string::npos;
        if (!is_ref) best = std::min(best, kv.second.best_ms);
        char ratio[32] = "-";
        if (ref_ms > 0 && !is_ref) std::snprintf(ratio, sizeof ratio, "%.0f", ref_ms / kv.second.best_ms);
        std::printf("| %s%s | %s | %dx%dx%d | %dx%d | %dx%d | %d | %.1f | %s | %.3f | %.1f | %.1f | %s |\n",
                    main.count(l) ? "*" : "", l->name.c_str(), op_type_name(l->op), l->x.h, l->x.w,
                    l->x.c, l->w.h, l->w.w, l->op == OpType::kFullyConnected ? 1 : l->attrs[0],
                    l->op == OpType::kFullyConnected ? 1 : l->attrs[1], l->op == OpType::kFullyConnected ? l->y.c : l->w.n,
                    static_cast<double>(l->macs) * 1e-6, kv.first.c_str(), kv.second.best_ms, g,
                    g_peak > 0 ? 100.0 * g / g_peak : 0.0, ratio);
        if (l->op == OpType::kFullyConnected && !is_ref) {
          const double gbs = static_cast<double>(l->weight_bytes) / (kv.second.best_ms * 1e6);
          std::printf("|  fc weights %.2f MB: %.1f GB/s (memcpy same size, read+write: %.1f GB/s) | | | | | | | | | | | |\n",
                      static_cast<double>(l->weight_bytes) * 1e-6, gbs, memcpy_gbs(l->weight_bytes));
        }
      }
      if (best < 1e29) {
        total_ms_best += best;
        const double pct = 100.0 * static_cast<double>(l->macs) / (best * 1e6) / g_peak;
        if (l->op != OpType::kFullyConnected) {
          log_sum += std::log(pct);
          ++n_ratio;
          if (main.count(l)) {
            main_log += std::log(pct);
            ++n_main;
          }
        }
      }
      total_ms_ref += ref_ms;
    }
    if (g_peak > 0 && n_ratio > 0) {
      std::printf("\n%s: best port total %.2f ms%s; geomean %% peak over conv/tconv %.1f%% (80%%-MAC layers %.1f%%)\n",
                  net.c_str(), total_ms_best,
                  with_reference ? (", reference " + std::to_string(total_ms_ref) + " ms").c_str() : "",
                  std::exp(log_sum / n_ratio), n_main ? std::exp(main_log / n_main) : 0.0);
    }
    rows.clear();
  };
  for (const auto& l : g_layers) {
    if (l->net != net) {
      flush();
      net = l->net;
    }
    rows.push_back(l.get());
  }
  flush();
}

}  // namespace
}  // namespace bench
}  // namespace deeptam

int main(int argc, char** argv) {
  using namespace deeptam;
  std::string nets = "tracking3,mapping_fb";
  bool with_reference = true;
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i) {
    if (std::strncmp(argv[i], "--nets=", 7) == 0) {
      nets = argv[i] + 7;
    } else if (std::strcmp(argv[i], "--reference=0") == 0) {
      with_reference = false;
    } else {
      args.push_back(argv[i]);
    }
  }
  int bargc = static_cast<int>(args.size());
#if DEEPTAM_BENCH_HAVE_AVX512VNNI
  if (host_isa().contains(Isa::kAvx512Vnni)) bench::g_peak = bench::vnni_peak_gmacs();
#endif
  size_t pos = 0;
  while (pos <= nets.size()) {
    const size_t comma = nets.find(',', pos);
    const std::string arch = nets.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    if (!arch.empty() && !bench::collect(arch)) return 1;
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  const OpType ops[] = {OpType::kConv2d, OpType::kTConv2d, OpType::kFullyConnected};
  for (const auto& l : bench::g_layers) {
    for (OpType op : ops) {
      if (l->op != op) continue;
      const KernelList& list = default_kernels().list(op, KernelDomain::kS8);
      for (int32_t i = 0; i < list.count; ++i) {
        const KernelEntry* k = &list.entries[i];
        const bool is_ref = k->isa == Isa::kReference;
        if (is_ref && !with_reference) continue;
        if (!host_isa().contains(k->isa) || !k->supports(l->call())) continue;
        auto* b = benchmark::RegisterBenchmark((l->net + "/" + l->name + "/" + k->name).c_str(),
                                               bench::run_kernel, l.get(), k);
        b->Unit(benchmark::kMillisecond)->Repetitions(is_ref ? 1 : 3)->ReportAggregatesOnly(false);
        b->MinTime(is_ref ? 0.01 : 0.1);
      }
    }
  }
  benchmark::Initialize(&bargc, args.data());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  bench::print_tables(with_reference);
  return 0;
}
