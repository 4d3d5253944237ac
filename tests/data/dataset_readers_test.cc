// Dataset readers (host/dataset) on every folder of shared/data/rgbd, on crafted
// folders (malformed files, CRLF / tabs, 7-Scenes 65535 depth) and on a folder written by
// `deeptam render`. Tests that need shared/data skip when it is absent (DEEPTAM_DATA_DIR).
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "host/dataset/calibration_io.h"
#include "host/dataset/dataset_source.h"
#include "host/dataset/text_file.h"
#include "host/dataset/trajectory.h"
#include "host/io/image_io.h"
#include "host/synthetic/settings.h"
#include "host/synthetic/synthetic_frame_source.h"
#include "ports/capture/frame_source.h"

namespace deeptam {
namespace dataset {
namespace {

std::string data_dir() {
  const char* env = std::getenv("DEEPTAM_DATA_DIR");
  return env && *env ? env : DEEPTAM_DATA_DIR_DEFAULT;
}

std::string rgbd(const std::string& folder) { return data_dir() + "/rgbd/" + folder; }

#define REQUIRE_DIR(path)                                                \
  do {                                                                   \
    if (!is_dir(path)) GTEST_SKIP() << "data not available: " << (path); \
  } while (0)

std::string temp_dir() {
  char tmpl[] = "/tmp/deeptam_data_XXXXXX";
  const char* d = mkdtemp(tmpl);
  return d ? d : "/tmp";
}

void write_file(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
}

template <typename T>
struct Aligned {
  T* p = nullptr;
  explicit Aligned(size_t n) {
    const size_t bytes = ((n * sizeof(T) + 63) / 64) * 64 + 64;
    p = static_cast<T*>(std::aligned_alloc(64, bytes));
    std::memset(p, 0, bytes);
  }
  ~Aligned() { std::free(p); }
  Aligned(const Aligned&) = delete;
  Aligned& operator=(const Aligned&) = delete;
};

// Caller-owned buffers for a source.
struct Buffers {
  Aligned<uint8_t> rgb;
  Aligned<uint16_t> du16;
  Aligned<float> dm;
  Frame frame;
  explicit Buffers(const SourceInfo& info)
      : rgb(info.rgb_bytes()), du16(info.depth_elements()), dm(info.depth_elements()) {
    frame.rgb = rgb.p;
    frame.rgb_capacity = info.rgb_bytes();
    frame.depth_u16 = du16.p;
    frame.depth_m = dm.p;
    frame.depth_capacity = info.depth_elements();
  }
};

struct Snapshot {
  int64_t index;
  double t;
  bool has_depth, has_pose;
  Eigen::Isometry3d T_w2c;
  std::vector<uint8_t> rgb;
  std::vector<uint16_t> depth;
};

// Reads every frame of the source, checking the invariants each frame must satisfy.
// `file_depth`: depth_m is exactly depth_u16 / depth_factor (recorded sources; the renderer
// delivers exact metres instead).
std::vector<Snapshot> read_all(FrameSource* src, bool file_depth = true) {
  const SourceInfo& info = src->info();
  Buffers b(info);
  std::vector<Snapshot> out;
  for (;;) {
    const Status s = src->next(&b.frame);
    EXPECT_EQ(s, Status::kOk) << src->last_error();
    if (s != Status::kOk || b.frame.end_of_stream) break;
    const Frame& f = b.frame;
    EXPECT_EQ(f.width, info.calibration.width);
    EXPECT_EQ(f.height, info.calibration.height);
    EXPECT_EQ(f.index, info.first_index + static_cast<int64_t>(out.size()));
    Snapshot sn{f.index, f.timestamp, f.has_depth, f.has_pose, f.T_w2c, {}, {}};
    sn.rgb.assign(f.rgb, f.rgb + info.rgb_bytes());
    if (f.has_depth) {
      sn.depth.assign(f.depth_u16, f.depth_u16 + info.depth_elements());
      for (size_t i = 0; i < info.depth_elements(); i += 97) {
        EXPECT_NE(f.depth_u16[i], 65535);
        if (file_depth) {
          EXPECT_FLOAT_EQ(f.depth_m[i],
                          static_cast<float>(f.depth_u16[i] / info.calibration.depth_factor));
        }
      }
    }
    out.push_back(std::move(sn));
  }
  EXPECT_EQ(static_cast<int64_t>(out.size()), info.frame_count);
  return out;
}

double valid_fraction(const Snapshot& s) {
  size_t n = 0;
  for (uint16_t v : s.depth) n += v != 0;
  return static_cast<double>(n) / static_cast<double>(s.depth.size());
}

double median_depth_m(const Snapshot& s, double factor) {
  std::vector<uint16_t> v;
  for (uint16_t d : s.depth) {
    if (d) v.push_back(d);
  }
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2] / factor;
}

Status open(DatasetSource* src, const std::string& dir, Layout layout = Layout::kAuto,
            const std::string& range = "") {
  DatasetOptions o;
  o.layout = layout;
  std::string error;
  EXPECT_TRUE(parse_frame_range(range, &o.range, &error)) << error;
  return src->open(dir, o);
}

// ---- shared/data/rgbd -------------------------------------------------------------------------

TEST(DatasetTum, Fr1XyzTwoFrames) {
  const std::string dir = rgbd("tum_rgbd_two_frame_pairs/fr1_xyz");
  REQUIRE_DIR(dir);
  DatasetSource src;
  ASSERT_EQ(open(&src, dir), Status::kOk) << src.last_error();
  EXPECT_EQ(src.layout(), Layout::kTum);
  const Calibration& c = src.info().calibration;
  EXPECT_DOUBLE_EQ(c.fx, 517.3);
  EXPECT_DOUBLE_EQ(c.fy, 516.5);
  EXPECT_DOUBLE_EQ(c.cx, 318.6);
  EXPECT_DOUBLE_EQ(c.cy, 255.3);
  EXPECT_DOUBLE_EQ(c.depth_factor, 5000);
  EXPECT_EQ(c.width, 640);  // 5-field intrinsics.txt: the size comes from the image
  EXPECT_EQ(c.height, 480);
  EXPECT_EQ(c.num_distortion, 0);
  EXPECT_TRUE(src.info().has_depth);
  EXPECT_FALSE(src.info().has_ground_truth);
  EXPECT_EQ(src.entry(0).depth_path, dir + "/depth/1305031102.160407.png");
  EXPECT_EQ(src.entry(1).depth_path, dir + "/depth/1305031102.262886.png");
  const std::vector<Snapshot> f = read_all(&src);
  ASSERT_EQ(f.size(), 2u);
  EXPECT_DOUBLE_EQ(f[0].t, 1305031102.175304);
  EXPECT_DOUBLE_EQ(f[1].t, 1305031102.275326);
  for (const Snapshot& s : f) {
    EXPECT_TRUE(s.has_depth);
    EXPECT_FALSE(s.has_pose);
    EXPECT_NEAR(valid_fraction(s), 0.75, 0.08);
    EXPECT_NEAR(median_depth_m(s, 5000), 1.15, 0.15);
  }
}

TEST(DatasetTum, Fr3LongOfficeHousehold) {
  const std::string dir = rgbd("tum_rgbd_two_frame_pairs/fr3_long_office_household");
  REQUIRE_DIR(dir);
  DatasetSource src;
  ASSERT_EQ(open(&src, dir), Status::kOk) << src.last_error();
  EXPECT_DOUBLE_EQ(src.info().calibration.fx, 535.4);
  EXPECT_DOUBLE_EQ(src.info().calibration.cy, 247.6);
  const std::vector<Snapshot> f = read_all(&src);
  ASSERT_EQ(f.size(), 2u);
  EXPECT_NEAR(f[1].t - f[0].t, 2.2758, 1e-3);
  EXPECT_NEAR(median_depth_m(f[0], 5000), 2.4, 0.3);
}

// Without associations.txt, rgb.txt and depth.txt are associated like TUM's associate.py
// (0.02 s): the fr1 depth frames are 14.9 and 12.4 ms earlier and must still be found.
TEST(DatasetTum, AssociatesByTimestampWithoutAssociationsFile) {
  const std::string src_dir = rgbd("tum_rgbd_two_frame_pairs/fr1_xyz");
  REQUIRE_DIR(src_dir);
  const std::string dir = temp_dir();
  for (const char* f : {"rgb.txt", "depth.txt", "intrinsics.txt"}) {
    std::ifstream in(src_dir + "/" + f, std::ios::binary);
    std::ofstream(dir + "/" + f, std::ios::binary) << in.rdbuf();
  }
  ASSERT_EQ(symlink((src_dir + "/rgb").c_str(), (dir + "/rgb").c_str()), 0);
  ASSERT_EQ(symlink((src_dir + "/depth").c_str(), (dir + "/depth").c_str()), 0);
  DatasetSource a, b;
  ASSERT_EQ(open(&a, src_dir), Status::kOk) << a.last_error();
  ASSERT_EQ(open(&b, dir), Status::kOk) << b.last_error();
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_DOUBLE_EQ(a.entry(i).depth_timestamp, b.entry(i).depth_timestamp);
  }
  // A tighter limit drops the 14.9 ms pair but keeps the 12.4 ms one.
  DatasetOptions o;
  o.max_difference = 0.013;
  DatasetSource c;
  ASSERT_EQ(c.open(dir, o), Status::kOk) << c.last_error();
  EXPECT_TRUE(c.entry(0).depth_path.empty());
  EXPECT_FALSE(c.entry(1).depth_path.empty());
}

TEST(DatasetTum, CorruptedVariantsDecode) {
  const std::string dir = rgbd("tum_rgbd_two_frame_pairs/corrupted_variants");
  REQUIRE_DIR(dir);
  for (const char* f : {"1305031102.175304_broken.png", "1341847980.722988_broken.png"}) {
    synthetic::HeapArray<uint8_t> rgb;
    int w = 0, h = 0;
    EXPECT_EQ(synthetic::read_image_rgb8((dir + "/" + f).c_str(), &rgb, &w, &h), Status::kOk) << f;
    EXPECT_EQ(w, 640);
    EXPECT_EQ(h, 480);
  }
}

TEST(DatasetSun3d, Frag1Subsequence) {
  const std::string dir = rgbd("sun3d_3dmatch_frag1");
  REQUIRE_DIR(dir);
  DatasetSource all;
  ASSERT_EQ(open(&all, dir), Status::kOk) << all.last_error();
  EXPECT_EQ(all.info().frame_count, 50);
  EXPECT_TRUE(all.info().has_ground_truth);
  const Calibration& c = all.info().calibration;
  EXPECT_DOUBLE_EQ(c.fx, 570.342205);
  EXPECT_DOUBLE_EQ(c.cx, 320);
  EXPECT_DOUBLE_EQ(c.depth_factor, 1000);
  EXPECT_EQ(c.width, 640);
  for (size_t i = 0; i < all.sequence_size(); ++i) EXPECT_TRUE(all.entry(i).has_pose) << i;
  DatasetSource src;
  ASSERT_EQ(open(&src, dir, Layout::kAuto, "10:14"), Status::kOk) << src.last_error();
  const std::vector<Snapshot> f = read_all(&src);
  ASSERT_EQ(f.size(), 5u);
  EXPECT_EQ(f[0].index, 10);
  EXPECT_NEAR(f[0].t, 945.0 / 30, 1e-6);
  for (const Snapshot& s : f) {
    EXPECT_TRUE(s.has_pose);
    EXPECT_GT(valid_fraction(s), 0.75);
    EXPECT_NEAR(median_depth_m(s, 1000), 3.45, 0.3);
  }
  // Frame 0 pose: groundtruth.txt `31.166667 -1.1740530 1.0295390 -1.1779530 qx qy qz qw` is
  // camera-to-world; the frame carries its inverse.
  Buffers b(all.info());
  ASSERT_EQ(all.next(&b.frame), Status::kOk);
  EXPECT_NEAR(
      (b.frame.T_c2w().translation() - Eigen::Vector3d(-1.1740530, 1.0295390, -1.1779530)).norm(),
      0, 1e-9);
  EXPECT_NEAR((b.frame.T_w2c * b.frame.T_c2w()).matrix().isIdentity(1e-12), true, 0);
}

// The 7-Scenes folders in both layouts: the TUM index (rgb.txt, groundtruth.txt) and the native
// frames/ files (pose.txt matrices) give the same frames and poses.
TEST(DatasetSevenScenes, RedKitchenBothLayoutsAgree) {
  const std::string dir = rgbd("7scenes_redkitchen_0000-0599");
  REQUIRE_DIR(dir);
  DatasetSource tum, native;
  ASSERT_EQ(open(&tum, dir, Layout::kAuto, "400:409"), Status::kOk) << tum.last_error();
  ASSERT_EQ(open(&native, dir, Layout::kSevenScenes, "400:409"), Status::kOk)
      << native.last_error();
  EXPECT_EQ(tum.layout(), Layout::kTum);
  EXPECT_EQ(tum.sequence_size(), 600u);
  EXPECT_EQ(native.sequence_size(), 600u);
  for (DatasetSource* s : {&tum, &native}) {
    const Calibration& c = s->info().calibration;
    EXPECT_DOUBLE_EQ(c.fx, 585);
    EXPECT_DOUBLE_EQ(c.fy, 585);
    EXPECT_DOUBLE_EQ(c.cx, 320);
    EXPECT_DOUBLE_EQ(c.cy, 240);
    EXPECT_DOUBLE_EQ(c.depth_factor, 1000);
    EXPECT_EQ(c.width, 640);
    EXPECT_EQ(c.height, 480);
    EXPECT_EQ(s->info().frame_count, 10);
    EXPECT_EQ(s->info().first_index, 400);
  }
  const std::vector<Snapshot> a = read_all(&tum), b = read_all(&native);
  ASSERT_EQ(a.size(), 10u);
  ASSERT_EQ(b.size(), 10u);
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].index, 400 + static_cast<int64_t>(i));
    EXPECT_NEAR(a[i].t, (400.0 + static_cast<double>(i)) / 30, 1e-6);
    EXPECT_NEAR(b[i].t, a[i].t, 1e-6);
    EXPECT_TRUE(a[i].has_pose && b[i].has_pose && a[i].has_depth && b[i].has_depth);
    EXPECT_EQ(a[i].rgb, b[i].rgb);
    EXPECT_EQ(a[i].depth, b[i].depth);
    EXPECT_NEAR((a[i].T_w2c.translation() - b[i].T_w2c.translation()).norm(), 0, 2e-4);
    EXPECT_NEAR((a[i].T_w2c.linear() - b[i].T_w2c.linear()).cwiseAbs().maxCoeff(), 0, 2e-4);
    // Re-orthonormalised rotations.
    EXPECT_NEAR(
        (b[i].T_w2c.linear() * b[i].T_w2c.linear().transpose() - Eigen::Matrix3d::Identity())
            .cwiseAbs()
            .maxCoeff(),
        0, 1e-12);
    EXPECT_NEAR(median_depth_m(a[i], 1000), 1.9, 0.7);
  }
  // The camera-to-world translation of the native frame 400 is the 4th column of its pose file.
  Eigen::Isometry3d c2w;
  std::string error;
  ASSERT_EQ(read_pose_matrix(dir + "/frames/frame-000400.pose.txt", &c2w, &error), Status::kOk)
      << error;
  EXPECT_NEAR((b[0].T_w2c.inverse().translation() - c2w.translation()).norm(), 0, 1e-12);
}

// PNG colour copy of frames 150-159 (CRLF pose files, tab-separated camera-intrinsics.txt with
// trailing tabs) against the JPEG folder: same depth and poses, colour within JPEG error.
TEST(DatasetSevenScenes, PngColorFolderMatchesJpegFolder) {
  const std::string png_dir = rgbd("7scenes_redkitchen_0150-0159_pngcolor");
  const std::string jpg_dir = rgbd("7scenes_redkitchen_0000-0599");
  REQUIRE_DIR(png_dir);
  REQUIRE_DIR(jpg_dir);
  for (Layout layout : {Layout::kTum, Layout::kSevenScenes}) {
    DatasetSource png, jpg;
    ASSERT_EQ(open(&png, png_dir, layout), Status::kOk) << png.last_error();
    ASSERT_EQ(open(&jpg, jpg_dir, layout, "150:159"), Status::kOk) << jpg.last_error();
    EXPECT_EQ(png.info().frame_count, 10);
    const std::vector<Snapshot> a = read_all(&png), b = read_all(&jpg);
    ASSERT_EQ(a.size(), 10u);
    ASSERT_EQ(b.size(), 10u);
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].index, static_cast<int64_t>(i));
      EXPECT_NEAR(a[i].t, b[i].t, 1e-6);
      EXPECT_EQ(a[i].depth, b[i].depth);
      EXPECT_NEAR((a[i].T_w2c.matrix() - b[i].T_w2c.matrix()).cwiseAbs().maxCoeff(), 0, 2e-4);
      double diff = 0;
      for (size_t k = 0; k < a[i].rgb.size(); ++k) diff += std::abs(a[i].rgb[k] - b[i].rgb[k]);
      EXPECT_LT(diff / static_cast<double>(a[i].rgb.size()), 4.0);
      EXPECT_NEAR(valid_fraction(a[i]), 0.88, 0.1);
    }
  }
}

// ---- crafted folders --------------------------------------------------------------------------

// A tiny TUM folder: 4 frames of 8x6, depth 1 frame later than colour by 5 ms, groundtruth at
// another rate, all index files with CRLF, tabs and trailing whitespace.
std::string make_tum_folder(bool with_intrinsics = true) {
  const std::string dir = temp_dir();
  mkdir((dir + "/rgb").c_str(), 0755);
  mkdir((dir + "/depth").c_str(), 0755);
  std::string rgb = "# color images\r\n# timestamp filename\r\n";
  std::string depth = "# depth\n";
  std::string gt = "# timestamp tx ty tz qx qy qz qw\n";
  for (int i = 0; i < 4; ++i) {
    uint8_t px[8 * 6 * 3];
    uint16_t d[8 * 6];
    for (int k = 0; k < 8 * 6 * 3; ++k) px[k] = static_cast<uint8_t>(k + 10 * i);
    for (int k = 0; k < 8 * 6; ++k) d[k] = static_cast<uint16_t>(k == 0 ? 0 : 5000 + 100 * i + k);
    const std::string name = std::to_string(i) + ".png";
    EXPECT_EQ(synthetic::write_png_rgb8((dir + "/rgb/" + name).c_str(), px, 8, 6, 1), Status::kOk);
    EXPECT_EQ(synthetic::write_png_gray16((dir + "/depth/" + name).c_str(), d, 8, 6, 1),
              Status::kOk);
    char line[128];
    std::snprintf(line, sizeof line, "%.6f\trgb/%s  \t\r\n", 1.0 + 0.1 * i, name.c_str());
    rgb += line;
    std::snprintf(line, sizeof line, "%.6f depth/%s\n", 1.005 + 0.1 * i, name.c_str());
    depth += line;
  }
  for (int i = 0; i < 8; ++i) {
    char line[128];
    std::snprintf(line, sizeof line, "%.6f %d 0 0 0 0 0 1 \r\n", 0.999 + 0.05 * i, i);
    gt += line;
  }
  write_file(dir + "/rgb.txt", rgb);
  write_file(dir + "/depth.txt", depth);
  write_file(dir + "/groundtruth.txt", gt);
  if (with_intrinsics)
    write_file(dir + "/intrinsics.txt",
               "# fx fy cx cy depth_factor w h\r\n10\t11 4 3 5000 8 6\t\r\n");
  return dir;
}

TEST(DatasetCrafted, TumToleratesCrlfTabsAndAssociates) {
  const std::string dir = make_tum_folder();
  DatasetSource src;
  ASSERT_EQ(open(&src, dir), Status::kOk) << src.last_error();
  const Calibration& c = src.info().calibration;
  EXPECT_EQ(c.fx, 10);
  EXPECT_EQ(c.fy, 11);
  EXPECT_EQ(c.width, 8);
  EXPECT_EQ(c.height, 6);
  const std::vector<Snapshot> f = read_all(&src);
  ASSERT_EQ(f.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    EXPECT_TRUE(f[i].has_depth);
    EXPECT_EQ(f[i].depth[0], 0);
    EXPECT_EQ(f[i].depth[5], 5000 + 100 * i + 5);
    EXPECT_EQ(f[i].rgb[7], static_cast<uint8_t>(7 + 10 * i));
    // gt at 0.999 + 0.05 k: rgb 1.0 + 0.1 i matches k = 2 i (1 ms away).
    ASSERT_TRUE(f[i].has_pose);
    EXPECT_NEAR(f[i].T_w2c.inverse().translation().x(), 2 * i, 1e-12);
  }
  // Random access and rewind.
  Buffers b(src.info());
  ASSERT_EQ(src.read(2, &b.frame), Status::kOk);
  EXPECT_EQ(b.frame.index, 2);
  ASSERT_EQ(src.rewind(), Status::kOk);
  ASSERT_EQ(src.next(&b.frame), Status::kOk);
  EXPECT_EQ(b.frame.index, 0);
  // Without depth buffers the frame has no depth.
  b.frame.depth_u16 = nullptr;
  b.frame.depth_m = nullptr;
  ASSERT_EQ(src.next(&b.frame), Status::kOk);
  EXPECT_FALSE(b.frame.has_depth);
}

TEST(DatasetCrafted, BufferChecks) {
  const std::string dir = make_tum_folder();
  DatasetSource src;
  ASSERT_EQ(open(&src, dir), Status::kOk) << src.last_error();
  Buffers b(src.info());
  Frame f = b.frame;
  f.rgb_capacity -= 1;
  EXPECT_EQ(src.next(&f), Status::kInvalidArgument);
  f = b.frame;
  f.rgb = b.rgb.p + 1;
  EXPECT_EQ(src.next(&f), Status::kMisaligned);
  f = b.frame;
  f.rgb = nullptr;
  EXPECT_EQ(src.next(&f), Status::kInvalidArgument);
}

TEST(DatasetCrafted, RangesAreInclusiveAndChecked) {
  const std::string dir = make_tum_folder();
  DatasetSource src;
  ASSERT_EQ(open(&src, dir, Layout::kAuto, "1:2"), Status::kOk) << src.last_error();
  EXPECT_EQ(src.info().frame_count, 2);
  EXPECT_EQ(read_all(&src).size(), 2u);
  ASSERT_EQ(open(&src, dir, Layout::kAuto, "2:"), Status::kOk) << src.last_error();
  EXPECT_EQ(src.info().frame_count, 2);
  EXPECT_EQ(open(&src, dir, Layout::kAuto, "1:4"), Status::kInvalidArgument);
  EXPECT_NE(std::string(src.last_error()).find("outside the sequence's frames 0:3"),
            std::string::npos)
      << src.last_error();
  FrameRange r;
  std::string error;
  EXPECT_FALSE(parse_frame_range("5:3", &r, &error));
  EXPECT_FALSE(parse_frame_range("a:3", &r, &error));
  EXPECT_FALSE(parse_frame_range("3", &r, &error));
  EXPECT_TRUE(parse_frame_range("400:599", &r, &error));
  EXPECT_EQ(r.last - r.first + 1, 200);
}

struct Malformed {
  const char* file;
  const char* contents;
  const char* expect;  // appended to "<dir>/<file>"
};

TEST(DatasetCrafted, MalformedTumFilesNameFileAndLine) {
  const Malformed cases[] = {
      {"rgb.txt", "# c\n1.0 rgb/0.png\n1.1 rgb/1.png extra\n", ":3: expected 2 fields"},
      {"rgb.txt", "1.0 rgb/0.png\r\nabc rgb/1.png\r\n", ":2: field 1 ('abc') is not a number"},
      {"depth.txt", "1.0\n", ":1: expected 2 fields"},
      {"groundtruth.txt", "1 0 0 0 0 0 0 1\n1.1 0 0 0 0 0 1\n", ":2: expected 8 fields"},
      {"intrinsics.txt", "# c\n# c\n10 11 4 3 5000 8\n", ":3: expected 5 or 7 fields"},
      {"intrinsics.txt", "10 11 4 3 5000\n10 11 4 3 5000\n", ":2: unexpected second data line"},
      {"intrinsics.txt", "10 11 4 3 0\n", ":1: depth_factor must be positive"},
      {"intrinsics.txt", "10 -1 4 3 5000\n", ":1: focal lengths must be positive"},
      {"intrinsics.txt", "10 11 4 3 5000 8.5 6\n",
       ":1: width and height must be positive integers"},
      {"associations.txt", "1.0 rgb/0.png 1.005 depth/0.png\n1.1 rgb/9.png 1.105 depth/1.png\n",
       ":2: rgb file 'rgb/9.png' is not in rgb.txt"},
      {"associations.txt", "1.0 rgb/0.png 1.005\n", ":1: expected 4 fields"},
  };
  for (const Malformed& m : cases) {
    const std::string dir = make_tum_folder();
    write_file(dir + "/" + m.file, m.contents);
    DatasetSource src;
    EXPECT_EQ(open(&src, dir), Status::kInvalidArgument) << m.file << ": " << m.contents;
    EXPECT_NE(std::string(src.last_error()).find(dir + "/" + m.file + m.expect), std::string::npos)
        << "error: " << src.last_error() << "\nexpected: " << m.expect;
  }
}

TEST(DatasetCrafted, MissingCalibrationIsAnErrorAndIntrinsicsFileSuppliesIt) {
  const std::string dir = make_tum_folder(/*with_intrinsics=*/false);
  DatasetSource src;
  EXPECT_EQ(open(&src, dir), Status::kInvalidArgument);
  EXPECT_NE(std::string(src.last_error()).find("no calibration"), std::string::npos)
      << src.last_error();

  const std::string k = dir + "/cam.txt";
  write_file(k,
             "# fx fy cx cy width height k1 k2 p1 p2 k3\n20 21 4 3 8 6 0.1 -0.2 0.001 0.002 0.3\n");
  DatasetOptions o;
  o.intrinsics_file = k;
  ASSERT_EQ(src.open(dir, o), Status::kOk) << src.last_error();
  const Calibration& c = src.info().calibration;
  EXPECT_EQ(c.fx, 20);
  EXPECT_EQ(c.num_distortion, 5);
  EXPECT_DOUBLE_EQ(c.distortion[4], 0.3);
  EXPECT_EQ(c.depth_factor, 5000);  // TUM's default with --intrinsics
  o.depth_factor = 1000;
  ASSERT_EQ(src.open(dir, o), Status::kOk) << src.last_error();
  EXPECT_EQ(src.info().calibration.depth_factor, 1000);
  // A size that disagrees with the images is an error.
  write_file(k, "20 21 4 3 640 480\n");
  EXPECT_EQ(src.open(dir, o), Status::kInvalidArgument);
  EXPECT_NE(std::string(src.last_error()).find("image is 8x6 but the calibration says 640x480"),
            std::string::npos)
      << src.last_error();
  write_file(k, "20 21 4 3 8\n");
  EXPECT_EQ(src.open(dir, o), Status::kInvalidArgument);
  EXPECT_NE(std::string(src.last_error()).find(k + ":1: expected 6 to 11 fields"),
            std::string::npos)
      << src.last_error();
}

// A native 7-Scenes folder: CRLF pose files with 3-digit exponents, tab-separated intrinsics
// with trailing tabs, and the 65535 "no depth" marker.
std::string make_7scenes_folder() {
  const std::string dir = temp_dir();
  mkdir((dir + "/frames").c_str(), 0755);
  write_file(dir + "/camera-intrinsics.txt",
             " 5.85000000e+002\t 0.00000000e+000\t 4.00000000e+000\t\r\n"
             " 0.00000000e+000\t 5.85000000e+002\t 3.00000000e+000\t\r\n"
             " 0.00000000e+000\t 0.00000000e+000\t 1.00000000e+000\t\r\n");
  for (int i : {3, 4, 10}) {
    char stem[64];
    std::snprintf(stem, sizeof stem, "%s/frames/frame-%06d", dir.c_str(), i);
    uint8_t px[8 * 6 * 3] = {};
    uint16_t d[8 * 6];
    for (int k = 0; k < 8 * 6; ++k) d[k] = static_cast<uint16_t>(k % 7 == 0 ? 65535 : 1000 + k);
    EXPECT_EQ(synthetic::write_png_rgb8((std::string(stem) + ".color.png").c_str(), px, 8, 6, 1),
              Status::kOk);
    EXPECT_EQ(synthetic::write_png_gray16((std::string(stem) + ".depth.png").c_str(), d, 8, 6, 1),
              Status::kOk);
    char pose[512];
    std::snprintf(pose, sizeof pose,
                  "  1.0000000e+000\t  0.0000000e+000\t  0.0000000e+000\t  %d.0000000e+000\t\r\n"
                  "  0.0000000e+000\t  1.0000000e+000\t  0.0000000e+000\t  0.0000000e+000\t\r\n"
                  "  0.0000000e+000\t  0.0000000e+000\t  1.0000000e+000\t  0.0000000e+000\t\r\n"
                  "  0.0000000e+000\t  0.0000000e+000\t  0.0000000e+000\t  1.0000000e+000\t\r\n",
                  i);
    write_file(std::string(stem) + ".pose.txt", pose);
  }
  return dir;
}

TEST(DatasetCrafted, SevenScenesNative) {
  const std::string dir = make_7scenes_folder();
  DatasetSource src;
  ASSERT_EQ(open(&src, dir), Status::kOk) << src.last_error();
  EXPECT_EQ(src.layout(), Layout::kSevenScenes);
  EXPECT_EQ(src.info().calibration.cx, 4);
  EXPECT_EQ(src.info().calibration.depth_factor, 1000);
  const std::vector<Snapshot> f = read_all(&src);
  ASSERT_EQ(f.size(), 3u);
  const int numbers[3] = {3, 4, 10};
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(f[i].t, numbers[i] / 30.0, 1e-12);
    EXPECT_EQ(f[i].depth[0], 0);  // 65535 -> invalid
    EXPECT_EQ(f[i].depth[1], 1001);
    EXPECT_NEAR(f[i].T_w2c.translation().x(), -numbers[i], 1e-12);  // c2w x = frame number
  }
}

TEST(DatasetCrafted, MalformedSevenScenesFilesNameFileAndLine) {
  const Malformed cases[] = {
      {"camera-intrinsics.txt", "585 0 4\n0 585 3\n", ": expected 3 rows of 3 numbers"},
      {"camera-intrinsics.txt", "585 0 4\n0 585\n0 0 1\n", ":2: expected 3 numbers, found 2"},
      {"camera-intrinsics.txt", "585 1 4\n0 585 3\n0 0 1\n",
       ":1: skew / off-diagonal terms are not supported"},
      {"camera-intrinsics.txt", "585 0 4\n0 585 3\n0 0 2\n", ":3: the last row must be 0 0 1"},
      {"frames/frame-000004.pose.txt", "1 0 0 0\r\n0 1 0 0\r\n0 0 1\r\n0 0 0 1\r\n",
       ":3: expected 4 numbers, found 3"},
      {"frames/frame-000004.pose.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 2\n",
       ":4: the last row must be 0 0 0 1"},
      {"frames/frame-000004.pose.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n1 2 3 4\n",
       ":5: unexpected data after the 4x4 pose matrix"},
      {"frames/frame-000004.pose.txt", "2 0 0 0\n0 1 0 0\n0 0 1 0\n",
       ": the rotation part is not a rotation"},
      {"frames/frame-000004.pose.txt", "1 0 0 0\n0 1 0 0\n0 0 1 nan\n",
       ":3: field 4 ('nan') is not a number"},
  };
  for (const Malformed& m : cases) {
    const std::string dir = make_7scenes_folder();
    write_file(dir + "/" + m.file, m.contents);
    DatasetSource src;
    EXPECT_EQ(open(&src, dir), Status::kInvalidArgument) << m.file << ": " << m.contents;
    EXPECT_NE(std::string(src.last_error()).find(dir + "/" + m.file + m.expect), std::string::npos)
        << "error: " << src.last_error() << "\nexpected: " << m.expect;
  }
  // No camera-intrinsics.txt: an error, unless an intrinsics file is given.
  const std::string dir = make_7scenes_folder();
  std::remove((dir + "/camera-intrinsics.txt").c_str());
  DatasetSource src;
  EXPECT_EQ(open(&src, dir), Status::kInvalidArgument);
  EXPECT_NE(std::string(src.last_error()).find("camera-intrinsics.txt is missing"),
            std::string::npos)
      << src.last_error();
}

// ---- deeptam render read back -----------------------------------------------------------------

std::string deeptam_binary() {
  if (const char* env = std::getenv("DEEPTAM_BINARY")) return env;
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) return "";
  std::string self(buf, static_cast<size_t>(n));
  self = self.substr(0, self.rfind('/'));
  return self.substr(0, self.rfind('/')) + "/deeptam";
}

TEST(DatasetRender, RenderedFolderReadsBackWithMatchingPoses) {
  const std::string bin = deeptam_binary();
  if (access(bin.c_str(), X_OK) != 0) GTEST_SKIP() << "deeptam program not built: " << bin;
  const std::string out = temp_dir();
  const std::string cmd =
      bin + " render --scenes 1 --frames 6 --size 64x48 --seed 11 --threads 1 --quiet --out " +
      out + " > /dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  DatasetSource file_src;
  ASSERT_EQ(open(&file_src, out + "/scene_0000"), Status::kOk) << file_src.last_error();
  EXPECT_TRUE(file_src.info().has_ground_truth);

  // The same frames rendered in memory through the FrameSource adapter.
  synthetic::SyntheticSettings set;
  set.scenes = 1;
  set.frames = 6;
  set.size = "64x48";
  set.seed = 11;
  synthetic::SyntheticConfig cfg;
  std::string error;
  ASSERT_EQ(synthetic::make_config(set, &cfg, &error), Status::kOk) << error;
  synthetic::SyntheticSource synth;
  ASSERT_EQ(synth.open(cfg), Status::kOk);
  capture::SyntheticFrameSource mem;
  ASSERT_EQ(mem.open(&synth), Status::kOk) << mem.last_error();

  const Calibration& a = file_src.info().calibration;
  const Calibration& b = mem.info().calibration;
  EXPECT_NEAR(a.fx, b.fx, 1e-6);
  EXPECT_NEAR(a.fy, b.fy, 1e-6);
  EXPECT_NEAR(a.cx, b.cx, 1e-6);
  EXPECT_NEAR(a.cy, b.cy, 1e-6);
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  EXPECT_EQ(a.depth_factor, b.depth_factor);

  const std::vector<Snapshot> fa = read_all(&file_src), fb = read_all(&mem, /*file_depth=*/false);
  ASSERT_EQ(fa.size(), 6u);
  ASSERT_EQ(fb.size(), 6u);
  for (size_t i = 0; i < fa.size(); ++i) {
    EXPECT_NEAR(fa[i].t, fb[i].t, 1e-6);
    ASSERT_TRUE(fa[i].has_pose);
    EXPECT_NEAR((fa[i].T_w2c.matrix() - fb[i].T_w2c.matrix()).cwiseAbs().maxCoeff(), 0, 1e-7) << i;
    EXPECT_EQ(fa[i].rgb, fb[i].rgb) << i;
    EXPECT_EQ(fa[i].depth, fb[i].depth) << i;
  }
}

TEST(DatasetRender, SyntheticAdapterDeliversMetricDepth) {
  synthetic::SyntheticSettings set;
  set.frames = 3;
  set.size = "32x24";
  synthetic::SyntheticConfig cfg;
  std::string error;
  ASSERT_EQ(synthetic::make_config(set, &cfg, &error), Status::kOk) << error;
  synthetic::SyntheticSource synth;
  ASSERT_EQ(synth.open(cfg), Status::kOk);
  capture::SyntheticFrameSource mem;
  EXPECT_EQ(mem.open(nullptr), Status::kInvalidArgument);
  ASSERT_EQ(mem.open(&synth), Status::kOk);
  Buffers b(mem.info());
  int n = 0;
  for (;;) {
    ASSERT_EQ(mem.next(&b.frame), Status::kOk) << mem.last_error();
    if (b.frame.end_of_stream) break;
    ++n;
    size_t valid = 0;
    for (size_t i = 0; i < mem.info().depth_elements(); ++i) {
      if (b.frame.depth_m[i] > 0) {
        ++valid;
        EXPECT_NEAR(b.frame.depth_u16[i] / 5000.0, b.frame.depth_m[i], 1.0 / 5000);
      }
    }
    EXPECT_GT(valid, 0u);
  }
  EXPECT_EQ(n, 3);
  Frame f = b.frame;
  f.depth_m = reinterpret_cast<float*>(reinterpret_cast<uint8_t*>(b.dm.p) + 4);
  ASSERT_EQ(mem.rewind(), Status::kOk);
  EXPECT_EQ(mem.next(&f), Status::kMisaligned);
}

}  // namespace
}  // namespace dataset
}  // namespace deeptam
