// deeptam_kernels_bench: per DeepTAM layer shape (conv2d / tconv2d / fc of the graphs that
// quant/deeptam_graphs.h builds), single thread, every s8 kernel of the default table that this
// host runs (reference included), through Google Benchmark. Layers, data, packing, the peak loops
// and memcpy come from bench/layer_bench.h (shared with `deeptam bench --layers`); kernels with a
// pack hook are packed once before timing, as Engine::init does. After the run a table prints, per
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

#include "bench/layer_bench.h"
#include "deeptam/dispatch.h"
#include "deeptam/kernel_abi.h"
#include "deeptam/model.h"

namespace deeptam {
namespace bench {

namespace {

struct Result {
  double best_ms = 1e30;
};

std::vector<std::unique_ptr<Layer>> g_layers;
std::map<std::string, std::map<std::string, Result>> g_results;  // layer key -> kernel -> result
double g_peak = 0.0;

std::string key_of(const Layer& l) { return l.net + "/" + l.name; }

void run_kernel(benchmark::State& state, const Layer* l, const KernelEntry* k) {
  const PreparedKernel pk(*l, *k);
  if (!pk.ok()) {
    state.SkipWithError("kernel failed");
    return;
  }
  int64_t iters = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (auto _ : state) {
    benchmark::DoNotOptimize(pk.run());
    benchmark::ClobberMemory();
    ++iters;
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double ms = s * 1e3 / static_cast<double>(iters);
  Result& r = g_results[key_of(*l)][k->name];
  r.best_ms = std::min(r.best_ms, ms);
  state.counters["GMACs"] = static_cast<double>(l->macs) / (ms * 1e6);
  if (g_peak > 0)
    state.counters["pct_peak"] = 100.0 * static_cast<double>(l->macs) / (ms * 1e6) / g_peak;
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
    std::sort(sorted.begin(), sorted.end(),
              [](const Layer* a, const Layer* b) { return a->macs > b->macs; });
    std::map<const Layer*, bool> main;
    int64_t acc = 0;
    for (const Layer* l : sorted) {
      if (acc >= total * 8 / 10) break;
      main[l] = true;
      acc += l->macs;
    }
    std::printf("\n## %s (%.3f GMAC in conv/tconv/fc; * = layers making 80%% of the MACs)\n\n",
                net.c_str(), static_cast<double>(total) * 1e-9);
    std::printf(
        "| layer | op | in HxWxC | k | s | cout | MMAC | kernel | ms | GMAC/s | %% peak | x ref |\n");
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
        if (ref_ms > 0 && !is_ref)
          std::snprintf(ratio, sizeof ratio, "%.0f", ref_ms / kv.second.best_ms);
        std::printf(
            "| %s%s | %s | %dx%dx%d | %dx%d | %dx%d | %d | %.1f | %s | %.3f | %.1f | %.1f | %s |\n",
            main.count(l) ? "*" : "", l->name.c_str(), op_type_name(l->op), l->x.h, l->x.w, l->x.c,
            l->w.h, l->w.w, l->op == OpType::kFullyConnected ? 1 : l->attrs[0],
            l->op == OpType::kFullyConnected ? 1 : l->attrs[1],
            l->op == OpType::kFullyConnected ? l->y.c : l->w.n, static_cast<double>(l->macs) * 1e-6,
            kv.first.c_str(), kv.second.best_ms, g, g_peak > 0 ? 100.0 * g / g_peak : 0.0, ratio);
        if (l->op == OpType::kFullyConnected && !is_ref) {
          const double gbs = static_cast<double>(l->weight_bytes) / (kv.second.best_ms * 1e6);
          std::printf(
              "|  fc weights %.2f MB: %.1f GB/s (memcpy same size, read+write: %.1f GB/s) | | | | | | | | | | | |\n",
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
      std::printf(
          "\n%s: best port total %.2f ms%s; geomean %% peak over conv/tconv %.1f%% (80%%-MAC layers %.1f%%)\n",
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
  bench::g_peak = bench::measured_peak_gmacs(Isa::kAvx512Vnni);
  for (const std::string& arch : bench::split_list(nets)) {
    if (!bench::collect_layers(arch, &bench::g_layers)) return 1;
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
        TensorView in[4], out[1];
        if (!host_isa().contains(k->isa) || !k->supports(l->call(in, out))) continue;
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
