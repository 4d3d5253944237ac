// V4L2 frame source against the simulated driver (host/v4l2_sim/sim_driver.h): format
// negotiation, streaming without allocation, every error path with its message, and the pixel
// conversions against a naive real-valued reference.
#include <linux/videodev2.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <jpeglib.h>

#include "host/v4l2_sim/sim_driver.h"
#include "ports/capture/v4l2/pixel_convert.h"
#include "ports/capture/v4l2/v4l2_source.h"
#include "support/alloc_counter.h"

namespace deeptam {
namespace capture {
namespace v4l2 {
namespace {

struct FreeDeleter {
  void operator()(void* p) const { std::free(p); }
};
using AlignedBuf = std::unique_ptr<uint8_t, FreeDeleter>;
AlignedBuf aligned(size_t n) {
  return AlignedBuf(static_cast<uint8_t*>(std::aligned_alloc(64, (n + 63) / 64 * 64)));
}

SimFormat fmt(uint32_t fourcc, std::initializer_list<std::pair<int, int>> sizes) {
  SimFormat f;
  f.fourcc = fourcc;
  for (auto s : sizes) {
    f.sizes[f.num_sizes][0] = s.first;
    f.sizes[f.num_sizes][1] = s.second;
    ++f.num_sizes;
  }
  return f;
}

// A webcam-like node: MJPG first (as uvcvideo lists it), then YUYV.
SimConfig webcam() {
  SimConfig c;
  c.formats[0] = fmt(V4L2_PIX_FMT_MJPEG, {{640, 480}, {320, 240}});
  c.formats[1] = fmt(V4L2_PIX_FMT_YUYV, {{640, 480}, {320, 240}, {160, 120}});
  c.num_formats = 2;
  return c;
}

SimConfig single(uint32_t fourcc, int w, int h) {
  SimConfig c;
  c.formats[0] = fmt(fourcc, {{w, h}});
  c.num_formats = 1;
  return c;
}

Calibration calib(int w, int h) {
  Calibration k;
  k.fx = k.fy = 0.9 * w;
  k.cx = 0.5 * w;
  k.cy = 0.5 * h;
  k.width = w;
  k.height = h;
  return k;
}

V4l2Options opts(int w = 640, int h = 480) {
  V4l2Options o;
  o.calibration = calib(w, h);
  return o;
}

// ---------------------------------------------------------------- conversion vs naive reference

void naive_yuv(YuvMatrix m, int y, int u, int v, double out[3]) {
  const bool bt709 = m == YuvMatrix::kBt709Limited || m == YuvMatrix::kBt709Full;
  const bool full = m == YuvMatrix::kBt601Full || m == YuvMatrix::kBt709Full;
  const double kr = bt709 ? 0.2126 : 0.299, kb = bt709 ? 0.0722 : 0.114, kg = 1 - kr - kb;
  const double yy = full ? y : (y - 16) * 255.0 / 219.0;
  const double pb = (u - 128) * (full ? 1.0 : 255.0 / 224.0);
  const double pr = (v - 128) * (full ? 1.0 : 255.0 / 224.0);
  out[0] = yy + 2 * (1 - kr) * pr;
  out[2] = yy + 2 * (1 - kb) * pb;
  out[1] = (yy - kr * out[0] - kb * out[2]) / kg;
}

int naive_u8(double v) {
  const double r = std::floor(v + 0.5);
  return r < 0 ? 0 : (r > 255 ? 255 : static_cast<int>(r));
}

// Max |converted - naive| over the image; also the count of differing samples.
int compare_yuv(const uint8_t* rgb, int w, int h, YuvMatrix m,
                int (*sample)(const std::vector<uint8_t>&, size_t, int, int, int),
                const std::vector<uint8_t>& src, size_t stride, int* differing) {
  int worst = 0;
  *differing = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      double ref[3];
      naive_yuv(m, sample(src, stride, x, y, 0), sample(src, stride, x, y, 1),
                sample(src, stride, x, y, 2), ref);
      for (int c = 0; c < 3; ++c) {
        const int d = std::abs(rgb[(static_cast<size_t>(y) * w + x) * 3 + c] - naive_u8(ref[c]));
        if (d > 0) ++*differing;
        if (d > worst) worst = d;
      }
    }
  }
  return worst;
}

// Naive samplers: component 0 = Y, 1 = U (Cb), 2 = V (Cr).
int yuyv_sample(const std::vector<uint8_t>& s, size_t stride, int x, int y, int c) {
  const size_t base = static_cast<size_t>(y) * stride + static_cast<size_t>(x / 2) * 4;
  if (c == 0) return s[base + (x % 2 == 0 ? 0 : 2)];
  return s[base + (c == 1 ? 1 : 3)];
}
int uyvy_sample(const std::vector<uint8_t>& s, size_t stride, int x, int y, int c) {
  const size_t base = static_cast<size_t>(y) * stride + static_cast<size_t>(x / 2) * 4;
  if (c == 0) return s[base + (x % 2 == 0 ? 1 : 3)];
  return s[base + (c == 1 ? 0 : 2)];
}
int g_nv12_height = 0;
int nv12_sample(const std::vector<uint8_t>& s, size_t stride, int x, int y, int c) {
  if (c == 0) return s[static_cast<size_t>(y) * stride + static_cast<size_t>(x)];
  const size_t uv = stride * static_cast<size_t>(g_nv12_height) +
                    static_cast<size_t>(y / 2) * stride + static_cast<size_t>(x / 2) * 2;
  return s[uv + (c == 1 ? 0 : 1)];
}

const YuvMatrix kMatrices[] = {YuvMatrix::kBt601Limited, YuvMatrix::kBt601Full,
                               YuvMatrix::kBt709Limited, YuvMatrix::kBt709Full};

TEST(PixelConvert, YuyvUyvyNv12MatchNaiveReference) {
  std::mt19937 rng(1234);
  const int sizes[][2] = {{64, 48}, {37, 11}, {1, 1}, {2, 3}, {161, 7}};
  for (const auto& sz : sizes) {
    const int w = sz[0], h = sz[1];
    for (YuvMatrix m : kMatrices) {
      for (PixelFormat f : {PixelFormat::kYuyv, PixelFormat::kUyvy, PixelFormat::kNv12}) {
        PixelLayout l;
        l.format = f;
        l.width = w;
        l.height = h;
        l.matrix = m;
        l.stride = min_stride(f, w) + 13;  // padded lines
        std::vector<uint8_t> src(frame_bytes(l));
        for (auto& b : src) b = static_cast<uint8_t>(rng());
        std::vector<uint8_t> rgb(static_cast<size_t>(w) * h * 3, 0xA5);
        ASSERT_EQ(convert_to_rgb(l, src.data(), src.size(), rgb.data(), static_cast<size_t>(w) * 3),
                  Status::kOk);
        g_nv12_height = h;
        auto sampler = f == PixelFormat::kYuyv   ? yuyv_sample
                       : f == PixelFormat::kUyvy ? uyvy_sample
                                                 : nv12_sample;
        int differing = 0;
        const int worst = compare_yuv(rgb.data(), w, h, m, sampler, src, l.stride, &differing);
        EXPECT_LE(worst, 1) << pixel_format_name(f) << " " << w << "x" << h;
        // Q16 coefficients: only values within ~0.01 of a rounding boundary may differ.
        EXPECT_LE(differing, std::max(2, w * h * 3 / 50)) << pixel_format_name(f);
      }
    }
  }
}

TEST(PixelConvert, KnownValues) {
  uint8_t rgb[3];
  yuv_to_rgb_pixel(YuvMatrix::kBt601Limited, 16, 128, 128, rgb);
  EXPECT_EQ(rgb[0], 0);
  EXPECT_EQ(rgb[1], 0);
  EXPECT_EQ(rgb[2], 0);
  yuv_to_rgb_pixel(YuvMatrix::kBt601Limited, 235, 128, 128, rgb);
  EXPECT_EQ(rgb[0], 255);
  EXPECT_EQ(rgb[1], 255);
  EXPECT_EQ(rgb[2], 255);
  yuv_to_rgb_pixel(YuvMatrix::kBt601Full, 128, 128, 128, rgb);
  EXPECT_EQ(rgb[0], 128);
  EXPECT_EQ(rgb[1], 128);
  EXPECT_EQ(rgb[2], 128);
  // 75% red of the BT.601 colour bars: Y 65, Cb 100, Cr 212 -> (191, 0, 0) within 1.
  yuv_to_rgb_pixel(YuvMatrix::kBt601Limited, 65, 100, 212, rgb);
  EXPECT_NEAR(rgb[0], 191, 1);
  EXPECT_NEAR(rgb[1], 0, 1);
  EXPECT_NEAR(rgb[2], 0, 1);
}

TEST(PixelConvert, PackedRgbAndGreyAreExact) {
  const int w = 5, h = 3;
  for (PixelFormat f : {PixelFormat::kRgb24, PixelFormat::kBgr24, PixelFormat::kGrey}) {
    PixelLayout l;
    l.format = f;
    l.width = w;
    l.height = h;
    l.stride = min_stride(f, w) + 3;
    std::vector<uint8_t> src(frame_bytes(l));
    for (size_t i = 0; i < src.size(); ++i) src[i] = static_cast<uint8_t>(i * 7 + 1);
    std::vector<uint8_t> rgb(w * h * 3);
    ASSERT_EQ(convert_to_rgb(l, src.data(), src.size(), rgb.data(), w * 3), Status::kOk);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const uint8_t* o = &rgb[(y * w + x) * 3];
        const uint8_t* s = &src[y * l.stride + x * (f == PixelFormat::kGrey ? 1 : 3)];
        if (f == PixelFormat::kRgb24) {
          EXPECT_TRUE(o[0] == s[0] && o[1] == s[1] && o[2] == s[2]);
        } else if (f == PixelFormat::kBgr24) {
          EXPECT_TRUE(o[0] == s[2] && o[1] == s[1] && o[2] == s[0]);
        } else {
          EXPECT_TRUE(o[0] == s[0] && o[1] == s[0] && o[2] == s[0]);
        }
      }
    }
  }
}

TEST(PixelConvert, RejectsShortOrInvalidInput) {
  PixelLayout l;
  l.format = PixelFormat::kNv12;
  l.width = 8;
  l.height = 4;
  l.stride = 8;
  std::vector<uint8_t> src(frame_bytes(l)), rgb(8 * 4 * 3);
  EXPECT_EQ(frame_bytes(l), 8u * 6u);
  EXPECT_EQ(convert_to_rgb(l, src.data(), src.size() - 1, rgb.data(), 24),
            Status::kInvalidArgument);
  EXPECT_EQ(convert_to_rgb(l, src.data(), src.size(), rgb.data(), 23), Status::kInvalidArgument);
  EXPECT_EQ(convert_to_rgb(l, nullptr, src.size(), rgb.data(), 24), Status::kInvalidArgument);
  l.stride = 7;  // below min_stride
  EXPECT_EQ(convert_to_rgb(l, src.data(), src.size(), rgb.data(), 24), Status::kInvalidArgument);
  l.stride = 8;
  l.width = 0;
  EXPECT_EQ(convert_to_rgb(l, src.data(), src.size(), rgb.data(), 24), Status::kInvalidArgument);
}

// Encodes RGB as a baseline JPEG (quality 95) with libjpeg.
std::vector<uint8_t> encode_jpeg(const std::vector<uint8_t>& rgb, int w, int h) {
  jpeg_compress_struct c;
  jpeg_error_mgr err;
  c.err = jpeg_std_error(&err);
  jpeg_create_compress(&c);
  unsigned char* out = nullptr;
  unsigned long out_size = 0;
  jpeg_mem_dest(&c, &out, &out_size);
  c.image_width = static_cast<JDIMENSION>(w);
  c.image_height = static_cast<JDIMENSION>(h);
  c.input_components = 3;
  c.in_color_space = JCS_RGB;
  jpeg_set_defaults(&c);
  jpeg_set_quality(&c, 95, TRUE);
  jpeg_start_compress(&c, TRUE);
  while (c.next_scanline < c.image_height) {
    JSAMPROW row = const_cast<uint8_t*>(&rgb[static_cast<size_t>(c.next_scanline) * w * 3]);
    jpeg_write_scanlines(&c, &row, 1);
  }
  jpeg_finish_compress(&c);
  jpeg_destroy_compress(&c);
  std::vector<uint8_t> v(out, out + out_size);
  std::free(out);
  return v;
}

std::vector<uint8_t> smooth_rgb(int w, int h) {
  std::vector<uint8_t> rgb(static_cast<size_t>(w) * h * 3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      uint8_t* p = &rgb[(static_cast<size_t>(y) * w + x) * 3];
      p[0] = static_cast<uint8_t>(x * 255 / w);
      p[1] = static_cast<uint8_t>(y * 255 / h);
      p[2] = 128;
    }
  }
  return rgb;
}

TEST(PixelConvert, MjpegDecodesAndRejectsCorruptFrames) {
  if (!pixel_format_supported(PixelFormat::kMjpeg)) GTEST_SKIP() << "built without libjpeg";
  const int w = 64, h = 48;
  const std::vector<uint8_t> ref = smooth_rgb(w, h);
  const std::vector<uint8_t> jpg = encode_jpeg(ref, w, h);
  PixelLayout l;
  l.format = PixelFormat::kMjpeg;
  l.width = w;
  l.height = h;
  std::vector<uint8_t> rgb(ref.size());
  ASSERT_EQ(convert_to_rgb(l, jpg.data(), jpg.size(), rgb.data(), w * 3), Status::kOk);
  double err = 0;
  for (size_t i = 0; i < rgb.size(); ++i) err += std::abs(rgb[i] - ref[i]);
  EXPECT_LT(err / static_cast<double>(rgb.size()), 2.0);
  // Wrong size, truncated header, garbage: an error, never a crash.
  l.width = 32;
  EXPECT_EQ(convert_to_rgb(l, jpg.data(), jpg.size(), rgb.data(), w * 3), Status::kInvalidArgument);
  l.width = w;
  EXPECT_EQ(convert_to_rgb(l, jpg.data(), 20, rgb.data(), w * 3), Status::kInvalidArgument);
  std::vector<uint8_t> junk(500, 0x5a);
  EXPECT_EQ(convert_to_rgb(l, junk.data(), junk.size(), rgb.data(), w * 3),
            Status::kInvalidArgument);
}

// ---------------------------------------------------------------- negotiation

TEST(V4l2Negotiation, PrefersRawYuyvOverMjpeg) {
  SimDriver sim(webcam());
  V4l2Source src(sim.syscalls());
  ASSERT_EQ(src.open(opts()), Status::kOk) << src.last_error();
  EXPECT_EQ(src.layout().format, PixelFormat::kYuyv);
  EXPECT_EQ(src.layout().width, 640);
  EXPECT_EQ(src.layout().height, 480);
  EXPECT_EQ(src.layout().stride, 1280u);
  EXPECT_EQ(src.layout().matrix, YuvMatrix::kBt601Limited);  // sRGB -> 601, limited range
  EXPECT_EQ(src.num_device_formats(), 2);
  EXPECT_STREQ(src.driver(), "vivid");
  EXPECT_EQ(src.buffer_count(), 4);
  EXPECT_EQ(src.info().frame_count, -1);
  EXPECT_EQ(src.info().rgb_bytes(), 640u * 480u * 3u);
  EXPECT_TRUE(sim.streaming());
}

TEST(V4l2Negotiation, ForcedMjpeg) {
  if (!pixel_format_supported(PixelFormat::kMjpeg)) GTEST_SKIP() << "built without libjpeg";
  SimConfig c = webcam();
  const std::vector<uint8_t> jpg = encode_jpeg(smooth_rgb(320, 240), 320, 240);
  c.jpeg = jpg.data();
  c.jpeg_bytes = jpg.size();
  SimDriver sim(c);
  V4l2Source src(sim.syscalls());
  V4l2Options o = opts(320, 240);
  o.any_format = false;
  o.format = PixelFormat::kMjpeg;
  ASSERT_EQ(src.open(o), Status::kOk) << src.last_error();
  EXPECT_EQ(src.layout().format, PixelFormat::kMjpeg);
  AlignedBuf rgb = aligned(src.info().rgb_bytes());
  Frame f;
  f.rgb = rgb.get();
  f.rgb_capacity = src.info().rgb_bytes();
  for (int i = 0; i < 3; ++i) ASSERT_EQ(src.next(&f), Status::kOk) << src.last_error();
  EXPECT_EQ(f.width, 320);
}

TEST(V4l2Negotiation, DriverAdjustsSize) {
  SimDriver sim(webcam());
  V4l2Source src(sim.syscalls());
  V4l2Options o;  // no calibration: capture-only, the adjusted size is accepted
  o.width = 600;
  o.height = 400;
  ASSERT_EQ(src.open(o), Status::kOk) << src.last_error();
  EXPECT_EQ(src.layout().width, 640);  // nearest listed size
  EXPECT_EQ(src.info().calibration.width, 640);
  src.close();
  // With a calibration for the requested size the mismatch is an error.
  o.calibration = calib(600, 400);
  EXPECT_EQ(src.open(o), Status::kInvalidArgument);
  EXPECT_STREQ(src.last_error(),
               "v4l2: /dev/video0: the driver negotiated 640x480 but the calibration is for "
               "600x400 (calibrate at the negotiated size)");
  EXPECT_EQ(sim.stats().open_fds, 0);
}

TEST(V4l2Negotiation, KeepsDriverSizeWithoutRequest) {
  SimDriver sim(webcam());
  V4l2Source src(sim.syscalls());
  V4l2Options o;
  ASSERT_EQ(src.open(o), Status::kOk) << src.last_error();
  EXPECT_EQ(src.layout().width, 640);
  EXPECT_EQ(src.layout().height, 480);
}

TEST(V4l2Negotiation, PaddedStrideAndColorimetry) {
  SimConfig c = single(V4L2_PIX_FMT_YUYV, 100, 20);
  c.stride_align = 64;
  c.colorspace = V4L2_COLORSPACE_REC709;
  SimDriver sim(c);
  V4l2Source src(sim.syscalls());
  ASSERT_EQ(src.open(opts(100, 20)), Status::kOk) << src.last_error();
  EXPECT_EQ(src.layout().stride, 256u);
  EXPECT_EQ(src.layout().matrix, YuvMatrix::kBt709Limited);
  src.close();
  sim.config().colorspace = V4L2_COLORSPACE_JPEG;
  ASSERT_EQ(src.open(opts(100, 20)), Status::kOk) << src.last_error();
  EXPECT_EQ(src.layout().matrix, YuvMatrix::kBt601Full);
  src.close();
  sim.config().quantization = V4L2_QUANTIZATION_LIM_RANGE;
  sim.config().ycbcr_enc = V4L2_YCBCR_ENC_709;
  ASSERT_EQ(src.open(opts(100, 20)), Status::kOk) << src.last_error();
  EXPECT_EQ(src.layout().matrix, YuvMatrix::kBt709Limited);
}

TEST(V4l2Negotiation, ForcedFormatNotOffered) {
  SimDriver sim(webcam());
  V4l2Source src(sim.syscalls());
  V4l2Options o = opts();
  o.any_format = false;
  o.format = PixelFormat::kNv12;
  EXPECT_EQ(src.open(o), Status::kUnsupported);
  EXPECT_STREQ(src.last_error(),
               "v4l2: /dev/video0: pixel format NV12 not offered (device offers: MJPG YUYV)");
  EXPECT_EQ(sim.stats().open_fds, 0);
}

TEST(V4l2Negotiation, NoSupportedFormat) {
  SimDriver sim(single(V4L2_PIX_FMT_H264, 640, 480));
  V4l2Source src(sim.syscalls());
  EXPECT_EQ(src.open(opts()), Status::kUnsupported);
  char expected[256];
  std::snprintf(expected, sizeof expected,
                "v4l2: /dev/video0: no supported pixel format (device offers: H264; supported: "
                "YUYV UYVY NV12 RGB3 BGR3 GREY%s)",
                pixel_format_supported(PixelFormat::kMjpeg) ? " MJPG JPEG" : "");
  EXPECT_STREQ(src.last_error(), expected);
}

TEST(V4l2Negotiation, UnsupportedFormatEinvalAndReplacement) {
  // The node lists GREY but S_FMT does not know it: an old driver fails with EINVAL...
  SimConfig c = single(V4L2_PIX_FMT_YUYV, 640, 480);
  c.enum_extra = V4L2_PIX_FMT_GREY;
  c.legacy_einval = true;
  SimDriver sim(c);
  V4l2Source src(sim.syscalls());
  V4l2Options o = opts();
  o.any_format = false;
  o.format = PixelFormat::kGrey;
  EXPECT_EQ(src.open(o), Status::kUnsupported);
  EXPECT_STREQ(src.last_error(),
               "v4l2: /dev/video0: format GREY 640x480 rejected (VIDIOC_S_FMT: EINVAL)");
  // ...a current one (vivid) substitutes its default format, which the source refuses.
  sim.config().legacy_einval = false;
  EXPECT_EQ(src.open(o), Status::kUnsupported);
  EXPECT_STREQ(src.last_error(),
               "v4l2: /dev/video0: the driver replaced pixel format GREY by YUYV");
  EXPECT_EQ(sim.stats().open_fds, 0);
}

// ---------------------------------------------------------------- streaming

TEST(V4l2Streaming, HundredFramesWithoutAllocation) {
  SimDriver sim(webcam());
  V4l2Source src(sim.syscalls());
  ASSERT_EQ(src.open(opts()), Status::kOk) << src.last_error();
  const SourceInfo& info = src.info();
  AlignedBuf rgb = aligned(info.rgb_bytes());
  // Expected frames: the driver's pattern through the same conversion (computed up front).
  std::vector<uint8_t> raw(sim.sizeimage()), expected(info.rgb_bytes());
  Frame f;
  f.rgb = rgb.get();
  f.rgb_capacity = info.rgb_bytes();
  const int64_t mmaps = sim.stats().mmaps, reqbufs = sim.stats().reqbufs;
  const int64_t before = test::allocation_count();
  double last_t = -1;
  bool all_equal = true;
  for (int i = 0; i < 100; ++i) {
    ASSERT_EQ(src.next(&f), Status::kOk) << src.last_error();
    ASSERT_EQ(f.index, i);
    ASSERT_FALSE(f.end_of_stream);
    ASSERT_EQ(f.width, 640);
    ASSERT_GT(f.timestamp, last_t);
    if (last_t >= 0) ASSERT_NEAR(f.timestamp - last_t, 0.033333, 1e-6);
    last_t = f.timestamp;
    if (i % 25 == 0) {  // spot-check content (conversion runs outside the counted region)
      const int64_t a = test::allocation_count();
      SimDriver::fill_pattern(V4L2_PIX_FMT_YUYV, 640, 480, sim.bytesperline(),
                              static_cast<uint32_t>(i), raw.data());
      ASSERT_EQ(convert_to_rgb(src.layout(), raw.data(), raw.size(), expected.data(), 640 * 3),
                Status::kOk);
      all_equal = all_equal && std::memcmp(expected.data(), f.rgb, expected.size()) == 0;
      ASSERT_EQ(test::allocation_count(), a);
    }
  }
  const int64_t after = test::allocation_count();
  EXPECT_TRUE(all_equal);
  if (test::alloc_counter_active()) EXPECT_EQ(after - before, 0) << "allocations while streaming";
  EXPECT_EQ(sim.stats().mmaps, mmaps);  // the ring is set up once
  EXPECT_EQ(sim.stats().reqbufs, reqbufs);
  EXPECT_EQ(sim.stats().frames_captured, 100);
  EXPECT_EQ(src.dropped_frames(), 0);
  EXPECT_NEAR(last_t, 1000.0 + 99 * 0.033333, 1e-3);  // the kernel (driver) timestamps
  src.close();
  EXPECT_EQ(sim.stats().open_fds, 0);
  EXPECT_EQ(sim.stats().mapped, 0);
  EXPECT_EQ(sim.stats().allocated, 0);  // REQBUFS(0) after munmap freed the driver's buffers
  EXPECT_FALSE(sim.streaming());
}

TEST(V4l2Streaming, EveryRawFormat) {
  const uint32_t fourccs[] = {V4L2_PIX_FMT_YUYV,  V4L2_PIX_FMT_UYVY,  V4L2_PIX_FMT_NV12,
                              V4L2_PIX_FMT_RGB24, V4L2_PIX_FMT_BGR24, V4L2_PIX_FMT_GREY};
  for (uint32_t fc : fourccs) {
    SimConfig c = single(fc, 96, 64);
    c.stride_align = 32;
    SimDriver sim(c);
    V4l2Source src(sim.syscalls());
    ASSERT_EQ(src.open(opts(96, 64)), Status::kOk) << src.last_error();
    PixelFormat pf;
    ASSERT_TRUE(pixel_format_of_fourcc(fc, &pf));
    EXPECT_EQ(src.layout().format, pf);
    AlignedBuf rgb = aligned(src.info().rgb_bytes());
    std::vector<uint8_t> raw(sim.sizeimage()), expected(src.info().rgb_bytes());
    Frame f;
    f.rgb = rgb.get();
    f.rgb_capacity = src.info().rgb_bytes();
    for (uint32_t i = 0; i < 10; ++i) {
      ASSERT_EQ(src.next(&f), Status::kOk) << src.last_error();
      SimDriver::fill_pattern(fc, 96, 64, sim.bytesperline(), i, raw.data());
      ASSERT_EQ(convert_to_rgb(src.layout(), raw.data(), raw.size(), expected.data(), 96 * 3),
                Status::kOk);
      EXPECT_EQ(std::memcmp(expected.data(), f.rgb, expected.size()), 0) << pixel_format_name(pf);
    }
  }
}

TEST(V4l2Streaming, SpuriousWakeupsDropsAndSequenceGaps) {
  SimConfig c = webcam();
  c.spurious_every = 3;  // poll says POLLIN, DQBUF says EAGAIN
  c.error_every = 7;     // V4L2_BUF_FLAG_ERROR
  c.short_every = 11;    // bytesused = sizeimage / 2
  c.skip_every = 13;     // a sequence number the driver skipped
  SimDriver sim(c);
  V4l2Source src(sim.syscalls());
  ASSERT_EQ(src.open(opts(320, 240)), Status::kOk) << src.last_error();
  AlignedBuf rgb = aligned(src.info().rgb_bytes());
  Frame f;
  f.rgb = rgb.get();
  f.rgb_capacity = src.info().rgb_bytes();
  for (int i = 0; i < 100; ++i) ASSERT_EQ(src.next(&f), Status::kOk) << src.last_error();
  EXPECT_EQ(f.index, 99);
  EXPECT_GT(sim.stats().eagain, 0);
  EXPECT_GT(src.dropped_frames(), 10);
  EXPECT_EQ(src.dropped_frames(),
            sim.stats().frames_captured - 100 + sim.stats().frames_captured / 13);
}

TEST(V4l2Streaming, BufferChecksAndRewind) {
  SimDriver sim(webcam());
  V4l2Source src(sim.syscalls());
  ASSERT_EQ(src.open(opts()), Status::kOk);
  AlignedBuf rgb = aligned(src.info().rgb_bytes() + 64);
  Frame f;
  f.rgb = rgb.get() + 1;
  f.rgb_capacity = src.info().rgb_bytes();
  EXPECT_EQ(src.next(&f), Status::kMisaligned);
  f.rgb = rgb.get();
  f.rgb_capacity = 10;
  EXPECT_EQ(src.next(&f), Status::kInvalidArgument);
  EXPECT_EQ(src.rewind(), Status::kUnsupported);
  EXPECT_STREQ(src.last_error(), "v4l2: /dev/video0: a live camera cannot rewind");
}

// ---------------------------------------------------------------- error paths

TEST(V4l2Errors, NoSuchDevice) {
  SimDriver sim(webcam());
  V4l2Source src(sim.syscalls());
  V4l2Options o = opts();
  o.device = "/dev/video9";
  EXPECT_EQ(src.open(o), Status::kDeviceError);
  EXPECT_STREQ(src.last_error(), "v4l2: /dev/video9: no such device");
}

TEST(V4l2Errors, NotAV4l2Device) {
  SimConfig c = webcam();
  c.not_v4l2 = true;
  SimDriver sim(c);
  V4l2Source src(sim.syscalls());
  EXPECT_EQ(src.open(opts()), Status::kDeviceError);
  EXPECT_STREQ(src.last_error(),
               "v4l2: /dev/video0: not a V4L2 device (VIDIOC_QUERYCAP failed: Inappropriate ioctl "
               "for device)");
  EXPECT_EQ(sim.stats().open_fds, 0);
}

TEST(V4l2Errors, NotACaptureDevice) {
  SimConfig c = webcam();
  c.device_caps = V4L2_CAP_VIDEO_OUTPUT | V4L2_CAP_STREAMING;  // vivid's output node
  SimDriver sim(c);
  V4l2Source src(sim.syscalls());
  EXPECT_EQ(src.open(opts()), Status::kUnsupported);
  EXPECT_STREQ(src.last_error(),
               "v4l2: /dev/video0: not a video capture device (vivid, capabilities 0x04000002)");
  sim.config().device_caps = V4L2_CAP_VIDEO_CAPTURE_MPLANE | V4L2_CAP_STREAMING;
  EXPECT_EQ(src.open(opts()), Status::kUnsupported);
  EXPECT_STREQ(src.last_error(),
               "v4l2: /dev/video0: multi-planar capture only (V4L2_CAP_VIDEO_CAPTURE_MPLANE); "
               "this source supports single-planar capture (use libcamera for this camera)");
  sim.config().device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_READWRITE;
  EXPECT_EQ(src.open(opts()), Status::kUnsupported);
  EXPECT_STREQ(src.last_error(),
               "v4l2: /dev/video0: no streaming I/O (V4L2_CAP_STREAMING missing)");
  EXPECT_EQ(sim.stats().open_fds, 0);
}

TEST(V4l2Errors, BusyAnotherProgramStreams) {
  SimDriver sim(webcam());
  V4l2Source first(sim.syscalls()), second(sim.syscalls());
  ASSERT_EQ(first.open(opts()), Status::kOk) << first.last_error();
  EXPECT_EQ(second.open(opts()), Status::kDeviceError);
  EXPECT_STREQ(second.last_error(),
               "v4l2: /dev/video0: device busy (VIDIOC_S_FMT: EBUSY; another program is "
               "streaming from it)");
  EXPECT_EQ(sim.stats().open_fds, 1);
  first.close();
  EXPECT_EQ(second.open(opts()), Status::kOk) << second.last_error();
}

TEST(V4l2Errors, BusyExclusiveOpen) {
  SimConfig c = webcam();
  c.exclusive_open = true;
  SimDriver sim(c);
  V4l2Source src(sim.syscalls());
  EXPECT_EQ(src.open(opts()), Status::kDeviceError);
  EXPECT_STREQ(src.last_error(),
               "v4l2: /dev/video0: device busy (EBUSY on open: another program holds it)");
}

TEST(V4l2Errors, NoMmapStreamingAndTooFewBuffers) {
  SimConfig c = webcam();
  c.reject_mmap_io = true;
  SimDriver sim(c);
  V4l2Source src(sim.syscalls());
  EXPECT_EQ(src.open(opts()), Status::kUnsupported);
  EXPECT_STREQ(src.last_error(),
               "v4l2: /dev/video0: mmap streaming not supported (VIDIOC_REQBUFS: EINVAL)");
  sim.config().reject_mmap_io = false;
  sim.config().min_buffers = 1;
  sim.config().max_buffers = 1;
  EXPECT_EQ(src.open(opts()), Status::kDeviceError);
  EXPECT_STREQ(src.last_error(),
               "v4l2: /dev/video0: insufficient buffer memory (REQBUFS granted 1 of 4)");
  EXPECT_EQ(sim.stats().open_fds, 0);
  EXPECT_EQ(sim.stats().allocated, 0);
}

TEST(V4l2Errors, Timeout) {
  SimConfig c = webcam();
  c.stalled = true;
  SimDriver sim(c);
  V4l2Source src(sim.syscalls());
  V4l2Options o = opts();
  o.timeout_ms = 250;
  ASSERT_EQ(src.open(o), Status::kOk);
  AlignedBuf rgb = aligned(src.info().rgb_bytes());
  Frame f;
  f.rgb = rgb.get();
  f.rgb_capacity = src.info().rgb_bytes();
  EXPECT_EQ(src.next(&f), Status::kTimeout);
  EXPECT_STREQ(src.last_error(), "v4l2: /dev/video0: no frame within 250 ms");
  sim.config().stalled = false;  // the camera recovers
  EXPECT_EQ(src.next(&f), Status::kOk) << src.last_error();
}

TEST(V4l2Errors, UnpluggedMidStream) {
  SimConfig c = webcam();
  c.unplug_after = 5;
  SimDriver sim(c);
  V4l2Source src(sim.syscalls());
  ASSERT_EQ(src.open(opts()), Status::kOk);
  AlignedBuf rgb = aligned(src.info().rgb_bytes());
  Frame f;
  f.rgb = rgb.get();
  f.rgb_capacity = src.info().rgb_bytes();
  for (int i = 0; i < 5; ++i) ASSERT_EQ(src.next(&f), Status::kOk) << src.last_error();
  const char* kMsg =
      "v4l2: /dev/video0: device disconnected (ENODEV) while streaming, after 5 frames";
  EXPECT_EQ(src.next(&f), Status::kDeviceError);
  EXPECT_STREQ(src.last_error(), kMsg);
  EXPECT_EQ(src.next(&f), Status::kDeviceError);  // stays disconnected
  EXPECT_STREQ(src.last_error(), kMsg);
  src.close();  // munmap + close still succeed after unplug
  EXPECT_EQ(sim.stats().open_fds, 0);
  EXPECT_EQ(sim.stats().mapped, 0);
  // The node is gone: reopening says so.
  EXPECT_EQ(src.open(opts()), Status::kDeviceError);
  EXPECT_STREQ(src.last_error(), "v4l2: /dev/video0: no such device");
}

TEST(V4l2Errors, TooManyCorruptFrames) {
  SimConfig c = webcam();
  c.error_every = 1;
  SimDriver sim(c);
  V4l2Source src(sim.syscalls());
  ASSERT_EQ(src.open(opts()), Status::kOk);
  AlignedBuf rgb = aligned(src.info().rgb_bytes());
  Frame f;
  f.rgb = rgb.get();
  f.rgb_capacity = src.info().rgb_bytes();
  EXPECT_EQ(src.next(&f), Status::kDeviceError);
  EXPECT_STREQ(src.last_error(),
               "v4l2: /dev/video0: 31 frames in a row dropped (corrupt or incomplete)");
}

TEST(V4l2Errors, BadOptions) {
  SimDriver sim(webcam());
  V4l2Source src(sim.syscalls());
  V4l2Options o = opts();
  o.buffers = 1;
  EXPECT_EQ(src.open(o), Status::kInvalidArgument);
  EXPECT_STREQ(
      src.last_error(),
      "v4l2: /dev/video0: options out of range (buffers 2..16, timeout_ms > 0, size >= 0)");
  EXPECT_EQ(sim.stats().opens, 0);
}

}  // namespace
}  // namespace v4l2
}  // namespace capture
}  // namespace deeptam
