// Keyframe point clouds (--export-ply): points land back on their pixel at their depth through
// the keyframe pose, invalid / too-far pixels are skipped, and the binary PLY has the documented
// header and vertex layout.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "deeptam/mapping/point_cloud.h"

namespace deeptam {
namespace mapping {
namespace {

TEST(PointCloud, PointsReprojectToTheirPixelAndSkipInvalid) {
  const int w = 8, h = 6;
  std::vector<float> inv(w * h);
  std::vector<uint8_t> rgb(w * h * 3);
  for (int p = 0; p < w * h; ++p) {
    inv[p] = 1.0f / (0.5f + 0.1f * static_cast<float>(p));  // depth 0.5 .. 5.2 m
    rgb[3 * p] = static_cast<uint8_t>(p);
    rgb[3 * p + 1] = static_cast<uint8_t>(100 + p);
    rgb[3 * p + 2] = static_cast<uint8_t>(200 - p);
  }
  inv[3] = 0.0f;
  inv[4] = std::nanf("");
  inv[5] = -1.0f;
  inv[6] = std::numeric_limits<float>::infinity();  // depth 0
  const geometry::Se3 T = geometry::Se3::from_angle_axis({0.1, -0.2, 0.3}, {0.5, -1.0, 2.0});
  const geometry::NormalizedIntrinsics k = geometry::kCanonicalIntrinsics;
  std::vector<ColouredPoint> pts(w * h);
  size_t n = 0;
  ASSERT_EQ(
      keyframe_point_cloud(inv.data(), rgb.data(), w, h, k, T, 3.95f, pts.data(), pts.size(), &n),
      Status::kOk);
  // Depth <= 3.95 m: p <= 34; minus the four invalid pixels.
  EXPECT_EQ(n, 35u - 4u);
  const geometry::PinholeCamera cam = geometry::PinholeCamera::from_normalized(k, w, h);
  size_t i = 0;
  for (int p = 0; p < w * h && i < n; ++p) {
    if (p >= 3 && p <= 6) continue;
    if (p > 34) continue;
    const Eigen::Vector3d pc = T.R * Eigen::Vector3d(pts[i].x, pts[i].y, pts[i].z) + T.t;
    EXPECT_NEAR(pc.z(), 1.0 / inv[p], 1e-5) << p;
    const Eigen::Vector2f uv = cam.project(pc.cast<float>());
    EXPECT_NEAR(uv.x(), (p % w) + 0.5, 1e-3) << p;
    EXPECT_NEAR(uv.y(), (p / w) + 0.5, 1e-3) << p;
    EXPECT_EQ(pts[i].r, rgb[3 * p]);
    EXPECT_EQ(pts[i].g, rgb[3 * p + 1]);
    EXPECT_EQ(pts[i].b, rgb[3 * p + 2]);
    ++i;
  }
  EXPECT_EQ(i, n);
  // Too small an output: an error, not a silent truncation.
  EXPECT_EQ(keyframe_point_cloud(inv.data(), rgb.data(), w, h, k, T, 0.0f, pts.data(), 10, &n),
            Status::kInvalidArgument);
  EXPECT_EQ(keyframe_point_cloud(nullptr, rgb.data(), w, h, k, T, 0.0f, pts.data(), 48, &n),
            Status::kInvalidArgument);
}

TEST(PointCloud, BinaryPlyLayout) {
  ColouredPoint pts[2];
  pts[0].x = 1.5f;
  pts[0].y = -2.25f;
  pts[0].z = 3.0f;
  pts[0].r = 10;
  pts[0].g = 20;
  pts[0].b = 30;
  pts[1].x = 0.125f;
  pts[1].b = 255;
  const size_t bytes = ply_bytes(2);
  std::vector<uint8_t> buf(bytes);
  size_t written = 0;
  ASSERT_EQ(write_ply(pts, 2, buf.data(), buf.size(), &written), Status::kOk);
  ASSERT_EQ(written, bytes);
  const std::string text(reinterpret_cast<const char*>(buf.data()), bytes);
  const size_t end = text.find("end_header\n");
  ASSERT_NE(end, std::string::npos);
  const size_t hl = end + 11;
  EXPECT_EQ(bytes, hl + 2 * 15);
  EXPECT_EQ(text.rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
  EXPECT_NE(text.find("element vertex 2\n"), std::string::npos);
  EXPECT_NE(text.find("property float x\nproperty float y\nproperty float z\nproperty uchar "
                      "red\nproperty uchar green\nproperty uchar blue\n"),
            std::string::npos);
  // Little-endian float32 x, y, z then r, g, b.
  const uint8_t* v = buf.data() + hl;
  const auto f32 = [](const uint8_t* b) {
    const uint32_t u = static_cast<uint32_t>(b[0]) | static_cast<uint32_t>(b[1]) << 8 |
                       static_cast<uint32_t>(b[2]) << 16 | static_cast<uint32_t>(b[3]) << 24;
    float f;
    std::memcpy(&f, &u, 4);
    return f;
  };
  EXPECT_EQ(f32(v), 1.5f);
  EXPECT_EQ(f32(v + 4), -2.25f);
  EXPECT_EQ(f32(v + 8), 3.0f);
  EXPECT_EQ(v[12], 10);
  EXPECT_EQ(v[13], 20);
  EXPECT_EQ(v[14], 30);
  EXPECT_EQ(f32(v + 15), 0.125f);
  EXPECT_EQ(v[29], 255);
  EXPECT_EQ(write_ply(pts, 2, buf.data(), bytes - 1, &written), Status::kInvalidArgument);
}

}  // namespace
}  // namespace mapping
}  // namespace deeptam
