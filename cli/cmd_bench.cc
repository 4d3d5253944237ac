// deeptam bench --layers [--isa NAME] [--peers] [--json] [--nets a,b] [--rounds N] [--min-ms T]
// deeptam bench --e2e [--threads N] [--json] [--rounds N] [--min-ms T]  (bench/e2e_bench.cc)
// deeptam bench --project BOARD [--threads N] [--json]  (cli/bench_project.cc,
// host/perf_model/perf_model.h) Per DeepTAM conv2d / tconv2d / fc layer (quant/'s graph builders,
// random data), single thread: the kernel the engine would choose (or the --isa path's), packed
// once as at init; ms (median), GMAC/s and % of that path's int8 peak measured now in this process.
// With --peers the same shape runs in-process through oneDNN (int8 and fp32) and XNNPACK (int8),
// interleaved with ours in each of --rounds rounds; every figure is the median over the rounds, and
// ratio_vs_onednn = onednn_ms / ms (> 1: ours is faster). geomean_ratio_vs_onednn is over the
// conv2d and tconv2d layers. The shared code is bench/layer_bench.h.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "bench/layer_bench.h"
#include "cli/bench_mapping.h"
#include "cli/bench_project.h"
#include "cli/commands.h"
#include "cli/threads_option.h"
#include "deeptam/dispatch.h"
#include "host/io/json_out.h"

namespace deeptam {
namespace cli {
namespace {

struct BenchOptions {
  bool layers = false;
  bool e2e = false;
  std::string isa;
  bool peers = false;
  bool json = false;
  std::string nets = "tracking3,mapping_fb";
  int rounds = 3;
  double min_ms = 25.0;
  int threads = 1;  // --e2e, --mapping: > 1 also runs the engines threaded (speed-up, same run)
};

double median_of(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !(x > 0); }), v.end());
  if (v.empty()) return -1.0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

using io::json_measured;
using io::measured_text;

struct Row {
  const bench::Layer* layer = nullptr;
  std::string kernel, isa;
  double ms = -1, gmacs = -1, pct = -1, dnnl = -1, dnnl_f32 = -1, xnn = -1, ratio = -1;
  std::string dnnl_note, xnn_note;
};

struct Peak {
  Isa isa;
  double gmacs;
};

double peak_of(const std::vector<Peak>& peaks, Isa isa) {
  for (const Peak& p : peaks) {
    if (p.isa == isa) return p.gmacs;
  }
  return 0.0;
}

io::Json row_json(const Row& r, bool peers) {
  const bench::Layer& l = *r.layer;
  io::Json j = {{"net", l.net},
                {"name", l.name},
                {"op", op_type_name(l.op)},
                {"h", l.x.h},
                {"w", l.x.w},
                {"cin", l.x.c},
                {"cout", l.cout()},
                {"kh", l.kh()},
                {"kw", l.kw()},
                {"stride", {l.stride_h(), l.stride_w()}},
                {"macs", l.macs},
                {"kernel", r.kernel},
                {"isa", r.isa},
                {"ms", json_measured(r.ms)},
                {"gmacs", json_measured(r.gmacs)},
                {"pct_peak", json_measured(r.pct)}};
  if (l.op == OpType::kFullyConnected) {
    j["weight_gbs"] = json_measured(static_cast<double>(l.weight_bytes) / (r.ms * 1e6));
    j["memcpy_gbs"] = json_measured(bench::memcpy_gbs(l.weight_bytes));
  }
  if (peers) {
    j["onednn_ms"] = json_measured(r.dnnl);
    j["onednn_quant"] = r.dnnl_note;
    j["onednn_f32_ms"] = json_measured(r.dnnl_f32);
    j["xnnpack_ms"] = json_measured(r.xnn);
    j["xnnpack_quant"] = r.xnn_note;
    j["ratio_vs_onednn"] = json_measured(r.ratio);
  }
  return j;
}

io::Json layers_json(const BenchOptions& o, const std::vector<Peak>& peaks, double ghz,
                     const std::vector<Row>& rows, double geomean) {
  io::Json peak = io::Json::object();
  for (const Peak& p : peaks) peak[isa_name(p.isa)] = json_measured(p.gmacs);
  io::Json layers = io::Json::array();
  for (const Row& r : rows) layers.push_back(row_json(r, o.peers));
  io::Json j = {
      {"peak_gmacs", std::move(peak)},
      {"clock_ghz", json_measured(ghz)},
      {"vpdpbusd_zmm_per_cycle", json_measured(peak_of(peaks, Isa::kAvx512Vnni) / (64.0 * ghz))},
      {"clock", bench::timing_clock()},
      {"threads", 1},
      {"rounds", o.rounds},
      {"layers", std::move(layers)}};
  if (o.peers) j["geomean_ratio_vs_onednn"] = json_measured(geomean);
  return j;
}

// The kernel paths --isa allows (all the host has when not given). kInvalidArgument for an
// unknown name, kUnsupported for a path not compiled in or not supported by this CPU.
Status allowed_paths(const BenchOptions& o, IsaSet* allowed) {
  *allowed = host_isa();
  if (o.isa.empty()) return Status::kOk;
  Isa isa = Isa::kReference;
  if (!parse_isa(o.isa.c_str(), &isa)) {
    std::fprintf(stderr, "deeptam bench: unknown --isa %s\n", o.isa.c_str());
    return Status::kInvalidArgument;
  }
  if (!default_kernels().runnable.contains(isa)) {
    std::fprintf(stderr, "deeptam bench: path %s is not compiled in or not supported by this CPU\n",
                 o.isa.c_str());
    return Status::kUnsupported;
  }
  *allowed = IsaSet::of(isa);
  return Status::kOk;
}

Status run_layers(const BenchOptions& o, IsaSet allowed) {
  const bool have_dnnl = bench::onednn_available(), have_xnn = bench::xnnpack_available();
  if (o.peers && !have_dnnl)
    std::fprintf(stderr, "deeptam bench: --peers: oneDNN not built in (libdnnl-dev)\n");
  if (o.peers && !have_xnn)
    std::fprintf(stderr, "deeptam bench: --peers: XNNPACK not built in (libxnnpack-dev)\n");

  std::vector<std::unique_ptr<bench::Layer>> layers;
  for (const std::string& arch : bench::split_list(o.nets)) {
    if (!bench::collect_layers(arch, &layers)) return Status::kInvalidArgument;
  }
  // Peaks first (the same process, single thread).
  std::vector<Peak> peaks;
  for (const Isa isa : {Isa::kAvx512Vnni, Isa::kAvx2, Isa::kSse41}) {
    if (!default_kernels().runnable.contains(isa)) continue;
    peaks.push_back({isa, bench::measured_peak_gmacs(isa)});
  }
  const double ghz = bench::clock_ghz();  // to check the VNNI peak against vpdpbusd per cycle

  std::vector<Row> rows;
  for (const auto& lp : layers) {
    const bench::Layer& l = *lp;
    Row r;
    r.layer = &l;
    const KernelEntry* k = bench::choose_kernel(l, allowed);
    if (k == nullptr) continue;
    r.kernel = k->name;
    r.isa = isa_name(k->isa);
    const bench::PreparedKernel pk(l, *k);
    if (!pk.ok()) {
      std::fprintf(stderr, "deeptam bench: %s/%s: %s failed\n", l.net.c_str(), l.name.c_str(),
                   k->name);
      continue;
    }
    const bool ref = k->isa == Isa::kReference;
    const int rounds = ref ? 1 : o.rounds;
    const double min_ms = ref ? 1.0 : o.min_ms;
    std::vector<double> ms, dn, dnf, xn;
    for (int i = 0; i < rounds; ++i) {
      ms.push_back(bench::median_ms([&]() { static_cast<void>(pk.run()); }, ref ? 1 : 5, min_ms));
      if (o.peers && have_dnnl) {
        dn.push_back(bench::onednn_ms(l, true, 5, o.min_ms, &r.dnnl_note));
        std::string f32_note;
        dnf.push_back(bench::onednn_ms(l, false, 5, o.min_ms, &f32_note));
      }
      if (o.peers && have_xnn) xn.push_back(bench::xnnpack_ms(l, 5, o.min_ms, &r.xnn_note));
    }
    r.ms = median_of(ms);
    r.gmacs = static_cast<double>(l.macs) / (r.ms * 1e6);
    const double pk_g = peak_of(peaks, k->isa);
    r.pct = pk_g > 0 ? 100.0 * r.gmacs / pk_g : -1;
    r.dnnl = median_of(dn);
    r.dnnl_f32 = median_of(dnf);
    r.xnn = median_of(xn);
    if (r.dnnl > 0) r.ratio = r.dnnl / r.ms;
    if (!o.json) {
      std::fprintf(stderr, "  %s/%s: %s %.3f ms%s\n", l.net.c_str(), l.name.c_str(),
                   r.kernel.c_str(), r.ms,
                   r.dnnl > 0 ? (" onednn " + measured_text(r.dnnl) + " ms").c_str() : "");
    }
    rows.push_back(r);
  }
  double log_sum = 0;
  int n_ratio = 0;
  for (const Row& r : rows) {
    if (r.ratio > 0 && r.layer->op != OpType::kFullyConnected) {
      log_sum += std::log(r.ratio);
      ++n_ratio;
    }
  }
  const double geomean = n_ratio > 0 ? std::exp(log_sum / n_ratio) : -1;

  if (o.json) {
    std::fputs(io::json_document(layers_json(o, peaks, ghz, rows, geomean)).c_str(), stdout);
    return Status::kOk;
  }
  std::printf("peak (GMAC/s, 1 thread, measured now):");
  for (const Peak& p : peaks) std::printf(" %s %.1f", isa_name(p.isa), p.gmacs);
  std::printf("; clock %.2f GHz = %.2f vpdpbusd zmm per cycle", ghz,
              peak_of(peaks, Isa::kAvx512Vnni) / (64.0 * ghz));
  std::printf(
      "\n\n| net | layer | op | in HxWxC | k | s | cout | MMAC | kernel | ms | GMAC/s | %% peak |%s\n",
      o.peers ? " oneDNN s8 ms | oneDNN f32 ms | XNNPACK s8 ms | x oneDNN s8 |" : "");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|%s\n",
              o.peers ? "---|---|---|---|" : "");
  for (const Row& r : rows) {
    const bench::Layer& l = *r.layer;
    std::printf("| %s | %s | %s | %dx%dx%d | %dx%d | %dx%d | %d | %.1f | %s | %.3f | %.1f | %s |",
                l.net.c_str(), l.name.c_str(), op_type_name(l.op), l.x.h, l.x.w, l.x.c, l.kh(),
                l.kw(), l.stride_h(), l.stride_w(), l.cout(), static_cast<double>(l.macs) * 1e-6,
                r.kernel.c_str(), r.ms, r.gmacs, measured_text(r.pct, "%.0f").c_str());
    if (o.peers) {
      std::printf(" %s (%s) | %s | %s (%s) | %s |", measured_text(r.dnnl, "%.3f").c_str(),
                  r.dnnl_note.c_str(), measured_text(r.dnnl_f32, "%.3f").c_str(),
                  measured_text(r.xnn, "%.3f").c_str(), r.xnn_note.c_str(),
                  measured_text(r.ratio, "%.2f").c_str());
    }
    std::printf("\n");
  }
  if (o.peers)
    std::printf("\ngeomean ratio vs oneDNN int8 (conv2d + tconv2d): %s\n",
                measured_text(geomean, "%.3f").c_str());
  return Status::kOk;
}

}  // namespace

void add_bench_command(CLI::App& app) {
  auto opts = std::make_shared<BenchOptions>();
  CLI::App* cmd =
      app.add_subcommand("bench", "benchmark the int8 kernels per DeepTAM layer (single thread)");
  cmd->add_flag("--layers", opts->layers, "per-layer conv2d / tconv2d / fc benchmark");
  cmd->add_flag(
      "--e2e", opts->e2e,
      "whole-network int8 tracking frame / mapping keyframe vs oneDNN fp32 (bench/e2e_bench.cc)");
  cmd->add_option("--isa", opts->isa, "force one path (reference, sse41, avx2, avx512vnni, ...)");
  cmd->add_flag("--peers", opts->peers,
                "also run oneDNN (int8, fp32) and XNNPACK (int8) in-process");
  cmd->add_flag("--json", opts->json, "print one JSON object");
  cmd->add_option("--nets", opts->nets, "networks (quant::NetConfig::arch), comma-separated")
      ->capture_default_str();
  cmd->add_option("--rounds", opts->rounds, "interleaved rounds per layer (median over them)")
      ->capture_default_str();
  cmd->add_option("--min-ms", opts->min_ms, "time per measurement (median over its calls)")
      ->capture_default_str();
  cmd->add_option("--threads", opts->threads,
                  "--e2e: also run every engine split over N threads, interleaved with the "
                  "single-threaded runs (0 = the cores available); --project: the board's pool of "
                  "N workers (0 = all its cores); --layers is single-threaded")
      ->capture_default_str();
  auto mapping_opts = std::make_shared<MappingBenchOptions>();
  add_bench_mapping_options(cmd, mapping_opts.get());  // cli/bench_mapping.cc
  auto project_opts = std::make_shared<ProjectBenchOptions>();
  add_bench_project_options(cmd, project_opts.get());  // cli/bench_project.cc
  // Exit codes: 2 for options that cannot run (an unknown board, ISA or thread count), 1 when
  // the benchmark itself fails.
  cmd->callback([opts, mapping_opts, project_opts]() {
    if (!project_opts->board.empty()) {
      project_opts->threads = opts->threads;
      perf::Board board;
      perf::EdgeConfig edge;
      std::string desc;
      if (resolve_project(*project_opts, &board, &edge, &desc) != Status::kOk) {
        throw CLI::RuntimeError(2);
      }
      if (print_projection(board, edge, desc, opts->json, project_opts->ops) != Status::kOk)
        throw CLI::RuntimeError(1);
      return;
    }
    if (mapping_opts->enabled) {
      if (run_bench_mapping(*mapping_opts, opts->json, opts->isa) != Status::kOk) {
        throw CLI::RuntimeError(1);
      }
      if (!opts->layers && !opts->e2e) return;
    }
    if (opts->e2e) {
      std::string error;
      const int32_t threads = resolve_threads(opts->threads);
      WorkerPool* pool = threads > 1 ? process_pool(threads, &error) : nullptr;
      if (threads > 1 && pool == nullptr) {
        std::fprintf(stderr, "deeptam bench: --threads: %s\n", error.c_str());
        throw CLI::RuntimeError(2);
      }
      if (bench::run_e2e(opts->json, opts->rounds, opts->min_ms, pool) != Status::kOk) {
        throw CLI::RuntimeError(1);
      }
      if (!opts->layers) return;
    }
    if (!opts->layers) {
      std::fprintf(stderr, "deeptam bench: only --layers is implemented so far\n");
      throw CLI::RuntimeError(2);
    }
    IsaSet allowed;
    if (allowed_paths(*opts, &allowed) != Status::kOk) throw CLI::RuntimeError(2);
    if (run_layers(*opts, allowed) != Status::kOk) throw CLI::RuntimeError(1);
  });
}

}  // namespace cli
}  // namespace deeptam
