// ports/opencv: cv::Mat views and conversions (docs/opencv.md).
#include "ports/opencv/opencv_adapter.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "deeptam/geometry/resample.h"
#include "support/alloc_counter.h"
#ifdef DEEPTAM_HAVE_DATASET
#include "host/dataset/dataset_source.h"
#endif

namespace deeptam {
namespace opencv {
namespace {

// A deterministic, non-symmetric test image: every channel of every pixel differs.
cv::Mat pattern_u8c3(int rows, int cols) {
  cv::Mat m(rows, cols, CV_8UC3);
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < cols; ++x) {
      uint8_t* p = m.ptr<uint8_t>(y) + 3 * x;
      p[0] = static_cast<uint8_t>(7 * x + 3 * y);
      p[1] = static_cast<uint8_t>(11 * x + 5 * y + 1);
      p[2] = static_cast<uint8_t>(13 * x + 17 * y + 2);
    }
  }
  return m;
}

TEST(OpencvAdapter, RgbViewIsZeroCopy) {
  cv::Mat m = pattern_u8c3(6, 8);
  geometry::ImageRef ref;
  ASSERT_EQ(image_view(m, ChannelOrder::kRgb, &ref), Status::kOk);
  EXPECT_EQ(ref.data, static_cast<const void*>(m.data));
  EXPECT_EQ(ref.format, geometry::ImageFormat::kRgbU8Hwc);
  EXPECT_EQ(ref.width, 8);
  EXPECT_EQ(ref.height, 6);
}

TEST(OpencvAdapter, ImageViewRejectsWhatItCannotView) {
  char why[160] = {0};
  geometry::ImageRef ref;
  cv::Mat bgr = pattern_u8c3(4, 4);
  EXPECT_EQ(image_view(bgr, ChannelOrder::kBgr, &ref, why, sizeof why), Status::kUnsupported);
  EXPECT_NE(std::string(why).find("copy_rgb"), std::string::npos) << why;
  cv::Mat grey(4, 4, CV_8UC1, cv::Scalar(1));
  EXPECT_EQ(image_view(grey, ChannelOrder::kRgb, &ref, why, sizeof why), Status::kUnsupported);
  EXPECT_NE(std::string(why).find("CV_8UC1"), std::string::npos) << why;
  cv::Mat f3(4, 4, CV_32FC3);
  EXPECT_EQ(image_view(f3, ChannelOrder::kRgb, &ref, why, sizeof why), Status::kUnsupported);
  EXPECT_EQ(image_view(cv::Mat(), ChannelOrder::kRgb, &ref, why, sizeof why),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(why).find("empty"), std::string::npos) << why;
  cv::Mat big = pattern_u8c3(8, 8);
  cv::Mat roi = big(cv::Rect(1, 1, 4, 4));
  ASSERT_FALSE(roi.isContinuous());
  EXPECT_EQ(image_view(roi, ChannelOrder::kRgb, &ref, why, sizeof why), Status::kInvalidArgument);
  EXPECT_NE(std::string(why).find("not contiguous"), std::string::npos) << why;
  EXPECT_EQ(image_view(big, ChannelOrder::kRgb, nullptr), Status::kInvalidArgument);
  const int sizes[3] = {2, 2, 2};
  cv::Mat cube(3, sizes, CV_8UC3);
  EXPECT_EQ(image_view(cube, ChannelOrder::kRgb, &ref, why, sizeof why), Status::kInvalidArgument);
}

TEST(OpencvAdapter, CopyRgbSwapsBgrAndHandlesRowPadding) {
  cv::Mat big = pattern_u8c3(9, 11);
  cv::Mat roi = big(cv::Rect(2, 3, 5, 4));  // step of 11 pixels for 5 columns
  std::vector<uint8_t> out(5 * 4 * 3, 0);
  geometry::ImageRef ref;
  ASSERT_EQ(copy_rgb(roi, ChannelOrder::kBgr, out.data(), out.size(), &ref), Status::kOk);
  EXPECT_EQ(ref.data, static_cast<const void*>(out.data()));
  EXPECT_EQ(ref.width, 5);
  EXPECT_EQ(ref.height, 4);
  for (int y = 0; y < 4; ++y) {
    for (int x = 0; x < 5; ++x) {
      const uint8_t* s = big.ptr<uint8_t>(y + 3) + 3 * (x + 2);
      const uint8_t* d = out.data() + (y * 5 + x) * 3;
      ASSERT_EQ(d[0], s[2]) << x << "," << y;
      ASSERT_EQ(d[1], s[1]) << x << "," << y;
      ASSERT_EQ(d[2], s[0]) << x << "," << y;
    }
  }
  ASSERT_EQ(copy_rgb(roi, ChannelOrder::kRgb, out.data(), out.size(), &ref), Status::kOk);
  for (int y = 0; y < 4; ++y) {
    ASSERT_EQ(std::memcmp(out.data() + y * 15, big.ptr<uint8_t>(y + 3) + 6, 15), 0) << y;
  }
}

TEST(OpencvAdapter, CopyRgbRejectsBadBuffers) {
  char why[160] = {0};
  cv::Mat m = pattern_u8c3(4, 4);
  std::vector<uint8_t> out(4 * 4 * 3);
  geometry::ImageRef ref;
  EXPECT_EQ(copy_rgb(m, ChannelOrder::kBgr, out.data(), out.size() - 1, &ref, why, sizeof why),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(why).find("need 48"), std::string::npos) << why;
  EXPECT_EQ(copy_rgb(m, ChannelOrder::kBgr, nullptr, out.size(), &ref), Status::kInvalidArgument);
  EXPECT_EQ(copy_rgb(m, ChannelOrder::kBgr, m.data, out.size(), &ref, why, sizeof why),
            Status::kInvalidArgument);  // in place would swap half-written pixels
  EXPECT_NE(std::string(why).find("overlaps"), std::string::npos) << why;
  cv::Mat rgba(4, 4, CV_8UC4);
  EXPECT_EQ(copy_rgb(rgba, ChannelOrder::kRgb, out.data(), out.size(), &ref), Status::kUnsupported);
}

TEST(OpencvAdapter, DepthViews) {
  cv::Mat mm(3, 5, CV_16UC1, cv::Scalar(1500));
  cv::Mat metres(3, 5, CV_32FC1, cv::Scalar(1.5f));
  DepthRef d;
  ASSERT_EQ(depth_view(mm, &d), Status::kOk);
  EXPECT_EQ(d.data, static_cast<const void*>(mm.data));
  EXPECT_EQ(d.format, DepthFormat::kU16);
  EXPECT_EQ(d.width, 5);
  EXPECT_EQ(d.height, 3);
  ASSERT_EQ(depth_view(metres, &d), Status::kOk);
  EXPECT_EQ(d.data, static_cast<const void*>(metres.data));
  EXPECT_EQ(d.format, DepthFormat::kF32Metres);

  char why[160] = {0};
  cv::Mat f64(3, 5, CV_64FC1);
  EXPECT_EQ(depth_view(f64, &d, why, sizeof why), Status::kUnsupported);
  EXPECT_NE(std::string(why).find("CV_64FC1"), std::string::npos) << why;
  cv::Mat roi = metres(cv::Rect(1, 0, 3, 3));
  EXPECT_EQ(depth_view(roi, &d, why, sizeof why), Status::kInvalidArgument);
  EXPECT_NE(std::string(why).find("copy_depth_m"), std::string::npos) << why;
  EXPECT_EQ(depth_view(cv::Mat(), &d), Status::kInvalidArgument);
  EXPECT_EQ(depth_view(mm, nullptr), Status::kInvalidArgument);
}

TEST(OpencvAdapter, CopyDepthMetres) {
  cv::Mat mm = (cv::Mat_<uint16_t>(2, 3) << 0, 65535, 1000, 1234, 801, 3602);
  float out[6];
  ASSERT_EQ(copy_depth_m(mm, 1000.0, out, 6), Status::kOk);
  const float want[6] = {0.0f,
                         0.0f,
                         1.0f,
                         static_cast<float>(1234 / 1000.0),
                         static_cast<float>(801 / 1000.0),
                         static_cast<float>(3602 / 1000.0)};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(out[i], want[i]) << i;

  cv::Mat metres(4, 6, CV_32FC1);
  for (int i = 0; i < 24; ++i) metres.ptr<float>()[i] = 0.25f * static_cast<float>(i);
  cv::Mat roi = metres(cv::Rect(2, 1, 3, 2));
  ASSERT_EQ(copy_depth_m(roi, 0.0, out, 6), Status::kOk);  // factor unused for metres
  const float roi_want[6] = {2.0f, 2.25f, 2.5f, 3.5f, 3.75f, 4.0f};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(out[i], roi_want[i]) << i;

  char why[160] = {0};
  EXPECT_EQ(copy_depth_m(mm, 0.0, out, 6, why, sizeof why), Status::kInvalidArgument);
  EXPECT_NE(std::string(why).find("depth factor"), std::string::npos) << why;
  EXPECT_EQ(copy_depth_m(mm, 1000.0, out, 5, why, sizeof why), Status::kInvalidArgument);
  EXPECT_EQ(copy_depth_m(mm, 1000.0, nullptr, 6), Status::kInvalidArgument);
  cv::Mat s16(2, 3, CV_16SC1);
  EXPECT_EQ(copy_depth_m(s16, 1000.0, out, 6), Status::kUnsupported);
}

TEST(OpencvAdapter, ViewsAndCopiesDoNotAllocate) {
  if (!test::alloc_counter_active()) GTEST_SKIP() << "allocation hooks inactive (sanitizer build)";
  cv::Mat m = pattern_u8c3(8, 8);
  cv::Mat d(8, 8, CV_16UC1, cv::Scalar(1000));
  std::vector<uint8_t> rgb(8 * 8 * 3);
  std::vector<float> metres(64);
  geometry::ImageRef ref;
  DepthRef dref;
  char why[64];
  const int64_t before = test::allocation_count();
  ASSERT_EQ(image_view(m, ChannelOrder::kRgb, &ref), Status::kOk);
  ASSERT_EQ(copy_rgb(m, ChannelOrder::kBgr, rgb.data(), rgb.size(), &ref), Status::kOk);
  ASSERT_EQ(depth_view(d, &dref), Status::kOk);
  ASSERT_EQ(copy_depth_m(d, 1000.0, metres.data(), metres.size()), Status::kOk);
  ASSERT_EQ(image_view(d, ChannelOrder::kRgb, &ref, why, sizeof why), Status::kUnsupported);
  EXPECT_EQ(test::allocation_count(), before);
}

// A u16 view fed to resample_depth_u16() and the converted metres fed to resample_depth() give
// the same canonical depth: the two adapter paths are interchangeable.
TEST(OpencvAdapter, DepthPathsResampleIdentically) {
  const int w = 64, h = 48;
  cv::Mat mm(h, w, CV_16UC1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      mm.at<uint16_t>(y, x) =
          static_cast<uint16_t>((x * 37 + y * 91) % 3000 == 0 ? 0 : 800 + (x * 37 + y * 91) % 3000);
  geometry::CameraCalibration cam;
  cam.fx = cam.fy = 58.5;
  cam.cx = 32;
  cam.cy = 24;
  cam.width = w;
  cam.height = h;
  geometry::ResamplePlan plan;
  ASSERT_EQ(geometry::plan_canonical_resample(cam, geometry::kCanonicalIntrinsics, 32, 24, &plan),
            Status::kOk);
  std::vector<uint64_t> scratch(geometry::resample_depth_scratch_bytes(plan) / 8 + 1);
  DepthRef view;
  ASSERT_EQ(depth_view(mm, &view), Status::kOk);
  std::vector<float> a(32 * 24), b(32 * 24), metres(w * h);
  ASSERT_EQ(geometry::resample_depth_u16(plan, static_cast<const uint16_t*>(view.data), 1000.0f,
                                         a.data(), scratch.data(), scratch.size() * 8),
            Status::kOk);
  ASSERT_EQ(copy_depth_m(mm, 1000.0, metres.data(), metres.size()), Status::kOk);
  ASSERT_EQ(
      geometry::resample_depth(plan, metres.data(), b.data(), scratch.data(), scratch.size() * 8),
      Status::kOk);
  int finite = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::isnan(a[i])) {
      ASSERT_TRUE(std::isnan(b[i])) << i;
    } else {
      ASSERT_EQ(a[i], b[i]) << i;
      ++finite;
    }
  }
  EXPECT_GT(finite, 0);
}

#ifdef DEEPTAM_HAVE_DATASET
// A real 7-Scenes frame (shared/data) wrapped as cv::Mat: the u16 -> metres conversion matches the
// dataset reader bit for bit, and a BGR copy of its colour converts back to the reader's RGB.
TEST(OpencvAdapter, MatchesDatasetReaderOn7Scenes) {
  const char* env = std::getenv("DEEPTAM_DATA_DIR");
  const std::string dir = std::string(env && *env ? env : DEEPTAM_DATA_DIR_DEFAULT) +
                          "/rgbd/7scenes_redkitchen_0000-0599";
  struct stat st;
  if (stat(dir.c_str(), &st) != 0) GTEST_SKIP() << "data not available: " << dir;
  dataset::DatasetOptions opt;
  std::string error;
  ASSERT_TRUE(dataset::parse_frame_range("400:400", &opt.range, &error)) << error;
  dataset::DatasetSource src;
  ASSERT_EQ(src.open(dir, opt), Status::kOk) << src.last_error();
  const capture::SourceInfo& info = src.info();
  const int w = info.calibration.width, h = info.calibration.height;
  // 64-byte aligned buffers owned by cv::Mat (fastMalloc aligns to 64).
  cv::Mat rgb(h, w, CV_8UC3), raw(h, w, CV_16UC1), reader_m(h, w, CV_32FC1);
  capture::Frame f;
  f.rgb = rgb.data;
  f.rgb_capacity = info.rgb_bytes();
  f.depth_u16 = raw.ptr<uint16_t>();
  f.depth_m = reader_m.ptr<float>();
  f.depth_capacity = info.depth_elements();
  ASSERT_EQ(src.next(&f), Status::kOk) << src.last_error();
  ASSERT_TRUE(f.has_depth);

  std::vector<float> metres(static_cast<size_t>(w) * h);
  ASSERT_EQ(copy_depth_m(raw, info.calibration.depth_factor, metres.data(), metres.size()),
            Status::kOk);
  ASSERT_EQ(std::memcmp(metres.data(), reader_m.data, metres.size() * sizeof(float)), 0);

  cv::Mat bgr(h, w, CV_8UC3);
  for (size_t i = 0; i < static_cast<size_t>(w) * h; ++i) {
    bgr.data[3 * i] = rgb.data[3 * i + 2];
    bgr.data[3 * i + 1] = rgb.data[3 * i + 1];
    bgr.data[3 * i + 2] = rgb.data[3 * i];
  }
  std::vector<uint8_t> back(static_cast<size_t>(w) * h * 3);
  geometry::ImageRef ref;
  ASSERT_EQ(copy_rgb(bgr, ChannelOrder::kBgr, back.data(), back.size(), &ref), Status::kOk);
  EXPECT_EQ(std::memcmp(back.data(), rgb.data, back.size()), 0);
  ASSERT_EQ(image_view(rgb, ChannelOrder::kRgb, &ref), Status::kOk);
  EXPECT_EQ(ref.width, w);
  EXPECT_EQ(ref.height, h);
}
#endif

}  // namespace
}  // namespace opencv
}  // namespace deeptam
