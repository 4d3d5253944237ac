// Quantization toolkit (quant/calibrate.h, quant/quantize.h, quant/report.h) on reduced DeepTAM
// graphs with seeded random weights and structured random inputs: the int8 model parses and
// runs, concats are zero-copy, multi-input calibration uses every input, the output SQNR stays
// above a bound (and the bound catches a doubled layer scale), re-quantization is bit-identical,
// and the offline tables match the independent oracle in tests/support/quant_helpers.cc.
#include "quant/quantize.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "deeptam/model.h"
#include "quant/calibrate.h"
#include "quant/deeptam_graphs.h"
#include "quant/report.h"
#include "support/quant_helpers.h"

namespace deeptam {
namespace quant {
namespace {

// Bounds on the SQNR (dB) of every graph output, int8 vs float32, on held-out samples. Measured
// values are printed by the tests (tracking ~22 dB, fixed band ~21 dB at these sizes: random
// weights, about 40 layers deep).
// The bounds sit ~6 dB below the measured values and well above what a doubled layer scale gives
// (5-11 dB, AccuracyCheckDetectsADoubledLayerScale).
constexpr double kTrackingOutputSqnrDb = 16.0;
constexpr double kFixedBandOutputSqnrDb = 15.0;

Graph build_float(const NetConfig& cfg) {
  DtqWriter w;
  std::string error;
  EXPECT_EQ(build_network(cfg, random_weights(7), &w, &error), Status::kOk) << error;
  std::vector<uint8_t> bytes;
  EXPECT_EQ(w.serialize(&bytes, &error), Status::kOk) << error;
  Graph g;
  EXPECT_EQ(graph_from_bytes(bytes, &g, &error), Status::kOk) << error;
  return g;
}

NetConfig tracking_config() {
  NetConfig c;
  c.arch = "tracking1";
  c.width = 0.25;
  return c;
}

NetConfig fb_config() {
  NetConfig c;
  c.arch = "mapping_fb";
  c.width = 0.25;
  c.labels = 8;
  c.width_px = 64;
  c.height_px = 48;
  return c;
}

// Smooth random fields per channel with a channel-dependent amplitude and offset, so that inputs
// mix ranges as the real ones do (RGB in [-0.5, 0.5], inverse depth up to 2.5, small flow, costs).
std::vector<float> structured(const GraphTensor& t, std::mt19937* rng, double gain) {
  const int32_t h = t.dims[1], w = t.dims[2], c = t.dims[3];
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<float> v(static_cast<size_t>(t.elements()));
  for (int32_t k = 0; k < c; ++k) {
    double amp = 0.5, off = 0.0;
    if (t.name == "depth_input" || (t.name == "flow_input" && (k == 9 || k == 10))) {
      amp = 1.2, off = 1.3;  // inverse depth in [0.1, 2.5]
    } else if (t.name == "flow_input" && k >= 11) {
      amp = 0.05;  // flow
    } else if (t.name == "fb_input" && k >= 3) {
      amp = 0.05, off = 0.05;  // costs
    }
    amp *= gain;
    off *= gain;
    const double fx = 0.05 + 0.3 * u(*rng), fy = 0.05 + 0.3 * u(*rng), ph = 6.28 * u(*rng);
    for (int32_t y = 0; y < h; ++y) {
      for (int32_t x = 0; x < w; ++x) {
        const double s =
            std::sin(fx * x + ph) * std::cos(fy * y - ph) * 0.8 + 0.2 * (2 * u(*rng) - 1);
        v[static_cast<size_t>((y * w + x) * c + k)] = static_cast<float>(off + amp * s);
      }
    }
  }
  return v;
}

std::vector<CalibSample> samples(const Graph& g, int n, uint32_t seed,
                                 const std::string& scaled_input = "", double gain = 1.0) {
  std::mt19937 rng(seed);
  std::vector<CalibSample> out(static_cast<size_t>(n));
  for (CalibSample& s : out) {
    for (int32_t id : g.inputs) {
      const GraphTensor& t = g.tensors[static_cast<size_t>(id)];
      s.inputs[t.name] = structured(t, &rng, t.name == scaled_input ? gain : 1.0);
    }
  }
  return out;
}

QuantizedModel quantize(const Graph& g, const std::vector<CalibSample>& calib,
                        QuantizeOptions opts = {}) {
  Calibration cal;
  std::string error;
  EXPECT_EQ(calibrate(g, calib, opts.range, &cal, &error), Status::kOk) << error;
  QuantizedModel q;
  EXPECT_EQ(quantize_model(g, cal, opts, &q, &error), Status::kOk) << error;
  return q;
}

std::vector<uint8_t> bytes_of(const Graph& g) {
  std::vector<uint8_t> b;
  std::string error;
  EXPECT_EQ(graph_serialize(g, &b, &error), Status::kOk) << error;
  return b;
}

QuantReport evaluate(const Graph& g, const QuantizedModel& q, const std::vector<CalibSample>& s) {
  QuantReport r;
  std::string error;
  EXPECT_EQ(evaluate_quantization(g, q, s, &r, &error), Status::kOk) << error;
  return r;
}

// The accuracy check of this suite: every graph output above the bound.
bool accuracy_ok(const QuantReport& r, double bound_db) {
  return r.min_output_sqnr_db() >= bound_db;
}

// Every s8 concat: inputs carry the output's params, and the engine elides it.
void expect_zero_copy_concats(const Graph& qg, int expected_concats) {
  GraphRunner runner;
  std::string error;
  ASSERT_EQ(runner.load(qg, &error), Status::kOk) << error;
  const ModelView& m = runner.model();
  int concats = 0;
  for (int32_t i = 0; i < m.num_ops(); ++i) {
    const OpInfo op = m.op(i);
    if (op.type != OpType::kConcat) continue;
    ++concats;
    const TensorInfo y = m.tensor(op.outputs[0]);
    ASSERT_EQ(y.dtype, DType::kS8) << op.name;
    for (int32_t k = 0; k < op.num_inputs; ++k) {
      const TensorInfo x = m.tensor(op.inputs[k]);
      ASSERT_EQ(x.quant.count, 1);
      EXPECT_EQ(x.quant.scale[0], y.quant.scale[0]) << op.name << " input " << k;
      EXPECT_EQ(x.quant.zero_point[0], y.quant.zero_point[0]) << op.name << " input " << k;
    }
    EXPECT_STREQ(runner.engine().kernel_name(i), "(elided)") << op.name;
  }
  EXPECT_EQ(concats, expected_concats);
}

TEST(Quantize, TrackingRunsWithZeroCopyConcatsAndAccurateOutput) {
  const Graph g = build_float(tracking_config());
  const QuantizedModel q = quantize(g, samples(g, 4, 1));
  // Graph edges: f32 in, f32 out, with the same names as the float model.
  ASSERT_EQ(q.graph.inputs.size(), g.inputs.size());
  for (size_t i = 0; i < g.inputs.size(); ++i) {
    EXPECT_EQ(q.graph.tensors[static_cast<size_t>(q.graph.inputs[i])].name,
              g.tensors[static_cast<size_t>(g.inputs[i])].name);
  }
  EXPECT_EQ(q.graph.tensors[static_cast<size_t>(q.graph.outputs[0])].name,
            "net_M1/motion/motion_predict");
  expect_zero_copy_concats(q.graph, 4);
  // Quantize/dequantize only at the edges.
  int converts = 0;
  for (const GraphOp& op : q.graph.ops) {
    converts += op.type == OpType::kQuantize || op.type == OpType::kDequantize;
  }
  EXPECT_EQ(converts, 3);  // two inputs, one output
  EXPECT_TRUE(q.inputs[0].per_channel);
  EXPECT_EQ(q.inputs[0].scale.size(), 14u);
  const QuantReport r = evaluate(g, q, samples(g, 2, 99));
  std::printf("%s", report_text(r).c_str());
  EXPECT_TRUE(accuracy_ok(r, kTrackingOutputSqnrDb)) << r.min_output_sqnr_db();
}

TEST(Quantize, MultiInputCalibrationUsesEveryInput) {
  const Graph g = build_float(tracking_config());
  const QuantizedModel a = quantize(g, samples(g, 2, 5));
  const QuantizedModel b = quantize(g, samples(g, 2, 5, "depth_input", 3.0));
  ASSERT_EQ(a.inputs.size(), 2u);
  EXPECT_EQ(a.inputs[0].name, "flow_input");
  EXPECT_EQ(a.inputs[1].name, "depth_input");
  // Perturbing depth_input changes its quantization (and the first layer it feeds), not
  // flow_input's.
  EXPECT_NE(a.inputs[1].scale, b.inputs[1].scale);
  EXPECT_EQ(a.inputs[0].scale, b.inputs[0].scale);
  EXPECT_EQ(a.inputs[0].zero_point, b.inputs[0].zero_point);
  const auto first = [](const QuantizedModel& q, const std::string& layer) {
    const int32_t op = q.graph.find_op(layer);
    const GraphTensor& x =
        q.graph.tensors[static_cast<size_t>(q.graph.ops[static_cast<size_t>(op)].inputs[0])];
    return x.quant.scale;
  };
  EXPECT_NE(first(a, "net_M1/motion/motion_conv1_by"), first(b, "net_M1/motion/motion_conv1_by"));
  EXPECT_EQ(first(a, "net_F1/flowdepth/conv0y"), first(b, "net_F1/flowdepth/conv0y"));
  // Samples are keyed by name: a missing input or a stray name is an error, never ignored.
  std::vector<CalibSample> s = samples(g, 1, 5);
  std::string error;
  Calibration cal;
  s[0].inputs.erase("depth_input");
  EXPECT_EQ(calibrate(g, s, {}, &cal, &error), Status::kInvalidArgument);
  EXPECT_NE(error.find("depth_input"), std::string::npos) << error;
  s = samples(g, 1, 5);
  s[0].inputs["depth"] = {1.0f};
  EXPECT_EQ(calibrate(g, s, {}, &cal, &error), Status::kInvalidArgument);
  EXPECT_NE(error.find("'depth'"), std::string::npos) << error;
}

TEST(Quantize, RequantizationIsBitIdentical) {
  const Graph g = build_float(tracking_config());
  for (RangeMethod m : {RangeMethod::kMinMax, RangeMethod::kMse}) {
    QuantizeOptions o;
    o.range.method = m;
    const std::vector<uint8_t> a = bytes_of(quantize(g, samples(g, 2, 3), o).graph);
    const std::vector<uint8_t> b = bytes_of(quantize(g, samples(g, 2, 3), o).graph);
    EXPECT_EQ(a, b) << range_method_name(m);
  }
}

TEST(Quantize, AccuracyCheckDetectsADoubledLayerScale) {
  const Graph g = build_float(tracking_config());
  const std::vector<CalibSample> calib = samples(g, 3, 11), held = samples(g, 2, 12);
  const QuantReport good = evaluate(g, quantize(g, calib), held);
  EXPECT_TRUE(accuracy_ok(good, kTrackingOutputSqnrDb)) << good.min_output_sqnr_db();
  for (const char* layer : {"net_F1/flowdepth/conv1_1x", "net_M1/motion/motion_conv3x"}) {
    QuantizeOptions o;
    o.fault_output_scale[layer] = 2.0;
    const QuantReport bad = evaluate(g, quantize(g, calib, o), held);
    std::printf("%s scale x2: output SQNR %.2f dB (bound %.1f, unfaulted %.2f), layer %.2f dB\n",
                layer, bad.min_output_sqnr_db(), kTrackingOutputSqnrDb, good.min_output_sqnr_db(),
                bad.find(layer)->sqnr_db);
    EXPECT_FALSE(accuracy_ok(bad, kTrackingOutputSqnrDb)) << layer;
  }
}

TEST(Quantize, FixedBandWithMixedPrecisionAndEstimators) {
  const Graph g = build_float(fb_config());
  const std::vector<CalibSample> calib = samples(g, 3, 21), held = samples(g, 2, 22);
  const QuantizedModel q = quantize(g, calib);
  expect_zero_copy_concats(q.graph, 1);
  const QuantReport r = evaluate(g, q, held);
  EXPECT_TRUE(accuracy_ok(r, kFixedBandOutputSqnrDb)) << r.min_output_sqnr_db();
  std::printf("%s", report_text(r).c_str());
  // abs_tanh runs in int8 through its LUT.
  const LayerQuantInfo* at = q.find("net_D_fb/abs_tanh");
  ASSERT_NE(at, nullptr);
  EXPECT_TRUE(at->int8_output);
  // Mixed precision: a layer kept float32 gets a dequantize before and a quantize after.
  QuantizeOptions keep;
  keep.keep_float = {"net_D_fb/depth_encoder/conv1y"};
  const QuantizedModel mixed = quantize(g, calib, keep);
  const int32_t op = mixed.graph.find_op("net_D_fb/depth_encoder/conv1y");
  ASSERT_GE(op, 0);
  const GraphOp& kept = mixed.graph.ops[static_cast<size_t>(op)];
  EXPECT_EQ(mixed.graph.tensors[static_cast<size_t>(kept.inputs[0])].dtype, DType::kF32);
  EXPECT_EQ(mixed.graph.tensors[static_cast<size_t>(kept.outputs[0])].dtype, DType::kF32);
  EXPECT_EQ(mixed.graph.ops[static_cast<size_t>(op) - 1].type, OpType::kDequantize);
  EXPECT_EQ(mixed.graph.ops[static_cast<size_t>(op) + 1].type, OpType::kQuantize);
  EXPECT_TRUE(mixed.find("net_D_fb/depth_encoder/conv1y")->kept_float);
  const QuantReport rm = evaluate(g, mixed, held);
  EXPECT_TRUE(accuracy_ok(rm, kFixedBandOutputSqnrDb)) << rm.min_output_sqnr_db();
  EXPECT_GE(rm.find("net_D_fb/depth_encoder/conv1y")->sqnr_db, 20.0);
  QuantizeOptions unknown;
  unknown.keep_float = {"no/such/layer"};
  QuantizedModel tmp;
  std::string error;
  Calibration cal;
  ASSERT_EQ(calibrate(g, calib, {}, &cal, &error), Status::kOk) << error;
  EXPECT_EQ(quantize_model(g, cal, unknown, &tmp, &error), Status::kInvalidArgument);
  // Histogram estimators from one calibration: each yields a working model.
  RangeOptions ro;
  ro.method = RangeMethod::kMse;
  ASSERT_EQ(calibrate(g, calib, ro, &cal, &error), Status::kOk) << error;
  for (RangeMethod m : {RangeMethod::kMinMax, RangeMethod::kPercentile, RangeMethod::kMse}) {
    QuantizeOptions o;
    o.range.method = m;
    QuantizedModel qm;
    ASSERT_EQ(quantize_model(g, cal, o, &qm, &error), Status::kOk) << error;
    const QuantReport rr = evaluate(g, qm, held);
    std::printf("fixed band, %s: min output SQNR %.2f dB\n", range_method_name(m),
                rr.min_output_sqnr_db());
    EXPECT_TRUE(accuracy_ok(rr, kFixedBandOutputSqnrDb)) << range_method_name(m);
  }
}

TEST(Quantize, NarrowBandAddsAndFloatSoftArgmin) {
  NetConfig c;
  c.arch = "mapping_nb";
  c.width = 0.25;
  c.labels = 8;
  c.width_px = 32;
  c.height_px = 32;
  const Graph g = build_float(c);
  QuantizeOptions o;
  o.input_quant = InputQuant::kPerTensor;
  const QuantizedModel q = quantize(g, samples(g, 2, 31), o);
  int adds = 0;
  for (const GraphOp& op : q.graph.ops) {
    if (op.type != OpType::kAdd) continue;
    ++adds;
    ASSERT_EQ(op.inputs.size(), 4u);  // three summands and the rescale table
    EXPECT_EQ(q.graph.tensors[static_cast<size_t>(op.inputs[3])].dims,
              (std::vector<int32_t>{4, 2}));
  }
  EXPECT_EQ(adds, 3);
  EXPECT_FALSE(q.inputs[0].per_channel);
  // soft_argmin stays float32 (the reader does not accept its exp-table input yet).
  const LayerQuantInfo* sa = q.find("net_D_iter_D_refine/soft_argmin");
  ASSERT_NE(sa, nullptr);
  EXPECT_TRUE(sa->kept_float);
  const QuantReport r = evaluate(g, q, samples(g, 1, 32));
  std::printf("narrow band: min output SQNR %.2f dB\n", r.min_output_sqnr_db());
  EXPECT_TRUE(accuracy_ok(r, kFixedBandOutputSqnrDb)) << r.min_output_sqnr_db();
}

TEST(Quantize, RangeEstimators) {
  // Laplace-distributed values (heavy tails) plus a few far outliers.
  std::mt19937 rng(3);
  std::exponential_distribution<double> e(1.0);
  std::vector<double> v;
  for (int i = 0; i < 100000; ++i) v.push_back((i % 2 ? 1.0 : -1.0) * e(rng));
  for (int i = 0; i < 3; ++i) v.push_back(60.0);
  TensorStats s;
  s.min = *std::min_element(v.begin(), v.end());
  s.max = *std::max_element(v.begin(), v.end());
  s.hist.assign(2048, 0);
  for (double x : v) {
    const int64_t b =
        std::min<int64_t>(2047, static_cast<int64_t>((x - s.min) / (s.max - s.min) * 2048));
    ++s.hist[static_cast<size_t>(b)];
  }
  s.count = static_cast<int64_t>(v.size());
  double lo = 0, hi = 0;
  estimate_range(s, {RangeMethod::kMinMax, 99.99, 2048}, &lo, &hi);
  EXPECT_EQ(lo, s.min);
  EXPECT_EQ(hi, 60.0);
  const double mse_minmax = histogram_quant_mse(s, lo, hi);
  estimate_range(s, {RangeMethod::kPercentile, 99.9, 2048}, &lo, &hi);
  EXPECT_GT(hi, 5.0);  // Laplace(1): the 99.9th percentile is ln(500) = 6.2
  EXPECT_LT(hi, 7.5);
  EXPECT_LT(lo, -5.0);
  const double mse_pct = histogram_quant_mse(s, lo, hi);
  estimate_range(s, {RangeMethod::kMse, 99.99, 2048}, &lo, &hi);
  const double mse_opt = histogram_quant_mse(s, lo, hi);
  std::printf("quantization MSE: minmax %.3g, percentile %.3g, mse %.3g (range [%.2f, %.2f])\n",
              mse_minmax, mse_pct, mse_opt, lo, hi);
  EXPECT_LT(hi, 60.0);
  EXPECT_LT(mse_opt, mse_minmax);
  EXPECT_LE(mse_opt, mse_pct);
}

TEST(Quantize, OfflineTablesMatchTheOracle) {
  for (double s_in : {0.01, 0.05, 0.2}) {
    EXPECT_EQ(softmax_exp_table(s_in), test::softmax_exp_table(s_in));
    for (int32_t zp_in : {-128, -3, 40}) {
      EXPECT_EQ(abs_tanh_lut(s_in, zp_in, 1.0 / 255, -128),
                test::abs_tanh_table(s_in, zp_in, 1.0 / 255, -128));
    }
  }
  std::vector<int32_t> t;
  ASSERT_EQ(add_rescale_table({0.02, 0.05, 0.01}, 0.07, &t), Status::kOk);
  ASSERT_EQ(t.size(), 8u);
  const double expect[4] = {0.02 / 0.1, 0.05 / 0.1, 0.01 / 0.1, 0.1 / (1048576.0 * 0.07)};
  for (int i = 0; i < 4; ++i) {
    int32_t m = 0, sh = 0;
    ASSERT_TRUE(test::quantize_multiplier(expect[i], &m, &sh));
    EXPECT_EQ(t[static_cast<size_t>(2 * i)], m);
    EXPECT_EQ(t[static_cast<size_t>(2 * i + 1)], sh);
    if (i < 3) EXPECT_LE(sh, 0);
  }
  float s = 0;
  int32_t z = 0;
  activation_params(-1.0, 3.0, &s, &z);
  EXPECT_FLOAT_EQ(s, 4.0f / 255.0f);
  EXPECT_EQ(z, -64);
  activation_params(0.5, 2.0, &s, &z);  // widened to contain 0
  EXPECT_EQ(z, -128);
}

}  // namespace
}  // namespace quant
}  // namespace deeptam
