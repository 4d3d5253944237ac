// Every golden fixture of shared/deeptam/fixtures, reproduced with EXACT float32 equality
// (bitwise; any NaN matches any NaN). The README states the evaluation order is reproducible
// for all files; lib/geometry follows it and is compiled with -ffp-contract=off.
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "deeptam/geometry/image_ops.h"
#include "deeptam/geometry/render.h"
#include "deeptam/geometry/rotation.h"
#include "tests/geometry/fixture_util.h"

namespace deeptam {
namespace geometry {
namespace {

using test::Fixture;

#define LOAD_OR_SKIP(name, fx)                                                         \
  Fixture fx;                                                                          \
  if (!test::load_fixture(name, &fx)) GTEST_SKIP() << "fixture " << name << " absent"; \
  ASSERT_TRUE(fx.ok)

Eigen::Vector3f vec3(const std::vector<float>& v, size_t row) {
  return {v[row * 3], v[row * 3 + 1], v[row * 3 + 2]};
}
NormalizedIntrinsics intr(const std::vector<float>& v, size_t row) {
  return {v[row * 4], v[row * 4 + 1], v[row * 4 + 2], v[row * 4 + 3]};
}

class Tkf2Fixture : public ::testing::TestWithParam<const char*> {};

TEST_P(Tkf2Fixture, NearAndFarPassesExact) {
  LOAD_OR_SKIP(GetParam(), fx);
  std::vector<int64_t> shape;
  const std::vector<float> image = fx.f("image", &shape);
  ASSERT_EQ(shape.size(), 4u);
  const auto n = static_cast<int32_t>(shape[0]), c = static_cast<int32_t>(shape[1]);
  const auto h = static_cast<int32_t>(shape[2]), w = static_cast<int32_t>(shape[3]);
  const std::vector<float> depth = fx.f("depth"), k = fx.f("intrinsics"), rot = fx.f("rotation"),
                           tr = fx.f("translation");
  EXPECT_EQ(fx.str("attr_rotation_format"), "angleaxis3");
  const float tau = fx.f("attr_depth_visible_threshold")[0];
  const bool inverse = fx.flag("attr_inverse_depth");
  const size_t plane = static_cast<size_t>(w) * static_cast<size_t>(h);
  std::vector<uint8_t> scratch(transfer_keyframe_scratch_bytes(w, h, c));
  for (const bool near : {true, false}) {
    const std::string sfx = near ? "_near" : "_far";
    const std::vector<float> want_img = fx.f("image2" + sfx), want_dep = fx.f("depth2" + sfx);
    for (int32_t b = 0; b < n; ++b) {
      std::vector<float> img2(plane * static_cast<size_t>(c)), dep2(plane);
      TransferOptions opt;
      opt.pass_near = near;
      opt.inverse_depth = inverse;
      opt.depth_visible_threshold = tau;
      const Eigen::Matrix3f R = angle_axis_to_rotation_matrix(vec3(rot, static_cast<size_t>(b)));
      ASSERT_EQ(
          transfer_keyframe(image.data() + static_cast<size_t>(b) * plane * static_cast<size_t>(c),
                            c, depth.data() + static_cast<size_t>(b) * plane, w, h,
                            intr(k, static_cast<size_t>(b)), R, vec3(tr, static_cast<size_t>(b)),
                            opt, img2.data(), dep2.data(), scratch.data(), scratch.size()),
          Status::kOk);
      const std::string what = std::string(GetParam()) + sfx + " b=" + std::to_string(b);
      DEEPTAM_EXPECT_EXACT(
          want_img.data() + static_cast<size_t>(b) * plane * static_cast<size_t>(c), img2.data(),
          plane * static_cast<size_t>(c), what + " image2");
      DEEPTAM_EXPECT_EXACT(want_dep.data() + static_cast<size_t>(b) * plane, dep2.data(), plane,
                           what + " depth2");
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    All, Tkf2Fixture,
    ::testing::Values("tkf2_h01_identity", "tkf2_h02_tx", "tkf2_h03_txy_neg", "tkf2_h04_rot",
                      "tkf2_h05_general", "tkf2_h06_behind", "tkf2_h07_zc_zero", "tkf2_h08_metric",
                      "tkf2_h09_threshold1", "tkf2_h10_batch2", "tkf2_r80_s1", "tkf2_r80_s2_behind",
                      "tkf2_r80_s4_identity", "tkf2_r160_s3_behind"),
    [](const ::testing::TestParamInfo<const char*>& i) { return std::string(i.param); });

class DtfFixture : public ::testing::TestWithParam<const char*> {};

TEST_P(DtfFixture, FlowExact) {
  LOAD_OR_SKIP(GetParam(), fx);
  std::vector<int64_t> shape;
  const std::vector<float> depth = fx.f("depth", &shape);
  ASSERT_EQ(shape.size(), 4u);
  const auto maps = static_cast<int32_t>(shape[0] * shape[1]);
  const auto h = static_cast<int32_t>(shape[2]), w = static_cast<int32_t>(shape[3]);
  const std::vector<float> k = fx.f("intrinsics"), rot = fx.f("rotation"), tr = fx.f("translation"),
                           want = fx.f("flow");
  const bool inverse = fx.flag("attr_inverse_depth"), normalize = fx.flag("attr_normalize_flow");
  const size_t plane = static_cast<size_t>(w) * static_cast<size_t>(h);
  ASSERT_EQ(want.size(), plane * 2 * static_cast<size_t>(maps));
  std::vector<float> flow(plane * 2);
  for (int32_t m = 0; m < maps; ++m) {
    const auto mi = static_cast<size_t>(m);
    ASSERT_EQ(depth_to_flow(depth.data() + mi * plane, w, h, intr(k, mi),
                            angle_axis_to_rotation_matrix(vec3(rot, mi)), vec3(tr, mi), inverse,
                            normalize, flow.data()),
              Status::kOk);
    DEEPTAM_EXPECT_EXACT(want.data() + mi * plane * 2, flow.data(), plane * 2,
                         std::string(GetParam()) + " map " + std::to_string(m));
  }
}

INSTANTIATE_TEST_SUITE_P(All, DtfFixture,
                         ::testing::Values("dtf_hand_batch", "dtf_hand_batch_normalized",
                                           "dtf_hand_batch_metric", "dtf_multiplane_b2d3",
                                           "dtf_r80_s1", "dtf_r160_s3_behind"),
                         [](const ::testing::TestParamInfo<const char*>& i) {
                           return std::string(i.param);
                         });

TEST(RotationFixture, AngleAxisToMatrixExact) {
  LOAD_OR_SKIP("rot_angle_axis_to_rotation_matrix", fx);
  const std::vector<float> aa = fx.f("aa"), want = fx.f("R");
  const size_t rows = aa.size() / 3;
  ASSERT_EQ(want.size(), rows * 9);
  for (size_t i = 0; i < rows; ++i) {
    const Eigen::Matrix3f R = angle_axis_to_rotation_matrix(vec3(aa, i));
    float got[9];
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) got[r * 3 + c] = R(r, c);
    DEEPTAM_EXPECT_EXACT(want.data() + i * 9, got, 9, "row " + std::to_string(i));
  }
}

TEST(RotationFixture, MatrixToAngleAxisExact) {
  LOAD_OR_SKIP("rot_rotation_matrix_to_angle_axis", fx);
  const std::vector<float> Rs = fx.f("R"), want = fx.f("aa");
  const size_t rows = want.size() / 3;
  ASSERT_EQ(Rs.size(), rows * 9);
  for (size_t i = 0; i < rows; ++i) {
    Eigen::Matrix3f R;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R(r, c) = Rs[i * 9 + static_cast<size_t>(r * 3 + c)];
    const Eigen::Vector3f aa = rotation_matrix_to_angle_axis(R);
    DEEPTAM_EXPECT_EXACT(want.data() + i * 3, aa.data(), 3, "row " + std::to_string(i));
  }
}

TEST(ReplaceNonfiniteFixture, BothValuesExact) {
  LOAD_OR_SKIP("replace_nonfinite", fx);
  const std::vector<float> x = fx.f("x");
  const std::pair<const char*, const char*> cases[] = {{"attr_value", "y"},
                                                       {"attr_value_b", "y_b"}};
  for (const auto& [attr, out] : cases) {
    const std::vector<float> want = fx.f(out);
    std::vector<float> y(x.size());
    replace_nonfinite(x.data(), x.size(), fx.f(attr)[0], y.data());
    DEEPTAM_EXPECT_EXACT(want.data(), y.data(), x.size(), out);
    std::vector<float> inplace = x;
    replace_nonfinite(inplace.data(), inplace.size(), fx.f(attr)[0], inplace.data());
    DEEPTAM_EXPECT_EXACT(want.data(), inplace.data(), x.size(), std::string(out) + " in place");
  }
}

}  // namespace
}  // namespace geometry
}  // namespace deeptam
