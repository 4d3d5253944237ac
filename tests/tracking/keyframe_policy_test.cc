// Keyframe policy (docs/design.md §6.4): each rule fires exactly past its threshold, in the
// reference's order; and the hypothesis combination (§5.4) on hand-made hypotheses.
#include <gtest/gtest.h>

#include <cmath>

#include "deeptam/tracking/tracker.h"

namespace deeptam {
namespace tracking {
namespace {

using geometry::Se3;

constexpr double kPi = 3.14159265358979323846;

// World-to-camera pose with camera centre c and rotation R (camera-to-world R_c2w = Rᵀ).
Se3 pose_at(const Eigen::Vector3d& c, const Eigen::Matrix3d& R = Eigen::Matrix3d::Identity()) {
  Se3 p;
  p.R = R;
  p.t = -R * c;
  return p;
}

Eigen::Matrix3d rot(const Eigen::Vector3d& axis, double deg) {
  return geometry::angle_axis_to_rotation_matrix(
      Eigen::Vector3d(axis.normalized() * deg * kPi / 180));
}

TEST(KeyframePolicy, DistanceThreshold) {
  const KeyframePolicy p;  // 0.15 m, 6 deg, valid-pixel ratio 0.5/3
  const Se3 key = pose_at({0.0, 0.0, 0.0});
  EXPECT_EQ(KeyframePolicy::centre_distance(key, pose_at({0.15, 0, 0})), 0.15);
  EXPECT_EQ(p.evaluate(key, pose_at({0.15, 0, 0}), 100, 100), KeyframeReason::kNone);
  EXPECT_EQ(p.evaluate(key, pose_at({0.15 + 1e-9, 0, 0}), 100, 100), KeyframeReason::kDistance);
  EXPECT_EQ(p.evaluate(key, pose_at({0, -0.1500001, 0}), 100, 100), KeyframeReason::kDistance);
  EXPECT_EQ(p.evaluate(key, pose_at({0, 0, 0.1499999}), 100, 100), KeyframeReason::kNone);
  // The centre, not the translation vector: a pure rotation about the centre moves nothing.
  const Se3 key2 = pose_at({1.0, 2.0, 3.0});
  EXPECT_EQ(p.evaluate(key2, pose_at({1.0, 2.0, 3.0}, rot({0, 0, 1}, 30)), 100, 100),
            KeyframeReason::kNone);  // roll about the optical axis: no rule fires
  KeyframePolicyOptions o;
  o.distance_threshold_m = 0.05;
  EXPECT_EQ(KeyframePolicy(o).evaluate(key, pose_at({0.06, 0, 0}), 100, 100),
            KeyframeReason::kDistance);
}

TEST(KeyframePolicy, AngleThreshold) {
  const KeyframePolicy p;
  const Se3 key = pose_at({0, 0, 0});
  for (const Eigen::Vector3d axis :
       {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(1, 1, 0)}) {
    EXPECT_NEAR(KeyframePolicy::optical_axis_angle_deg(key, pose_at({0, 0, 0}, rot(axis, 6.0))),
                6.0, 1e-9);
    EXPECT_EQ(p.evaluate(key, pose_at({0, 0, 0}, rot(axis, 6.0 - 1e-6)), 100, 100),
              KeyframeReason::kNone);
    EXPECT_EQ(p.evaluate(key, pose_at({0, 0, 0}, rot(axis, 6.0 + 1e-6)), 100, 100),
              KeyframeReason::kAngle);
  }
  // Roll is ignored; beyond 90 degrees the angle saturates at 90.
  EXPECT_NEAR(KeyframePolicy::optical_axis_angle_deg(key, pose_at({0, 0, 0}, rot({0, 0, 1}, 45))),
              0.0, 1e-6);
  EXPECT_EQ(KeyframePolicy::optical_axis_angle_deg(key, pose_at({0, 0, 0}, rot({1, 0, 0}, 135))),
            90.0);
  // Distance is checked first.
  EXPECT_EQ(p.evaluate(key, pose_at({0.2, 0, 0}, rot({1, 0, 0}, 10)), 100, 100),
            KeyframeReason::kDistance);
  KeyframePolicyOptions o;
  o.angle_threshold_deg = 2.0;
  EXPECT_EQ(KeyframePolicy(o).evaluate(key, pose_at({0, 0, 0}, rot({0, 1, 0}, 2.1)), 100, 100),
            KeyframeReason::kAngle);
}

TEST(KeyframePolicy, ValidPixelRuleCountsPixels) {
  const KeyframePolicy p;  // ratio 0.5/3 on pixels: the reference's effective threshold
  const Se3 key = pose_at({0, 0, 0});
  // 600 valid keyframe pixels: fires below 100 rendered pixels.
  EXPECT_EQ(p.evaluate(key, key, 100, 600), KeyframeReason::kNone);
  EXPECT_EQ(p.evaluate(key, key, 99, 600), KeyframeReason::kValidPixels);
  EXPECT_EQ(p.evaluate(key, key, 0, 0), KeyframeReason::kNone);  // no valid keyframe pixels
  KeyframePolicyOptions o;
  o.valid_pixel_ratio = 0.5;
  EXPECT_EQ(KeyframePolicy(o).evaluate(key, key, 299, 600), KeyframeReason::kValidPixels);
  EXPECT_EQ(KeyframePolicy(o).evaluate(key, key, 300, 600), KeyframeReason::kNone);
  o.valid_pixel_ratio = 0;  // disabled
  EXPECT_EQ(KeyframePolicy(o).evaluate(key, key, 0, 600), KeyframeReason::kNone);
  // Order: distance, angle, then pixels.
  EXPECT_EQ(p.evaluate(key, pose_at({0, 0, 0}, rot({1, 0, 0}, 7)), 0, 600), KeyframeReason::kAngle);
  EXPECT_STREQ(keyframe_reason_name(KeyframeReason::kValidPixels), "valid_pixels");
}

TEST(CombineHypotheses, MeanAndCovarianceWithoutEpsilon) {
  float h[kNumHypotheses * 6];
  // Hypotheses alternate between m + d and m − d: mean m, covariance d dᵀ.
  const float m[6] = {0.01f, -0.02f, 0.005f, 0.1f, 0.0f, -0.05f};
  const float d[6] = {0.001f, 0.0f, 0.002f, -0.01f, 0.004f, 0.0f};
  for (int j = 0; j < kNumHypotheses; ++j) {
    for (int k = 0; k < 6; ++k) h[6 * j + k] = (j % 2 == 0) ? m[k] + d[k] : m[k] - d[k];
  }
  geometry::RelativePose mean;
  Matrix6d cov;
  combine_hypotheses(h, &mean, &cov);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(mean.r[k], m[k], 1e-8);
    EXPECT_NEAR(mean.t[k], m[3 + k], 1e-8);
  }
  for (int a = 0; a < 6; ++a) {
    for (int b = 0; b < 6; ++b) {
      const double da = (static_cast<double>(m[a] + d[a]) - static_cast<double>(m[a] - d[a])) / 2;
      const double db = (static_cast<double>(m[b] + d[b]) - static_cast<double>(m[b] - d[b])) / 2;
      EXPECT_NEAR(cov(a, b), da * db, 1e-12) << a << "," << b;
    }
  }
  // Identical hypotheses: zero covariance (the 0.1·I epsilon is not included).
  for (int j = 0; j < kNumHypotheses; ++j) {
    for (int k = 0; k < 6; ++k) h[6 * j + k] = m[k];
  }
  combine_hypotheses(h, &mean, &cov);
  EXPECT_EQ(cov.cwiseAbs().maxCoeff(), 0.0);
}

}  // namespace
}  // namespace tracking
}  // namespace deeptam
