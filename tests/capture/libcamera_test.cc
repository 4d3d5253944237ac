// libcamera frame source without hardware: enumeration with zero cameras, format mapping and
// stream-configuration validation. Built only when libcamera was found (DEEPTAM_HAVE_LIBCAMERA).
#include <gtest/gtest.h>

#if DEEPTAM_HAVE_LIBCAMERA
#include <libcamera/color_space.h>
#include <libcamera/formats.h>

#include "ports/capture/libcamera/libcamera_config.h"
#include "ports/capture/libcamera/libcamera_source.h"

namespace deeptam {
namespace capture {
namespace libcam {
namespace {

namespace lc = libcamera;

TEST(LibcameraFormats, MapsDrmNamesToByteOrder) {
  PixelFormat f;
  ASSERT_TRUE(pixel_format_of_libcamera(lc::formats::BGR888, &f));
  EXPECT_EQ(f, PixelFormat::kRgb24);  // DRM BGR888 is R, G, B in memory
  ASSERT_TRUE(pixel_format_of_libcamera(lc::formats::RGB888, &f));
  EXPECT_EQ(f, PixelFormat::kBgr24);
  ASSERT_TRUE(pixel_format_of_libcamera(lc::formats::YUYV, &f));
  EXPECT_EQ(f, PixelFormat::kYuyv);
  ASSERT_TRUE(pixel_format_of_libcamera(lc::formats::NV12, &f));
  EXPECT_EQ(f, PixelFormat::kNv12);
  ASSERT_TRUE(pixel_format_of_libcamera(lc::formats::R8, &f));
  EXPECT_EQ(f, PixelFormat::kGrey);
  EXPECT_FALSE(pixel_format_of_libcamera(lc::formats::SRGGB10, &f));
  EXPECT_FALSE(pixel_format_of_libcamera(lc::formats::XRGB8888, &f));
  int n = 0;
  const lc::PixelFormat* pref = preferred_libcamera_formats(&n);
  ASSERT_GT(n, 0);
  EXPECT_EQ(pref[0], lc::formats::BGR888);
}

lc::StreamConfiguration stream(lc::PixelFormat f, unsigned w, unsigned h, unsigned stride,
                               unsigned frame_size) {
  lc::StreamConfiguration c;
  c.pixelFormat = f;
  c.size = lc::Size(w, h);
  c.stride = stride;
  c.frameSize = frame_size;
  c.bufferCount = 4;
  return c;
}

Calibration calib(int w, int h) {
  Calibration k;
  k.fx = k.fy = 500;
  k.cx = w / 2.0;
  k.cy = h / 2.0;
  k.width = w;
  k.height = h;
  return k;
}

TEST(LibcameraConfig, AcceptsValidAndAdjusted) {
  PixelLayout l;
  char err[200] = {0};
  lc::StreamConfiguration c = stream(lc::formats::YUYV, 640, 480, 1280, 640 * 480 * 2);
  ASSERT_EQ(
      check_stream_config(c, lc::CameraConfiguration::Valid, calib(640, 480), &l, err, sizeof err),
      Status::kOk)
      << err;
  EXPECT_EQ(l.format, PixelFormat::kYuyv);
  EXPECT_EQ(l.stride, 1280u);
  EXPECT_EQ(l.matrix, YuvMatrix::kBt601Limited);
  c.colorSpace = lc::ColorSpace::Rec709;
  ASSERT_EQ(check_stream_config(c, lc::CameraConfiguration::Adjusted, calib(640, 480), &l, err,
                                sizeof err),
            Status::kOk);
  EXPECT_EQ(l.matrix, YuvMatrix::kBt709Limited);
  c.colorSpace = lc::ColorSpace::Sycc;
  ASSERT_EQ(
      check_stream_config(c, lc::CameraConfiguration::Valid, Calibration(), &l, err, sizeof err),
      Status::kOk);
  EXPECT_EQ(l.matrix, YuvMatrix::kBt601Full);
  // NV12 with a padded stride; frameSize covers both planes.
  c = stream(lc::formats::NV12, 64, 48, 128, 128 * 72);
  ASSERT_EQ(
      check_stream_config(c, lc::CameraConfiguration::Valid, calib(64, 48), &l, err, sizeof err),
      Status::kOk);
  EXPECT_EQ(l.format, PixelFormat::kNv12);
}

TEST(LibcameraConfig, RejectsWithMessages) {
  PixelLayout l;
  char err[200] = {0};
  lc::StreamConfiguration c = stream(lc::formats::YUYV, 640, 480, 1280, 640 * 480 * 2);
  EXPECT_EQ(check_stream_config(c, lc::CameraConfiguration::Invalid, calib(640, 480), &l, err,
                                sizeof err),
            Status::kInvalidArgument);
  EXPECT_EQ(std::string(err).rfind("configuration invalid (", 0), 0u) << err;
  // validate() adjusted the size away from the calibration.
  c.size = lc::Size(1280, 720);
  c.stride = 2560;
  c.frameSize = 2560 * 720;
  EXPECT_EQ(check_stream_config(c, lc::CameraConfiguration::Adjusted, calib(640, 480), &l, err,
                                sizeof err),
            Status::kInvalidArgument);
  EXPECT_STREQ(err,
               "the camera configured 1280x720 but the calibration is for 640x480 (calibrate at "
               "the configured size)");
  // validate() substituted a raw Bayer format.
  c = stream(lc::formats::SRGGB10, 640, 480, 1280, 640 * 480 * 2);
  EXPECT_EQ(check_stream_config(c, lc::CameraConfiguration::Adjusted, calib(640, 480), &l, err,
                                sizeof err),
            Status::kUnsupported);
  EXPECT_STREQ(err, "no convertible pixel format (the camera chose SRGGB10)");
  c = stream(lc::formats::BGR888, 640, 480, 1000, 0);
  EXPECT_EQ(
      check_stream_config(c, lc::CameraConfiguration::Valid, calib(640, 480), &l, err, sizeof err),
      Status::kDeviceError);
  EXPECT_STREQ(err, "stride 1000 below the minimum 1920 for RGB24");
  c = stream(lc::formats::BGR888, 640, 480, 1920, 1920 * 100);
  EXPECT_EQ(
      check_stream_config(c, lc::CameraConfiguration::Valid, calib(640, 480), &l, err, sizeof err),
      Status::kDeviceError);
  EXPECT_STREQ(err, "frameSize 192000 below the 921600 bytes of a RGB24 frame");
}

TEST(LibcameraSource, ZeroCamerasIsAClearError) {
  const int n = count_cameras();
  ASSERT_GE(n, 0) << "the camera manager failed to start";
  if (n > 0) GTEST_SKIP() << n << " camera(s) present: the zero-camera path cannot be tested";
  LibcameraSource src;
  LibcameraOptions o;
  EXPECT_EQ(src.open(o), Status::kDeviceError);
  EXPECT_STREQ(src.last_error(), "libcamera: no cameras found");
  o.camera_id = "/base/soc/i2c0mux/i2c@1/imx219@10";
  EXPECT_EQ(src.open(o), Status::kDeviceError);
  EXPECT_STREQ(src.last_error(), "libcamera: no cameras found");
  Frame f;
  EXPECT_EQ(src.next(&f), Status::kInvalidArgument);
  EXPECT_STREQ(src.last_error(), "libcamera: not open");
}

TEST(LibcameraSource, OptionsAndRewind) {
  LibcameraSource src;
  LibcameraOptions o;
  o.buffers = 1;
  EXPECT_EQ(src.open(o), Status::kInvalidArgument);
  EXPECT_STREQ(src.last_error(), "libcamera: options out of range (buffers 2..8, timeout_ms > 0)");
  EXPECT_EQ(src.rewind(), Status::kUnsupported);
  EXPECT_STREQ(src.last_error(), "libcamera: a live camera cannot rewind");
}

}  // namespace
}  // namespace libcam
}  // namespace capture
}  // namespace deeptam

#else
TEST(LibcameraSource, NotBuilt) { GTEST_SKIP() << "libcamera not found: the source is not built"; }
#endif
