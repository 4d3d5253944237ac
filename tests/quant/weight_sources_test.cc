// Weight sources of `deeptam convert`: the same network built from an .npz and from a TF
// checkpoint holding the same variables is bit-identical; missing, mis-shaped and unknown
// variables give errors that name them.
#include "quant/weight_sources.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "support/tf_bundle_writer.h"

namespace deeptam {
namespace quant {
namespace {

namespace fs = std::filesystem;

std::string fixture(const char* name) {
  return std::string(DEEPTAM_SOURCE_DIR) + "/tests/golden/fixtures/" + name;
}

NetConfig level1_config() {
  NetConfig cfg;
  cfg.arch = "tracking1";
  cfg.width = 0.125;  // the width train/make_golden.py used
  return cfg;
}

std::vector<uint8_t> build_bytes(const NetConfig& cfg, const WeightSource& ws) {
  DtqWriter w;
  std::string error;
  EXPECT_EQ(build_network(cfg, ws, &w, &error), Status::kOk) << error;
  std::vector<uint8_t> bytes;
  EXPECT_EQ(w.serialize(&bytes, &error), Status::kOk) << error;
  return bytes;
}

TEST(WeightSources, NpzAndTfCheckpointGiveTheSameModel) {
  NpzFile npz;
  std::string error;
  ASSERT_EQ(read_npz(fixture("tracking_level1.npz"), &npz, &error), Status::kOk) << error;
  UsedNames used_npz = std::make_shared<std::set<std::string>>();
  const std::vector<uint8_t> a = build_bytes(level1_config(), npz_weight_source(&npz, used_npz));

  std::map<std::string, std::pair<std::vector<int64_t>, std::vector<float>>> vars;
  for (const std::string& name : npz.names) {
    if (name.rfind("net_", 0) != 0) continue;
    std::vector<float> v;
    std::vector<int64_t> shape;
    ASSERT_EQ(npz.get_float(name, &v, &shape, &error), Status::kOk) << error;
    vars[name] = {shape, v};
  }
  vars["net_F1/flowdepth/conv0y/kernel/Adam"] = {{1}, {0.f}};  // optimizer state: ignored
  const fs::path dir = fs::temp_directory_path() / ("deeptam_ws_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string prefix = (dir / "model.ckpt").string();
  ASSERT_TRUE(test::tf_bundle::write_float_bundle(prefix, vars));
  TfCheckpoint ckpt;
  ASSERT_EQ(ckpt.open(prefix, &error), Status::kOk) << error;
  UsedNames used_ckpt = std::make_shared<std::set<std::string>>();
  const std::vector<uint8_t> b =
      build_bytes(level1_config(), checkpoint_weight_source(&ckpt, used_ckpt));
  fs::remove_all(dir);
  EXPECT_EQ(a, b);
  EXPECT_EQ(*used_npz, *used_ckpt);
  EXPECT_EQ(used_npz->size(), 80u);  // predict_flow0 is pruned at inference
}

TEST(WeightSources, MissingAndMisShapedVariablesAreNamed) {
  NpzFile npz;
  std::string error;
  ASSERT_EQ(read_npz(fixture("tracking_level1.npz"), &npz, &error), Status::kOk) << error;
  WeightSource ws = npz_weight_source(&npz, std::make_shared<std::set<std::string>>());
  std::vector<float> v;
  EXPECT_EQ(ws("net_F1/flowdepth/conv0y/kernel", {3, 1, 14, 6}, &v, &error),
            Status::kInvalidArgument);
  EXPECT_NE(error.find("variable 'net_F1/flowdepth/conv0y/kernel': the network expects "
                       "[3,1,14,6], the file has [3,1,14,3]"),
            std::string::npos)
      << error;
  EXPECT_EQ(ws("net_F1/flowdepth/nope/kernel", {1}, &v, &error), Status::kInvalidArgument);
  EXPECT_NE(error.find("missing variable 'net_F1/flowdepth/nope/kernel'"), std::string::npos)
      << error;

  DtqWriter w;
  NetConfig wrong = level1_config();
  wrong.width = 0.25;
  EXPECT_EQ(build_network(wrong, ws, &w, &error), Status::kInvalidArgument);
  EXPECT_NE(error.find("the network expects"), std::string::npos) << error;
}

TEST(WeightSources, UnknownVariablesAreListedOptimizerStateAndOtherNetworksAreNot) {
  const std::set<std::string> used = {"net_F1/flowdepth/conv0y/kernel"};
  const std::vector<std::string> all = {"net_F1/flowdepth/conv0y/kernel",
                                        "net_F1/flowdepth/conv0y/kernel/Adam",
                                        "net_F1/flowdepth/conv0y/kernel/Adam_1",
                                        "net_F1/flowdepth/typo/kernel",
                                        "net_F2/flowdepth/conv0y/kernel",
                                        "global_step",
                                        "beta1_power",
                                        "net_M1/motion/extra/bias"};
  EXPECT_EQ(unknown_variables(all, used, "tracking1"),
            (std::vector<std::string>{"net_F1/flowdepth/typo/kernel", "net_M1/motion/extra/bias"}));
  EXPECT_EQ(unknown_variables({"net_D_iter_D_refine/net_D_single_refine/x/kernel",
                               "net_D_iter_D_refine/depth_encoder/y/kernel"},
                              {}, "mapping_nb"),
            (std::vector<std::string>{"net_D_iter_D_refine/depth_encoder/y/kernel"}));
}

}  // namespace
}  // namespace quant
}  // namespace deeptam
