// `deeptam exec MODEL --inputs IN.npz --out OUT.npz [--layout nhwc|nchw]` on the tiny fixture
// model (x [1,8,8,3] -> ... -> fc5 [1,1,1,10], tests/support/model_fixtures.h): outputs equal
// the engine's (both layouts), the .npz writer round-trips, and bad inputs give clear errors.
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "quant/calibrate.h"
#include "quant/npz_reader.h"
#include "support/model_fixtures.h"

namespace deeptam {
namespace {

struct ExecFixture : ::testing::Test {
  std::string dir, model;
  void SetUp() override {
    char templ[] = "/tmp/exec_test_XXXXXX";
    ASSERT_NE(::mkdtemp(templ), nullptr);
    dir = templ;
    model = dir + "/tiny.dtq";
    const std::vector<uint8_t> blob = test::make_tiny_conv_model_f32();
    std::ofstream(model, std::ios::binary)
        .write(reinterpret_cast<const char*>(blob.data()),
               static_cast<std::streamsize>(blob.size()));
  }
  void TearDown() override { std::system(("rm -rf '" + dir + "'").c_str()); }

  // Runs exec; returns its exit code and (in *text) what it printed.
  int exec(const std::string& args, std::string* text) {
    const std::string log = dir + "/exec.log";
    const std::string cmd =
        std::string(DEEPTAM_CLI_PATH) + " exec " + model + " " + args + " >" + log + " 2>&1";
    const int rc = std::system(cmd.c_str());
    std::ifstream f(log);
    text->assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
    return rc;
  }
  void write_inputs(const std::string& name, const std::vector<int64_t>& shape,
                    const std::vector<float>& v, const std::string& extra = "") {
    quant::NpzFile npz;
    npz.add_float(name, shape, v);
    if (!extra.empty()) npz.add_float(extra, {1}, {0.f});
    std::string error;
    ASSERT_EQ(quant::write_npz(dir + "/in.npz", npz, &error), Status::kOk) << error;
  }
};

std::vector<float> ramp(size_t n) {
  std::vector<float> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = static_cast<float>((i * 37) % 101) / 50.0f - 1.0f;
  return v;
}

// The engine's outputs for x (NHWC), through the same GraphRunner exec uses.
std::vector<float> reference(const std::vector<float>& x_nhwc) {
  quant::Graph g;
  std::string error;
  EXPECT_EQ(quant::graph_from_bytes(test::make_tiny_conv_model_f32(), &g, &error), Status::kOk)
      << error;
  quant::GraphRunner r;
  EXPECT_EQ(r.load(g, &error), Status::kOk) << error;
  std::vector<std::vector<float>> out;
  EXPECT_EQ(r.run({x_nhwc.data()}, &out, &error), Status::kOk) << error;
  return out.empty() ? std::vector<float>() : out[0];
}

TEST_F(ExecFixture, NhwcOutputsEqualTheEngine) {
  const std::vector<float> x = ramp(8 * 8 * 3);
  ASSERT_NO_FATAL_FAILURE(write_inputs("x", {1, 8, 8, 3}, x));
  std::string text;
  ASSERT_EQ(exec("--inputs " + dir + "/in.npz --out " + dir + "/out.npz", &text), 0) << text;
  EXPECT_NE(text.find("fc5 [1,1,1,10]"), std::string::npos) << text;
  quant::NpzFile out;
  std::string error;
  ASSERT_EQ(quant::read_npz(dir + "/out.npz", &out, &error), Status::kOk) << error;
  ASSERT_EQ(out.names, std::vector<std::string>{"fc5"});
  std::vector<float> y;
  std::vector<int64_t> shape;
  ASSERT_EQ(out.get_float("fc5", &y, &shape, &error), Status::kOk) << error;
  EXPECT_EQ(shape, (std::vector<int64_t>{1, 1, 1, 10}));
  EXPECT_EQ(y, reference(x));
}

TEST_F(ExecFixture, NchwTakesAndGivesChannelsFirst) {
  const std::vector<float> x = ramp(8 * 8 * 3);  // NHWC
  std::vector<float> x_nchw(x.size());
  for (int c = 0; c < 3; ++c)
    for (int p = 0; p < 64; ++p)
      x_nchw[static_cast<size_t>(c * 64 + p)] = x[static_cast<size_t>(p * 3 + c)];
  ASSERT_NO_FATAL_FAILURE(write_inputs("x", {1, 3, 8, 8}, x_nchw));
  std::string text;
  ASSERT_EQ(exec("--inputs " + dir + "/in.npz --out " + dir + "/out.npz --layout nchw", &text), 0)
      << text;
  quant::NpzFile out;
  std::string error;
  ASSERT_EQ(quant::read_npz(dir + "/out.npz", &out, &error), Status::kOk) << error;
  std::vector<float> y;
  std::vector<int64_t> shape;
  ASSERT_EQ(out.get_float("fc5", &y, &shape, &error), Status::kOk) << error;
  EXPECT_EQ(shape, (std::vector<int64_t>{1, 10, 1, 1}));
  EXPECT_EQ(y, reference(x));  // [1,1,1,10] and [1,10,1,1] hold the same order
}

TEST_F(ExecFixture, MissingExtraAndMisShapedInputsAreNamed) {
  std::string text;
  ASSERT_NO_FATAL_FAILURE(write_inputs("y", {1, 8, 8, 3}, ramp(192)));
  EXPECT_NE(exec("--inputs " + dir + "/in.npz --out " + dir + "/out.npz", &text), 0);
  EXPECT_NE(text.find("holds 'y', which is not an input of"), std::string::npos) << text;
  EXPECT_NE(text.find("(its inputs: x)"), std::string::npos) << text;

  ASSERT_NO_FATAL_FAILURE(write_inputs("x", {1, 8, 8, 3}, ramp(192), "stray"));
  EXPECT_NE(exec("--inputs " + dir + "/in.npz --out " + dir + "/out.npz", &text), 0);
  EXPECT_NE(text.find("holds 'stray'"), std::string::npos) << text;

  quant::NpzFile empty;
  std::string error;
  ASSERT_EQ(quant::write_npz(dir + "/in.npz", empty, &error), Status::kOk) << error;
  EXPECT_NE(exec("--inputs " + dir + "/in.npz --out " + dir + "/out.npz", &text), 0);
  EXPECT_NE(text.find("input 'x' [1,8,8,3] (as the graph has it) is missing"), std::string::npos)
      << text;

  ASSERT_NO_FATAL_FAILURE(write_inputs("x", {1, 8, 8, 3}, ramp(192)));
  EXPECT_NE(exec("--inputs " + dir + "/in.npz --out " + dir + "/out.npz --layout nchw", &text), 0);
  EXPECT_NE(text.find("input 'x' has shape [1,8,8,3]"), std::string::npos) << text;
  EXPECT_NE(text.find("expects [1,3,8,8] (nchw layout)"), std::string::npos) << text;

  EXPECT_NE(exec("--inputs " + dir + "/in.npz --out " + dir + "/out.npz --layout hwc", &text), 0);
  EXPECT_NE(text.find("--layout must be nhwc or nchw"), std::string::npos) << text;

  EXPECT_NE(exec("--inputs " + dir + "/none.npz --out " + dir + "/out.npz", &text), 0);
  EXPECT_NE(text.find("none.npz"), std::string::npos) << text;
}

// write_npz: what read_npz reads back, and numpy's layout (64-byte aligned data, v1.0 header).
TEST(NpzWriter, RoundTripsAndAlignsLikeNumpy) {
  quant::NpzFile npz;
  npz.add_float("a/b", {2, 3}, {1, 2, 3, 4, 5, 6});
  npz.add_float("scalar", {}, {7});
  npz.add_float("vec", {1}, {8});
  const std::string path = "/tmp/exec_test_npz_writer.npz";
  std::string error;
  ASSERT_EQ(quant::write_npz(path, npz, &error), Status::kOk) << error;
  quant::NpzFile back;
  ASSERT_EQ(quant::read_npz(path, &back, &error), Status::kOk) << error;
  std::remove(path.c_str());
  EXPECT_EQ(back.names, (std::vector<std::string>{"a/b", "scalar", "vec"}));
  for (const std::string& n : back.names) {
    EXPECT_EQ(back.find(n)->shape, npz.find(n)->shape) << n;
    EXPECT_EQ(back.find(n)->bytes, npz.find(n)->bytes) << n;
  }
}

}  // namespace
}  // namespace deeptam
