// Synthetic renderer: exact depth of known geometry, reprojection consistency between frames
// (poses, intrinsics and depth agree), determinism for a seed, thread-count independence.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "host/io/image_io.h"
#include "host/synthetic/renderer.h"
#include "host/synthetic/scene.h"
#include "host/synthetic/synthetic_source.h"

namespace deeptam {
namespace synthetic {
namespace {

using Eigen::Isometry3d;
using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr int kW = 320, kH = 240;

struct Buffers {
  std::vector<uint8_t> rgb = std::vector<uint8_t>(kW * kH * 3);
  std::vector<float> depth = std::vector<float>(kW * kH);
  std::vector<int32_t> face = std::vector<int32_t>(kW * kH);
  FrameView view() { return FrameView{rgb.data(), depth.data(), face.data()}; }
};

Vector3d ray_cam(const Intrinsics& k, int x, int y) {
  return Vector3d((x + 0.5 - k.cx) / k.fx, (y + 0.5 - k.cy) / k.fy, 1.0);
}

// True when the 3x3 neighbourhood of (x, y) is inside the image and shows one face.
bool interior(const std::vector<int32_t>& face, int x, int y) {
  if (x < 1 || y < 1 || x >= kW - 1 || y >= kH - 1) return false;
  const int32_t f = face[static_cast<size_t>(y * kW + x)];
  if (f < 0) return false;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx)
      if (face[static_cast<size_t>((y + dy) * kW + x + dx)] != f) return false;
  return true;
}

TextureLibrary one_texture_library() {
  TextureLibrary lib;
  lib.add_procedural(7, 1, 64);
  return lib;
}

Isometry3d pose(const Vector3d& c, const Vector3d& axis, double angle) {
  Isometry3d T = Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  T.translation() = c;
  return T;
}

TEST(SyntheticRenderer, PlaneDepthIsAnalytic) {
  const TextureLibrary lib = one_texture_library();
  Scene scene(&lib);
  Material m;
  // A plane through p with normal n (towards the camera at the origin), spanned by a, b.
  const Vector3d n = Vector3d(0.3, -0.2, -1.0).normalized();
  const Vector3d p(0.1, 0.05, 2.5);
  const Vector3d a = n.cross(Vector3d::UnitX()).normalized(), b = n.cross(a);
  scene.add_quad(p - 30 * a - 30 * b, 60 * a, 60 * b, m);
  ASSERT_GT(n.dot(-p), 0.0);
  Renderer r;
  const Intrinsics k = canonical_intrinsics(kW, kH);
  ASSERT_EQ(r.prepare(&scene, k), Status::kOk);
  Buffers buf;
  ASSERT_EQ(r.render(Isometry3d::Identity(), clean_render_options(), 1.0f, 0, buf.view(), nullptr),
            Status::kOk);
  double max_rel = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const Vector3d d = ray_cam(k, x, y);
      const double z = n.dot(p) / n.dot(d);  // z of the ray/plane intersection (d.z = 1)
      const double got = buf.depth[static_cast<size_t>(y * kW + x)];
      max_rel = std::max(max_rel, std::fabs(got - z) / z);
    }
  EXPECT_LT(max_rel, 1e-4);
  std::printf("plane: max relative depth error %.3g\n", max_rel);
}

// Ray / oriented box (slab method). Returns the entry t or -1.
double ray_box(const Vector3d& o, const Vector3d& d, const Vector3d& c, const Matrix3d& R,
               const Vector3d& h) {
  const Vector3d ol = R.transpose() * (o - c), dl = R.transpose() * d;
  double t0 = -1e30, t1 = 1e30;
  for (int i = 0; i < 3; ++i) {
    const double a = (-h[i] - ol[i]) / dl[i], b = (h[i] - ol[i]) / dl[i];
    t0 = std::max(t0, std::min(a, b));
    t1 = std::min(t1, std::max(a, b));
  }
  return (t0 <= t1 && t0 > 0) ? t0 : -1.0;
}

TEST(SyntheticRenderer, BoxDepthIsAnalytic) {
  const TextureLibrary lib = one_texture_library();
  Scene scene(&lib);
  Material m;
  const Vector3d c(0.3, -0.2, 3.0), h(0.5, 0.4, 0.6);
  const Matrix3d R = Eigen::AngleAxisd(0.5, Vector3d(1, 2, 0.5).normalized()).toRotationMatrix();
  scene.add_box(c, R, h, m, m);
  // Background: a large plane z = 7 facing -z.
  scene.add_quad(Vector3d(-40, -40, 7), Vector3d(0, 80, 0), Vector3d(80, 0, 0), m);
  Renderer r;
  const Intrinsics k = canonical_intrinsics(kW, kH);
  ASSERT_EQ(r.prepare(&scene, k), Status::kOk);
  const Isometry3d T = pose(Vector3d(0.4, 0.3, -0.2), Vector3d(0.2, 1, 0.1), 0.12);
  Buffers buf;
  ASSERT_EQ(r.render(T, clean_render_options(), 1.0f, 0, buf.view(), nullptr), Status::kOk);
  double max_rel = 0;
  int box_pixels = 0, checked = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      if (!interior(buf.face, x, y)) continue;
      const Vector3d d = T.linear() * ray_cam(k, x, y);  // world ray with camera-z step 1
      double t = ray_box(T.translation(), d, c, R, h);
      if (t > 0)
        ++box_pixels;
      else
        t = (7.0 - T.translation().z()) / d.z();
      max_rel = std::max(max_rel, std::fabs(buf.depth[static_cast<size_t>(y * kW + x)] - t) / t);
      ++checked;
    }
  EXPECT_GT(box_pixels, 3000);
  EXPECT_GT(checked, kW * kH * 9 / 10);
  EXPECT_LT(max_rel, 1e-4);
  std::printf("box: %d box pixels, %d checked, max relative depth error %.3g\n", box_pixels,
              checked, max_rel);
}

// Smooth periodic textures: bilinear interpolation of the rendered image is then accurate, so
// the comparison measures geometry, not resampling of fine detail.
TextureLibrary smooth_library() {
  TextureLibrary lib;
  std::vector<uint8_t> img(256 * 256 * 3);
  for (int t = 0; t < 9; ++t) {
    for (int y = 0; y < 256; ++y)
      for (int x = 0; x < 256; ++x)
        for (int ch = 0; ch < 3; ++ch) {
          const double ph = 2 * M_PI / 256.0;
          const double v =
              128 + 45 * std::sin(ph * x + t + ch) + 40 * std::cos(ph * y + 2 * t + 0.5 * ch);
          img[static_cast<size_t>((y * 256 + x) * 3 + ch)] = static_cast<uint8_t>(std::lround(v));
        }
    lib.add_rgb(img.data(), 256, 256, 256, false);
  }
  return lib;
}

double bilinear(const std::vector<uint8_t>& rgb, double u, double v, int ch) {
  const double sx = u - 0.5, sy = v - 0.5;  // 0.5-centred continuous -> pixel index space
  const int x0 = static_cast<int>(std::floor(sx)), y0 = static_cast<int>(std::floor(sy));
  const double ax = sx - x0, ay = sy - y0;
  auto at = [&](int x, int y) {
    return static_cast<double>(rgb[static_cast<size_t>((y * kW + x) * 3 + ch)]);
  };
  return (1 - ay) * ((1 - ax) * at(x0, y0) + ax * at(x0 + 1, y0)) +
         ay * ((1 - ax) * at(x0, y0 + 1) + ax * at(x0 + 1, y0 + 1));
}

TEST(SyntheticRenderer, ReprojectionHitsTheSameTexturePoint) {
  const TextureLibrary lib = smooth_library();
  SyntheticConfig cfg;
  cfg.seed = 11;
  cfg.frames = 30;
  cfg.render = clean_render_options();
  cfg.render.mipmap = false;
  cfg.trajectory.exposure_variation = 0;
  cfg.trajectory.kind = TrajectoryKind::kHandheld;
  double total_err = 0;
  long total_n = 0;
  for (int scene = 0; scene < 4; ++scene) {
    SyntheticSource src;
    ASSERT_EQ(src.open(cfg, &lib), Status::kOk);
    Buffers a, b;
    Frame fa, fb;
    fa.rgb = a.rgb.data(), fa.depth = a.depth.data(), fa.face = a.face.data();
    fb.rgb = b.rgb.data(), fb.depth = b.depth.data(), fb.face = b.face.data();
    ASSERT_EQ(src.render(scene, 0, &fa), Status::kOk);
    ASSERT_EQ(src.render(scene, 29, &fb), Status::kOk);
    const Intrinsics& k = fa.intrinsics;
    const Isometry3d T_ba = fb.T_w2c() * fa.T_c2w;  // camera a -> camera b
    double err = 0, depth_err = 0;
    long n = 0, face_ok = 0, face_n = 0;
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) {
        if (!interior(a.face, x, y)) continue;
        const size_t p = static_cast<size_t>(y * kW + x);
        const Vector3d Xb = T_ba * (a.depth[p] * ray_cam(k, x, y));
        if (Xb.z() < 0.05) continue;
        const double u = k.fx * Xb.x() / Xb.z() + k.cx, v = k.fy * Xb.y() / Xb.z() + k.cy;
        if (u < 1.5 || v < 1.5 || u > kW - 1.5 || v > kH - 1.5) continue;
        const int xn = static_cast<int>(u), yn = static_cast<int>(v);
        ++face_n;
        face_ok += b.face[static_cast<size_t>(yn * kW + xn)] == a.face[p];
        // Visible in b and away from b's edges: the 2x2 interpolation footprint shows the face.
        const int x0 = static_cast<int>(std::floor(u - 0.5)),
                  y0 = static_cast<int>(std::floor(v - 0.5));
        bool same = true;
        for (int dy = 0; dy <= 1; ++dy)
          for (int dx = 0; dx <= 1; ++dx)
            same &= b.face[static_cast<size_t>((y0 + dy) * kW + x0 + dx)] == a.face[p];
        if (!same) continue;
        for (int ch = 0; ch < 3; ++ch)
          err += std::fabs(bilinear(b.rgb, u, v, ch) - a.rgb[3 * p + static_cast<size_t>(ch)]);
        const double zb = b.depth[static_cast<size_t>(yn * kW + xn)];
        depth_err = std::max(depth_err, std::fabs(zb - Xb.z()) / Xb.z());
        ++n;
      }
    ASSERT_GT(n, 5000) << "scene " << scene << ": too little overlap";
    const double mean = err / (3.0 * n);
    std::printf(
        "scene %d: %ld pixels, mean |colour error| %.3f / 255, faces agree %.2f%%, nearest-pixel depth rel err <= %.3g\n",
        scene, n, mean, 100.0 * face_ok / face_n, depth_err);
    EXPECT_LT(mean, 1.0) << "scene " << scene;
    EXPECT_GT(static_cast<double>(face_ok) / face_n, 0.97) << "scene " << scene;
    total_err += err;
    total_n += 3 * n;
  }
  EXPECT_LT(total_err / total_n, 1.0);
}

std::vector<uint8_t> render_all(SyntheticConfig cfg, int threads, std::vector<float>* depth_out) {
  cfg.threads = threads;
  SyntheticSource src;
  EXPECT_EQ(src.open(cfg), Status::kOk);
  Buffers b;
  Frame f;
  f.rgb = b.rgb.data();
  f.depth = b.depth.data();
  std::vector<uint8_t> all;
  while (src.next(&f)) {
    all.insert(all.end(), b.rgb.begin(), b.rgb.end());
    if (depth_out) depth_out->insert(depth_out->end(), b.depth.begin(), b.depth.end());
  }
  return all;
}

SyntheticConfig small_config(uint64_t seed) {
  SyntheticConfig cfg;
  cfg.seed = seed;
  cfg.scenes = 3;
  cfg.frames = 4;
  cfg.render.depth_noise = true;
  cfg.render.depth_holes = true;
  return cfg;
}

TEST(SyntheticRenderer, DeterministicForASeed) {
  std::vector<float> d1, d2, d3;
  const std::vector<uint8_t> a = render_all(small_config(5), 1, &d1);
  const std::vector<uint8_t> b = render_all(small_config(5), 1, &d2);
  const std::vector<uint8_t> c = render_all(small_config(6), 1, &d3);
  ASSERT_EQ(a.size(), static_cast<size_t>(3 * 4 * kW * kH * 3));
  EXPECT_TRUE(a == b);
  EXPECT_EQ(std::memcmp(d1.data(), d2.data(), d1.size() * sizeof(float)), 0);
  EXPECT_FALSE(a == c);
}

TEST(SyntheticRenderer, IdenticalForAnyThreadCount) {
  std::vector<float> d1, d2, d3;
  const std::vector<uint8_t> a = render_all(small_config(9), 1, &d1);
  const std::vector<uint8_t> b = render_all(small_config(9), 2, &d2);
  const std::vector<uint8_t> c = render_all(small_config(9), 3, &d3);
  EXPECT_TRUE(a == b);
  EXPECT_TRUE(a == c);
  EXPECT_EQ(std::memcmp(d1.data(), d2.data(), d1.size() * sizeof(float)), 0);
  EXPECT_EQ(std::memcmp(d1.data(), d3.data(), d1.size() * sizeof(float)), 0);
}

TEST(SyntheticRenderer, FramesAreCoveredAndInRange) {
  SyntheticConfig cfg = small_config(21);
  cfg.render.depth_noise = cfg.render.depth_holes = false;
  cfg.scenes = 6;
  cfg.frames = 2;
  std::vector<float> d;
  render_all(cfg, 2, &d);
  size_t valid = 0, in_range = 0;
  for (float z : d) {
    valid += z > 0;
    in_range += z > 0.05f && z < 13.1f;
  }
  EXPECT_EQ(valid, d.size()) << "every pixel sees a surface from inside a room";
  EXPECT_EQ(in_range, d.size());
}

TEST(SyntheticTrajectory, RespectsSpeedLimits) {
  const TextureLibrary lib = one_texture_library();
  TrajectoryParams tp;
  for (int s = 0; s < 20; ++s) {
    Scene scene(&lib);
    generate_scene(100 + static_cast<uint64_t>(s), SceneParams(), &scene);
    Trajectory t;
    generate_trajectory(200 + static_cast<uint64_t>(s), scene, tp, 90, &t);
    for (int i = 1; i < 90; ++i) {
      const Isometry3d d =
          t.c2w[static_cast<size_t>(i - 1)].inverse() * t.c2w[static_cast<size_t>(i)];
      const double v = d.translation().norm() * tp.fps;
      const double w = Eigen::AngleAxisd(d.linear()).angle() * 180 / M_PI * tp.fps;
      EXPECT_LE(v, tp.max_speed * 1.02) << "scene " << s << " frame " << i;
      EXPECT_LE(w, tp.max_angular_deg * 1.02) << "scene " << s << " frame " << i;
      ASSERT_LE(v, t.speed_limit * 1.05 + 1e-6);
      ASSERT_LE(w, t.angular_limit_deg * 1.05 + 1e-6);
    }
  }
}

// The fast and standing-still motion profiles of the generalization suite (issue #20): with
// exact limits the scenes move at up to them (10 cm and 5 degrees per frame at 30 Hz; the path's
// fastest point, which sets its time scale, need not fall in the 3 s rendered), a still camera
// does not move at all.
TEST(SyntheticTrajectory, ExactLimitsAreReachedAndStillStandsStill) {
  const TextureLibrary lib = one_texture_library();
  TrajectoryParams fast;
  fast.kind = TrajectoryKind::kHandheld;
  fast.max_speed = 3.0;          // 10 cm per frame
  fast.max_angular_deg = 150.0;  // 5 degrees per frame
  fast.exact_limits = true;
  TrajectoryParams still = fast;
  still.kind = TrajectoryKind::kStill;
  double best = 0;
  for (int s = 0; s < 5; ++s) {
    Scene scene(&lib);
    generate_scene(300 + static_cast<uint64_t>(s), SceneParams(), &scene);
    Trajectory t, st;
    generate_trajectory(400 + static_cast<uint64_t>(s), scene, fast, 90, &t);
    generate_trajectory(400 + static_cast<uint64_t>(s), scene, still, 90, &st);
    EXPECT_DOUBLE_EQ(t.speed_limit, 3.0);
    double vmax = 0, wmax = 0;
    for (int i = 1; i < 90; ++i) {
      const Isometry3d d =
          t.c2w[static_cast<size_t>(i - 1)].inverse() * t.c2w[static_cast<size_t>(i)];
      vmax = std::max(vmax, d.translation().norm() * fast.fps);
      wmax = std::max(wmax, Eigen::AngleAxisd(d.linear()).angle() * 180 / M_PI * fast.fps);
      EXPECT_TRUE(st.c2w[static_cast<size_t>(i)].isApprox(st.c2w[0], 0.0)) << "frame " << i;
    }
    EXPECT_LE(vmax, 3.0 * 1.05);
    EXPECT_LE(wmax, 150.0 * 1.05);
    const double reached = std::max(vmax / 3.0, wmax / 150.0);
    EXPECT_GT(reached, 0.3) << "scene " << s;
    best = std::max(best, reached);
  }
  EXPECT_GT(best, 0.85);
}

TEST(SyntheticImageIo, Png16RoundTrip) {
  std::vector<uint16_t> d(37 * 11);
  for (size_t i = 0; i < d.size(); ++i) d[i] = static_cast<uint16_t>(i * 177 + 3);
  const std::string path = testing::TempDir() + "/deeptam_depth16.png";
  ASSERT_EQ(write_png_gray16(path.c_str(), d.data(), 37, 11, 3), Status::kOk);
  HeapArray<uint16_t> back;
  int w = 0, h = 0;
  ASSERT_EQ(read_png_gray16(path.c_str(), &back, &w, &h), Status::kOk);
  ASSERT_EQ(w, 37);
  ASSERT_EQ(h, 11);
  EXPECT_EQ(std::memcmp(back.data(), d.data(), d.size() * 2), 0);
  std::remove(path.c_str());
}

}  // namespace
}  // namespace synthetic
}  // namespace deeptam
