// Graph builders of the DeepTAM networks (quant/deeptam_graphs.h): totals against
// docs/design.md §1, layer rows (pads, sizes, concat orders), planning, weight-layout
// conversions through the float engine, and the PyTorch golden fixtures (tests/golden/fixtures).
#include "quant/deeptam_graphs.h"
#include "quant/weight_sources.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "deeptam/dispatch.h"
#include "deeptam/engine.h"
#include "deeptam/model.h"
#include "deeptam/model_stats.h"
#include "support/original_golden.h"

namespace deeptam {
namespace quant {
namespace {

// ---------------------------------------------------------------------------------------------
// Helpers

struct Built {
  ModelBlob blob;
  ModelView model;
};

void build(const NetConfig& cfg, const WeightSource& ws, Built* out) {
  DtqWriter w;
  std::string error;
  ASSERT_EQ(build_network(cfg, ws, &w, &error), Status::kOk) << error;
  ASSERT_EQ(out->blob.assign(w, &error), Status::kOk) << error;
  ErrorInfo err;
  ASSERT_EQ(ModelView::parse(out->blob.data(), out->blob.size(), &out->model, &err), Status::kOk)
      << err.message();
}

int32_t find_op(const ModelView& m, const std::string& name) {
  for (int32_t i = 0; i < m.num_ops(); ++i) {
    if (name == m.op(i).name) return i;
  }
  return -1;
}

std::vector<int32_t> dims_of(const ModelView& m, int32_t tensor) {
  const TensorInfo t = m.tensor(tensor);
  return std::vector<int32_t>(t.dims, t.dims + t.rank);
}

std::string input_name(const ModelView& m, int32_t op, int32_t i) {
  return m.tensor(m.op(op).inputs[i]).name;
}

// Runs a float model through the engine in an arena of exactly required_arena_bytes.
struct Runner {
  std::unique_ptr<uint8_t, void (*)(void*)> arena{nullptr, std::free};
  Engine engine;

  void run(const ModelView& model, const std::vector<std::vector<float>>& inputs,
           std::vector<std::vector<float>>* outputs) {
    ArenaRequirements req;
    ErrorInfo err;
    const KernelTable& k = default_kernels();
    ASSERT_EQ(required_arena_bytes(model, k, k.runnable, {}, &req, &err), Status::kOk)
        << err.message();
    arena.reset(static_cast<uint8_t*>(std::aligned_alloc(64, (req.total_bytes + 63) / 64 * 64)));
    ASSERT_EQ(engine.init(model, k, {arena.get(), req.total_bytes}), Status::kOk)
        << engine.last_error().message();
    ASSERT_EQ(static_cast<size_t>(model.num_inputs()), inputs.size());
    std::vector<ConstByteSpan> in;
    for (size_t i = 0; i < inputs.size(); ++i) {
      ASSERT_EQ(engine.input_bytes(static_cast<int32_t>(i)), inputs[i].size() * sizeof(float))
          << "input " << i;
      in.push_back({inputs[i].data(), inputs[i].size() * sizeof(float)});
    }
    outputs->resize(static_cast<size_t>(model.num_outputs()));
    std::vector<ByteSpan> out;
    for (int32_t i = 0; i < model.num_outputs(); ++i) {
      (*outputs)[static_cast<size_t>(i)].assign(engine.output_bytes(i) / sizeof(float), 0.0f);
      out.push_back({(*outputs)[static_cast<size_t>(i)].data(), engine.output_bytes(i)});
    }
    ASSERT_EQ(engine.run(in.data(), static_cast<int32_t>(in.size()), out.data(),
                         static_cast<int32_t>(out.size())),
              Status::kOk)
        << engine.last_error().message();
  }
};

std::vector<float> random_vector(size_t n, uint32_t seed, float lo = -1.f, float hi = 1.f) {
  std::vector<float> v(n);
  uint64_t s = seed * 0x9e3779b97f4a7c15ull + 1;
  for (float& x : v) {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    x = lo + (hi - lo) * static_cast<float>(s >> 40) / static_cast<float>(1 << 24);
  }
  return v;
}

// max |a - b| / max |b|
double rel_error(const std::vector<float>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) {
    ADD_FAILURE() << "size " << a.size() << " vs reference " << b.size();
    return 1e30;
  }
  double num = 0, den = 0;
  for (size_t i = 0; i < b.size(); ++i) {
    num = std::max(num, std::fabs(static_cast<double>(a[i]) - b[i]));
    den = std::max(den, std::fabs(b[i]));
  }
  const double e = den > 0 ? num / den : num;
  if (den == 0) ADD_FAILURE() << "reference is all zero";
  std::printf("    rel error %.3g (max |ref| %.3g, %zu values)\n", e, den, b.size());
  return e;
}

// ---------------------------------------------------------------------------------------------
// Totals (docs/design.md §1, §5.6, §7.7) and planning

struct Expected {
  const char* arch;
  int64_t params, macs_needed, macs_all;
};

constexpr Expected kTotals[] = {
    {"tracking1", 3327122, 212580096, 274788096},
    {"tracking2", 3333330, 727529856, 976361856},
    {"tracking3", 5197082, 2869577472, 3864905472},
    {"mapping_fb", 7320273, 13109452800, 13109452800},
    {"mapping_nb", 2709824, 9980313600, 10452172800},
    {"mapping_refine", 8291537, 13435084800, 13435084800},
};

TEST(DeeptamGraphs, ScaledChannelsRoundHalfUp) {
  EXPECT_EQ(scaled_channels(24, 1.0), 24);
  EXPECT_EQ(scaled_channels(3, 0.5), 2);
  EXPECT_EQ(scaled_channels(5, 0.5), 3);
  EXPECT_EQ(scaled_channels(4, 0.1), 1);
  EXPECT_EQ(scaled_channels(24, 0.125), 3);
}

TEST(DeeptamGraphs, TotalsMatchArchitectureAndPlannerIsTight) {
  int64_t tracking_params = 0, tracking_macs = 0, tracking_all = 0;
  for (const Expected& e : kTotals) {
    NetConfig cfg;
    cfg.arch = e.arch;
    NetworkFigures f;
    std::string error;
    ASSERT_EQ(measure_network(cfg, &f, &error), Status::kOk) << error;
    EXPECT_EQ(f.params, e.params) << e.arch;
    EXPECT_EQ(f.macs, e.macs_needed) << e.arch;
    EXPECT_EQ(f.macs_all, e.macs_all) << e.arch;
    const double ratio = static_cast<double>(f.arena.scratch_bytes) /
                         static_cast<double>(f.arena.live_lower_bound_bytes);
    std::printf(
        "  %-15s params %10lld macs %12lld arena %10zu scratch %10zu lower bound %10zu "
        "ratio %.4f\n",
        e.arch, static_cast<long long>(f.params), static_cast<long long>(f.macs),
        f.arena.total_bytes, f.arena.scratch_bytes, f.arena.live_lower_bound_bytes, ratio);
    EXPECT_LE(ratio, 1.15) << e.arch << ": planner scratch " << f.arena.scratch_bytes
                           << " vs live lower bound " << f.arena.live_lower_bound_bytes;
    if (std::string(e.arch).rfind("tracking", 0) == 0) {
      tracking_params += f.params;
      tracking_macs += f.macs;
      tracking_all += f.macs_all;
    }
  }
  EXPECT_EQ(tracking_params, 11857534);
  EXPECT_EQ(tracking_macs, 3809687424);
  EXPECT_EQ(tracking_all, 5116055424);
}

TEST(DeeptamGraphs, RejectsBadConfigs) {
  const char* bad[][2] = {{"tracking4", ""}, {"mapping_fb", "100x64"}, {"tracking1", "16x16"}};
  for (const auto& b : bad) {
    NetConfig cfg;
    cfg.arch = b[0];
    if (b[1][0] != '\0') std::sscanf(b[1], "%dx%d", &cfg.width_px, &cfg.height_px);
    DtqWriter w;
    std::string error;
    EXPECT_EQ(build_network(cfg, zero_weights(), &w, &error), Status::kInvalidArgument) << b[0];
    EXPECT_FALSE(error.empty());
  }
  // A weight source error names the variable.
  NetConfig cfg;
  cfg.arch = "tracking1";
  DtqWriter w;
  std::string error;
  const WeightSource missing = [](const std::string& name, const std::vector<int64_t>&,
                                  std::vector<float>*, std::string* why) {
    *why = "missing variable " + name;
    return Status::kInvalidArgument;
  };
  EXPECT_EQ(build_network(cfg, missing, &w, &error), Status::kInvalidArgument);
  EXPECT_NE(error.find("net_F1/flowdepth/conv0y/kernel"), std::string::npos) << error;
}

// ---------------------------------------------------------------------------------------------
// Layer rows

void expect_conv(const ModelView& m, const std::string& name, std::vector<int32_t> strides_pads,
                 std::vector<int32_t> out_dims, bool leaky = true) {
  const int32_t i = find_op(m, name);
  ASSERT_GE(i, 0) << name;
  const OpInfo op = m.op(i);
  const std::vector<int32_t> have(op.attrs, op.attrs + 6);
  EXPECT_EQ(have, strides_pads) << name << " (stride h,w, pad t,b,l,r)";
  EXPECT_EQ(dims_of(m, op.outputs[0]), out_dims) << name;
  EXPECT_EQ(op.attrs[attr::kActivation],
            static_cast<int32_t>(leaky ? Activation::kLeakyRelu : Activation::kNone))
      << name;
  if (leaky) {
    float alpha = 0;
    std::memcpy(&alpha, &op.attrs[attr::kAlphaBits], sizeof alpha);
    EXPECT_EQ(alpha, 0.1f) << name;
  }
}

TEST(DeeptamGraphs, TrackingLevel1Rows) {
  NetConfig cfg;
  cfg.arch = "tracking1";
  Built b;
  ASSERT_NO_FATAL_FAILURE(build(cfg, zero_weights(), &b));
  const ModelView& m = b.model;
  const std::string f = "net_F1/flowdepth/";
  expect_conv(m, f + "conv0y", {1, 1, 1, 1, 0, 0}, {1, 60, 80, 24});
  expect_conv(m, f + "conv1y", {2, 1, 0, 1, 0, 0}, {1, 30, 80, 24});
  expect_conv(m, f + "conv1x", {1, 2, 0, 0, 0, 1}, {1, 30, 40, 32});
  expect_conv(m, f + "conv2y", {2, 1, 0, 1, 0, 0}, {1, 15, 40, 48});
  expect_conv(m, f + "conv3y", {2, 1, 1, 1, 0, 0}, {1, 8, 20, 96});  // odd 15 rows: pads 1,1
  expect_conv(m, f + "conv3x", {1, 2, 0, 0, 0, 1}, {1, 8, 10, 128});
  expect_conv(m, f + "predict_flow3/conv2", {1, 1, 1, 1, 1, 1}, {1, 8, 10, 4}, false);
  expect_conv(m, f + "upsample_flow3to2/upconv", {2, 2, 1, 0, 1, 0}, {1, 16, 20, 4}, false);
  expect_conv(m, f + "refine2/upconv", {2, 2, 1, 0, 1, 0}, {1, 16, 20, 64});
  // The 16 -> 15 row top-left crops before concat2 = [upconv 64, conv2_1 64, flow3to2 4].
  const int32_t c0 = find_op(m, f + "refine2/concat/crop0");
  const int32_t c2 = find_op(m, f + "refine2/concat/crop2");
  ASSERT_GE(c0, 0);
  ASSERT_GE(c2, 0);
  EXPECT_EQ(m.op(c0).type, OpType::kCrop);
  EXPECT_EQ(dims_of(m, m.op(c0).inputs[0]), (std::vector<int32_t>{1, 16, 20, 64}));
  EXPECT_EQ(dims_of(m, m.op(c0).outputs[0]), (std::vector<int32_t>{1, 15, 20, 64}));
  EXPECT_EQ(dims_of(m, m.op(c2).outputs[0]), (std::vector<int32_t>{1, 15, 20, 4}));
  EXPECT_EQ(m.op(c0).attrs[attr::kOffsetY], 0);
  const int32_t cat2 = find_op(m, f + "refine2/concat");
  ASSERT_GE(cat2, 0);
  ASSERT_EQ(m.op(cat2).num_inputs, 3);
  EXPECT_EQ(input_name(m, cat2, 0), f + "refine2/concat/crop0");
  EXPECT_EQ(input_name(m, cat2, 1), f + "conv2_1x");
  EXPECT_EQ(input_name(m, cat2, 2), f + "refine2/concat/crop2");
  EXPECT_EQ(dims_of(m, m.op(cat2).outputs[0]), (std::vector<int32_t>{1, 15, 20, 132}));
  const int32_t cat0 = find_op(m, f + "refine0/concat");
  ASSERT_GE(cat0, 0);
  EXPECT_EQ(input_name(m, cat0, 0), f + "refine0/upconv");
  EXPECT_EQ(input_name(m, cat0, 1), f + "conv0_1x");
  EXPECT_EQ(dims_of(m, m.op(cat0).outputs[0]), (std::vector<int32_t>{1, 60, 80, 56}));
  EXPECT_LT(find_op(m, f + "predict_flow0/conv1"), 0) << "unused head must be pruned";
  // Motion block: VALID, branch a first, channel-major dense, 64 x 24 hypotheses.
  const std::string mm = "net_M1/motion/";
  expect_conv(m, mm + "motion_conv1_ay", {2, 1, 0, 0, 0, 0}, {1, 29, 80, 32});
  expect_conv(m, mm + "motion_conv2_bx", {1, 1, 0, 0, 0, 0}, {1, 27, 37, 16});
  expect_conv(m, mm + "motion_conv5x", {1, 2, 0, 0, 0, 0}, {1, 2, 3, 256});
  const int32_t mc2 = find_op(m, mm + "motion_conv2");
  ASSERT_GE(mc2, 0);
  EXPECT_EQ(input_name(m, mc2, 0), mm + "motion_conv2_ax");
  EXPECT_EQ(input_name(m, mc2, 1), mm + "motion_conv2_bx");
  const int32_t fc = find_op(m, mm + "motion_fc1");
  ASSERT_GE(fc, 0);
  EXPECT_EQ(m.op(fc).attrs[attr::kFlattenOrder], static_cast<int32_t>(FlattenOrder::kChannelMajor));
  EXPECT_EQ(dims_of(m, m.op(fc).inputs[1]), (std::vector<int32_t>{1536, 1, 1, 1536}));
  const int32_t hyp = find_op(m, mm + "hypotheses");
  ASSERT_GE(hyp, 0);
  EXPECT_EQ(m.op(hyp).type, OpType::kReshape);
  EXPECT_EQ(dims_of(m, m.op(hyp).outputs[0]), (std::vector<int32_t>{1, 64, 1, 24}));
  ASSERT_EQ(m.num_outputs(), 1);
  EXPECT_EQ(dims_of(m, m.output(0)), (std::vector<int32_t>{1, 64, 1, 6}));
  EXPECT_STREQ(m.meta("resolution"), "80x60");
  EXPECT_STREQ(m.meta("values_per_hypothesis"), "24");
  EXPECT_STREQ(m.meta("checkpoint_params"), "3327122");
}

TEST(DeeptamGraphs, TrackingLevel3AndMappingRows) {
  {
    NetConfig cfg;
    cfg.arch = "tracking3";
    Built b;
    ASSERT_NO_FATAL_FAILURE(build(cfg, zero_weights(), &b));
    const std::string mm = "net_M3/motion/";
    expect_conv(b.model, mm + "motion_conv1_ay", {4, 1, 0, 0, 0, 0}, {1, 59, 320, 32});
    expect_conv(b.model, mm + "motion_conv3x", {1, 4, 0, 0, 0, 0}, {1, 14, 19, 96});
    expect_conv(b.model, mm + "motion_conv5x", {1, 2, 0, 0, 0, 0}, {1, 2, 4, 256});
    expect_conv(b.model, mm + "motion_conv6", {1, 1, 0, 0, 0, 0}, {1, 64, 1, 32});
    EXPECT_LT(find_op(b.model, "net_F3/flowdepth/refine2/concat/crop0"), 0) << "no crop at 320x240";
  }
  {
    NetConfig cfg;
    cfg.arch = "mapping_fb";
    Built b;
    ASSERT_NO_FATAL_FAILURE(build(cfg, zero_weights(), &b));
    const std::string e = "net_D_fb/depth_encoder/", d = "net_D_fb/decoder/";
    expect_conv(b.model, e + "conv0y", {1, 1, 3, 3, 0, 0}, {1, 240, 320, 48});
    expect_conv(b.model, e + "conv1y", {2, 1, 2, 3, 0, 0}, {1, 120, 320, 64});
    expect_conv(b.model, e + "conv1x", {1, 2, 0, 0, 2, 3}, {1, 120, 160, 64});
    expect_conv(b.model, e + "conv2y", {2, 1, 1, 2, 0, 0}, {1, 60, 160, 128});
    expect_conv(b.model, e + "conv4y", {2, 1, 0, 1, 0, 0}, {1, 15, 40, 512});
    expect_conv(b.model, d + "refine1/conv2", {1, 1, 1, 1, 1, 1}, {1, 240, 320, 1}, false);
    const int32_t cat4 = find_op(b.model, d + "refine4/concat");
    ASSERT_GE(cat4, 0);
    EXPECT_EQ(input_name(b.model, cat4, 0), d + "refine4/upconv");
    EXPECT_EQ(input_name(b.model, cat4, 1), e + "conv3_1x");
    EXPECT_EQ(b.model.op(find_op(b.model, d + "refine3/upconv")).inputs[0],
              b.model.op(cat4).outputs[0]);
    ASSERT_EQ(b.model.num_outputs(), 2);
    EXPECT_EQ(b.model.op(find_op(b.model, "net_D_fb/abs_tanh")).type, OpType::kAbsTanh);
  }
  {
    NetConfig cfg;
    cfg.arch = "mapping_nb";
    Built b;
    ASSERT_NO_FATAL_FAILURE(build(cfg, zero_weights(), &b));
    const ModelView& m = b.model;
    const std::string e = "net_D_iter_D_refine/depth_encoder/";
    const std::string v = "net_D_iter_D_refine/cv_encoder/";
    const std::string d = "net_D_iter_D_refine/decoder/";
    // The odd wiring: cv_encoder/conv0_1 reads depth_encoder/conv0; cv_encoder/conv0 is pruned.
    EXPECT_EQ(input_name(m, find_op(m, v + "conv0_1y"), 0), e + "conv0x");
    EXPECT_LT(find_op(m, v + "conv0y"), 0);
    expect_conv(m, v + "conv1y", {2, 1, 0, 1, 0, 0}, {1, 120, 320, 64});
    const char* sums[][4] = {{"refine3/sum", "refine3/upconv", "conv2_1x", "conv2_1x"},
                             {"refine2/sum", "refine2/upconv", "conv1_1x", "conv1_1x"},
                             {"refine1/sum", "refine1/upconv", "conv0_1x", "conv0_1x"}};
    for (const auto& s : sums) {
      const int32_t i = find_op(m, d + s[0]);
      ASSERT_GE(i, 0) << s[0];
      EXPECT_EQ(m.op(i).type, OpType::kAdd);
      ASSERT_EQ(m.op(i).num_inputs, 3);
      EXPECT_EQ(input_name(m, i, 0), d + s[1]);
      EXPECT_EQ(input_name(m, i, 1), e + s[2]);
      EXPECT_EQ(input_name(m, i, 2), v + s[3]);
    }
    expect_conv(m, d + "refine1/costvolumex", {1, 1, 0, 0, 1, 1}, {1, 240, 320, 32});
    ASSERT_EQ(m.num_inputs(), 2);
    ASSERT_EQ(m.num_outputs(), 2);
    EXPECT_EQ(dims_of(m, m.output(1)), (std::vector<int32_t>{1, 240, 320, 1}));
  }
  {
    NetConfig cfg;
    cfg.arch = "mapping_refine";
    Built b;
    ASSERT_NO_FATAL_FAILURE(build(cfg, zero_weights(), &b));
    const std::string p = "net_D_iter_D_refine/net_D_single_refine/depth_org_reso/";
    expect_conv(b.model, p + "conv0y", {1, 1, 4, 4, 0, 0}, {1, 240, 320, 32});
    expect_conv(b.model, p + "conv1x", {1, 2, 0, 0, 3, 4}, {1, 120, 160, 64});
    expect_conv(b.model, p + "conv2y", {2, 1, 2, 3, 0, 0}, {1, 60, 160, 128});
    expect_conv(b.model, p + "predict_depth0/conv1", {1, 1, 1, 1, 1, 1}, {1, 240, 320, 24});
    EXPECT_EQ(dims_of(b.model, b.model.input(0)), (std::vector<int32_t>{1, 240, 320, 36}));
  }
}

TEST(DeeptamGraphs, IncludeUnusedAddsTheDeadHeads) {
  NetConfig cfg;
  cfg.arch = "mapping_nb";
  cfg.include_unused = true;
  Built b;
  ASSERT_NO_FATAL_FAILURE(build(cfg, zero_weights(), &b));
  EXPECT_EQ(model_stats(b.model).params, 2709824);
  const int32_t i = find_op(b.model, "net_D_iter_D_refine/cv_encoder/conv0y");
  ASSERT_GE(i, 0);
  EXPECT_STREQ(b.model.tensor(b.model.op(i).inputs[0]).name, "cost_volume");
  EXPECT_EQ(b.model.num_inputs(), 3);
  EXPECT_EQ(b.model.num_outputs(), 3);
}

// ---------------------------------------------------------------------------------------------
// Weight layout conversions, through the float engine, against TF-layout formulas

TEST(DeeptamGraphs, ConvAndTconvLayoutsMatchTfFormulas) {
  const int h = 5, w = 6, cin = 3, cout = 4, kh = 3, kw = 2, sh = 2, sw = 1;
  const int oh = 3, ow = 6, pt = 1, pl = 0;  // TF SAME: rows total 2 -> 1,1; cols total 1 -> 0,1
  const std::vector<float> x = random_vector(size_t{h} * w * cin, 1);
  const std::vector<float> kc = random_vector(size_t{kh} * kw * cin * cout, 2);  // [kh,kw,Cin,Cout]
  const std::vector<float> kt = random_vector(size_t{16} * cout * cin, 3);       // [4,4,Cout,Cin]
  const std::vector<float> bias = random_vector(cout, 4);
  DtqWriter wr;
  const int32_t xi = wr.add_activation("x", DType::kF32, {1, h, w, cin});
  const int32_t yc = wr.add_activation("conv", DType::kF32, {1, oh, ow, cout});
  const int32_t yt = wr.add_activation("tconv", DType::kF32, {1, 2 * h, 2 * w, cout});
  wr.add_op(OpType::kConv2d, "conv",
            {xi,
             wr.add_constant_f32("ck", {cout, kh, kw, cin},
                                 graph_layout::conv_tf_to_ohwi(kc, kh, kw, cin, cout)),
             wr.add_constant_f32("cb", {cout}, bias)},
            {yc}, {sh, sw, 1, 1, 0, 1, 0, 0});
  wr.add_op(OpType::kTConv2d, "tconv",
            {xi,
             wr.add_constant_f32("tk", {cout, 4, 4, cin},
                                 graph_layout::tconv_tf_to_ohwi(kt, 4, 4, cin, cout)),
             wr.add_constant_f32("tb", {cout}, bias)},
            {yt}, {2, 2, 1, 0, 1, 0, 0, 0});
  wr.set_inputs({xi});
  wr.set_outputs({yc, yt});
  ModelBlob blob;
  std::string error;
  ASSERT_EQ(blob.assign(wr, &error), Status::kOk) << error;
  ModelView m;
  ASSERT_EQ(ModelView::parse(blob.data(), blob.size(), &m), Status::kOk);
  Runner r;
  std::vector<std::vector<float>> out;
  ASSERT_NO_FATAL_FAILURE(r.run(m, {x}, &out));
  const auto X = [&](int i, int j, int c) { return static_cast<double>(x[(i * w + j) * cin + c]); };
  std::vector<double> want_c(size_t{oh} * ow * cout), want_t(size_t{4} * h * w * cout);
  for (int i = 0; i < oh; ++i)
    for (int j = 0; j < ow; ++j)
      for (int o = 0; o < cout; ++o) {
        double acc = bias[static_cast<size_t>(o)];
        for (int u = 0; u < kh; ++u)
          for (int v = 0; v < kw; ++v)
            for (int c = 0; c < cin; ++c) {
              const int yy = i * sh + u - pt, xx = j * sw + v - pl;
              if (yy < 0 || yy >= h || xx < 0 || xx >= w) continue;
              acc += kc[static_cast<size_t>(((u * kw + v) * cin + c) * cout + o)] * X(yy, xx, c);
            }
        want_c[static_cast<size_t>((i * ow + j) * cout + o)] = acc;
      }
  for (size_t k = 0; k < want_t.size(); ++k) want_t[k] = bias[k % cout];
  // TF conv2d_transpose scatter (docs/design.md §3.3): y[o, 2i+u-1, 2j+v-1] += W[u,v,o,c] x.
  for (int i = 0; i < h; ++i)
    for (int j = 0; j < w; ++j)
      for (int u = 0; u < 4; ++u)
        for (int v = 0; v < 4; ++v) {
          const int yy = 2 * i + u - 1, xx = 2 * j + v - 1;
          if (yy < 0 || yy >= 2 * h || xx < 0 || xx >= 2 * w) continue;
          for (int o = 0; o < cout; ++o)
            for (int c = 0; c < cin; ++c) {
              want_t[static_cast<size_t>((yy * 2 * w + xx) * cout + o)] +=
                  kt[static_cast<size_t>(((u * 4 + v) * cout + o) * cin + c)] * X(i, j, c);
            }
        }
  EXPECT_LT(rel_error(out[0], want_c), 1e-6);
  EXPECT_LT(rel_error(out[1], want_t), 1e-6);
}

TEST(DeeptamGraphs, DenseChannelMajorAndHypothesisPermutationAreExact) {
  const int h = 2, w = 3, c = 4, nin = h * w * c, v = 3, nout = 64 * v;
  const std::vector<float> x = random_vector(size_t{nin}, 5);
  const std::vector<float> k = random_vector(size_t{nin} * nout, 6);  // TF [Nin, Nout]
  const std::vector<float> bias = random_vector(nout, 7);
  DtqWriter wr;
  const int32_t xi = wr.add_activation("x", DType::kF32, {1, h, w, c});
  const int32_t f = wr.add_activation("f", DType::kF32, {1, 1, 1, nout});
  const int32_t y = wr.add_activation("y", DType::kF32, {1, 64, 1, v});
  wr.add_op(
      OpType::kFullyConnected, "fc",
      {xi,
       wr.add_constant_f32("k", {nout, 1, 1, nin}, graph_layout::dense_tf_to_fc(k, nin, nout, 64)),
       wr.add_constant_f32("b", {nout}, graph_layout::permute_hypothesis_bias(bias, 64))},
      {f}, {static_cast<int32_t>(FlattenOrder::kChannelMajor), 0, 0});
  wr.add_op(OpType::kReshape, "hyp", {f}, {y});
  wr.set_inputs({xi});
  wr.set_outputs({y});
  ModelBlob blob;
  std::string error;
  ASSERT_EQ(blob.assign(wr, &error), Status::kOk) << error;
  ModelView m;
  ASSERT_EQ(ModelView::parse(blob.data(), blob.size(), &m), Status::kOk);
  Runner r;
  std::vector<std::vector<float>> out;
  ASSERT_NO_FATAL_FAILURE(r.run(m, {x}, &out));
  // TF: flat[c*H*W + h*W + w] = x[c,h,w]; f = flat W + b; hypothesis j value i = f[i*64 + j].
  std::vector<double> fo(static_cast<size_t>(nout));
  for (int o = 0; o < nout; ++o) {
    double acc = bias[static_cast<size_t>(o)];
    for (int cc = 0; cc < c; ++cc)
      for (int yy = 0; yy < h; ++yy)
        for (int xx = 0; xx < w; ++xx) {
          acc += static_cast<double>(x[static_cast<size_t>((yy * w + xx) * c + cc)]) *
                 k[static_cast<size_t>((cc * h * w + yy * w + xx) * nout + o)];
        }
    fo[static_cast<size_t>(o)] = acc;
  }
  std::vector<double> want(static_cast<size_t>(nout));
  for (int j = 0; j < 64; ++j)
    for (int i = 0; i < v; ++i)
      want[static_cast<size_t>(j * v + i)] = fo[static_cast<size_t>(i * 64 + j)];
  EXPECT_LT(rel_error(out[0], want), 1e-6);
}

// ---------------------------------------------------------------------------------------------
// End to end through the float engine (small configuration, random weights)

TEST(DeeptamGraphs, TrackingLevel1QuarterWidthRunsInFloat) {
  NetConfig cfg;
  cfg.arch = "tracking1";
  cfg.width = 0.25;
  cfg.tracking_flow3_output = true;
  Built b;
  ASSERT_NO_FATAL_FAILURE(build(cfg, random_weights(3), &b));
  std::vector<float> flow = random_vector(size_t{60} * 80 * 14, 11, -0.5f, 0.5f);
  std::vector<float> dep(size_t{60} * 80 * 2);
  for (size_t p = 0; p < size_t{60} * 80; ++p) {
    dep[2 * p] = flow[14 * p + 9] = 0.5f + 0.5f * std::fabs(flow[14 * p + 9]);
    dep[2 * p + 1] = flow[14 * p + 10] = 0.4f + 0.5f * std::fabs(flow[14 * p + 10]);
  }
  Runner r;
  std::vector<std::vector<float>> out;
  ASSERT_NO_FATAL_FAILURE(r.run(b.model, {flow, dep}, &out));
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].size(), 64u * 6u);
  EXPECT_EQ(out[1].size(), 8u * 10u * 4u);
  double energy = 0;
  for (float v : out[0]) {
    ASSERT_TRUE(std::isfinite(v));
    energy += static_cast<double>(v) * v;
  }
  EXPECT_GT(energy, 0.0);
}

// ---------------------------------------------------------------------------------------------
// Golden fixtures of the PyTorch twins (tests/golden/fixtures, train/make_golden.py)

struct Npy {
  std::vector<int64_t> shape;
  std::vector<float> data;
};

// The fixture's float arrays (weights under their TF names, inputs/, outputs/), read with the
// project's .npz reader; the weights go to the graph builder through npz_weight_source.
struct Fixture {
  NpzFile npz;
  std::map<std::string, Npy> arrays;
  const Npy& operator[](const std::string& name) const { return arrays.at(name); }
  WeightSource weights() const {
    return npz_weight_source(&npz, std::make_shared<std::set<std::string>>());
  }
};

bool read_fixture(const std::string& path, Fixture* f, std::string* why) {
  if (read_npz(path, &f->npz, why) != Status::kOk) return false;
  for (const std::string& name : f->npz.names) {
    Npy a;
    if (f->npz.find(name)->dtype != NpyDType::kFloat32) continue;  // meta/config_json (uint8)
    if (f->npz.get_float(name, &a.data, &a.shape, why) != Status::kOk) return false;
    f->arrays[name] = std::move(a);
  }
  return true;
}

// NCHW [1,C,H,W] arrays -> one NHWC buffer with their channels concatenated in order.
std::vector<float> nhwc_concat(const std::vector<const Npy*>& parts) {
  std::vector<const std::vector<float>*> data;
  std::vector<std::vector<int64_t>> dims;
  for (const Npy* p : parts) {
    data.push_back(&p->data);
    dims.push_back(p->shape);
  }
  return test::original_golden::nhwc_concat(data, dims);
}

// NCHW reference [1,C,H,W] (channels [c_begin, c_end)) -> NHWC doubles, times `scale`.
std::vector<double> nhwc_ref(const Npy& a, int64_t c_begin, int64_t c_end, double scale) {
  const int64_t h = a.shape[2], w = a.shape[3], c = c_end - c_begin;
  std::vector<double> out(static_cast<size_t>(h * w * c));
  for (int64_t k = 0; k < c; ++k)
    for (int64_t y = 0; y < h; ++y)
      for (int64_t x = 0; x < w; ++x) {
        out[static_cast<size_t>((y * w + x) * c + k)] =
            scale * a.data[static_cast<size_t>(((c_begin + k) * h + y) * w + x)];
      }
  return out;
}

using test::original_golden::nhwc_channels;

std::string fixture(const char* name) {
  return std::string(DEEPTAM_SOURCE_DIR) + "/tests/golden/fixtures/" + name;
}

constexpr double kGoldenTol = 1e-4;

TEST(DeeptamGraphsGolden, TrackingLevel1) {
  Fixture z;
  std::string why;
  if (!read_fixture(fixture("tracking_level1.npz"), &z, &why)) GTEST_SKIP() << why;
  NetConfig cfg;
  cfg.arch = "tracking1";
  cfg.width = 0.125;
  cfg.include_unused = true;
  cfg.tracking_flow3_output = true;
  Built b;
  ASSERT_NO_FATAL_FAILURE(build(cfg, z.weights(), &b));
  Runner r;
  std::vector<std::vector<float>> out;
  ASSERT_NO_FATAL_FAILURE(r.run(
      b.model, {nhwc_concat({&z["inputs/flow_input"]}), nhwc_concat({&z["inputs/depth_input"]})},
      &out));
  ASSERT_EQ(out.size(), 3u);
  // predict_motion_samples [1,6,64] = 0.1 * motion_predict; ours [1,64,1,6], row j.
  const Npy& s = z["outputs/predict_motion_samples"];
  std::vector<double> want(64 * 6);
  for (int j = 0; j < 64; ++j)
    for (int k = 0; k < 6; ++k)
      want[static_cast<size_t>(j * 6 + k)] = 10.0 * s.data[static_cast<size_t>(k * 64 + j)];
  ASSERT_EQ(out[0].size(), want.size());
  EXPECT_LT(rel_error(out[0], want), kGoldenTol) << "motion hypotheses";
  const char* flows[][2] = {{"outputs/predict_flow3_near", "outputs/predict_flow3_far"},
                            {"outputs/predict_flow0_near", "outputs/predict_flow0_far"}};
  for (int i = 0; i < 2; ++i) {
    const std::vector<float>& o = out[static_cast<size_t>(1 + i)];
    EXPECT_LT(rel_error(nhwc_channels(o, 4, 0, 2), nhwc_ref(z[flows[i][0]], 0, 2, 100.0)),
              kGoldenTol)
        << flows[i][0];
    EXPECT_LT(rel_error(nhwc_channels(o, 4, 2, 4), nhwc_ref(z[flows[i][1]], 0, 2, 100.0)),
              kGoldenTol)
        << flows[i][1];
  }
}

TEST(DeeptamGraphsGolden, MappingFixedBand) {
  Fixture z;
  std::string why;
  if (!read_fixture(fixture("mapping_fb.npz"), &z, &why)) GTEST_SKIP() << why;
  NetConfig cfg;
  cfg.arch = "mapping_fb";
  cfg.width = 0.0625;
  cfg.labels = 8;
  cfg.width_px = 64;
  cfg.height_px = 48;
  Built b;
  ASSERT_NO_FATAL_FAILURE(build(cfg, z.weights(), &b));
  Runner r;
  std::vector<std::vector<float>> out;
  ASSERT_NO_FATAL_FAILURE(
      r.run(b.model, {nhwc_concat({&z["inputs/image"], &z["inputs/cv"]})}, &out));
  const std::vector<double> raw = nhwc_ref(z["outputs/predict_depth0_raw"], 0, 1, 1.0);
  EXPECT_LT(rel_error(out[0], raw), kGoldenTol) << "r";
  std::vector<double> s(raw.size());
  for (size_t i = 0; i < s.size(); ++i) s[i] = std::fabs(std::tanh(raw[i]));
  EXPECT_LT(rel_error(out[1], s), kGoldenTol) << "|tanh r|";
}

TEST(DeeptamGraphsGolden, MappingNarrowBand) {
  Fixture z;
  std::string why;
  if (!read_fixture(fixture("mapping_nb.npz"), &z, &why)) GTEST_SKIP() << why;
  NetConfig cfg;
  cfg.arch = "mapping_nb";
  cfg.width = 0.125;
  cfg.labels = 8;
  cfg.width_px = 64;
  cfg.height_px = 48;
  cfg.include_unused = true;
  Built b;
  ASSERT_NO_FATAL_FAILURE(build(cfg, z.weights(), &b));
  const Npy& labels = z["inputs/depth_labels"];  // D_prev * lambda_l, lambda_0 = 0.8
  std::vector<float> d_prev = nhwc_channels(nhwc_concat({&labels}), 8, 0, 1);
  for (float& v : d_prev) v /= 0.8f;
  Runner r;
  std::vector<std::vector<float>> out;
  ASSERT_NO_FATAL_FAILURE(r.run(
      b.model,
      {nhwc_concat({&z["inputs/image"], &z["inputs/cv"]}), d_prev, nhwc_concat({&z["inputs/cv"]})},
      &out));
  EXPECT_LT(rel_error(out[0], nhwc_ref(z["outputs/cost"], 0, 8, 1.0)), kGoldenTol) << "cost";
  EXPECT_LT(rel_error(out[1], nhwc_ref(z["outputs/predict_depth"], 0, 1, 1.0)), kGoldenTol)
      << "D_nb1";
}

TEST(DeeptamGraphsGolden, MappingRefinement) {
  Fixture z;
  std::string why;
  if (!read_fixture(fixture("mapping_refine.npz"), &z, &why)) GTEST_SKIP() << why;
  NetConfig cfg;
  cfg.arch = "mapping_refine";
  cfg.width = 0.0625;
  cfg.labels = 8;
  cfg.width_px = 64;
  cfg.height_px = 48;
  Built b;
  ASSERT_NO_FATAL_FAILURE(build(cfg, z.weights(), &b));
  Runner r;
  std::vector<std::vector<float>> out;
  ASSERT_NO_FATAL_FAILURE(r.run(
      b.model, {nhwc_concat({&z["inputs/image"], &z["inputs/depth"], &z["inputs/cv"]})}, &out));
  EXPECT_LT(rel_error(out[0], nhwc_ref(z["outputs/predict_depth"], 0, 1, 1.0)), kGoldenTol);
}

}  // namespace
}  // namespace quant
}  // namespace deeptam
