// The JSON of `deeptam info`, `eval`, `bench` and the quantization reports (issue #24,
// acceptance 4) parses whatever the figures and strings in it are: NaN and infinities become
// null, quotes, backslashes and control characters are escaped, bytes that are not UTF-8 are
// replaced. Unit level (host/io/json_out, host/eval's and quant/report's printers fed odd data)
// and end to end (`deeptam info`, `bench --project`, `bench --mapping`, `bench --layers`, `eval
// traj`, `eval depth` on files and folders with odd names). DEEPTAM_CLI=PATH runs another
// `deeptam` program (an older build, to see the test fail).
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "host/eval/eval_json.h"
#include "host/io/json_out.h"
#include "quant/report.h"

namespace deeptam {
namespace {

using nlohmann::json;

const double kNan = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();
// A quote, a backslash, a tab, a newline, a bell, DEL and a byte that is not UTF-8.
const std::string kOdd = std::string(
    "a\"b\\c\td\ne\x07"
    "f\x7f"
    "g\xff"
    "h");
// What kOdd reads back as: the invalid byte replaced by U+FFFD.
const std::string kOddParsed = std::string(
    "a\"b\\c\td\ne\x07"
    "f\x7f"
    "g\xef\xbf\xbd"
    "h");

// Parses `text` (which must be one JSON value and nothing else).
json parse(const std::string& text) {
  json j;
  EXPECT_NO_THROW(j = json::parse(text)) << text;
  return j;
}

TEST(JsonOut, NonFiniteNumbersAreNullAndStringsEscaped) {
  const io::Json doc = {{"nan", io::json_number(kNan)},
                        {"inf", io::json_number(-kInf, "%.4g")},
                        {"raw_nan", kNan},
                        {"not_measured", io::json_measured(-1)},
                        {"measured", io::json_measured(12.34567)},
                        {kOdd, kOdd},
                        {"rows", {{{"name", kOdd}, {"v", kNan}}, {{"name", ""}, {"v", 1}}}}};
  for (const std::string& text : {io::json_document(doc), io::json_line(doc)}) {
    const json j = parse(text);
    EXPECT_TRUE(j["nan"].is_null());
    EXPECT_TRUE(j["inf"].is_null());
    EXPECT_TRUE(j["raw_nan"].is_null());
    EXPECT_TRUE(j["not_measured"].is_null());
    EXPECT_DOUBLE_EQ(j["measured"].get<double>(), 12.35);  // four significant digits
    EXPECT_EQ(j[kOddParsed].get<std::string>(), kOddParsed);
    EXPECT_EQ(j["rows"][0]["name"].get<std::string>(), kOddParsed);
    EXPECT_TRUE(j["rows"][0]["v"].is_null());
  }
  EXPECT_EQ(io::measured_text(kNan), "null");
  EXPECT_EQ(io::measured_text(0.5, "%.3f"), "0.500");
}

TEST(JsonOut, DocumentLayoutKeepsKeyOrder) {
  const io::Json doc = {{"b", 1}, {"a", {{"y", 2}, {"x", 3}}}, {"rows", {{{"k", 1}}, {{"k", 2}}}}};
  EXPECT_EQ(io::json_document(doc),
            "{\n  \"b\": 1,\n  \"a\": {\"y\": 2, \"x\": 3},\n  \"rows\": [\n    {\"k\": 1},\n"
            "    {\"k\": 2}\n  ]\n}\n");
}

TEST(JsonPrinters, QuantizationReportWithNanAndOddNames) {
  quant::QuantReport r;
  r.method = kOdd;
  r.num_samples = 2;
  quant::LayerReport l;
  l.quant.op_name = kOdd;
  l.quant.float_tensor = "t\"1";
  l.quant.int8_tensor = "t\n2";
  l.quant.observed_min = -kInf;
  l.quant.scale = std::numeric_limits<float>::quiet_NaN();
  l.quant.has_weights = true;
  l.quant.weight_max = kNan;
  l.sqnr_db = kNan;
  l.is_output = true;
  r.layers = {l, l};
  const json j = parse(quant::report_json(r));
  EXPECT_EQ(j["method"].get<std::string>(), kOddParsed);
  EXPECT_TRUE(j["min_output_sqnr_db"].is_null() || j["min_output_sqnr_db"].is_number());
  ASSERT_EQ(j["layers"].size(), 2u);
  EXPECT_EQ(j["layers"][1]["name"].get<std::string>(), kOddParsed);
  EXPECT_EQ(j["layers"][0]["int8_tensor"].get<std::string>(), "t\n2");
  EXPECT_TRUE(j["layers"][0]["sqnr_db"].is_null());
  EXPECT_TRUE(j["layers"][0]["observed_min"].is_null());
  EXPECT_TRUE(j["layers"][0]["scale"].is_null());
  EXPECT_TRUE(j["layers"][0]["weight_max"].is_null());

  quant::EndTaskFigures f, q;
  f.model = "float32";
  f.has_tracking = q.has_tracking = true;
  f.rpe_trans_m = 0;  // score: 0 / max(0, 1e-12) = 0; NaN below
  q.model = kOdd;
  q.rpe_trans_vs_float_m = kNan;
  q.depth_l1_rel = kInf;
  const json e = parse(quant::end_task_json({f, q}));
  ASSERT_EQ(e["rows"].size(), 2u);
  EXPECT_EQ(e["rows"][1]["model"].get<std::string>(), kOddParsed);
  EXPECT_TRUE(e["rows"][1]["rpe_trans_vs_float_m"].is_null());
  EXPECT_TRUE(e["rows"][1]["depth_l1_rel"].is_null());
  EXPECT_TRUE(e["rows"][1]["score"].is_null());
  EXPECT_TRUE(e["best"].is_string());
}

TEST(JsonPrinters, EvaluationWithNanFigures) {
  eval::EvalResult r;
  r.gt_poses = 3;
  r.ate.error.count = 2;
  r.ate.error.rmse = kNan;
  r.ate.R(0, 1) = kNan;
  r.ate.t.x() = kInf;
  r.rpe_second.trans.count = 1;
  r.drift_m_per_s = kNan;
  eval::EvalOptions o;
  o.rpe_delta_s = kNan;
  const json j = parse(io::json_document(eval::trajectory_json(r, o)));
  EXPECT_EQ(j["gt_poses"].get<int>(), 3);
  EXPECT_TRUE(j["ate"]["trans_m"]["rmse"].is_null());
  EXPECT_TRUE(j["ate"]["R"][1].is_null());
  EXPECT_DOUBLE_EQ(j["ate"]["R"][0].get<double>(), 1.0);
  EXPECT_TRUE(j["ate"]["t"][0].is_null());
  EXPECT_TRUE(j["rpe_delta_s"].is_null());
  EXPECT_TRUE(j["drift_m_per_s"].is_null());
  EXPECT_TRUE(j["rpe_1frame"]["trans_m"]["mean"].is_null());  // no pairs

  eval::DepthMetrics m;
  m.count = 4;
  m.sc_inv = kNan;
  m.rmse = -kInf;
  m.delta1 = 0.25;
  const json d = parse(io::json_line(eval::depth_metrics_json(m)));
  EXPECT_EQ(d["pixels"].get<int>(), 4);
  EXPECT_TRUE(d["sc_inv"].is_null());
  EXPECT_TRUE(d["rmse"].is_null());
  EXPECT_DOUBLE_EQ(d["delta1"].get<double>(), 0.25);
}

// ---- end to end: the commands on odd file and folder names ---------------------------------

// This process's scratch folder (removed at the end) and a fresh folder inside it.
std::string g_root;

std::string temp_dir() {
  if (g_root.empty()) {
    char tmpl[] = "/tmp/deeptam_json_reports_XXXXXX";
    const char* d = mkdtemp(tmpl);
    g_root = d != nullptr ? d : "/tmp";
  }
  static int n = 0;
  const std::string dir = g_root + "/" + std::to_string(n++);
  EXPECT_EQ(mkdir(dir.c_str(), 0755), 0) << dir;
  return dir;
}

class RemoveScratch : public ::testing::Environment {
 public:
  void TearDown() override {
    if (g_root.rfind("/tmp/deeptam_json_reports_", 0) == 0) {
      EXPECT_EQ(std::system(("rm -rf '" + g_root + "'").c_str()), 0);
    }
  }
};
const ::testing::Environment* const kRemoveScratch =
    ::testing::AddGlobalTestEnvironment(new RemoveScratch);

std::string deeptam() {
  const char* env = std::getenv("DEEPTAM_CLI");
  return env != nullptr && env[0] != '\0' ? env : DEEPTAM_CLI_PATH;
}

// A folder name with a quote, a tab and a backslash, inside a fresh temporary folder.
std::string odd_dir() {
  const std::string dir = temp_dir() + "/m\"o\td\\el";
  EXPECT_EQ(std::system(("mkdir -p '" + dir + "'").c_str()), 0);
  return dir;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// `deeptam ARGS` (shell words) with stdout parsed as JSON; exit status 0 expected.
json run_json(const std::string& args) {
  const std::string out = temp_dir() + "/out.json";
  const std::string cmd = deeptam() + " " + args + " > " + out + " 2>/dev/null";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  return parse(read_text(out));
}

std::string quoted(const std::string& s) { return "'" + s + "'"; }

const std::string kModels = std::string(DEEPTAM_SOURCE_DIR) + "/models/deeptam-edge/int8";

TEST(JsonCommands, InfoAndBenchProjectOnOddNames) {
  const std::string dir = odd_dir();
  ASSERT_EQ(std::system(("cp " + kModels + "/*.dtq " + quoted(dir)).c_str()), 0);
  const json info = run_json("info " + quoted(dir + "/tracking1.dtq") + " --json");
  EXPECT_EQ(info["file"].get<std::string>(), dir + "/tracking1.dtq");
  EXPECT_GT(info["ops"].size(), 0u);
  EXPECT_TRUE(info["meta"].is_object());
  const json arch = run_json("info --arch tracking --width 0.25 --json");
  EXPECT_EQ(arch["levels"].size(), 3u);
  // The folder's name reaches the JSON as the model's source.
  const json p = run_json("bench --project cortex-a76 --project-model " + quoted(dir) + " --json");
  EXPECT_EQ(p["model"]["source"].get<std::string>().rfind(dir + " (", 0), 0u) << p.dump();
  EXPECT_GT(p["tracking"]["nets"][0]["macs"].get<long long>(), 0);
  EXPECT_TRUE(p["targets"]["keyframe_lt_1s"].is_boolean());
}

TEST(JsonCommands, BenchMappingAndLayers) {
  const json m = run_json(
      "bench --mapping --mapping-width 0.125 --mapping-labels 8 --mapping-resolutions half "
      "--mapping-frames 1 --mapping-repeats 1 --mapping-nb-iterations 1 --json");
  ASSERT_EQ(m["rows"].size(), 1u);
  EXPECT_GT(m["rows"][0]["macs_total"].get<long long>(), 0);
  const json l = run_json("bench --layers --nets tracking1 --rounds 1 --min-ms 1 --peers --json");
  ASSERT_GT(l["layers"].size(), 0u);
  EXPECT_TRUE(l["layers"][0].contains("ratio_vs_onednn"));  // null without oneDNN
}

TEST(JsonCommands, EvalTrajAndDepthOnOddNames) {
  const std::string dir = odd_dir();
  {
    std::ofstream gt(dir + "/gt.txt"), est(dir + "/est.txt");
    for (int i = 0; i < 60; ++i) {
      const double t = i / 30.0;
      gt << t << " " << std::sin(t) << " 0 " << std::cos(t) << " 0 0 0 1\n";
      est << t << " " << std::sin(t) + 0.01 * std::sin(i) << " 0 " << std::cos(t) << " 0 0 0 1\n";
    }
  }
  const json t = run_json("eval traj --gt " + quoted(dir + "/gt.txt") + " --est " +
                          quoted(dir + "/est.txt") + " --json");
  EXPECT_EQ(t["gt_poses"].get<int>(), 60);
  EXPECT_GT(t["ate"]["trans_m"]["rmse"].get<double>(), 0.0);
  // Depth: a rendered sequence, its own depth maps as the estimate.
  const std::string seq = dir + "/seq";
  ASSERT_EQ(std::system((deeptam() +
                         " render --scenes 1 --frames 2 --size 64x48 "
                         "--seed 3 --threads 1 --quiet --out " +
                         quoted(seq) + " > /dev/null 2>&1")
                            .c_str()),
            0);
  ASSERT_EQ(std::system(("mkdir " + quoted(dir + "/kf") + " && cp \"$(ls -d " + quoted(seq) +
                         "/scene_0000/depth/* | head -1)\" " + quoted(dir + "/kf/000000.depth.png"))
                            .c_str()),
            0);
  const json d = run_json("eval depth --gt " + quoted(seq + "/scene_0000") + " --est " +
                          quoted(dir + "/kf") + " --json");
  ASSERT_EQ(d["keyframes"].size(), 1u);
  EXPECT_GT(d["mean_over_keyframes"]["pixels"].get<long long>(), 0);
  EXPECT_EQ(d["keyframes_evaluated"].get<int>(), 1);
}

}  // namespace
}  // namespace deeptam
