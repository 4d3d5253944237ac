// deeptam demo: the round trip of the inference core on a DeepTAM-shaped block, until the
// tracking and mapping pipelines exist. Builds a float32 model (separable 3x1/1x3 convs with
// per-axis strides, a transposed conv, a zero-copy concat and a head, as in the flow block of
// docs/design.md §5.2) with seeded random weights, calibrates activation ranges with the float
// engine and quantizes with quant/ (calibrate.h, quantize.h), writes float and int8 .dtq files,
// maps them back read-only, runs both in arenas of exactly required_arena_bytes(), and prints
// accuracy (int8 vs float SQNR) and speed.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "cli/cli_util.h"
#include "cli/commands.h"
#include "cli/mapped_file.h"
#include "deeptam/dispatch.h"
#include "deeptam/engine.h"
#include "deeptam/model.h"
#include "deeptam/model_stats.h"
#include "quant/calibrate.h"
#include "quant/dtq_writer.h"
#include "quant/quantize.h"

namespace deeptam {
namespace cli {
namespace {

struct DemoOptions {
  std::string out = "build/demo";
  int width = 80, height = 60;
  int runs = 20;
  uint32_t seed = 1;
};

// One layer of the demo graph; inputs index earlier layers (-1 = graph input).
struct Layer {
  std::string name;
  OpType type;
  std::vector<int> inputs;
  int k_h = 1, k_w = 1, s_h = 1, s_w = 1, cout = 0;
  bool leaky = true;
  // Filled by shape inference / weight generation / calibration:
  int h = 0, w = 0, c = 0;
  int pad_t = 0, pad_b = 0, pad_l = 0, pad_r = 0;
  std::vector<float> weights;  // OHWI
  std::vector<float> bias;
};

// TF SAME padding along one axis.
void same_pad(int in, int k, int s, int* out, int* before, int* after) {
  *out = (in + s - 1) / s;
  const int total = std::max((*out - 1) * s + k - in, 0);
  *before = total / 2;
  *after = total - *before;
}

std::vector<Layer> demo_layers(int in_c) {
  std::vector<Layer> L;
  auto conv = [&](const char* name, int from, int kh, int kw, int sh, int sw, int cout,
                  bool leaky) {
    Layer l;
    l.name = name;
    l.type = OpType::kConv2d;
    l.inputs = {from};
    l.k_h = kh, l.k_w = kw, l.s_h = sh, l.s_w = sw, l.cout = cout, l.leaky = leaky;
    L.push_back(l);
    return static_cast<int>(L.size()) - 1;
  };
  static_cast<void>(in_c);
  const int c0y = conv("conv0y", -1, 3, 1, 1, 1, 24, true);
  const int c0x = conv("conv0x", c0y, 1, 3, 1, 1, 24, true);
  const int c1y = conv("conv1y", c0x, 3, 1, 2, 1, 32, true);
  const int c1x = conv("conv1x", c1y, 1, 3, 1, 2, 32, true);
  const int c11y = conv("conv1_1y", c1x, 3, 1, 1, 1, 32, true);
  const int c11x = conv("conv1_1x", c11y, 1, 3, 1, 1, 32, true);
  Layer up;
  up.name = "refine0/upconv";
  up.type = OpType::kTConv2d;
  up.inputs = {c11x};
  up.k_h = 4, up.k_w = 4, up.s_h = 2, up.s_w = 2, up.cout = 32;
  L.push_back(up);
  const int u = static_cast<int>(L.size()) - 1;
  Layer cat;
  cat.name = "concat0";
  cat.type = OpType::kConcat;
  cat.inputs = {u, c0x};
  L.push_back(cat);
  const int ct = static_cast<int>(L.size()) - 1;
  const int p1 = conv("predict_flow0/conv1", ct, 3, 3, 1, 1, 24, true);
  conv("predict_flow0/conv2", p1, 3, 3, 1, 1, 4, false);
  return L;
}

void infer_shapes(std::vector<Layer>* layers, int h, int w, int c, std::mt19937* rng) {
  for (Layer& l : *layers) {
    auto in = [&](int i, int* ih, int* iw, int* ic) {
      const int src = l.inputs[static_cast<size_t>(i)];
      *ih = src < 0 ? h : (*layers)[static_cast<size_t>(src)].h;
      *iw = src < 0 ? w : (*layers)[static_cast<size_t>(src)].w;
      *ic = src < 0 ? c : (*layers)[static_cast<size_t>(src)].c;
    };
    int ih = 0, iw = 0, ic = 0;
    in(0, &ih, &iw, &ic);
    if (l.type == OpType::kConv2d) {
      same_pad(ih, l.k_h, l.s_h, &l.h, &l.pad_t, &l.pad_b);
      same_pad(iw, l.k_w, l.s_w, &l.w, &l.pad_l, &l.pad_r);
      l.c = l.cout;
    } else if (l.type == OpType::kTConv2d) {
      l.h = ih * 2, l.w = iw * 2, l.c = l.cout, l.pad_t = 1, l.pad_l = 1;
    } else {  // concat
      l.h = ih, l.w = iw, l.c = 0;
      for (size_t i = 0; i < l.inputs.size(); ++i) {
        int a = 0, b = 0, cc = 0;
        in(static_cast<int>(i), &a, &b, &cc);
        l.c += cc;
      }
      continue;
    }
    const int fan_in = l.k_h * l.k_w * ic;
    std::normal_distribution<float> wd(0.f, std::sqrt(2.f / static_cast<float>(fan_in)));
    l.weights.resize(static_cast<size_t>(l.cout * l.k_h * l.k_w * ic));
    for (float& v : l.weights) v = wd(*rng);
    std::uniform_real_distribution<float> bd(-0.05f, 0.05f);
    l.bias.resize(static_cast<size_t>(l.cout));
    for (float& v : l.bias) v = bd(*rng);
  }
}

std::vector<int32_t> conv_attrs(const Layer& l) {
  return {l.s_h,
          l.s_w,
          l.pad_t,
          l.pad_b,
          l.pad_l,
          l.pad_r,
          static_cast<int32_t>(l.leaky ? Activation::kLeakyRelu : Activation::kNone),
          [&l] {
            if (!l.leaky) return int32_t{0};
            const float a = 0.1f;
            int32_t bits = 0;
            std::memcpy(&bits, &a, sizeof bits);
            return bits;
          }()};
}

// Float model; with `all_outputs` every layer output is a graph output (for calibration).
quant::DtqWriter float_model(const std::vector<Layer>& layers, int h, int w, int c,
                             bool all_outputs) {
  quant::DtqWriter wr;
  wr.set_meta("role", "demo");
  const int32_t x = wr.add_activation("image", DType::kF32, {1, h, w, c});
  std::vector<int32_t> ids;
  for (const Layer& l : layers) {
    const int32_t y = wr.add_activation(l.name, DType::kF32, {1, l.h, l.w, l.c});
    std::vector<int32_t> in;
    for (int src : l.inputs) in.push_back(src < 0 ? x : ids[static_cast<size_t>(src)]);
    if (l.type == OpType::kConcat) {
      wr.add_op(OpType::kConcat, l.name, in, {y}, {3});
    } else {
      const int ic = static_cast<int>(l.weights.size()) / (l.cout * l.k_h * l.k_w);
      const int32_t wt =
          wr.add_constant_f32(l.name + "/kernel", {l.cout, l.k_h, l.k_w, ic}, l.weights);
      const int32_t bt = wr.add_constant_f32(l.name + "/bias", {l.cout}, l.bias);
      in.push_back(wt);
      in.push_back(bt);
      wr.add_op(l.type, l.name, in, {y}, conv_attrs(l));
    }
    ids.push_back(y);
  }
  wr.set_inputs({x});
  if (all_outputs) {
    wr.set_outputs(ids);
  } else {
    wr.set_outputs({ids.back()});
  }
  return wr;
}

// A model file mapped read-only, parsed, with an engine over an exact arena.
struct LoadedModel {
  MappedFile file;
  ModelView model;
  ArenaRequirements req;
  std::unique_ptr<uint8_t, void (*)(void*)> arena{nullptr, std::free};
  Engine engine;

  Status load(const std::string& path) {
    std::string error;
    ErrorInfo err;
    Status s = file.open(path, &error);
    if (s != Status::kOk) {
      std::fprintf(stderr, "deeptam demo: %s\n", error.c_str());
      return s;
    }
    s = ModelView::parse(file.data(), file.size(), &model, &err);
    if (s == Status::kOk) {
      s = required_arena_bytes(model, default_kernels(), default_kernels().runnable, {}, &req,
                               &err);
    }
    if (s != Status::kOk) {
      std::fprintf(stderr, "deeptam demo: %s: %s\n", path.c_str(), err.message());
      return s;
    }
    arena.reset(static_cast<uint8_t*>(std::aligned_alloc(64, (req.total_bytes + 63) / 64 * 64)));
    s = engine.init(model, default_kernels(), {arena.get(), req.total_bytes});
    if (s != Status::kOk)
      std::fprintf(stderr, "deeptam demo: init: %s\n", engine.last_error().message());
    return s;
  }
  Status run(const std::vector<float>& in, std::vector<std::vector<float>>* outs) {
    outs->resize(static_cast<size_t>(model.num_outputs()));
    std::vector<ByteSpan> spans;
    for (int32_t i = 0; i < model.num_outputs(); ++i) {
      (*outs)[static_cast<size_t>(i)].resize(engine.output_bytes(i) / sizeof(float));
      spans.push_back({(*outs)[static_cast<size_t>(i)].data(), engine.output_bytes(i)});
    }
    const ConstByteSpan input{in.data(), in.size() * sizeof(float)};
    if (engine.run(&input, 1, spans.data(), static_cast<int32_t>(spans.size())) != Status::kOk) {
      std::fprintf(stderr, "deeptam demo: run: %s\n", engine.last_error().message());
      return engine.last_error().status();
    }
    return Status::kOk;
  }
};

std::vector<float> random_image(int h, int w, int c, uint32_t seed) {
  // Smooth random "image" in [-0.5, 0.5] like the networks' inputs.
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  const float fx = 0.05f + 0.1f * (u(rng) + 1.f), fy = 0.05f + 0.1f * (u(rng) + 1.f);
  std::vector<float> img(static_cast<size_t>(h * w * c));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int k = 0; k < c; ++k) {
        const float v = 0.3f * std::sin(fx * static_cast<float>(x) + static_cast<float>(k)) *
                            std::cos(fy * static_cast<float>(y)) +
                        0.15f * u(rng);
        img[static_cast<size_t>((y * w + x) * c + k)] = std::max(-0.5f, std::min(0.5f, v));
      }
  return img;
}

double time_runs(LoadedModel* m, const std::vector<float>& in, int runs) {
  std::vector<std::vector<float>> outs;
  static_cast<void>(m->run(in, &outs));  // warm-up
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < runs; ++i) static_cast<void>(m->run(in, &outs));
  const auto t1 = std::chrono::steady_clock::now();
  return std::chrono::duration<double, std::milli>(t1 - t0).count() / runs;
}

// Every failure exits 1, an int8 output further than 20 dB SQNR from float32 included.
Status run_demo(const DemoOptions& o) {
  const int h = o.height, w = o.width, c = 14;  // the tracking flow block's 14-channel input
  std::mt19937 rng(o.seed);
  std::vector<Layer> layers = demo_layers(c);
  infer_shapes(&layers, h, w, c, &rng);
  if (!make_output_dir("deeptam demo", o.out)) return Status::kDeviceError;
  std::string error;
  const std::string f32_path = o.out + "/demo_f32.dtq";
  const std::string s8_path = o.out + "/demo_int8.dtq";
  Status st = float_model(layers, h, w, c, false).write_file(f32_path, &error);
  if (st != Status::kOk) {
    std::fprintf(stderr, "deeptam demo: write: %s\n", error.c_str());
    return st;
  }
  // Calibrate on a few inputs and quantize with the quant/ library (min/max ranges; the concat
  // and its inputs share one scale, so the int8 concat is zero-copy).
  quant::Graph graph;
  std::vector<quant::CalibSample> calib(4);
  for (uint32_t s = 0; s < 4; ++s) calib[s].inputs["image"] = random_image(h, w, c, 100 + s);
  quant::Calibration cal;
  quant::QuantizedModel q;
  quant::DtqWriter int8_writer;
  st = quant::graph_from_file(f32_path, &graph, &error);
  if (st == Status::kOk) st = quant::calibrate(graph, calib, {}, &cal, &error);
  if (st == Status::kOk) st = quant::quantize_model(graph, cal, {}, &q, &error);
  if (st == Status::kOk) st = quant::graph_to_writer(q.graph, &int8_writer, &error);
  if (st == Status::kOk) st = int8_writer.write_file(s8_path, &error);
  if (st != Status::kOk) {
    std::fprintf(stderr, "deeptam demo: int8 model: %s\n", error.c_str());
    return st;
  }
  LoadedModel f32, s8;
  DEEPTAM_RETURN_IF_ERROR(f32.load(f32_path));
  DEEPTAM_RETURN_IF_ERROR(s8.load(s8_path));
  // Accuracy on held-out inputs.
  double signal = 0, noise = 0;
  for (uint32_t s = 0; s < 4; ++s) {
    const std::vector<float> img = random_image(h, w, c, 900 + s);
    std::vector<std::vector<float>> a, b;
    DEEPTAM_RETURN_IF_ERROR(f32.run(img, &a));
    DEEPTAM_RETURN_IF_ERROR(s8.run(img, &b));
    for (size_t i = 0; i < a[0].size(); ++i) {
      const double ref = a[0][i], err = ref - static_cast<double>(b[0][i]);
      signal += ref * ref;
      noise += err * err;
    }
  }
  const double sqnr = 10.0 * std::log10(signal / std::max(noise, 1e-30));
  const std::vector<float> img = random_image(h, w, c, 7);
  const double ms_f32 = time_runs(&f32, img, o.runs);
  const double ms_s8 = time_runs(&s8, img, o.runs);
  const ModelStats stats = model_stats(s8.model);
  std::printf(
      "deeptam demo: DeepTAM flow-block slice at %dx%d, %zu layers, %lld params, %.1f MMAC\n", w, h,
      layers.size(), static_cast<long long>(stats.params), static_cast<double>(stats.macs) / 1e6);
  std::printf("  models      %s (%zu bytes), %s (%zu bytes)\n", f32_path.c_str(), f32.file.size(),
              s8_path.c_str(), s8.file.size());
  std::printf("  arena       float32 %zu bytes, int8 %zu bytes (exactly required_arena_bytes)\n",
              f32.req.total_bytes, s8.req.total_bytes);
  std::printf("  kernels     %s ... %s\n", s8.engine.kernel_name(1),
              s8.engine.kernel_name(s8.engine.num_ops() - 2));
  std::printf("  accuracy    int8 vs float32 output SQNR %.1f dB (4 held-out inputs)\n", sqnr);
  std::printf("  speed       float32 %.2f ms, int8 %.2f ms per run (%d runs, %.2f GMAC/s int8)\n",
              ms_f32, ms_s8, o.runs, static_cast<double>(stats.macs) / (ms_s8 * 1e6));
  return sqnr > 20.0 ? Status::kOk : Status::kInternal;
}

}  // namespace

void add_demo_command(CLI::App& app) {
  auto opts = std::make_shared<DemoOptions>();
  CLI::App* cmd = app.add_subcommand(
      "demo", "Round trip of the inference core: build, quantize, write, map and run a model");
  cmd->add_option("--out", opts->out, "folder for the .dtq files")->capture_default_str();
  cmd->add_option("--width", opts->width, "input width")->capture_default_str();
  cmd->add_option("--height", opts->height, "input height")->capture_default_str();
  cmd->add_option("--runs", opts->runs, "timed runs")->capture_default_str();
  cmd->add_option("--seed", opts->seed, "weights seed")->capture_default_str();
  cmd->callback([opts]() {
    if (run_demo(*opts) != Status::kOk) throw CLI::RuntimeError(1);
  });
}

}  // namespace cli
}  // namespace deeptam
