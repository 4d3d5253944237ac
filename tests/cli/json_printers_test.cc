// The JSON of `deeptam run` (summary.json) and `deeptam simulate --json` parses whatever the
// strings and numbers in it are (issue #24, acceptance 4): a model folder and a sequence folder
// whose names hold quotes, a backslash, control characters and a byte that is not UTF-8, a bad
// frame whose message names such a file, and figures that are infinite or NaN (null).
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "quant/deeptam_graphs.h"

namespace {

using nlohmann::json;

// Quotes, a backslash, TAB, a newline, U+0001, DEL and 0xff (not UTF-8).
const std::string kOdd = std::string("q\"u\\o\tt\ne\x01") + "\x7f" + "\xff";
// What a parser gives back for kOdd: 0xff is written as U+FFFD.
const std::string kOddParsed = std::string("q\"u\\o\tt\ne\x01") + "\x7f" + "\xef\xbf\xbd";

std::string g_tmp;  // this process's folder, removed at the end

std::string tmp_dir() {
  if (g_tmp.empty()) {
    char tmpl[] = "/tmp/deeptam_json_printers_XXXXXX";
    const char* d = mkdtemp(tmpl);
    g_tmp = d != nullptr ? d : "";
  }
  return g_tmp;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string shell_quoted(const std::string& s) {
  std::string o = "'";
  for (char c : s) o += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return o + "'";
}

// The program under test: DEEPTAM_CLI (e.g. another build of it), else this build's.
std::string cli_path() {
  const char* env = std::getenv("DEEPTAM_CLI");
  return env != nullptr && *env != '\0' ? env : DEEPTAM_CLI_PATH;
}

// `deeptam ARGS`; its stdout, stderr and exit status.
int deeptam(const std::string& args, std::string* out, std::string* err) {
  const std::string o = tmp_dir() + "/stdout", e = tmp_dir() + "/stderr";
  const int rc = std::system((cli_path() + " " + args + " > " + o + " 2> " + e).c_str());
  *out = read_file(o);
  *err = read_file(e);
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

// A folder named kOdd holding the six networks with random weights (width 0.125, 8 labels).
const std::string& odd_model_dir() {
  static std::string dir;
  if (!dir.empty()) return dir;
  const std::string d = tmp_dir() + "/model " + kOdd;
  if (mkdir(d.c_str(), 0755) != 0) return dir;
  for (const char* arch :
       {"tracking1", "tracking2", "tracking3", "mapping_fb", "mapping_nb", "mapping_refine"}) {
    deeptam::quant::NetConfig cfg;
    cfg.arch = arch;
    cfg.width = 0.125;
    cfg.labels = 8;
    deeptam::quant::DtqWriter w;
    deeptam::quant::ModelBlob blob;
    std::string error;
    if (deeptam::quant::build_network(cfg, deeptam::quant::random_weights(1), &w, &error) !=
            deeptam::Status::kOk ||
        blob.assign(w, &error) != deeptam::Status::kOk) {
      return dir;
    }
    std::ofstream(d + "/" + arch + ".dtq", std::ios::binary)
        .write(reinterpret_cast<const char*>(blob.data()),
               static_cast<std::streamsize>(blob.size()));
  }
  dir = d;
  return dir;
}

// A rendered 12-frame sequence (TUM layout, ground truth) in a folder named kOdd, its frame 5
// cut in half (a bad frame whose message names it).
const std::string& odd_sequence() {
  static std::string seq;
  if (!seq.empty()) return seq;
  const std::string render = tmp_dir() + "/render " + kOdd;
  std::string out, err;
  if (deeptam("render --scenes 1 --frames 12 --size 64x48 --seed 3 --threads 1 --quiet --out " +
                  shell_quoted(render),
              &out, &err) != 0) {
    return seq;
  }
  seq = render + "/scene_0000";
  return seq;
}

std::string cut_frame(const std::string& seq, int index) {
  std::ifstream list(seq + "/rgb.txt");
  std::string line;
  int n = 0;
  while (std::getline(list, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (n++ != index) continue;
    const std::string rel = line.substr(line.find(' ') + 1);
    const std::string png = read_file(seq + "/" + rel);
    std::ofstream(seq + "/" + rel, std::ios::binary)
        .write(png.data(), static_cast<std::streamsize>(png.size() / 2));
    return rel;
  }
  return "";
}

class RemoveTmp : public ::testing::Environment {
 public:
  void TearDown() override {
    if (!g_tmp.empty()) EXPECT_EQ(std::system(("rm -rf " + shell_quoted(g_tmp)).c_str()), 0);
  }
};
::testing::Environment* const kRemoveTmp = ::testing::AddGlobalTestEnvironment(new RemoveTmp);

TEST(JsonPrinters, RunSummaryParsesWithOddNamesABadFrameAndNaN) {
  ASSERT_FALSE(odd_model_dir().empty());
  ASSERT_FALSE(odd_sequence().empty());
  const std::string bad = cut_frame(odd_sequence(), 5);
  ASSERT_FALSE(bad.empty());
  const std::string out_dir = tmp_dir() + "/run";
  std::string out, err;
  ASSERT_EQ(deeptam("run --tracking-only --quiet --keyframe-angle nan --sequence " +
                        shell_quoted(odd_sequence()) + " --model " + shell_quoted(odd_model_dir()) +
                        " --out " + shell_quoted(out_dir),
                    &out, &err),
            0)
      << err;
  const std::string text = read_file(out_dir + "/summary.json");
  json js;
  ASSERT_NO_THROW(js = json::parse(text)) << text;
  EXPECT_EQ(js["status"], "complete");
  EXPECT_EQ(js["sequence"], tmp_dir() + "/render " + kOddParsed + "/scene_0000") << text;
  EXPECT_EQ(js["model"], tmp_dir() + "/model " + kOddParsed) << text;
  EXPECT_EQ(js["bad_frames"], 1) << text;
  ASSERT_EQ(js["bad_frame_messages"].size(), 1u) << text;
  EXPECT_NE(js["bad_frame_messages"][0].get<std::string>().find(kOddParsed + "/scene_0000/" + bad),
            std::string::npos)
      << text;
  EXPECT_TRUE(js["keyframe_angle_deg"].is_null()) << text;  // NaN
  EXPECT_EQ(js["frames"], 11) << text;
}

TEST(JsonPrinters, SimulateJsonParsesWithAnOddModelNameAndInfiniteRate) {
  ASSERT_FALSE(odd_model_dir().empty());
  ASSERT_FALSE(odd_sequence().empty());
  std::string out, err;
  // Frames 0..4: simulate has no bad-frame policy, and the run test (in the same process when
  // the binary runs all tests) cuts frame 5.
  ASSERT_EQ(deeptam("simulate --board cortex-a76 --quiet --json --frames 0:4 --camera-hz inf "
                    "--sequence " +
                        shell_quoted(odd_sequence()) + " --model " + shell_quoted(odd_model_dir()),
                    &out, &err),
            0)
      << err;
  json js;
  ASSERT_NO_THROW(js = json::parse(out)) << out;
  EXPECT_EQ(js["model"], tmp_dir() + "/model " + kOddParsed) << out;
  EXPECT_EQ(js["frames"], 5) << out;
  EXPECT_EQ(js["status"], "complete") << out;
  // Frames at an infinite rate: the replay's frame rate is not finite.
  EXPECT_TRUE(js["projected_tracking_fps"].is_null()) << out;
}

TEST(JsonPrinters, SimulateJsonOfAModelThatDoesNotFitParses) {
  ASSERT_FALSE(odd_model_dir().empty());
  ASSERT_FALSE(odd_sequence().empty());
  std::string out, err;
  EXPECT_EQ(deeptam("simulate --board cortex-a55 --mem 0.001 --quiet --json --sequence " +
                        shell_quoted(odd_sequence()) + " --model " + shell_quoted(odd_model_dir()),
                    &out, &err),
            1);
  json js;
  ASSERT_NO_THROW(js = json::parse(out)) << out;
  EXPECT_EQ(js["fits_memory"], false) << out;
  EXPECT_TRUE(js["projected_tracking_fps"].is_null()) << out;
}

}  // namespace
