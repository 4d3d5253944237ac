// Canonical resampler (docs/design.md §2.6): hand-computed plans for TUM (freiburg1/2/3 and the
// 525 px ROS-default camera), 7-Scenes (585 px) and SUN3D (570.342205 px) at 640x480, and
// pixel-level checks of crop, padding, nearest-neighbour depth and undistortion. Exact RGB
// agreement with PIL is checked in tests/geometry/python_geometry_test.py.
#include "deeptam/geometry/resample.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

namespace deeptam {
namespace geometry {
namespace {

struct Expected {
  const char* name;
  double fx, fy, cx, cy;
  double sx, sy;
  int32_t rw, rh, x0, y0;
  bool padding;
};

// sx, sy, sizes and origins computed by hand (double) from §2.6 with k = [0.89115971,
// 1.18821287, 0.5, 0.5]; the freiburg rows are the table of §2.6.
const Expected kCameras[] = {
    {"freiburg1", 517.3, 516.5, 318.6, 255.3, 0.551268, 0.552122, 352, 265, 16, 21, false},
    {"freiburg2", 520.9, 521.0, 325.1, 249.7, 0.547458, 0.547353, 350, 262, 18, 17, false},
    {"freiburg3", 535.4, 539.2, 320.1, 247.6, 0.532632, 0.528878, 340, 253, 10, 11, false},
    // fx = fy = 525: 640·0.543183 = 347.64, 480·0.543183 = 260.73; x0 = round(13.547) = 14,
    // y0 = round(10.092) = 10.
    {"tum_525", 525.0, 525.0, 319.5, 239.5, 0.543183, 0.543183, 347, 260, 14, 10, false},
    // 7-Scenes: 311.98 → 311, 233.99 → 233; x0 = round(−4.009) = −4, y0 = round(−3.007) = −3:
    // the crop leaves the resized image on all four sides (4 + 5 columns, 3 + 4 rows of padding).
    {"7scenes", 585.0, 585.0, 320.0, 240.0, 0.487472, 0.487472, 311, 233, -4, -3, true},
    // SUN3D (the networks' own camera at 640x480): 640·sx = 320.000005 → 320 but
    // 480·sy = 239.99999 → 239, so the last output row is padding; x0 = y0 = 0.
    {"sun3d", 570.342205, 570.342205, 320.0, 240.0, 0.5, 0.5, 320, 239, 0, 0, true},
};

class CanonicalPlan : public ::testing::TestWithParam<Expected> {};

TEST_P(CanonicalPlan, MatchesHandComputation) {
  const Expected& e = GetParam();
  CameraCalibration c;
  c.fx = e.fx;
  c.fy = e.fy;
  c.cx = e.cx;
  c.cy = e.cy;
  c.width = 640;
  c.height = 480;
  ResamplePlan p;
  ASSERT_EQ(plan_canonical_resample(c, kCanonicalIntrinsics, 320, 240, &p), Status::kOk);
  EXPECT_NEAR(p.sx, e.sx, 5e-7) << e.name;
  EXPECT_NEAR(p.sy, e.sy, 5e-7) << e.name;
  EXPECT_EQ(p.resized_width, e.rw) << e.name;
  EXPECT_EQ(p.resized_height, e.rh) << e.name;
  EXPECT_EQ(p.x0, e.x0) << e.name;
  EXPECT_EQ(p.y0, e.y0) << e.name;
  EXPECT_FALSE(p.bilinear) << e.name;  // all downscale: Lanczos
  EXPECT_EQ(p.needs_padding, e.padding) << e.name;
}

INSTANTIATE_TEST_SUITE_P(Cameras, CanonicalPlan, ::testing::ValuesIn(kCameras),
                         [](const ::testing::TestParamInfo<Expected>& i) {
                           return std::string(i.param.name);
                         });

CameraCalibration camera(double f, double cx, double cy) {
  CameraCalibration c;
  c.fx = c.fy = f;
  c.cx = cx;
  c.cy = cy;
  c.width = 640;
  c.height = 480;
  return c;
}

// Depth that encodes its own source pixel: 1 + x + 1000·y metres.
std::vector<float> index_depth() {
  std::vector<float> d(640 * 480);
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x)
      d[static_cast<size_t>(y * 640 + x)] = static_cast<float>(1 + x + 1000 * y);
  return d;
}

TEST(CanonicalResample, SevenScenesDepthNearestCropAndPadding) {
  ResamplePlan p;
  ASSERT_EQ(plan_canonical_resample(camera(585, 320, 240), kCanonicalIntrinsics, 320, 240, &p),
            Status::kOk);
  const std::vector<float> d = index_depth();
  std::vector<float> out(320 * 240);
  ASSERT_EQ(resample_depth(p, d.data(), out.data(), nullptr, 0), Status::kOk);
  // Output (x, y) is resized (x − 4, y − 3); resized i reads source round((i+0.5)·640/311 − 0.5).
  // Output (4, 3) → resized (0, 0) → source (round(0.529), round(0.530)) = (1, 1).
  EXPECT_EQ(out[3 * 320 + 4], 1.0f + 1 + 1000 * 1);
  // Output (100, 50) → resized (96, 47) → source x = round(96.5·2.05788 − 0.5) = round(198.09) =
  // 198, y = round(47.5·480/233 − 0.5) = round(97.35) = 97.
  EXPECT_EQ(out[50 * 320 + 100], 1.0f + 198 + 1000 * 97);
  // Last resized column 310 (output 314) → source round(310.5·2.05788 − 0.5) = round(638.47) = 638.
  EXPECT_EQ(out[3 * 320 + 314], 1.0f + 638 + 1000 * 1);
  // Padding: columns 0..3 and 315..319, rows 0..2 and 236..239 → NaN (depth 0 → invalid).
  for (int x : {0, 3, 315, 319}) EXPECT_TRUE(std::isnan(out[100 * 320 + x])) << x;
  for (int y : {0, 2, 236, 239})
    EXPECT_TRUE(std::isnan(out[static_cast<size_t>(y) * 320 + 100])) << y;
  EXPECT_FALSE(std::isnan(out[235 * 320 + 100]));
}

TEST(CanonicalResample, RgbConstantStaysConstantAndBorderIsGrey) {
  for (const Expected& e : kCameras) {
    ResamplePlan p;
    CameraCalibration c = camera(e.fx, e.cx, e.cy);
    c.fy = e.fy;
    ASSERT_EQ(plan_canonical_resample(c, kCanonicalIntrinsics, 320, 240, &p), Status::kOk);
    std::vector<uint8_t> rgb(640 * 480 * 3);
    for (size_t i = 0; i < rgb.size(); i += 3) {
      rgb[i] = 200;
      rgb[i + 1] = 30;
      rgb[i + 2] = 0;
    }
    std::vector<uint64_t> scratch(resample_rgb_scratch_bytes(p) / 8 + 1);
    std::vector<uint8_t> out(320 * 240 * 3);
    ASSERT_EQ(
        resample_rgb_u8(p, rgb.data(), 640 * 3, out.data(), scratch.data(), scratch.size() * 8),
        Status::kOk);
    for (int y = 0; y < 240; ++y) {
      for (int x = 0; x < 320; ++x) {
        const int rx = x + p.x0, ry = y + p.y0;
        const bool pad = rx < 0 || ry < 0 || rx >= p.resized_width || ry >= p.resized_height;
        const uint8_t* px = &out[static_cast<size_t>(y * 320 + x) * 3];
        if (pad) {
          ASSERT_TRUE(px[0] == 127 && px[1] == 127 && px[2] == 127)
              << e.name << " " << x << "," << y;
        } else {
          ASSERT_TRUE(px[0] == 200 && px[1] == 30 && px[2] == 0) << e.name << " " << x << "," << y;
        }
      }
    }
  }
}

TEST(CanonicalResample, ScratchTooSmallIsRejected) {
  ResamplePlan p;
  ASSERT_EQ(plan_canonical_resample(camera(525, 319.5, 239.5), kCanonicalIntrinsics, 320, 240, &p),
            Status::kOk);
  std::vector<uint8_t> rgb(640 * 480 * 3), out(320 * 240 * 3);
  std::vector<uint64_t> scratch(resample_rgb_scratch_bytes(p) / 8 + 1);
  EXPECT_EQ(resample_rgb_u8(p, rgb.data(), 640 * 3, out.data(), scratch.data(),
                            resample_rgb_scratch_bytes(p) - 1),
            Status::kInvalidArgument);
  CameraCalibration bad = camera(0, 320, 240);
  EXPECT_EQ(plan_canonical_resample(bad, kCanonicalIntrinsics, 320, 240, &p),
            Status::kInvalidArgument);
}

TEST(CanonicalResample, ZeroDistortionEqualsNoDistortion) {
  CameraCalibration c = camera(525, 319.5, 239.5);
  ResamplePlan p0, p1;
  ASSERT_EQ(plan_canonical_resample(c, kCanonicalIntrinsics, 320, 240, &p0), Status::kOk);
  c.has_distortion = true;  // all coefficients 0: the undistortion map is the identity
  ASSERT_EQ(plan_canonical_resample(c, kCanonicalIntrinsics, 320, 240, &p1), Status::kOk);
  std::vector<uint8_t> rgb(640 * 480 * 3);
  for (size_t i = 0; i < rgb.size(); ++i) rgb[i] = static_cast<uint8_t>((i * 2654435761u) >> 24);
  std::vector<uint64_t> s0(resample_rgb_scratch_bytes(p0) / 8 + 1),
      s1(resample_rgb_scratch_bytes(p1) / 8 + 1);
  std::vector<uint8_t> o0(320 * 240 * 3), o1(320 * 240 * 3);
  ASSERT_EQ(resample_rgb_u8(p0, rgb.data(), 640 * 3, o0.data(), s0.data(), s0.size() * 8),
            Status::kOk);
  ASSERT_EQ(resample_rgb_u8(p1, rgb.data(), 640 * 3, o1.data(), s1.data(), s1.size() * 8),
            Status::kOk);
  EXPECT_EQ(o0, o1);
  const std::vector<float> d = index_depth();
  std::vector<float> d0(320 * 240), d1(320 * 240);
  std::vector<uint64_t> ds(resample_depth_scratch_bytes(p1) / 8 + 1);
  ASSERT_EQ(resample_depth(p0, d.data(), d0.data(), nullptr, 0), Status::kOk);
  ASSERT_EQ(resample_depth(p1, d.data(), d1.data(), ds.data(), ds.size() * 8), Status::kOk);
  EXPECT_EQ(d0, d1);
}

TEST(CanonicalResample, RadialDistortionMovesSamplesOutward) {
  // k1 > 0 (pincushion): an undistorted pixel away from the centre reads a source pixel further
  // out. Hand check at undistorted (620, 240): xn = 300/525, r² = 0.3265, radial = 1 + 0.1·r²,
  // u = 525·xn·radial + 320 = 620 + 300·0.03265 = 629.80 → nearest 630.
  CameraCalibration c = camera(525, 320, 240);
  c.has_distortion = true;
  c.k1 = 0.1;
  ResamplePlan p;
  ASSERT_EQ(plan_canonical_resample(c, kCanonicalIntrinsics, 320, 240, &p), Status::kOk);
  const std::vector<float> d = index_depth();
  std::vector<float> out(320 * 240);
  std::vector<uint64_t> ds(resample_depth_scratch_bytes(p) / 8 + 1);
  ASSERT_EQ(resample_depth(p, d.data(), out.data(), ds.data(), ds.size() * 8), Status::kOk);
  // Find the output pixel reading undistorted (620, 240) is indirect; check the centre instead:
  // the centre is a fixed point of the distortion, so centre output equals the undistorted case.
  ResamplePlan p0;
  c.has_distortion = false;
  ASSERT_EQ(plan_canonical_resample(c, kCanonicalIntrinsics, 320, 240, &p0), Status::kOk);
  std::vector<float> out0(320 * 240);
  ASSERT_EQ(resample_depth(p0, d.data(), out0.data(), nullptr, 0), Status::kOk);
  EXPECT_EQ(out[120 * 320 + 160], out0[120 * 320 + 160]);
  // Near the right border the distorted case reads further right (larger encoded x).
  const float a = out[120 * 320 + 300], b = out0[120 * 320 + 300];
  const int xa = static_cast<int>(a - 1) % 1000, xb = static_cast<int>(b - 1) % 1000;
  EXPECT_GT(xa, xb + 5);
}

}  // namespace
}  // namespace geometry
}  // namespace deeptam
