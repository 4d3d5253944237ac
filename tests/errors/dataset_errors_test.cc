// Bad-input catalogue: recorded sequences (host/dataset): missing files, unreadable,
// truncated or oversized images, depth of the wrong size or type, NaN/Inf and non-rigid poses,
// timestamps out of order. Every case asserts the exact status and message
// (tests/errors/catalogue.h); "<dir>" stands for the sequence folder.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "deeptam/geometry/se3.h"
#include "host/dataset/calibration_io.h"
#include "host/dataset/dataset_source.h"
#include "host/dataset/trajectory.h"
#include "host/io/image_io.h"
#include "tests/errors/catalogue.h"

namespace deeptam {
namespace {

using capture::Frame;
using dataset::DatasetOptions;
using dataset::DatasetSource;
using test::expect_error;
using test::write_text;

constexpr int kW = 8, kH = 6;

void write_rgb(const std::string& path, int w = kW, int h = kH) {
  std::vector<uint8_t> px(static_cast<size_t>(w * h * 3), 100);
  ASSERT_EQ(synthetic::write_png_rgb8(path.c_str(), px.data(), w, h, 1), Status::kOk);
}
void write_depth(const std::string& path, int w = kW, int h = kH) {
  std::vector<uint16_t> d(static_cast<size_t>(w * h), 5000);
  ASSERT_EQ(synthetic::write_png_gray16(path.c_str(), d.data(), w, h, 1), Status::kOk);
}

// A valid TUM folder of 3 frames (8x6) with depth, ground truth and intrinsics.
std::string make_tum() {
  const std::string dir = test::make_temp_dir();
  mkdir((dir + "/rgb").c_str(), 0755);
  mkdir((dir + "/depth").c_str(), 0755);
  std::string rgb, depth, gt;
  for (int i = 0; i < 3; ++i) {
    write_rgb(dir + "/rgb/" + std::to_string(i) + ".png");
    write_depth(dir + "/depth/" + std::to_string(i) + ".png");
    rgb += "1." + std::to_string(i) + " rgb/" + std::to_string(i) + ".png\n";
    depth += "1." + std::to_string(i) + " depth/" + std::to_string(i) + ".png\n";
    gt += "1." + std::to_string(i) + " 0 0 " + std::to_string(i) + " 0 0 0 1\n";
  }
  write_text(dir + "/rgb.txt", rgb);
  write_text(dir + "/depth.txt", depth);
  write_text(dir + "/groundtruth.txt", gt);
  write_text(dir + "/intrinsics.txt", "10 10 4 3 5000 8 6\n");
  return dir;
}

// A valid native 7-Scenes folder of 2 frames.
std::string make_7scenes() {
  const std::string dir = test::make_temp_dir();
  mkdir((dir + "/frames").c_str(), 0755);
  write_text(dir + "/camera-intrinsics.txt", "585 0 4\n0 585 3\n0 0 1\n");
  for (int i = 0; i < 2; ++i) {
    char stem[64];
    std::snprintf(stem, sizeof stem, "/frames/frame-%06d", i);
    write_rgb(dir + stem + ".color.png");
    write_depth(dir + stem + ".depth.png");
    write_text(dir + stem + ".pose.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  }
  return dir;
}

struct Buffers {
  explicit Buffers(const capture::SourceInfo& info)
      : rgb(info.rgb_bytes()), depth(info.depth_elements()) {
    frame.rgb = rgb.data();
    frame.rgb_capacity = info.rgb_bytes();
    frame.depth_u16 = depth.data();
    frame.depth_capacity = info.depth_elements();
  }
  template <typename T>
  struct Aligned {
    explicit Aligned(size_t n)
        : p(static_cast<T*>(aligned_alloc(64, (n * sizeof(T) + 63) / 64 * 64))) {}
    ~Aligned() { free(p); }
    T* data() { return p; }
    T* p;
  };
  Aligned<uint8_t> rgb;
  Aligned<uint16_t> depth;
  Frame frame;
};

// Opens `dir`; on success reads frames until an error or the end. Returns the first error and
// the number of frames delivered before it.
Status open_and_read(const std::string& dir, std::string* message, int* delivered = nullptr) {
  DatasetSource src;
  Status s = src.open(dir, DatasetOptions{});
  if (delivered != nullptr) *delivered = 0;
  if (s == Status::kOk) {
    Buffers b(src.info());
    for (;;) {
      s = src.next(&b.frame);
      if (s != Status::kOk || b.frame.end_of_stream) break;
      if (delivered != nullptr) ++*delivered;
    }
  }
  *message = src.last_error();
  return s;
}

// ---- missing files
// -------------------------------------------------------------------------------

TEST(SequenceErrors, NoIndexFiles) {
  const std::string dir = test::make_temp_dir();
  std::string msg;
  DatasetSource src;
  dataset::DatasetOptions o;
  o.layout = dataset::Layout::kTum;
  const Status s = src.open(dir, o);
  expect_error("TUM folder without rgb.txt or associations.txt", Status::kInvalidArgument, s,
               src.last_error(), "<dir>: neither rgb.txt nor associations.txt (TUM layout)", dir);
}

TEST(SequenceErrors, EmptySevenScenesFolder) {
  const std::string dir = test::make_temp_dir();
  mkdir((dir + "/frames").c_str(), 0755);
  std::string msg;
  const Status s = open_and_read(dir, &msg);
  expect_error("7-Scenes folder without frame-NNNNNN.color.* files", Status::kInvalidArgument, s,
               msg, "<dir>/frames: no frame-NNNNNN.color.png / .color.jpg files (7-Scenes layout)",
               dir);
}

TEST(SequenceErrors, FirstImageMissing) {
  const std::string dir = make_tum();
  std::remove((dir + "/rgb/0.png").c_str());
  std::string msg;
  const Status s = open_and_read(dir, &msg);
  expect_error("the first colour image listed in rgb.txt is missing", Status::kInvalidArgument, s,
               msg, "<dir>/rgb/0.png: cannot decode (PNG or JPEG expected): cannot open the file",
               dir);
}

TEST(SequenceErrors, LaterImageMissing) {
  const std::string dir = make_tum();
  std::remove((dir + "/rgb/2.png").c_str());
  std::string msg;
  int delivered = 0;
  const Status s = open_and_read(dir, &msg, &delivered);
  expect_error(
      "a colour image in the middle of a sequence is missing (frames before it are delivered)",
      Status::kInvalidArgument, s, msg,
      "<dir>/rgb/2.png: cannot decode (PNG or JPEG expected): cannot open the file", dir);
  EXPECT_EQ(delivered, 2);
}

TEST(SequenceErrors, DepthMissing) {
  const std::string dir = make_tum();
  std::remove((dir + "/depth/1.png").c_str());
  std::string msg;
  const Status s = open_and_read(dir, &msg);
  expect_error("a depth image listed in depth.txt is missing", Status::kInvalidArgument, s, msg,
               "<dir>/depth/1.png: cannot decode (16-bit greyscale PNG expected): cannot open the "
               "file",
               dir);
}

TEST(SequenceErrors, IntrinsicsMissing) {
  const std::string dir = make_tum();
  std::remove((dir + "/intrinsics.txt").c_str());
  std::string msg;
  const Status s = open_and_read(dir, &msg);
  expect_error("TUM folder without intrinsics.txt (and no --intrinsics)", Status::kInvalidArgument,
               s, msg,
               "<dir>: no calibration (intrinsics.txt is missing): pass an intrinsics file (fx fy "
               "cx cy width height [k1 k2 p1 p2 k3])",
               dir);
}

// ---- unreadable / truncated / oversized images
// ---------------------------------------------------

TEST(ImageErrors, NotAnImage) {
  const std::string dir = make_tum();
  write_text(dir + "/rgb/0.png", "this is not an image\n");
  std::string msg;
  const Status s = open_and_read(dir, &msg);
  expect_error("a text file named .png", Status::kInvalidArgument, s, msg,
               "<dir>/rgb/0.png: cannot decode (PNG or JPEG expected): not a PNG or JPEG file "
               "(unknown signature)",
               dir);
}

TEST(ImageErrors, DirectoryInsteadOfImage) {
  const std::string dir = make_tum();
  std::remove((dir + "/rgb/0.png").c_str());
  mkdir((dir + "/rgb/0.png").c_str(), 0755);
  std::string msg;
  const Status s = open_and_read(dir, &msg);
  expect_error("an unreadable image path (a directory)", Status::kInvalidArgument, s, msg,
               "<dir>/rgb/0.png: cannot decode (PNG or JPEG expected): cannot read the file (not a "
               "regular file, or unreadable)",
               dir);
}

TEST(ImageErrors, TruncatedPng) {
  const std::string dir = make_tum();
  const std::string png = test::read_bytes(dir + "/rgb/1.png");
  write_text(dir + "/rgb/1.png", png.substr(0, png.size() - 30));
  std::string msg;
  const Status s = open_and_read(dir, &msg);
  expect_error("a truncated colour PNG", Status::kInvalidArgument, s, msg,
               "<dir>/rgb/1.png: cannot decode (PNG or JPEG expected): corrupt or truncated PNG",
               dir);
}

TEST(ImageErrors, TruncatedJpeg) {
  const std::string dir = make_7scenes();
  const std::string jpg = test::read_bytes(std::string(DEEPTAM_SOURCE_DIR) +
                                           "/tests/fuzz/corpus/image_decode_fuzz/progressive.jpg");
  ASSERT_GT(jpg.size(), 400u);
  std::remove((dir + "/frames/frame-000001.color.png").c_str());
  write_text(dir + "/frames/frame-000001.color.jpg", jpg.substr(0, jpg.size() * 3 / 4));
  synthetic::HeapArray<uint8_t> rgb;
  int w = 0, h = 0;
  const char* why = "";
  const Status s = synthetic::read_image_rgb8((dir + "/frames/frame-000001.color.jpg").c_str(),
                                              &rgb, &w, &h, &why);
  expect_error("a truncated JPEG (libjpeg would pad it with grey)", Status::kInvalidArgument, s,
               why, "truncated JPEG (premature end of data)");
}

// A PNG whose IHDR claims width x height, followed by an empty IDAT and IEND (no pixels).
std::string png_header(uint32_t width, uint32_t height, uint8_t bit_depth, uint8_t color_type) {
  auto be32 = [](uint32_t v) {
    return std::string{static_cast<char>(v >> 24), static_cast<char>(v >> 16),
                       static_cast<char>(v >> 8), static_cast<char>(v)};
  };
  auto chunk = [&](const std::string& type_and_data) {
    uint32_t crc = 0xffffffffu;  // CRC-32 (PNG) of type + data
    for (const char ch : type_and_data) {
      crc ^= static_cast<uint8_t>(ch);
      for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
    }
    return be32(static_cast<uint32_t>(type_and_data.size() - 4)) + type_and_data + be32(~crc);
  };
  std::string ihdr = "IHDR" + be32(width) + be32(height);
  ihdr += static_cast<char>(bit_depth);
  ihdr += static_cast<char>(color_type);
  ihdr += std::string(3, '\0');
  return std::string("\x89PNG\r\n\x1a\n", 8) + chunk(ihdr) + chunk("IDAT") + chunk("IEND");
}

TEST(ImageErrors, HostileHugeHeader) {
  const std::string dir = make_tum();
  write_text(dir + "/rgb/0.png", png_header(1000000, 1000000, 8, 2));
  std::string msg;
  const Status s = open_and_read(dir, &msg);
  expect_error("a PNG header claiming 1000000x1000000 pixels (rejected before allocation)",
               Status::kInvalidArgument, s, msg,
               "<dir>/rgb/0.png: cannot decode (PNG or JPEG expected): image dimensions exceed "
               "the decoder limit (16384 pixels per side, 64 Mpx)",
               dir);
}

TEST(ImageErrors, ColourImageOfAnotherSize) {
  const std::string dir = make_tum();
  write_rgb(dir + "/rgb/1.png", 4, 3);
  std::string msg;
  const Status s = open_and_read(dir, &msg);
  expect_error("a colour image whose size differs from the sequence's", Status::kInvalidArgument, s,
               msg, "<dir>/rgb/1.png: image is 4x3, the sequence is 8x6", dir);
}

// ---- depth
// ---------------------------------------------------------------------------------------

TEST(DepthErrors, DepthOfTheWrongSize) {
  const std::string dir = make_tum();
  write_depth(dir + "/depth/1.png", 4, 3);
  std::string msg;
  const Status s = open_and_read(dir, &msg);
  expect_error("a depth image smaller than the colour image", Status::kInvalidArgument, s, msg,
               "<dir>/depth/1.png: depth is 4x3, the colour image 8x6", dir);
}

TEST(DepthErrors, DepthNot16Bit) {
  const std::string dir = make_tum();
  write_rgb(dir + "/depth/0.png");
  std::string msg;
  const Status s = open_and_read(dir, &msg);
  expect_error("an 8-bit RGB PNG as depth", Status::kInvalidArgument, s, msg,
               "<dir>/depth/0.png: cannot decode (16-bit greyscale PNG expected): not a 16-bit "
               "greyscale PNG",
               dir);
}

// Regression: 16-bit grey+alpha depth used to pass the check and overflow the row buffer.
TEST(DepthErrors, DepthWithAlpha) {
  const std::string png = test::read_bytes(std::string(DEEPTAM_SOURCE_DIR) +
                                           "/tests/fuzz/corpus/image_decode_fuzz/gray_alpha16.png");
  ASSERT_FALSE(png.empty());
  synthetic::HeapArray<uint16_t> d;
  int w = 0, h = 0;
  const char* why = "";
  const Status s = synthetic::decode_png_gray16(reinterpret_cast<const uint8_t*>(png.data()),
                                                png.size(), &d, &w, &h, &why);
  expect_error("a 16-bit grey+alpha PNG as depth", Status::kInvalidArgument, s, why,
               "not a 16-bit greyscale PNG");
}

// ---- poses
// ---------------------------------------------------------------------------------------

TEST(PoseErrors, NanInGroundTruth) {
  const std::string dir = make_tum();
  write_text(dir + "/groundtruth.txt", "1.0 0 0 0 0 0 0 1\n1.1 nan 0 0 0 0 0 1\n");
  std::string msg;
  const Status s = open_and_read(dir, &msg);
  expect_error("NaN translation in groundtruth.txt", Status::kInvalidArgument, s, msg,
               "<dir>/groundtruth.txt:2: field 2 ('nan') is not a number", dir);
}

TEST(PoseErrors, InfInGroundTruth) {
  const std::string dir = make_tum();
  write_text(dir + "/groundtruth.txt", "1.0 0 0 0 0 0 0 1\n1.1 0 0 0 0 0 0 inf\n");
  std::string msg;
  const Status s = open_and_read(dir, &msg);
  expect_error("Inf quaternion component in groundtruth.txt", Status::kInvalidArgument, s, msg,
               "<dir>/groundtruth.txt:2: field 8 ('inf') is not a number", dir);
}

TEST(PoseErrors, OverflowingQuaternion) {
  const std::string dir = make_tum();
  write_text(dir + "/groundtruth.txt", "1.0 0 0 0 1e300 1e300 0 1\n");
  std::string msg;
  const Status s = open_and_read(dir, &msg);
  expect_error("a quaternion whose norm overflows to Inf", Status::kInvalidArgument, s, msg,
               "<dir>/groundtruth.txt:1: quaternion norm overflows (not finite)", dir);
}

TEST(PoseErrors, ZeroQuaternion) {
  const std::string dir = make_tum();
  write_text(dir + "/groundtruth.txt", "1.0 0 0 0 0 0 0 0\n");
  std::string msg;
  const Status s = open_and_read(dir, &msg);
  expect_error("a zero quaternion in groundtruth.txt", Status::kInvalidArgument, s, msg,
               "<dir>/groundtruth.txt:1: zero quaternion", dir);
}

TEST(PoseErrors, NanInSevenScenesPose) {
  const std::string dir = make_7scenes();
  write_text(dir + "/frames/frame-000001.pose.txt", "1 0 0 0\n0 1 0 0\n0 0 nan 0\n0 0 0 1\n");
  std::string msg;
  const Status s = open_and_read(dir, &msg);
  expect_error("NaN rotation entry in a 7-Scenes pose", Status::kInvalidArgument, s, msg,
               "<dir>/frames/frame-000001.pose.txt:3: field 3 ('nan') is not a number", dir);
}

TEST(PoseErrors, RotationNotOrthonormal) {
  const std::string dir = make_7scenes();
  // Scale 1.0006: |R^T R - I| = 1.2e-3 > 1e-3.
  write_text(dir + "/frames/frame-000001.pose.txt",
             "1.0006 0 0 0\n0 1.0006 0 0\n0 0 1.0006 0\n0 0 0 1\n");
  std::string msg;
  const Status s = open_and_read(dir, &msg);
  expect_error("a 7-Scenes rotation off orthonormal by 1.2e-3 (beyond the 1e-3 tolerance)",
               Status::kInvalidArgument, s, msg,
               "<dir>/frames/frame-000001.pose.txt: the rotation part is not a rotation: the "
               "rotation is not orthonormal (|R^T R - I| > 1e-3)",
               dir);
}

TEST(PoseErrors, RotationIsAReflection) {
  const std::string dir = make_7scenes();
  write_text(dir + "/frames/frame-000001.pose.txt", "1 0 0 0\n0 1 0 0\n0 0 -1 0\n0 0 0 1\n");
  std::string msg;
  const Status s = open_and_read(dir, &msg);
  expect_error("a 7-Scenes pose whose rotation is a reflection (det -1)", Status::kInvalidArgument,
               s, msg,
               "<dir>/frames/frame-000001.pose.txt: the rotation part is not a rotation: the "
               "rotation has det <= 0 (a reflection)",
               dir);
}

// Within the tolerance the rotation is re-orthonormalized (7-Scenes matrices are off by 2.7e-4).
TEST(PoseErrors, RotationWithinToleranceIsReorthonormalized) {
  dataset::TextFile f;
  f.assign("pose.txt", "1.0004 0.0001 0 1\n0 0.9997 0 2\n0 0 1.0002 3\n0 0 0 1\n");
  Eigen::Isometry3d T;
  std::string error;
  ASSERT_EQ(dataset::read_pose_matrix(&f, &T, &error), Status::kOk) << error;
  const Eigen::Matrix3d R = T.linear();
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  EXPECT_EQ(T.translation(), Eigen::Vector3d(1, 2, 3));
}

// ---- timestamps
// ----------------------------------------------------------------------------------

TEST(TimestampErrors, RgbOutOfOrder) {
  const std::string dir = make_tum();
  write_text(dir + "/rgb.txt", "1.0 rgb/0.png\n1.2 rgb/2.png\n1.1 rgb/1.png\n");
  std::string msg;
  const Status s = open_and_read(dir, &msg);
  expect_error("rgb.txt timestamps out of order", Status::kInvalidArgument, s, msg,
               "<dir>/rgb.txt:3: timestamp 1.100000 is not after 1.200000 on line 2 (timestamps "
               "out of order)",
               dir);
}

TEST(TimestampErrors, DepthDuplicateTimestamp) {
  const std::string dir = make_tum();
  write_text(dir + "/depth.txt", "1.0 depth/0.png\n1.0 depth/1.png\n");
  std::string msg;
  const Status s = open_and_read(dir, &msg);
  expect_error("depth.txt with a repeated timestamp", Status::kInvalidArgument, s, msg,
               "<dir>/depth.txt:2: timestamp 1.000000 is not after 1.000000 on line 1 "
               "(timestamps out of order)",
               dir);
}

TEST(TimestampErrors, AssociationsOutOfOrder) {
  const std::string dir = make_tum();
  write_text(dir + "/associations.txt",
             "1.1 rgb/1.png 1.1 depth/1.png\n1.0 rgb/0.png 1.0 depth/0.png\n");
  std::string msg;
  const Status s = open_and_read(dir, &msg);
  expect_error("associations.txt timestamps out of order", Status::kInvalidArgument, s, msg,
               "<dir>/associations.txt:2: timestamp 1.000000 is not after 1.100000 on line 1 "
               "(timestamps out of order)",
               dir);
}

TEST(TimestampErrors, GroundTruthDuplicateTimestamp) {
  const std::string dir = make_tum();
  write_text(dir + "/groundtruth.txt", "1.0 0 0 0 0 0 0 1\n1.1 0 0 0 0 0 0 1\n1.0 1 0 0 0 0 0 1\n");
  std::string msg;
  const Status s = open_and_read(dir, &msg);
  expect_error("groundtruth.txt with a repeated timestamp (other orders are sorted)",
               Status::kInvalidArgument, s, msg,
               "<dir>/groundtruth.txt:3: duplicate timestamp (also on line 1)", dir);
}

}  // namespace
}  // namespace deeptam
