// Quantization accuracy on a real subsequence (issue 7): 60 frames of 7-Scenes RedKitchen from
// the selection split (400-459) of shared/data, skipped cleanly when the data is missing.
// The float32 tracker and mapper run over the frames and record the inputs of all six networks
// (quant/calibrate_pipeline.h); every network is quantized from half of those samples and
// checked on the other half (output SQNR bounds), and the int8 pipeline is compared with the
// float32 pipeline (tracking-only RPE, mapping-only depth L1-rel: end-task bounds).
//
// Models: DEEPTAM_QUANT_MODEL_DIR (a float32 model directory, e.g. the trained models) when set,
// else seeded random weights at width 0.125 (8 depth labels). The bounds below sit under the
// values measured with the random models (printed by the tests: output SQNR 18-40 dB, RPE_t
// ~0.005 m, L1-rel ~0.17 against float32); trained models print their own figures, and the
// bounds are to be revisited with them.
// DEEPTAM_QUANT_FAULT=<layer> multiplies that layer's recorded output scale by 2 in the main
// test (to show that it then fails); DoubledLayerScaleFailsTheCheck does the same for two named
// layers and asserts that the check reports the failure.
//
// The Shipped* tests (below) check the shipped deeptam-edge int8 models against the float ones
// (issue 8 acceptance 3: 5 % relative), and FewerNetworks* the pipeline quantization of a model
// directory with one tracking level and the fixed band only (determinism).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "cli/model_dir.h"
#include "cli/quant_pipeline.h"
#include "quant/calibrate.h"
#include "quant/calibrate_pipeline.h"
#include "quant/deeptam_graphs.h"
#include "quant/quantize.h"
#include "quant/report.h"

namespace deeptam {
namespace quant {
namespace {

// Bounds (int8 vs float32). Per-network minimum output SQNR (dB) on held-out pipeline samples.
constexpr double kTrackingOutputSqnrDb = 15.0;
constexpr double kMappingOutputSqnrDb = 15.0;
// End task, int8 pipeline against the float32 pipeline: absolute bounds (measured with the random
// models: RPE_t 0.0044-0.0051 m, L1-rel 0.16-0.17 for the three estimators), and relative to the
// float32 pipeline's own error against the ground truth (binding for trained models; random
// models are far off the ground truth): RPE_t(int8 vs float) <= k * RPE_t(float vs GT), same
// for L1-rel.
constexpr double kRpeVsFloatMaxM = 0.01;
constexpr double kDepthVsFloatMax = 0.3;
constexpr double kRpeRatio = 0.5;
constexpr double kDepthRatio = 0.5;

const char* const kNames[6] = {"tracking1",  "tracking2",  "tracking3",
                               "mapping_fb", "mapping_nb", "mapping_refine"};

std::string data_dir() {
  const char* env = std::getenv("DEEPTAM_DATA_DIR");
  return env != nullptr && *env ? env : DEEPTAM_DATA_DIR_DEFAULT;
}

std::string sequence_dir() { return data_dir() + "/rgbd/7scenes_redkitchen_0000-0599"; }

bool have_data() {
  FILE* f = std::fopen((sequence_dir() + "/frames/frame-000459.depth.png").c_str(), "rb");
  if (f == nullptr) return false;
  std::fclose(f);
  return true;
}

PipelineOptions pipeline_options() {
  PipelineOptions o;
  o.tracking_sample_every = 6;
  o.keyframe_every = 20;
  o.nb_iterations = 1;
  return o;
}

Graph random_graph(const std::string& arch) {
  NetConfig c;
  c.arch = arch;
  c.width = 0.125;  // keeps the float runs short on a small CI machine
  c.labels = 8;
  DtqWriter w;
  std::string error;
  EXPECT_EQ(build_network(c, random_weights(7), &w, &error), Status::kOk) << error;
  std::vector<uint8_t> bytes;
  EXPECT_EQ(w.serialize(&bytes, &error), Status::kOk) << error;
  Graph g;
  EXPECT_EQ(graph_from_bytes(bytes, &g, &error), Status::kOk) << error;
  return g;
}

// Everything the checks share, computed once: frames, float models, pipeline samples and the
// float32 end-task results.
struct Shared {
  std::vector<PipelineFrame> frames;
  Graph nets[6];              // tracking1-3, mapping_fb/nb/refine
  cli::ModelDirNets present;  // which of them (all six for the random models)
  PipelineOptions po;
  std::vector<CalibSample> samples[6];
  std::vector<geometry::Se3> float_poses;
  std::vector<MappedKeyframe> float_depth;
  EndTaskFigures float_row;
  std::string model_desc;
  bool ok = false;
};

const Shared& shared() {
  static Shared* s = nullptr;
  if (s != nullptr) return *s;
  s = new Shared;
  std::string error;
  cli::SequenceSpec spec;
  EXPECT_TRUE(cli::parse_sequence_spec(sequence_dir() + ":400:459", &spec, &error)) << error;
  if (!cli::load_pipeline_frames(spec, &s->frames, &error)) {
    ADD_FAILURE() << error;
    return *s;
  }
  const char* dir = std::getenv("DEEPTAM_QUANT_MODEL_DIR");
  if (dir != nullptr && *dir) {
    if (!cli::load_model_dir(dir, s->nets, s->nets + 3, &s->present, &error) ||
        s->present.tracking_levels == 0 || !s->present.mapping) {
      ADD_FAILURE() << dir << ": "
                    << (error.empty() ? "needs both tracking and mapping models" : error);
      return *s;
    }
    s->model_desc = dir;
  } else {
    for (int i = 0; i < 6; ++i) s->nets[i] = random_graph(kNames[i]);
    s->present.tracking_levels = 3;
    s->present.mapping = true;
    s->model_desc = "random weights, width 0.125, 8 labels";
  }
  s->po = pipeline_options();
  s->present.apply(&s->po);
  const PipelineOptions& po = s->po;
  // The recording run is the float32 pipeline: its poses and depths are the float end task.
  if (collect_tracking_samples(s->nets, s->frames, po, s->samples, &error, nullptr,
                               &s->float_poses) != Status::kOk ||
      collect_mapping_samples(s->nets + 3, s->frames, po, s->samples + 3, &error, nullptr,
                              &s->float_depth) != Status::kOk) {
    ADD_FAILURE() << error;
    return *s;
  }
  s->float_row.model = "float32";
  if (!cli::end_task_figures(s->frames, s->float_poses, s->float_depth, nullptr, nullptr,
                             &s->float_row, &error)) {
    ADD_FAILURE() << error;
    return *s;
  }
  s->ok = true;
  return *s;
}

void split(const std::vector<CalibSample>& all, std::vector<CalibSample>* calib,
           std::vector<CalibSample>* held) {
  for (size_t i = 0; i < all.size(); ++i) (i % 2 == 0 ? calib : held)->push_back(all[i]);
}

struct CheckResult {
  std::vector<std::string> failures;
  double output_sqnr_db[6] = {0, 0, 0, 0, 0, 0};
  EndTaskFigures row;
  Graph int8[6];
};

// The accuracy check: quantize the six networks (calibrated on half the pipeline samples) with
// `opts` (fault_output_scale entries apply to the network that has the layer) and compare.
CheckResult accuracy_check(const QuantizeOptions& opts) {
  const Shared& s = shared();
  CheckResult r;
  std::string error;
  for (int i = 0; i < 6; ++i) {
    if (!s.present.has(i)) continue;
    std::vector<CalibSample> calib, held;
    split(s.samples[i], &calib, &held);
    QuantizeOptions o = opts;
    o.fault_output_scale.clear();
    for (const auto& f : opts.fault_output_scale) {
      if (s.nets[i].find_op(f.first) >= 0) o.fault_output_scale.insert(f);
    }
    Calibration cal;
    QuantizedModel q;
    QuantReport rep;
    if (calibrate(s.nets[i], calib, o.range, &cal, &error) != Status::kOk ||
        quantize_model(s.nets[i], cal, o, &q, &error) != Status::kOk ||
        evaluate_quantization(s.nets[i], q, held, &rep, &error) != Status::kOk) {
      r.failures.push_back(std::string(kNames[i]) + ": " + error);
      return r;
    }
    r.int8[i] = q.graph;
    r.output_sqnr_db[i] = rep.min_output_sqnr_db();
    const double bound = i < 3 ? kTrackingOutputSqnrDb : kMappingOutputSqnrDb;
    std::printf("%-15s %3zu calib / %3zu held-out samples: min output SQNR %6.2f dB (bound %.1f)\n",
                kNames[i], calib.size(), held.size(), r.output_sqnr_db[i], bound);
    if (!(r.output_sqnr_db[i] >= bound)) {
      r.failures.push_back(std::string(kNames[i]) + ": output SQNR " +
                           std::to_string(r.output_sqnr_db[i]) + " dB below " +
                           std::to_string(bound));
    }
  }
  r.row.model = range_method_name(opts.range.method);
  std::vector<geometry::Se3> poses;
  std::vector<MappedKeyframe> depth;
  if (!cli::end_task_row(r.int8, r.int8 + 3, s.frames, s.po, &s.float_poses, &s.float_depth, &r.row,
                         &poses, &depth, &error)) {
    r.failures.push_back("end task: " + error);
    return r;
  }
  std::printf("%s", end_task_text({s.float_row, r.row}).c_str());
  const double rpe_bound = std::min(kRpeVsFloatMaxM, kRpeRatio * s.float_row.rpe_trans_m);
  const double depth_bound = std::min(kDepthVsFloatMax, kDepthRatio * s.float_row.depth_l1_rel);
  if (!(r.row.rpe_trans_vs_float_m <= rpe_bound)) {
    r.failures.push_back("RPE_t int8 vs float " + std::to_string(r.row.rpe_trans_vs_float_m) +
                         " m above " + std::to_string(rpe_bound));
  }
  if (!(r.row.depth_l1_rel_vs_float <= depth_bound)) {
    r.failures.push_back("depth L1-rel int8 vs float " +
                         std::to_string(r.row.depth_l1_rel_vs_float) + " above " +
                         std::to_string(depth_bound));
  }
  return r;
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& x : v) s += "  " + x + "\n";
  return s;
}

#define SKIP_WITHOUT_DATA()                                                          \
  do {                                                                               \
    if (!have_data()) GTEST_SKIP() << "no 7-Scenes frames under " << sequence_dir(); \
    ASSERT_TRUE(shared().ok);                                                        \
  } while (0)

TEST(QuantAccuracy, Int8WithinBoundsOnRealSubsequence) {
  SKIP_WITHOUT_DATA();
  std::printf("models: %s; %zu frames (400-459)\n", shared().model_desc.c_str(),
              shared().frames.size());
  QuantizeOptions o;
  o.range.method = RangeMethod::kMse;  // bounds measured with mse (the CLI default: percentile)
  if (const char* fault = std::getenv("DEEPTAM_QUANT_FAULT")) {
    if (*fault) {
      std::printf("DEEPTAM_QUANT_FAULT: output scale of %s x2\n", fault);
      o.fault_output_scale[fault] = 2.0;
    }
  }
  const CheckResult r = accuracy_check(o);
  EXPECT_TRUE(r.failures.empty()) << joined(r.failures);
  // The estimator comparison of docs/quantization.md section 8 (bounds apply to the default).
  std::vector<EndTaskFigures> rows = {shared().float_row};
  for (RangeMethod m : {RangeMethod::kMinMax, RangeMethod::kPercentile}) {
    QuantizeOptions om = o;
    om.range.method = m;
    rows.push_back(accuracy_check(om).row);
  }
  rows.push_back(r.row);
  std::printf("estimator comparison:\n%s", end_task_text(rows).c_str());
}

TEST(QuantAccuracy, DoubledLayerScaleFailsTheCheck) {
  SKIP_WITHOUT_DATA();
  for (const char* layer : {"net_F3/flowdepth/conv1_1x", "net_D_fb/depth_encoder/conv1y"}) {
    const int net = std::string(layer).rfind("net_F3", 0) == 0 ? 2 : 3;  // tracking3 / mapping_fb
    if (!shared().present.has(net)) continue;  // a model directory without that network
    QuantizeOptions o;
    o.range.method = RangeMethod::kMse;
    o.fault_output_scale[layer] = 2.0;
    const CheckResult r = accuracy_check(o);
    std::printf("%s scale x2: check reports\n%s", layer, joined(r.failures).c_str());
    EXPECT_FALSE(r.failures.empty()) << layer;
  }
}

TEST(QuantAccuracy, PipelineCalibrationUsesEveryInputAndIsDeterministic) {
  SKIP_WITHOUT_DATA();
  const Shared& s = shared();
  std::string error;
  for (int i = 0; i < 6; ++i) {
    if (!s.present.has(i)) continue;
    ASSERT_GE(s.samples[i].size(), 2u) << kNames[i];
    for (const CalibSample& c : s.samples[i]) {
      ASSERT_EQ(check_sample(s.nets[i], c, &error), Status::kOk) << kNames[i] << ": " << error;
    }
    // Every input varies over the samples (a constant or all-zero input would mean a stage of
    // the pipeline was not wired to the network).
    Calibration cal;
    ASSERT_EQ(calibrate(s.nets[i], s.samples[i], {}, &cal, &error), Status::kOk) << error;
    for (int32_t id : s.nets[i].inputs) {
      const std::string& name = s.nets[i].tensors[static_cast<size_t>(id)].name;
      const TensorStats* st = cal.find(name);
      ASSERT_NE(st, nullptr) << name;
      EXPECT_LT(st->min, st->max) << kNames[i] << " " << name;
      std::printf("%-15s %-13s [%9.4f, %9.4f]\n", kNames[i], name.c_str(), st->min, st->max);
    }
  }
  // One FB, one NB and one refine sample per keyframe (1 narrow-band iteration); d_prev is fed.
  if (!s.present.fixed_band_only) {
    EXPECT_EQ(s.samples[4].size(), s.samples[5].size());
    EXPECT_EQ(s.samples[4].size(), s.samples[3].size());
    EXPECT_EQ(s.samples[4][0].inputs.count("d_prev"), 1u);
  }

  // Deterministic: a second pipeline run gives the same samples, and re-quantizing gives a
  // bit-identical .dtq (one process: the float pipeline runs once per test process).
  std::vector<CalibSample> again[3];
  ASSERT_EQ(collect_mapping_samples(s.nets + 3, s.frames, s.po, again, &error), Status::kOk)
      << error;
  for (int i = 0; i < 3; ++i) {
    if (!s.present.has(3 + i)) continue;
    RangeOptions ro;
    ro.method = RangeMethod::kMse;
    QuantizeOptions o;
    o.range = ro;
    std::vector<uint8_t> bytes[2];
    for (int k = 0; k < 2; ++k) {
      Calibration cal;
      QuantizedModel q;
      ASSERT_EQ(calibrate(s.nets[3 + i], k == 0 ? s.samples[3 + i] : again[i], ro, &cal, &error),
                Status::kOk);
      ASSERT_EQ(quantize_model(s.nets[3 + i], cal, o, &q, &error), Status::kOk) << error;
      ASSERT_EQ(graph_serialize(q.graph, &bytes[k], &error), Status::kOk);
    }
    EXPECT_EQ(bytes[0], bytes[1]) << kNames[3 + i];
  }
}

TEST(QuantAccuracy, AcceptanceFramesAreRefused) {
  cli::SequenceSpec spec;
  std::string error;
  const std::string d = "/data/rgbd/7scenes_redkitchen_0000-0599";
  EXPECT_FALSE(cli::parse_sequence_spec(d + ":450:550", &spec, &error));
  EXPECT_NE(error.find("acceptance"), std::string::npos) << error;
  EXPECT_FALSE(cli::parse_sequence_spec(d, &spec, &error));  // open range reaches 500
  EXPECT_FALSE(cli::parse_sequence_spec(d + ":500:599", &spec, &error));
  ASSERT_TRUE(cli::parse_sequence_spec(d + ":400:499", &spec, &error)) << error;
  EXPECT_EQ(spec.dir, d);
  EXPECT_EQ(spec.range.first, 400);
  EXPECT_EQ(spec.range.last, 499);
  EXPECT_TRUE(cli::parse_sequence_spec("/data/rgbd/sun3d_3dmatch_frag1", &spec, &error)) << error;
  EXPECT_EQ(spec.range.last, -1);
}

// ---- The shipped deeptam-edge models (issue 7 acceptance 2, issue 8 acceptance 3) ----------
//
// models/deeptam-edge/int8 against models/deeptam-edge/float (DEEPTAM_MODELS_DIR moves the
// root, as for `deeptam run`), whatever networks the folders hold (cli/model_dir.h: one
// tracking level and the fixed band today), on 7-Scenes RedKitchen 500-579 (80 frames of the
// acceptance split: never seen by training, selection or calibration, which used 400-499):
//   - end task: tracking-only drift (RPE 1 s, m/s, ground-truth-depth keyframes) and
//     mapping-only keyframe depth L1-rel (ground-truth poses), int8 within 5 % relative of
//     float32 (issue 8 acceptance 3);
//   - per network: the output SQNR of the int8 network against the float network on the inputs
//     the float pipeline gives it, and the int8 pipeline's keyframe depth against float32's.
// DEEPTAM_QUANT_FAULT=<layer> doubles that layer's output scale in the shipped int8 model (its
// requantization now produces codes for 2x the stored scale: double_output_scale), so the
// check must fail; ShippedDoubledLayerScaleFailsTheCheck asserts so for one layer per network.

constexpr int64_t kShippedFirst = 500, kShippedLast = 579;
constexpr double kShippedRelative = 0.05;  // issue 8 acceptance 3
// Output SQNR bounds of the shipped networks (measured 2026-12-14 with the shipped files:
// tracking1 motion_predict, mapping_fb depth output; see the test output) and of the int8
// keyframe depth against float32 (L1-rel).
constexpr double kShippedTrackingSqnrDb = 15.0;
constexpr double kShippedMappingSqnrDb = 25.0;
constexpr double kShippedDepthVsFloatMax = 0.05;

std::string edge_dir(const char* precision) {
  const char* env = std::getenv("DEEPTAM_MODELS_DIR");
  const std::string root =
      env != nullptr && *env ? env : std::string(DEEPTAM_SOURCE_DIR) + "/models";
  return root + "/" + cli::kDefaultModelName + "/" + precision;
}

bool have_shipped_data() {
  FILE* f = std::fopen((sequence_dir() + "/frames/frame-000579.depth.png").c_str(), "rb");
  if (f == nullptr) return false;
  std::fclose(f);
  return true;
}

/// Test hook: the layer (conv2d / tconv2d / fc op) `layer` of an int8 graph requantizes for
/// twice its output scale (M / 2: shift - 1 in every channel's pair), while its output tensor
/// and every consumer keep the stored scale. False when the graph has no such layer.
bool double_output_scale(Graph* g, const std::string& layer) {
  const int32_t op = g->find_op(layer);
  const int32_t rq = op < 0 ? -1 : g->find(layer + "/requant");
  if (rq < 0) return false;
  GraphTensor& t = g->tensors[static_cast<size_t>(rq)];
  std::vector<int32_t> v(t.bytes.size() / 4);
  std::memcpy(v.data(), t.bytes.data(), v.size() * 4);
  for (size_t c = 0; c + 3 < v.size(); c += 4) {  // mult_pos, shift_pos, mult_neg, shift_neg
    for (size_t k = 0; k < 4; k += 2) {
      if (v[c + k] == 0) continue;  // dead channel
      if (v[c + k + 1] == -31)
        v[c + k] = 0;  // M / 2 below 2^-32: every output rounds to zp
      else
        v[c + k + 1] -= 1;
    }
  }
  std::memcpy(t.bytes.data(), v.data(), v.size() * 4);
  return true;
}

// Runs `g` on `samples` (float buffers by input name; an s8 graph input is quantized with its
// tensor's parameters, per channel on the last axis) and returns the outputs of each sample.
bool run_graph(const Graph& g, const std::vector<CalibSample>& samples,
               std::vector<std::vector<std::vector<float>>>* outs, std::string* error) {
  GraphRunner runner;
  if (runner.load(g, error) != Status::kOk) return false;
  for (const CalibSample& cs : samples) {
    std::vector<std::vector<int8_t>> q(g.inputs.size());
    std::vector<const void*> ptrs(g.inputs.size());
    for (size_t i = 0; i < g.inputs.size(); ++i) {
      const GraphTensor& t = g.tensors[static_cast<size_t>(g.inputs[i])];
      const auto it = cs.inputs.find(t.name);
      if (it == cs.inputs.end()) {
        *error = "sample lacks input " + t.name;
        return false;
      }
      if (t.dtype == DType::kF32) {
        ptrs[i] = it->second.data();
        continue;
      }
      const size_t C = static_cast<size_t>(t.channels()), per = t.quant.scale.size();
      q[i].resize(it->second.size());
      for (size_t e = 0; e < q[i].size(); ++e) {
        const size_t c = per == 1 ? 0 : e % C;
        const double v = std::nearbyint(it->second[e] / static_cast<double>(t.quant.scale[c])) +
                         t.quant.zero_point[c];
        q[i][e] = static_cast<int8_t>(std::min(127.0, std::max(-128.0, v)));
      }
      ptrs[i] = q[i].data();
    }
    outs->emplace_back();
    if (runner.run(ptrs, &outs->back(), error) != Status::kOk) return false;
  }
  return true;
}

// Minimum over the float graph's outputs (matched by name) of the SQNR (dB) of `q` against the
// float outputs `of` (run_graph of `f` on `samples`).
bool output_sqnr_db(const Graph& f, const std::vector<std::vector<std::vector<float>>>& of,
                    const Graph& q, const std::vector<CalibSample>& samples, double* sqnr,
                    std::string* error) {
  std::vector<std::vector<std::vector<float>>> oq;
  if (!run_graph(q, samples, &oq, error)) return false;
  *sqnr = 1e9;
  for (size_t o = 0; o < f.outputs.size(); ++o) {
    const std::string& name = f.tensors[static_cast<size_t>(f.outputs[o])].name;
    size_t k = 0;
    while (k < q.outputs.size() && q.tensors[static_cast<size_t>(q.outputs[k])].name != name) ++k;
    if (k == q.outputs.size()) {
      *error = "int8 model lacks output " + name;
      return false;
    }
    double sig = 0, err = 0;
    for (size_t s = 0; s < samples.size(); ++s) {
      const std::vector<float>& a = of[s][o];
      const std::vector<float>& b = oq[s][k];
      for (size_t i = 0; i < a.size() && i < b.size(); ++i) {
        sig += static_cast<double>(a[i]) * a[i];
        err += (static_cast<double>(a[i]) - b[i]) * (static_cast<double>(a[i]) - b[i]);
      }
    }
    *sqnr = std::min(*sqnr, err > 0 ? 10.0 * std::log10(sig / err) : 300.0);
  }
  return true;
}

struct ShippedFloat {
  std::vector<PipelineFrame> frames;
  Graph nets[6];
  cli::ModelDirNets present;
  PipelineOptions po;
  std::vector<CalibSample> samples[6];  // what the float pipeline gives each network
  std::vector<std::vector<std::vector<float>>> outputs[6];  // the float network's outputs on them
  std::vector<geometry::Se3> poses;
  std::vector<MappedKeyframe> depth;
  double drift = 0, l1_rel = 0;
  bool ok = false;
};

const ShippedFloat& shipped_float() {
  static ShippedFloat* s = nullptr;
  if (s != nullptr) return *s;
  s = new ShippedFloat;
  std::string error;
  cli::SequenceSpec spec;  // the acceptance frames: parse_sequence_spec refuses them on purpose
  spec.dir = sequence_dir();
  spec.range.first = kShippedFirst;
  spec.range.last = kShippedLast;
  spec.text = spec.dir + ":500:579";
  if (!cli::load_pipeline_frames(spec, &s->frames, &error)) {
    ADD_FAILURE() << error;
    return *s;
  }
  if (!cli::load_model_dir(edge_dir("float"), s->nets, s->nets + 3, &s->present, &error)) {
    ADD_FAILURE() << error;
    return *s;
  }
  s->po.tracking_sample_every = 4;
  s->po.keyframe_every = 10;  // the model card's mapping-only setting (10 frames per keyframe)
  s->present.apply(&s->po);
  eval::EvalResult ev;
  const bool tracked = s->present.tracking_levels == 0 ||
                       (collect_tracking_samples(s->nets, s->frames, s->po, s->samples, &error,
                                                 nullptr, &s->poses) == Status::kOk &&
                        cli::evaluate_poses(s->frames, s->poses, nullptr, &ev, &error));
  const bool mapped =
      tracked &&
      (!s->present.mapping || collect_mapping_samples(s->nets + 3, s->frames, s->po, s->samples + 3,
                                                      &error, nullptr, &s->depth) == Status::kOk);
  if (!tracked || !mapped) {
    ADD_FAILURE() << error;
    return *s;
  }
  for (int i = 0; i < 6; ++i) {
    if (s->present.has(i) && !run_graph(s->nets[i], s->samples[i], &s->outputs[i], &error)) {
      ADD_FAILURE() << kNames[i] << ": " << error;
      return *s;
    }
  }
  s->drift = ev.drift_m_per_s;
  s->l1_rel = cli::mean_l1_rel(s->depth, nullptr);
  s->ok = true;
  return *s;
}

// What shipped_check covers: the tracking networks (SQNR, drift), the mapping ones (SQNR,
// L1-rel), or both.
enum CheckScope { kCheckTracking = 1, kCheckMapping = 2, kCheckBoth = 3 };

// The check of the shipped int8 models `int8` against the float32 ones; failures listed.
std::vector<std::string> shipped_check(const Graph int8[6], const cli::ModelDirNets& present,
                                       CheckScope scope = kCheckBoth) {
  const bool tracking = (scope & kCheckTracking) != 0;
  const bool mapping = (scope & kCheckMapping) != 0;
  const ShippedFloat& s = shipped_float();
  std::vector<std::string> failures;
  std::string error;
  if (present.tracking_levels != s.present.tracking_levels ||
      present.mapping != s.present.mapping ||
      present.fixed_band_only != s.present.fixed_band_only) {
    return {"the int8 folder does not hold the same networks as the float folder (int8: " +
            std::to_string(present.tracking_levels) + " tracking level(s), mapping " +
            (present.mapping ? "yes" : "no") +
            "; float: " + std::to_string(s.present.tracking_levels) + ", " +
            (s.present.mapping ? "yes" : "no") + ")"};
  }
  for (int i = 0; i < 6; ++i) {
    if (!present.has(i) || !(i < 3 ? tracking : mapping)) continue;
    double sqnr = 0;
    if (!output_sqnr_db(s.nets[i], s.outputs[i], int8[i], s.samples[i], &sqnr, &error)) {
      failures.push_back(std::string(kNames[i]) + ": " + error);
      continue;
    }
    const double bound = i < 3 ? kShippedTrackingSqnrDb : kShippedMappingSqnrDb;
    std::printf("%-15s %3zu pipeline samples: output SQNR int8 vs float %6.2f dB (bound %.1f)\n",
                kNames[i], s.samples[i].size(), sqnr, bound);
    if (!(sqnr >= bound)) {
      failures.push_back(std::string(kNames[i]) + ": output SQNR " + std::to_string(sqnr) +
                         " dB below " + std::to_string(bound));
    }
  }
  const auto relative = [](double a, double b) { return std::fabs(a - b) / b; };
  if (tracking && present.tracking_levels > 0) {
    std::vector<geometry::Se3> poses;
    eval::EvalResult ev;
    if (track_sequence(int8, s.frames, s.po, &poses, &error) != Status::kOk ||
        !cli::evaluate_poses(s.frames, poses, nullptr, &ev, &error)) {
      failures.push_back("tracking: " + error);
    } else {
      const double rel = relative(ev.drift_m_per_s, s.drift);
      std::printf(
          "tracking-only drift (RPE 1 s): float32 %.5f m/s, int8 %.5f m/s: %.2f %% "
          "(bound %.0f %%)\n",
          s.drift, ev.drift_m_per_s, 100 * rel, 100 * kShippedRelative);
      if (!(rel <= kShippedRelative)) {
        failures.push_back("tracking drift int8 " + std::to_string(ev.drift_m_per_s) +
                           " vs float " + std::to_string(s.drift) + ": " +
                           std::to_string(100 * rel) + " % apart");
      }
    }
  }
  if (mapping && present.mapping) {
    std::vector<MappedKeyframe> depth;
    if (map_sequence(int8 + 3, s.frames, s.po, &depth, &error) != Status::kOk) {
      failures.push_back("mapping: " + error);
    } else {
      const double l1 = cli::mean_l1_rel(depth, nullptr);
      const double vs_float = cli::mean_l1_rel(depth, &s.depth);
      const double rel = relative(l1, s.l1_rel);
      std::printf(
          "mapping-only depth L1-rel (%zu keyframes): float32 %.4f, int8 %.4f: %.2f %% "
          "(bound %.0f %%); int8 vs float32 %.4f (bound %.2f)\n",
          depth.size(), s.l1_rel, l1, 100 * rel, 100 * kShippedRelative, vs_float,
          kShippedDepthVsFloatMax);
      if (!(rel <= kShippedRelative)) {
        failures.push_back("depth L1-rel int8 " + std::to_string(l1) + " vs float " +
                           std::to_string(s.l1_rel) + ": " + std::to_string(100 * rel) +
                           " % apart");
      }
      if (!(vs_float <= kShippedDepthVsFloatMax)) {
        failures.push_back("depth L1-rel int8 vs float " + std::to_string(vs_float) + " above " +
                           std::to_string(kShippedDepthVsFloatMax));
      }
    }
  }
  return failures;
}

bool load_shipped_int8(Graph int8[6], cli::ModelDirNets* present) {
  std::string error;
  const bool ok = cli::load_model_dir(edge_dir("int8"), int8, int8 + 3, present, &error);
  EXPECT_TRUE(ok) << error;
  return ok;
}

#define SKIP_WITHOUT_SHIPPED_DATA()                                          \
  do {                                                                       \
    if (!have_shipped_data()) {                                              \
      GTEST_SKIP() << "no 7-Scenes frames 500-579 under " << sequence_dir(); \
    }                                                                        \
    ASSERT_TRUE(shipped_float().ok);                                         \
  } while (0)

TEST(QuantAccuracy, ShippedEdgeInt8WithinFivePercentOfFloat) {
  SKIP_WITHOUT_SHIPPED_DATA();
  Graph int8[6];
  cli::ModelDirNets present;
  ASSERT_TRUE(load_shipped_int8(int8, &present));
  std::printf("models: %s vs %s (%d tracking level(s), mapping %s); %zu frames (500-579)\n",
              edge_dir("int8").c_str(), edge_dir("float").c_str(), present.tracking_levels,
              !present.mapping          ? "none"
              : present.fixed_band_only ? "fixed band only"
                                        : "fb + nb + refine",
              shipped_float().frames.size());
  if (const char* fault = std::getenv("DEEPTAM_QUANT_FAULT")) {
    if (*fault) {
      bool found = false;
      for (int i = 0; i < 6; ++i) {
        found = (present.has(i) && double_output_scale(&int8[i], fault)) || found;
      }
      ASSERT_TRUE(found) << "DEEPTAM_QUANT_FAULT: no int8 layer '" << fault << "'";
      std::printf("DEEPTAM_QUANT_FAULT: output scale of %s x2\n", fault);
    }
  }
  const std::vector<std::string> failures = shipped_check(int8, present);
  EXPECT_TRUE(failures.empty()) << joined(failures);
}

TEST(QuantAccuracy, ShippedDoubledLayerScaleFailsTheCheck) {
  SKIP_WITHOUT_SHIPPED_DATA();
  Graph int8[6];
  cli::ModelDirNets present;
  ASSERT_TRUE(load_shipped_int8(int8, &present));
  // One layer in the middle of each shipped network (flow encoder / depth encoder); each fault
  // is checked on the side of the pipeline it is in (the other side is ShippedEdge's check).
  const struct {
    int net;
    const char* layer;
    CheckScope scope;
  } kFaults[] = {{0, "net_F1/flowdepth/conv2_1x", kCheckTracking},
                 {3, "net_D_fb/depth_encoder/conv2y", kCheckMapping}};
  for (const auto& f : kFaults) {
    if (!present.has(f.net)) continue;
    Graph faulty[6];
    for (int i = 0; i < 6; ++i) faulty[i] = int8[i];
    ASSERT_TRUE(double_output_scale(&faulty[f.net], f.layer)) << f.layer;
    const std::vector<std::string> failures = shipped_check(faulty, present, f.scope);
    std::printf("%s scale x2: check reports\n%s", f.layer, joined(failures).c_str());
    EXPECT_FALSE(failures.empty()) << f.layer;
  }
}

// Acceptance 4 for a model directory with fewer networks (deeptam-edge's float folder: one
// tracking level, fixed band only): the pipeline records samples for exactly the networks
// present, and two pipeline runs + quantizations (as `deeptam quantize --model-dir` does them,
// mapping with the s8 input) give bit-identical .dtq files.
TEST(QuantAccuracy, FewerNetworksPipelineQuantizationIsDeterministic) {
  if (!have_data()) GTEST_SKIP() << "no 7-Scenes frames under " << sequence_dir();
  std::string error;
  Graph nets[6];
  cli::ModelDirNets present;
  ASSERT_TRUE(cli::load_model_dir(edge_dir("float"), nets, nets + 3, &present, &error)) << error;
  PipelineOptions po;
  po.tracking_sample_every = 4;
  po.keyframe_every = 10;
  present.apply(&po);
  ASSERT_EQ(po.tracking_levels, present.tracking_levels);
  ASSERT_EQ(po.fixed_band_only, present.fixed_band_only);
  cli::SequenceSpec spec;
  ASSERT_TRUE(cli::parse_sequence_spec(sequence_dir() + ":400:419", &spec, &error)) << error;
  std::vector<PipelineFrame> frames;
  ASSERT_TRUE(cli::load_pipeline_frames(spec, &frames, &error)) << error;
  static const char* const kInputs[3] = {"fb_input", "nb_input", "refine_input"};
  std::vector<uint8_t> bytes[2][6];
  for (int run = 0; run < 2; ++run) {
    std::vector<CalibSample> samples[6];
    if (present.tracking_levels > 0) {
      ASSERT_EQ(collect_tracking_samples(nets, frames, po, samples, &error), Status::kOk) << error;
    }
    if (present.mapping) {
      ASSERT_EQ(collect_mapping_samples(nets + 3, frames, po, samples + 3, &error), Status::kOk)
          << error;
    }
    for (int i = 0; i < 6; ++i) {
      // Samples exactly for the networks present.
      EXPECT_EQ(samples[i].empty(), !present.has(i)) << kNames[i];
      if (!present.has(i)) continue;
      QuantizeOptions o;
      o.range.method = RangeMethod::kPercentile;  // the default of `deeptam quantize`
      Calibration cal;
      QuantizedModel q;
      ASSERT_EQ(calibrate(nets[i], samples[i], o.range, &cal, &error), Status::kOk) << error;
      ASSERT_EQ(quantize_model(nets[i], cal, o, &q, &error), Status::kOk) << error;
      if (i >= 3) ASSERT_TRUE(make_graph_input_s8(&q.graph, kInputs[i - 3])) << kNames[i];
      ASSERT_EQ(graph_serialize(q.graph, &bytes[run][i], &error), Status::kOk) << error;
    }
  }
  for (int i = 0; i < 6; ++i) {
    if (!present.has(i)) continue;
    EXPECT_FALSE(bytes[0][i].empty()) << kNames[i];
    EXPECT_EQ(bytes[0][i], bytes[1][i]) << kNames[i] << ": re-quantization is not bit-identical";
  }
}

}  // namespace
}  // namespace quant
}  // namespace deeptam
