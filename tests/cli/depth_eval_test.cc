// Depth metrics of host/eval/depth_eval.h against hand-computed cases.
#include <gtest/gtest.h>

#include <cmath>

#include "host/eval/depth_eval.h"

namespace deeptam {
namespace eval {
namespace {

TEST(DepthMetrics, HandComputedCases) {
  // D = (1, 2, 4), GT = (2, 2, 2), plus invalid pixels (0, NaN, negative) that must be skipped.
  const float nan = std::nanf("");
  const float d[6] = {1, 2, 4, 0, 3, nan};
  const float g[6] = {2, 2, 2, 5, -1, 1};
  const DepthMetrics m = compute_depth_metrics(d, g, 6);
  ASSERT_EQ(m.count, 3);
  // E = ln(1/2), 0, ln 2: mean 0, mean E² = 2 ln²2 / 3.
  const double l2 = std::log(2.0);
  EXPECT_NEAR(m.sc_inv, std::sqrt(2 * l2 * l2 / 3), 1e-12);
  EXPECT_NEAR(m.rmse_log, std::sqrt(2 * l2 * l2 / 3), 1e-12);
  EXPECT_NEAR(m.l1_rel, (0.5 + 0 + 1.0) / 3, 1e-12);   // normalised by the GT
  EXPECT_NEAR(m.l1_inv, (0.5 + 0 + 0.25) / 3, 1e-12);  // |1 − 0.5|, 0, |0.25 − 0.5|
  EXPECT_NEAR(m.l1, (1 + 0 + 2) / 3.0, 1e-12);
  EXPECT_NEAR(m.rmse, std::sqrt((1 + 0 + 4) / 3.0), 1e-12);
  EXPECT_NEAR(m.sq_rel, (0.5 + 0 + 2) / 3, 1e-12);
  EXPECT_NEAR(m.log10, 2 * std::log10(2.0) / 3, 1e-12);
  EXPECT_NEAR(m.delta1, 1.0 / 3, 1e-12);  // only the exact pixel (ratio 2 fails 1.25, 1.5625)
  EXPECT_NEAR(m.delta2, 1.0 / 3, 1e-12);
  EXPECT_NEAR(m.delta3, 1.0 / 3, 1e-12);  // 1.953 < 2
  // A global scale leaves sc-inv at 0.
  const float s[3] = {2, 4, 8}, t[3] = {1, 2, 4};
  EXPECT_NEAR(compute_depth_metrics(s, t, 3).sc_inv, 0.0, 1e-7);
  EXPECT_NEAR(compute_depth_metrics(s, t, 3).l1_rel, 1.0, 1e-12);
  EXPECT_EQ(compute_depth_metrics(d + 3, g + 3, 3).count, 0);
}

TEST(DepthMetrics, InverseDepthMapsAreInvertedAndInvalidPixelsSkipped) {
  // Inverse depths (1, 0.5, 0.25) against (0.5, 0.5, 0.5): the D = (1, 2, 4), GT = 2 case above;
  // 0, NaN and negative inverse depths are invalid.
  const float nan = std::nanf("");
  const float inv[6] = {1, 0.5f, 0.25f, 0, nan, -1};
  const float inv_gt[6] = {0.5f, 0.5f, 0.5f, 1, 1, 1};
  const DepthMetrics m = compute_inverse_depth_metrics(inv, inv_gt, 6);
  ASSERT_EQ(m.count, 3);
  EXPECT_NEAR(m.l1_rel, (0.5 + 0 + 1.0) / 3, 1e-12);
  EXPECT_NEAR(m.l1, (1 + 0 + 2) / 3.0, 1e-12);
}

TEST(DepthMetrics, MeanIsOverTheMapsWithPixels) {
  DepthMetrics maps[3];
  maps[0].count = 10;
  maps[0].l1_rel = 0.2;
  maps[0].delta1 = 0.5;
  maps[2].count = 30;
  maps[2].l1_rel = 0.4;
  maps[2].delta1 = 1.0;  // maps[1] has no pixel and does not count
  int used = -1;
  const DepthMetrics mean = mean_depth_metrics(maps, 3, &used);
  EXPECT_EQ(used, 2);
  EXPECT_EQ(mean.count, 40);
  EXPECT_DOUBLE_EQ(mean.l1_rel, 0.3);  // per map, not per pixel
  EXPECT_DOUBLE_EQ(mean.delta1, 0.75);
  EXPECT_EQ(mean_depth_metrics(maps + 1, 1, &used).count, 0);
  EXPECT_EQ(used, 0);
}

}  // namespace
}  // namespace eval
}  // namespace deeptam
