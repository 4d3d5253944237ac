// `deeptam bench --e2e`: whole-network int8 inference through the Engine (every op, the kernels
// the planner chooses, packed at init) against oneDNN fp32 running the network's conv2d /
// tconv2d / fc layers, single thread, in the same process. See layer_bench.h. With a pool of
// N > 1 threads (--threads N) the same engines planned for N threads run interleaved with the
// single-threaded ones in every round, both timed in wall time (wall_ms_1_thread,
// wall_ms_threads, threads_speedup; their outputs must be equal).
//
// Models: quant::build_network with seeded random weights, calibrated on one random input
// sample (min/max) and quantized by quant::quantize_model, as `deeptam quantize` does; timing
// does not depend on the weight values. oneDNN's side is the sum of its per-layer times over the
// same conv / tconv / fc shapes (bench::onednn_ms, NHWC, fp32), i.e. it leaves out the other ops
// (concat, add, resize, softmax, ...) that our figure includes: the ratio is a lower bound.
// A tracking frame = tracking1 + tracking2 + tracking3, one pass (the tracker's default two
// passes double both sides alike, docs/tracking.md);
// a mapping keyframe = mapping_fb + 3 x mapping_nb (the default narrow-band iterations,
// docs/mapping.md; refinement is off by default). The cost volumes are outside the networks
// and outside both figures.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "bench/layer_bench.h"
#include "deeptam/dispatch.h"
#include "deeptam/engine.h"
#include "deeptam/model.h"
#include "host/io/json_out.h"
#include "quant/calibrate.h"
#include "quant/deeptam_graphs.h"
#include "quant/quantize.h"

namespace deeptam {
namespace bench {

namespace {

double median(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !(x > 0); }), v.end());
  if (v.empty()) return -1.0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// The int8 model of `arch`, ready to run; false with *error.
struct Int8Net {
  quant::ModelBlob blob;
  ModelView model;
  std::unique_ptr<AlignedBuf> arena;
  Engine engine;
  std::vector<std::vector<uint8_t>> in, out;
  std::vector<ConstByteSpan> in_spans;
  std::vector<ByteSpan> out_spans;

  bool build(const std::string& arch, ThreadPool* pool, std::string* error) {
    EngineOptions options;
    options.threads = pool != nullptr ? pool->num_threads() : 1;
    options.pool = pool;
    quant::NetConfig cfg;
    cfg.arch = arch;
    quant::DtqWriter fw;
    if (quant::build_network(cfg, quant::random_weights(7), &fw, error) != Status::kOk)
      return false;
    quant::ModelBlob fblob;
    ModelView fm;
    quant::Graph g;
    if (fblob.assign(fw, error) != Status::kOk) return false;
    if (ModelView::parse(fblob.data(), fblob.size(), &fm) != Status::kOk) {
      *error = "cannot parse the float model";
      return false;
    }
    if (quant::graph_from_model(fm, &g, error) != Status::kOk) return false;
    // One random calibration sample in [0, 1) (positive, so d_prev is a valid inverse depth).
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> u(0.f, 1.f);
    std::vector<quant::CalibSample> samples(1);
    for (int32_t i = 0; i < fm.num_inputs(); ++i) {
      const TensorInfo t = fm.tensor(fm.input(i));
      std::vector<float> v(static_cast<size_t>(t.elements()));
      for (float& x : v) x = u(rng);
      samples[0].inputs[t.name] = std::move(v);
    }
    quant::Calibration cal;
    quant::QuantizedModel qm;
    quant::DtqWriter qw;
    if (quant::calibrate(g, samples, {}, &cal, error) != Status::kOk ||
        quant::quantize_model(g, cal, {}, &qm, error) != Status::kOk ||
        quant::graph_to_writer(qm.graph, &qw, error) != Status::kOk ||
        blob.assign(qw, error) != Status::kOk) {
      return false;
    }
    ErrorInfo err;
    ArenaRequirements req;
    if (ModelView::parse(blob.data(), blob.size(), &model, &err) != Status::kOk ||
        required_arena_bytes(model, default_kernels(), default_kernels().runnable, options, &req,
                             &err) != Status::kOk) {
      *error = err.message();
      return false;
    }
    arena = std::make_unique<AlignedBuf>(req.total_bytes);
    if (engine.init(model, default_kernels(), {arena->data(), req.total_bytes}, options) !=
        Status::kOk) {
      *error = engine.last_error().message();
      return false;
    }
    std::uniform_int_distribution<int> byte(0, 255);
    for (int32_t i = 0; i < model.num_inputs(); ++i) {
      in.emplace_back(engine.input_bytes(i));
      // Random bytes are valid s8/u8 activations; float inputs (if any) get [0, 1).
      if (engine.input_view(i).dtype == DType::kF32) {
        float* f = reinterpret_cast<float*>(in.back().data());
        for (size_t k = 0; k < in.back().size() / 4; ++k) f[k] = u(rng);
      } else {
        for (uint8_t& b : in.back()) b = static_cast<uint8_t>(byte(rng));
      }
    }
    for (int32_t i = 0; i < model.num_outputs(); ++i) out.emplace_back(engine.output_bytes(i));
    for (auto& v : in) in_spans.push_back({v.data(), v.size()});
    for (auto& v : out) out_spans.push_back({v.data(), v.size()});
    return true;
  }
  Status run() {
    return engine.run(in_spans.data(), static_cast<int32_t>(in_spans.size()), out_spans.data(),
                      static_cast<int32_t>(out_spans.size()));
  }
};

using io::json_measured;
using io::measured_text;

struct Net {
  std::string arch;
  int times = 1;  // runs per tracking frame / mapping keyframe
  double ours = -1, f32 = -1, s8 = -1;
  double threaded = -1;  // wall ms of the same engine planned for the pool's threads
  double wall_1 = -1;    // wall ms of the single-threaded engine, same rounds
  int64_t macs = 0;
};

// A tracking frame or a mapping keyframe: its networks' times, -1 where one is missing.
struct Total {
  const char* name;
  double ours = 0, f32 = 0, s8 = 0, threaded = 0, wall_1 = 0;
};

io::Json e2e_json(int32_t threads, int rounds, const std::vector<Net>& nets,
                  const Total (&totals)[2]) {
  io::Json js = io::Json::array();
  for (const Net& n : nets) {
    js.push_back({{"arch", n.arch},
                  {"runs_per_unit", n.times},
                  {"conv_macs", n.macs},
                  {"ms", json_measured(n.ours)},
                  {"wall_ms_1_thread", json_measured(n.wall_1)},
                  {"wall_ms_threads", json_measured(n.threaded)},
                  {"onednn_f32_layers_ms", json_measured(n.f32)},
                  {"onednn_s8_layers_ms", json_measured(n.s8)}});
  }
  io::Json j = {{"threads", threads}, {"rounds", rounds}, {"nets", std::move(js)}};
  for (const Total& t : totals) {
    j[t.name] = {{"ms", json_measured(t.ours)},
                 {"wall_ms_1_thread", json_measured(t.wall_1)},
                 {"wall_ms_threads", json_measured(t.threaded)},
                 {"threads_speedup", json_measured(t.threaded > 0 ? t.wall_1 / t.threaded : -1)},
                 {"onednn_f32_ms", json_measured(t.f32)},
                 {"ratio_vs_onednn_f32", json_measured(t.f32 > 0 ? t.f32 / t.ours : -1)},
                 {"onednn_s8_ms", json_measured(t.s8)},
                 {"ratio_vs_onednn_s8", json_measured(t.s8 > 0 ? t.s8 / t.ours : -1)}};
  }
  return j;
}

void print_e2e_table(int32_t threads, const std::vector<Net>& nets, const Total (&totals)[2]) {
  std::printf(
      "| net | runs | conv/tconv/fc MMAC | ours int8 ms (whole net) | oneDNN f32 ms (conv/tconv/fc sum) | oneDNN s8 ms (same) |\n");
  std::printf("|---|---|---|---|---|---|\n");
  for (const Net& n : nets) {
    std::printf("| %s | %d | %.1f | %.3f | %s | %s |\n", n.arch.c_str(), n.times,
                static_cast<double>(n.macs) * 1e-6, n.ours, measured_text(n.f32).c_str(),
                measured_text(n.s8).c_str());
  }
  std::printf("\n");
  for (const Total& t : totals) {
    std::printf("%s: ours %.2f ms, oneDNN f32 %s ms (%sx), oneDNN s8 %s ms (%sx)\n", t.name, t.ours,
                measured_text(t.f32).c_str(),
                measured_text(t.f32 > 0 ? t.f32 / t.ours : -1).c_str(), measured_text(t.s8).c_str(),
                measured_text(t.s8 > 0 ? t.s8 / t.ours : -1).c_str());
    if (threads > 1) {
      std::printf("%s: wall time 1 thread %s ms, %d threads %s ms: %sx (same run, same bytes)\n",
                  t.name, measured_text(t.wall_1).c_str(), threads,
                  measured_text(t.threaded).c_str(),
                  measured_text(t.threaded > 0 ? t.wall_1 / t.threaded : -1).c_str());
    }
  }
}

}  // namespace

Status run_e2e(bool json, int rounds, double min_ms, ThreadPool* pool) {
  const int32_t threads = pool != nullptr ? pool->num_threads() : 1;
  std::vector<Net> nets = {
      {"tracking1", 1}, {"tracking2", 1}, {"tracking3", 1}, {"mapping_fb", 1}, {"mapping_nb", 3}};
  const bool have_dnnl = onednn_available();
  if (!have_dnnl) std::fprintf(stderr, "deeptam bench --e2e: oneDNN not built in (libdnnl-dev)\n");
  for (Net& n : nets) {
    std::string error;
    Int8Net net, net_t;
    if (!net.build(n.arch, nullptr, &error) ||
        (threads > 1 && !net_t.build(n.arch, pool, &error))) {
      std::fprintf(stderr, "deeptam bench --e2e: %s: %s\n", n.arch.c_str(), error.c_str());
      return Status::kInvalidArgument;
    }
    if (net.run() != Status::kOk || (threads > 1 && net_t.run() != Status::kOk)) {
      std::fprintf(stderr, "deeptam bench --e2e: %s: run: %s %s\n", n.arch.c_str(),
                   net.engine.last_error().message(), net_t.engine.last_error().message());
      return Status::kInternal;
    }
    if (threads > 1 && net.out != net_t.out) {  // never expected: the split is bit-exact
      std::fprintf(stderr, "deeptam bench --e2e: %s: %d threads changed the output\n",
                   n.arch.c_str(), threads);
      return Status::kInternal;
    }
    std::vector<std::unique_ptr<Layer>> layers;
    if (!collect_layers(n.arch, &layers)) return Status::kInvalidArgument;
    for (const auto& l : layers) n.macs += l->macs;
    std::vector<double> ours, ours_w, ours_t, f32, s8;
    for (int r = 0; r < rounds; ++r) {
      ours.push_back(median_ms([&]() { static_cast<void>(net.run()); }, 3, min_ms));
      if (threads > 1) {  // wall time on both sides: the workers' time is not the caller's CPU
        ours_w.push_back(median_wall_ms([&]() { static_cast<void>(net.run()); }, 3, min_ms));
        ours_t.push_back(median_wall_ms([&]() { static_cast<void>(net_t.run()); }, 3, min_ms));
      }
      if (!have_dnnl) continue;
      double sum32 = 0, sum8 = 0;
      for (const auto& l : layers) {
        std::string note;
        const double a = onednn_ms(*l, false, 3, min_ms / 4, &note);
        const double b = onednn_ms(*l, true, 3, min_ms / 4, &note);
        sum32 = a > 0 && sum32 >= 0 ? sum32 + a : -1;
        sum8 = b > 0 && sum8 >= 0 ? sum8 + b : -1;
      }
      f32.push_back(sum32);
      s8.push_back(sum8);
    }
    n.ours = median(ours);
    n.threaded = median(ours_t);
    n.wall_1 = median(ours_w);
    n.f32 = median(f32);
    n.s8 = median(s8);
    if (!json) {
      std::fprintf(stderr,
                   "  %s: ours %.3f ms (wall: 1 thread %s ms, %d threads %s ms), oneDNN "
                   "f32 %s ms, s8 %s ms\n",
                   n.arch.c_str(), n.ours, measured_text(n.wall_1).c_str(), threads,
                   measured_text(n.threaded).c_str(), measured_text(n.f32).c_str(),
                   measured_text(n.s8).c_str());
    }
  }
  Total totals[2] = {{"tracking_frame"}, {"mapping_keyframe"}};
  for (const Net& n : nets) {
    Total& t = totals[n.arch.rfind("tracking", 0) == 0 ? 0 : 1];
    t.ours += n.times * n.ours;
    t.threaded = n.threaded > 0 && t.threaded >= 0 ? t.threaded + n.times * n.threaded : -1;
    t.wall_1 = n.wall_1 > 0 && t.wall_1 >= 0 ? t.wall_1 + n.times * n.wall_1 : -1;
    t.f32 = n.f32 > 0 && t.f32 >= 0 ? t.f32 + n.times * n.f32 : -1;
    t.s8 = n.s8 > 0 && t.s8 >= 0 ? t.s8 + n.times * n.s8 : -1;
  }
  if (json) {
    std::fputs(io::json_document(e2e_json(threads, rounds, nets, totals)).c_str(), stdout);
  } else {
    print_e2e_table(threads, nets, totals);
  }
  return Status::kOk;
}

}  // namespace bench
}  // namespace deeptam
