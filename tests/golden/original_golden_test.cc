// The six DeepTAM networks against the ORIGINAL TensorFlow graphs (tests/golden/original, written
// by train/make_original_golden.py from lmb-freiburg/deeptam; docs/golden-original.md).
//
// For each of the two training-snapshot checkpoints (tracking: net_F1..net_M3; mapping: net_D_fb,
// net_D_iter_D_refine, .../net_D_single_refine; Adam slots and global_step included) the test
// regenerates the variable values, rebuilds the .data shard next to TensorFlow's .index (every
// tensor's CRC32C must match), converts it with `deeptam convert --from tf-checkpoint`, runs the
// float32 executor on the regenerated inputs and compares with the original graph's outputs.
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "quant/calibrate.h"
#include "quant/deeptam_graphs.h"
#include "quant/npz_reader.h"
#include "quant/weight_sources.h"
#include "support/original_golden.h"

namespace deeptam {
namespace {

namespace og = test::original_golden;

constexpr double kTol = 1e-4;  // max |ours - TF| / max |TF|, per output

std::string fixture_dir(const std::string& group) {
  return std::string(DEEPTAM_SOURCE_DIR) + "/tests/golden/original/" + group;
}

std::string make_temp_dir() {
  const char* base = std::getenv("TMPDIR");
  std::string templ = std::string(base && *base ? base : "/tmp") + "/original_golden_XXXXXX";
  std::vector<char> buf(templ.begin(), templ.end());
  buf.push_back('\0');
  return ::mkdtemp(buf.data()) ? std::string(buf.data()) : std::string();
}

// Runs the CLI; on failure the test reports its output. *text (optional) gets what it printed.
void run_cli(const std::string& args, const std::string& log, std::string* text = nullptr) {
  const std::string cmd = std::string(DEEPTAM_CLI_PATH) + " " + args + " >" + log + " 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream f(log);
  const std::string out((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (text != nullptr) *text = out;
  ASSERT_EQ(rc, 0) << cmd << "\n" << out;
}

// One fixture group: the rebuilt checkpoint in a temporary folder, the reference outputs.
struct Group {
  std::string dir, tmp, prefix;
  og::Spec spec;
  quant::NpzFile outputs;

  void open(const std::string& group) {
    dir = fixture_dir(group);
    std::string error;
    ASSERT_TRUE(og::read_spec(dir, &spec, &error)) << error;
    ASSERT_EQ(quant::read_npz(dir + "/outputs.npz", &outputs, &error), Status::kOk) << error;
    tmp = make_temp_dir();
    ASSERT_FALSE(tmp.empty());
    ASSERT_TRUE(og::rebuild_checkpoint(dir, spec, tmp, &prefix, &error)) << error;
  }
  ~Group() {
    if (!tmp.empty()) std::system(("rm -rf '" + tmp + "'").c_str());
  }
  std::vector<float> input(const std::string& name) const {
    const og::Input* in = spec.input(name);
    EXPECT_NE(in, nullptr) << "generator.txt has no input " << name;
    return in ? in->values() : std::vector<float>();
  }
  std::vector<int64_t> dims(const std::string& name) const {
    const og::Input* in = spec.input(name);
    return in ? in->dims : std::vector<int64_t>{1, 1, 1, 1};
  }
  // Reference output, NCHW [1,C,H,W] (or [1,6,64]) and its shape.
  std::vector<float> ref(const std::string& name, std::vector<int64_t>* shape) const {
    std::vector<float> v;
    std::string error;
    EXPECT_EQ(outputs.get_float(name, &v, shape, &error), Status::kOk) << error;
    return v;
  }
};

// Converts NCHW [1,C,H,W] channels [c0, c1) to NHWC doubles times `scale`.
std::vector<double> nhwc(const std::vector<float>& a, const std::vector<int64_t>& s, double scale) {
  const int64_t c = s[1], h = s[2], w = s[3];
  std::vector<double> out(a.size());
  for (int64_t k = 0; k < c; ++k)
    for (int64_t y = 0; y < h; ++y)
      for (int64_t x = 0; x < w; ++x)
        out[static_cast<size_t>((y * w + x) * c + k)] =
            scale * a[static_cast<size_t>((k * h + y) * w + x)];
  return out;
}

using og::nhwc_channels;

// max |a - b| / max |b|
double rel_error(const std::vector<float>& a, const std::vector<double>& b,
                 const std::string& what) {
  if (a.size() != b.size()) {
    ADD_FAILURE() << what << ": " << a.size() << " values, the reference has " << b.size();
    return 1e30;
  }
  double num = 0, den = 0;
  for (size_t i = 0; i < b.size(); ++i) {
    num = std::max(num, std::fabs(static_cast<double>(a[i]) - b[i]));
    den = std::max(den, std::fabs(b[i]));
  }
  if (den == 0) ADD_FAILURE() << what << ": the reference is all zero";
  const double e = den > 0 ? num / den : num;
  std::printf("    %-34s rel error %.3g (max |ref| %.3g, %zu values)\n", what.c_str(), e, den,
              b.size());
  return e;
}

// Runs a float .dtq (or a graph built in-process) on NHWC inputs.
void run_graph(const quant::Graph& g, const std::vector<std::vector<float>>& inputs,
               std::vector<std::vector<float>>* outputs) {
  quant::GraphRunner runner;
  std::string error;
  ASSERT_EQ(runner.load(g, &error), Status::kOk) << error;
  std::vector<const void*> in;
  ASSERT_EQ(inputs.size(), static_cast<size_t>(runner.model().num_inputs()));
  for (size_t i = 0; i < inputs.size(); ++i) {
    ASSERT_EQ(runner.input_bytes(static_cast<int32_t>(i)), inputs[i].size() * sizeof(float))
        << "input " << i;
    in.push_back(inputs[i].data());
  }
  ASSERT_EQ(runner.run(in, outputs, &error), Status::kOk) << error;
}

void run_file(const std::string& path, const std::vector<std::vector<float>>& inputs,
              std::vector<std::vector<float>>* outputs) {
  quant::Graph g;
  std::string error;
  ASSERT_EQ(quant::graph_from_file(path, &g, &error), Status::kOk) << error;
  ASSERT_NO_FATAL_FAILURE(run_graph(g, inputs, outputs));
}

TEST(OriginalGolden, TrackingSnapshotAllThreeLevels) {
  Group z;
  ASSERT_NO_FATAL_FAILURE(z.open("tracking"));
  // One checkpoint with all three levels and the optimizer state, converted as it is.
  std::string log;
  ASSERT_NO_FATAL_FAILURE(run_cli(
      "convert --from tf-checkpoint " + z.prefix + " --arch tracking --out " + z.tmp + "/float",
      z.tmp + "/convert.log", &log));
  // Ignored and said so: Adam's two slots of each of the 252 variables, the beta powers and
  // global_step (507), and the other two levels' 168 variables.
  EXPECT_NE(
      log.find("tracking1: ignored 507 training-state tensor(s) (optimizer slots, beta powers, "
               "global_step) and 168 outside its scopes"),
      std::string::npos)
      << log;
  quant::TfCheckpoint ckpt;
  std::string error;
  ASSERT_EQ(ckpt.open(z.prefix, &error), Status::kOk) << error;
  for (int level = 1; level <= 3; ++level) {
    SCOPED_TRACE("level " + std::to_string(level));
    const std::string l = "tracking" + std::to_string(level);
    const std::vector<float> flow = z.input(l + "/flow_input");
    const std::vector<int64_t> d = z.dims(l + "/flow_input");
    const std::vector<float> flow_nhwc = og::nhwc_concat({&flow}, {d});
    const std::vector<float> depth_nhwc =
        nhwc_channels(flow_nhwc, 14, 9, 11);  // rendered depth near, far
    // motion: the converted file. predict_motion_samples [1,6,64] = 0.1 * hypothesis j in row j.
    std::vector<std::vector<float>> out;
    ASSERT_NO_FATAL_FAILURE(
        run_file(z.tmp + "/float/" + l + ".dtq", {flow_nhwc, depth_nhwc}, &out));
    std::vector<int64_t> s;
    const std::vector<float> samples = z.ref(l + "/predict_motion_samples", &s);
    ASSERT_EQ(samples.size(), 6u * 64u);
    std::vector<double> want(64 * 6);
    for (int j = 0; j < 64; ++j)
      for (int k = 0; k < 6; ++k)
        want[static_cast<size_t>(j * 6 + k)] = 10.0 * samples[static_cast<size_t>(k * 64 + j)];
    ASSERT_EQ(out.size(), 1u);
    EXPECT_LT(rel_error(out[0], want, l + " motion hypotheses"), kTol);
    // flows: the same checkpoint, built with the heads inference prunes (predict_flow3/0).
    quant::NetConfig cfg;
    cfg.arch = l;
    cfg.include_unused = true;
    cfg.tracking_flow3_output = true;
    quant::DtqWriter w;
    ASSERT_EQ(
        quant::build_network(
            cfg, quant::checkpoint_weight_source(&ckpt, std::make_shared<std::set<std::string>>()),
            &w, &error),
        Status::kOk)
        << error;
    std::vector<uint8_t> blob;
    quant::Graph g;
    quant::ModelBlob mb;
    ASSERT_EQ(mb.assign(w, &error), Status::kOk) << error;
    blob.assign(mb.data(), mb.data() + mb.size());
    ASSERT_EQ(quant::graph_from_bytes(blob, &g, &error), Status::kOk) << error;
    ASSERT_NO_FATAL_FAILURE(run_graph(g, {flow_nhwc, depth_nhwc}, &out));
    ASSERT_EQ(out.size(), 3u);
    const char* heads[] = {"predict_flow3", "predict_flow0"};
    for (int i = 0; i < 2; ++i) {
      const std::vector<float>& o = out[static_cast<size_t>(1 + i)];
      for (int far = 0; far < 2; ++far) {
        const std::string name = l + "/" + heads[i] + (far ? "_far" : "_near");
        const std::vector<float> r = z.ref(name, &s);
        EXPECT_LT(rel_error(nhwc_channels(o, 4, 2 * far, 2 * far + 2), nhwc(r, s, 100.0), name),
                  kTol);
      }
    }
  }
}

TEST(OriginalGolden, MappingSnapshotAllThreeNetworks) {
  Group z;
  ASSERT_NO_FATAL_FAILURE(z.open("mapping"));
  for (const char* arch : {"mapping_fb", "mapping_nb", "mapping_refine"}) {
    ASSERT_NO_FATAL_FAILURE(run_cli(std::string("convert --from tf-checkpoint ") + z.prefix +
                                        " --arch " + arch + " --resolution 64x48 --out " + z.tmp +
                                        "/" + arch + ".dtq",
                                    z.tmp + "/convert.log"));
  }
  const std::string a = "mapping_fb/";
  std::vector<std::vector<float>> out;
  std::vector<int64_t> s;
  {  // fixed band: r, s = |tanh r|, and the original head (1 - s) * 0.01 + s * 2.5
    const std::vector<float> image = z.input(a + "image"), cv = z.input(a + "cv");
    ASSERT_NO_FATAL_FAILURE(
        run_file(z.tmp + "/mapping_fb.dtq",
                 {og::nhwc_concat({&image, &cv}, {z.dims(a + "image"), z.dims(a + "cv")})}, &out));
    ASSERT_EQ(out.size(), 2u);
    const std::vector<float> raw = z.ref(a + "predict_depth0_raw", &s);
    EXPECT_LT(rel_error(out[0], nhwc(raw, s, 1.0), "fixed band r"), kTol);
    std::vector<double> tanh_r = nhwc(raw, s, 1.0);
    for (double& v : tanh_r) v = std::fabs(std::tanh(v));
    EXPECT_LT(rel_error(out[1], tanh_r, "fixed band |tanh r|"), kTol);
    std::vector<float> depth(out[1].size());
    for (size_t i = 0; i < depth.size(); ++i) depth[i] = 0.01f + 2.49f * out[1][i];
    EXPECT_LT(rel_error(depth, nhwc(z.ref(a + "predict_depth", &s), s, 1.0), "fixed band depth"),
              kTol);
  }
  {  // narrow band: learned cost and its soft-argmin over d_prev * linspace(0.8, 1.2, 32)
    const std::string b = "mapping_nb/";
    const std::vector<float> image = z.input(b + "image"), cv = z.input(b + "cv"),
                             d_prev = z.input(b + "d_prev");
    ASSERT_NO_FATAL_FAILURE(
        run_file(z.tmp + "/mapping_nb.dtq",
                 {og::nhwc_concat({&image, &cv}, {z.dims(b + "image"), z.dims(b + "cv")}),
                  og::nhwc_concat({&d_prev}, {z.dims(b + "d_prev")})},
                 &out));
    ASSERT_EQ(out.size(), 2u);
    EXPECT_LT(rel_error(out[0], nhwc(z.ref(b + "cost", &s), s, 1.0), "narrow band cost"), kTol);
    EXPECT_LT(rel_error(out[1], nhwc(z.ref(b + "predict_depth", &s), s, 1.0), "narrow band depth"),
              kTol);
  }
  {  // refinement: image, D_nb1, cost volume
    const std::string c = "mapping_refine/";
    const std::vector<float> image = z.input(c + "image"), depth = z.input(c + "depth"),
                             cv = z.input(c + "cv");
    ASSERT_NO_FATAL_FAILURE(
        run_file(z.tmp + "/mapping_refine.dtq",
                 {og::nhwc_concat({&image, &depth, &cv},
                                  {z.dims(c + "image"), z.dims(c + "depth"), z.dims(c + "cv")})},
                 &out));
    ASSERT_EQ(out.size(), 1u);
    EXPECT_LT(rel_error(out[0], nhwc(z.ref(c + "predict_depth", &s), s, 1.0), "refinement depth"),
              kTol);
  }
}

// The generator against values printed by train/golden_values.py (numpy), so a drift shows
// here by name before any checkpoint CRC does.
TEST(OriginalGolden, GeneratorMatchesPython) {
  EXPECT_EQ(og::name_key(""), 0xCBF29CE484222325ull);
  EXPECT_EQ(og::name_key("net_F1/flowdepth/conv0y/kernel"), 0x2d33ae067368f70aull);
  const std::vector<float> v = og::generate("net_F1/flowdepth/conv0y/kernel", 3, 0.25, 0.0);
  EXPECT_EQ(v, (std::vector<float>{-0x1.81814ap-3f, -0x1.7e908p-9f, -0x1.eee59ep-3f}));
  EXPECT_EQ(og::generate("inputs/x", 2, 0.5, 1.0),
            (std::vector<float>{0x1.2ca90ap+0f, 0x1.0301bep+0f}));
  EXPECT_EQ(og::generate("beta1_power", 1, 0.0, 0.9)[0], 0.9f);  // Adam's initial beta1 power
}

}  // namespace
}  // namespace deeptam
