// scripts/get-original-weights.sh end to end, offline: tarballs laid out like the published ones
// (deeptam_tracker_weights/snapshot-300000, deeptam_mapper_weights/snapshot-800000), built from the
// original-graph golden checkpoints (tests/golden/original: TensorFlow's .index, the data shard
// regenerated), go through download check -> convert -> quantize -> model card, and
// `deeptam run --model deeptam-original` runs on the result. Needs the 7-Scenes data (skips
// without it). Minutes (full-width float calibration): label long, run by scripts/long-tests.sh
// original-weights, excluded from the host-release test preset (CI).
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "support/original_golden.h"

namespace deeptam {
namespace {

namespace og = test::original_golden;

std::string data_dir() {
  const char* env = std::getenv("DEEPTAM_DATA_DIR");
  return env != nullptr && env[0] != '\0' ? env : DEEPTAM_DATA_DIR_DEFAULT;
}

bool exists(const std::string& p) {
  struct stat st;
  return ::stat(p.c_str(), &st) == 0;
}

int sh(const std::string& cmd, const std::string& log, std::string* text) {
  const int rc = std::system((cmd + " >" + log + " 2>&1").c_str());
  std::ifstream f(log);
  text->assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  return rc;
}

// A temporary folder, removed when the test ends (also after a failed assertion).
struct TempDir {
  std::string path;
  TempDir() {
    char templ[] = "/tmp/original_weights_XXXXXX";
    if (::mkdtemp(templ) != nullptr) path = templ;
  }
  ~TempDir() {
    if (!path.empty()) std::system(("rm -rf '" + path + "'").c_str());
  }
};

TEST(OriginalWeights, ScriptRunsOfflineOnPublishedLayout) {
  const std::string seq = data_dir() + "/rgbd/7scenes_redkitchen_0000-0599";
  if (!exists(seq + "/associations.txt")) GTEST_SKIP() << "no " << seq << " (DEEPTAM_DATA_DIR)";
  TempDir dir;
  ASSERT_FALSE(dir.path.empty());
  const std::string& tmp = dir.path;
  std::string text, error, prefix;
  // The two snapshots, as the published tarballs hold them.
  const char* groups[][2] = {{"tracking", "deeptam_tracker_weights"},
                             {"mapping", "deeptam_mapper_weights"}};
  ASSERT_EQ(std::system(("mkdir -p " + tmp + "/src " + tmp + "/tarballs").c_str()), 0);
  for (const auto& g : groups) {
    const std::string fixture = std::string(DEEPTAM_SOURCE_DIR) + "/tests/golden/original/" + g[0];
    og::Spec spec;
    ASSERT_TRUE(og::read_spec(fixture, &spec, &error)) << error;
    const std::string dir = tmp + "/src/" + g[1];
    ASSERT_EQ(std::system(("mkdir -p " + dir).c_str()), 0);
    ASSERT_TRUE(og::rebuild_checkpoint(fixture, spec, dir, &prefix, &error)) << error;
    ASSERT_EQ(sh("tar -czf " + tmp + "/tarballs/" + g[1] + ".tgz -C " + tmp + "/src " + g[1],
                 tmp + "/tar.log", &text),
              0)
        << text;
  }
  // A checksum file as a user would keep it, then the script.
  ASSERT_EQ(
      sh("(cd " + tmp + "/tarballs && sha256sum *.tgz > ../SHA256SUMS)", tmp + "/sha.log", &text),
      0)
      << text;
  const std::string out = tmp + "/models/deeptam-original";
  const std::string script = std::string(DEEPTAM_SOURCE_DIR) + "/scripts/get-original-weights.sh";
  ASSERT_EQ(
      sh("bash " + script + " --from " + tmp + "/tarballs --sha256 " + tmp + "/SHA256SUMS --out " +
             out + " --calib " + seq + ":0:4 --deeptam " + DEEPTAM_CLI_PATH,
         tmp + "/script.log", &text),
      0)
      << text;
  for (const char* f :
       {"tracking1", "tracking2", "tracking3", "mapping_fb", "mapping_nb", "mapping_refine"}) {
    EXPECT_TRUE(exists(out + "/float/" + f + ".dtq")) << f;
    EXPECT_TRUE(exists(out + "/int8/" + f + ".dtq")) << f;
  }
  std::ifstream card(out + "/README.md");
  const std::string card_text((std::istreambuf_iterator<char>(card)),
                              std::istreambuf_iterator<char>());
  EXPECT_NE(card_text.find("deeptam_tracker_weights.tgz"), std::string::npos);
  EXPECT_NE(card_text.find("snapshot-800000"), std::string::npos);
  // The named model runs.
  ASSERT_EQ(sh("DEEPTAM_MODELS_DIR=" + tmp + "/models " + DEEPTAM_CLI_PATH +
                   " run --model deeptam-original --sequence " + seq + " --frames 0:5 --out " +
                   tmp + "/run",
               tmp + "/run.log", &text),
            0)
      << text;
  EXPECT_TRUE(exists(tmp + "/run/trajectory.txt")) << text;

  // A tarball without the expected members is refused, naming the member.
  ASSERT_EQ(sh("mkdir -p " + tmp + "/bad && cp " + tmp + "/tarballs/deeptam_mapper_weights.tgz " +
                   tmp + "/bad/ && tar -czf " + tmp + "/bad/deeptam_tracker_weights.tgz -C " + tmp +
                   "/src deeptam_mapper_weights",
               tmp + "/bad.log", &text),
            0)
      << text;
  EXPECT_NE(sh("bash " + script + " --from " + tmp + "/bad --out " + tmp + "/bad_out --deeptam " +
                   DEEPTAM_CLI_PATH,
               tmp + "/bad_script.log", &text),
            0);
  EXPECT_NE(text.find("has no deeptam_tracker_weights/snapshot-300000.index"), std::string::npos)
      << text;
}

}  // namespace
}  // namespace deeptam
