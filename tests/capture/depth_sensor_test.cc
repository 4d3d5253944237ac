// Depth sensor models of the renderer (docs/renderer.md, "Depth sensors"): each departs from the
// exact depth the way its sensor does, is the same bytes for any thread count, stays inside its
// working range, and the blob dropouts cover the share asked for (60 %+ included).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "host/synthetic/settings.h"
#include "host/synthetic/synthetic_source.h"

namespace deeptam {
namespace synthetic {
namespace {

constexpr int kW = 320, kH = 240, kFrames = 3;

struct Frames {
  std::vector<std::vector<uint8_t>> rgb;
  std::vector<std::vector<float>> depth;
};

Frames render(const std::string& sensor, float hole_fraction = 0.0f, int threads = 1) {
  SyntheticSettings s;
  s.seed = 4242;
  s.frames = kFrames;
  s.threads = threads;
  s.sensor = sensor;
  s.depth_hole_fraction = hole_fraction;
  SyntheticConfig cfg;
  std::string error;
  EXPECT_EQ(make_config(s, &cfg, &error), Status::kOk) << error;
  SyntheticSource src;
  EXPECT_EQ(src.open(cfg), Status::kOk);
  Frames out;
  std::vector<uint8_t> rgb(kW * kH * 3);
  std::vector<float> depth(kW * kH);
  Frame f;
  f.rgb = rgb.data();
  f.depth = depth.data();
  while (src.next(&f)) {
    out.rgb.push_back(rgb);
    out.depth.push_back(depth);
  }
  EXPECT_EQ(out.depth.size(), static_cast<size_t>(kFrames));
  return out;
}

// Share of the exact depth's valid pixels that the sensor leaves invalid.
double hole_share(const Frames& exact, const Frames& sensor) {
  double valid = 0, lost = 0;
  for (size_t f = 0; f < exact.depth.size(); ++f) {
    for (size_t i = 0; i < exact.depth[f].size(); ++i) {
      if (!(exact.depth[f][i] > 0)) continue;
      ++valid;
      lost += !(sensor.depth[f][i] > 0);
    }
  }
  return lost / valid;
}

class DepthSensorTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { exact_ = new Frames(render("exact")); }
  static void TearDownTestSuite() { delete exact_; }
  static Frames* exact_;
};
Frames* DepthSensorTest::exact_ = nullptr;

TEST_F(DepthSensorTest, UnknownSensorAndBadOptionsAreErrors) {
  SyntheticSettings s;
  SyntheticConfig cfg;
  std::string error;
  s.sensor = "lidar";
  EXPECT_EQ(make_config(s, &cfg, &error), Status::kInvalidArgument);
  EXPECT_EQ(error, "unknown depth sensor 'lidar' (exact, structured-light, tof, active-stereo)");
  s.sensor = "tof";
  s.depth_hole_fraction = 0.99f;
  EXPECT_EQ(make_config(s, &cfg, &error), Status::kInvalidArgument);
  EXPECT_EQ(error, "depth-hole-fraction must be in [0, 0.95]");
  s.depth_hole_fraction = 0;
  s.depth_shift = "2";
  EXPECT_EQ(make_config(s, &cfg, &error), Status::kInvalidArgument);
}

TEST_F(DepthSensorTest, ColourIsTheSameForEverySensor) {
  for (const char* sensor : {"structured-light", "tof", "active-stereo"}) {
    EXPECT_EQ(render(sensor).rgb, exact_->rgb) << sensor;
  }
}

TEST_F(DepthSensorTest, EverySensorIsTheSameBytesForAnyThreadCount) {
  for (const char* sensor : {"structured-light", "tof", "active-stereo"}) {
    EXPECT_EQ(render(sensor, 0.3f, 1).depth, render(sensor, 0.3f, 3).depth) << sensor;
  }
}

TEST_F(DepthSensorTest, ValidDepthStaysInTheWorkingRange) {
  const struct {
    const char* name;
    float near, far;
  } sensors[] = {
      {"structured-light", 0.45f, 4.5f}, {"tof", 0.25f, 5.5f}, {"active-stereo", 0.2f, 6.0f}};
  for (const auto& s : sensors) {
    const Frames f = render(s.name);
    for (const auto& d : f.depth) {
      for (float z : d) {
        if (z > 0) {
          ASSERT_GE(z, s.near) << s.name;
          ASSERT_LE(z, s.far) << s.name;
        }
      }
    }
  }
}

TEST_F(DepthSensorTest, TimeOfFlightIsBiasedLongAndHasFlyingPixels) {
  const Frames tof = render("tof");
  std::vector<double> ratio;
  int flying = 0;
  for (size_t f = 0; f < tof.depth.size(); ++f) {
    const std::vector<float>& e = exact_->depth[f];
    const std::vector<float>& t = tof.depth[f];
    for (int y = 1; y + 1 < kH; ++y) {
      for (int x = 2; x + 2 < kW; ++x) {
        // The exact depth at tof pixel (x, y) is that of (x + 1, y): a 1-px misregistration.
        const size_t i = static_cast<size_t>(y * kW + x);
        const float z = e[i + 1];
        if (!(z > 0) || !(t[i] > 0)) continue;
        const float zl = e[i], zr = e[i + 2];
        const bool edge = std::fabs(zl - z) > 0.2f * z || std::fabs(zr - z) > 0.2f * z;
        if (!edge) {
          ratio.push_back(t[i] / z);
        } else {
          const float lo = std::min({zl, z, zr}), hi = std::max({zl, z, zr});
          // Between the two surfaces, away from both: a mixed return.
          flying += t[i] > lo * 1.1f && t[i] < hi * 0.9f;
        }
      }
    }
  }
  ASSERT_GT(ratio.size(), 10000u);
  std::nth_element(ratio.begin(), ratio.begin() + ratio.size() / 2, ratio.end());
  const double median = ratio[ratio.size() / 2];
  std::printf("tof: median depth ratio %.4f, %d flying pixels\n", median, flying);
  EXPECT_GT(median, 1.005);
  EXPECT_LT(median, 1.03);
  EXPECT_GT(flying, 50);
}

TEST_F(DepthSensorTest, ActiveStereoLosesTexturelessPixels) {
  const Frames st = render("active-stereo");
  // Mean luminance step of the lost and the kept pixels: the lost ones have less texture.
  double lost_tex = 0, kept_tex = 0, lost = 0, kept = 0;
  for (size_t f = 0; f < st.depth.size(); ++f) {
    const std::vector<uint8_t>& c = st.rgb[f];
    for (int y = 0; y + 1 < kH; ++y) {
      for (int x = 0; x + 1 < kW; ++x) {
        const size_t i = static_cast<size_t>(y * kW + x);
        if (!(exact_->depth[f][i] > 0)) continue;
        const double step = std::abs(c[3 * i + 1] - c[3 * (i + 1) + 1]) +
                            std::abs(c[3 * i + 1] - c[3 * (i + kW) + 1]);
        if (st.depth[f][i] > 0) {
          kept_tex += step;
          ++kept;
        } else {
          lost_tex += step;
          ++lost;
        }
      }
    }
  }
  ASSERT_GT(lost, 0);
  ASSERT_GT(kept, 0);
  std::printf("active-stereo: %.3f of the pixels lost; luminance step lost %.2f, kept %.2f\n",
              lost / (lost + kept), lost_tex / lost, kept_tex / kept);
  EXPECT_LT(lost_tex / lost, 0.7 * kept_tex / kept);
}

TEST_F(DepthSensorTest, BlobDropoutsCoverTheShareAskedFor) {
  for (float f : {0.3f, 0.6f, 0.8f}) {
    const double share = hole_share(*exact_, render("active-stereo", f));
    std::printf("active-stereo, hole fraction %.1f: %.3f of the pixels lost\n", f, share);
    EXPECT_GT(share, f - 0.1) << f;
    EXPECT_LT(share, f + 0.2) << f;  // plus the sensor's own holes
  }
  EXPECT_GT(hole_share(*exact_, render("tof", 0.8f)), 0.6);
}

TEST_F(DepthSensorTest, StructuredLightIsQuantizedInDisparity) {
  const Frames sl = render("structured-light");
  int off_grid = 0, on = 0;
  for (const auto& d : sl.depth) {
    for (float z : d) {
      if (!(z > 0)) continue;
      const double q = 348.0 / z;  // 1/8-px steps of a 7.5 cm x 580 px disparity
      off_grid += std::fabs(q - std::round(q)) > 1e-3;
      ++on;
    }
  }
  ASSERT_GT(on, 10000);
  EXPECT_EQ(off_grid, 0);
}

}  // namespace
}  // namespace synthetic
}  // namespace deeptam
