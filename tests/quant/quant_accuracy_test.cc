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
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "quant/calibrate.h"
#include "quant/calibrate_pipeline.h"
#include "quant/deeptam_graphs.h"
#include "quant/quantize.h"
#include "quant/report.h"
#include "tools/quant_pipeline.h"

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

const char* const kNames[6] = {"tracking1", "tracking2", "tracking3",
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
  Graph nets[6];  // tracking1-3, mapping_fb/nb/refine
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
  tools::SequenceSpec spec;
  EXPECT_TRUE(tools::parse_sequence_spec(sequence_dir() + ":400:459", &spec, &error)) << error;
  if (!tools::load_pipeline_frames(spec, &s->frames, &error)) {
    ADD_FAILURE() << error;
    return *s;
  }
  const char* dir = std::getenv("DEEPTAM_QUANT_MODEL_DIR");
  if (dir != nullptr && *dir) {
    bool ht = false, hm = false;
    if (!tools::load_model_dir(dir, s->nets, s->nets + 3, &ht, &hm, &error) || !ht || !hm) {
      ADD_FAILURE() << dir << ": " << (error.empty() ? "needs both tracking and mapping models" : error);
      return *s;
    }
    s->model_desc = dir;
  } else {
    for (int i = 0; i < 6; ++i) s->nets[i] = random_graph(kNames[i]);
    s->model_desc = "random weights, width 0.125, 8 labels";
  }
  const PipelineOptions po = pipeline_options();
  // The recording run is the float32 pipeline: its poses and depths are the float end task.
  if (collect_tracking_samples(s->nets, s->frames, po, s->samples, &error, nullptr,
                               &s->float_poses) != Status::kOk ||
      collect_mapping_samples(s->nets + 3, s->frames, po, s->samples + 3, &error, nullptr,
                              &s->float_depth) != Status::kOk) {
    ADD_FAILURE() << error;
    return *s;
  }
  s->float_row.model = "float32";
  if (!tools::end_task_figures(s->frames, s->float_poses, s->float_depth, nullptr, nullptr,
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
                           std::to_string(r.output_sqnr_db[i]) + " dB below " + std::to_string(bound));
    }
  }
  r.row.model = range_method_name(opts.range.method);
  std::vector<geometry::Se3> poses;
  std::vector<MappedKeyframe> depth;
  if (!tools::end_task_row(r.int8, r.int8 + 3, s.frames, pipeline_options(), &s.float_poses,
                           &s.float_depth, &r.row, &poses, &depth, &error)) {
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
    r.failures.push_back("depth L1-rel int8 vs float " + std::to_string(r.row.depth_l1_rel_vs_float) +
                         " above " + std::to_string(depth_bound));
  }
  return r;
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& x : v) s += "  " + x + "\n";
  return s;
}

#define SKIP_WITHOUT_DATA()                                                              \
  do {                                                                                   \
    if (!have_data()) GTEST_SKIP() << "no 7-Scenes frames under " << sequence_dir();     \
    ASSERT_TRUE(shared().ok);                                                            \
  } while (0)

TEST(QuantAccuracy, Int8WithinBoundsOnRealSubsequence) {
  SKIP_WITHOUT_DATA();
  std::printf("models: %s; %zu frames (400-459)\n", shared().model_desc.c_str(), shared().frames.size());
  QuantizeOptions o;
  o.range.method = RangeMethod::kMse;  // the documented default of `deeptam quantize --model-dir`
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
  EXPECT_EQ(s.samples[4].size(), s.samples[5].size());
  EXPECT_EQ(s.samples[4].size(), s.samples[3].size());
  EXPECT_EQ(s.samples[4][0].inputs.count("d_prev"), 1u);

  // Deterministic: a second pipeline run gives the same samples, and re-quantizing gives a
  // bit-identical .dtq (one process: the float pipeline runs once per test process).
  std::vector<CalibSample> again[3];
  ASSERT_EQ(collect_mapping_samples(s.nets + 3, s.frames, pipeline_options(), again, &error), Status::kOk) << error;
  for (int i = 0; i < 3; ++i) {
    RangeOptions ro;
    ro.method = RangeMethod::kMse;
    QuantizeOptions o;
    o.range = ro;
    std::vector<uint8_t> bytes[2];
    for (int k = 0; k < 2; ++k) {
      Calibration cal;
      QuantizedModel q;
      ASSERT_EQ(calibrate(s.nets[3 + i], k == 0 ? s.samples[3 + i] : again[i], ro, &cal, &error), Status::kOk);
      ASSERT_EQ(quantize_model(s.nets[3 + i], cal, o, &q, &error), Status::kOk) << error;
      ASSERT_EQ(graph_serialize(q.graph, &bytes[k], &error), Status::kOk);
    }
    EXPECT_EQ(bytes[0], bytes[1]) << kNames[3 + i];
  }
}

TEST(QuantAccuracy, AcceptanceFramesAreRefused) {
  tools::SequenceSpec spec;
  std::string error;
  const std::string d = "/data/rgbd/7scenes_redkitchen_0000-0599";
  EXPECT_FALSE(tools::parse_sequence_spec(d + ":450:550", &spec, &error));
  EXPECT_NE(error.find("acceptance"), std::string::npos) << error;
  EXPECT_FALSE(tools::parse_sequence_spec(d, &spec, &error));  // open range reaches 500
  EXPECT_FALSE(tools::parse_sequence_spec(d + ":500:599", &spec, &error));
  ASSERT_TRUE(tools::parse_sequence_spec(d + ":400:499", &spec, &error)) << error;
  EXPECT_EQ(spec.dir, d);
  EXPECT_EQ(spec.range.first, 400);
  EXPECT_EQ(spec.range.last, 499);
  EXPECT_TRUE(tools::parse_sequence_spec("/data/rgbd/sun3d_3dmatch_frag1", &spec, &error)) << error;
  EXPECT_EQ(spec.range.last, -1);
}

}  // namespace
}  // namespace quant
}  // namespace deeptam
