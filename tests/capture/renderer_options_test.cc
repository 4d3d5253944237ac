// Optional renderer effects (motion blur, ambient occlusion, supersampling): each changes the
// image the expected way and leaves depth untouched; with all of them off the output is the
// same bytes as before they existed (the training cache relies on that).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "host/synthetic/renderer.h"
#include "host/synthetic/scene.h"
#include "host/synthetic/synthetic_source.h"

namespace deeptam {
namespace synthetic {
namespace {

constexpr int kW = 320, kH = 240;

uint64_t fnv1a(uint64_t h, const void* data, size_t n) {
  const uint8_t* p = static_cast<const uint8_t*>(data);
  for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 0x100000001B3ull;
  return h;
}

// Hash of every rgb and depth byte of a small default-option set (sensor noise on).
uint64_t default_set_hash(const SyntheticConfig& cfg) {
  SyntheticSource src;
  EXPECT_EQ(src.open(cfg), Status::kOk);
  std::vector<uint8_t> rgb(kW * kH * 3);
  std::vector<float> depth(kW * kH);
  Frame f;
  f.rgb = rgb.data();
  f.depth = depth.data();
  uint64_t h = 0xCBF29CE484222325ull;
  while (src.next(&f)) {
    h = fnv1a(h, rgb.data(), rgb.size());
    h = fnv1a(h, depth.data(), depth.size() * sizeof(float));
  }
  return h;
}

SyntheticConfig hash_config() {
  SyntheticConfig cfg;
  cfg.seed = 20261213;
  cfg.scenes = 2;
  cfg.frames = 3;
  return cfg;
}

// Hash computed with the renderer before the optional effects were added; the same on x86-64 and
// under qemu-aarch64 (scripts/test.sh aarch64 runs it there).
constexpr uint64_t kDefaultHash = 0xa193bde9b9487263ull;

TEST(SyntheticRenderOptions, DefaultOutputUnchanged) {
  const uint64_t h = default_set_hash(hash_config());
  std::printf("default set hash 0x%016llx\n", static_cast<unsigned long long>(h));
  EXPECT_EQ(h, kDefaultHash);
}

using Eigen::Isometry3d;
using Eigen::Vector3d;

struct Buffers {
  std::vector<uint8_t> rgb = std::vector<uint8_t>(kW * kH * 3);
  std::vector<float> depth = std::vector<float>(kW * kH);
  std::vector<int32_t> face = std::vector<int32_t>(kW * kH);
  FrameView view() { return FrameView{rgb.data(), depth.data(), face.data()}; }
};

// Sum of squared horizontal and vertical differences of all channels.
double gradient_energy(const std::vector<uint8_t>& rgb) {
  double e = 0;
  for (int y = 0; y + 1 < kH; ++y)
    for (int x = 0; x + 1 < kW; ++x)
      for (int c = 0; c < 3; ++c) {
        const double v = rgb[static_cast<size_t>((y * kW + x) * 3 + c)];
        const double dx = rgb[static_cast<size_t>((y * kW + x + 1) * 3 + c)] - v;
        const double dy = rgb[static_cast<size_t>(((y + 1) * kW + x) * 3 + c)] - v;
        e += dx * dx + dy * dy;
      }
  return e;
}

// Renders every frame of cfg; appends rgb and depth.
void render_set(const SyntheticConfig& cfg, std::vector<std::vector<uint8_t>>* rgb,
                std::vector<float>* depth) {
  SyntheticSource src;
  ASSERT_EQ(src.open(cfg), Status::kOk);
  Buffers b;
  Frame f;
  f.rgb = b.rgb.data();
  f.depth = b.depth.data();
  while (src.next(&f)) {
    rgb->push_back(b.rgb);
    depth->insert(depth->end(), b.depth.begin(), b.depth.end());
  }
}

SyntheticConfig moving_config() {
  SyntheticConfig cfg;
  cfg.seed = 31;
  cfg.scenes = 2;
  cfg.frames = 4;
  cfg.render = clean_render_options();
  cfg.trajectory.exposure_variation = 0;
  cfg.trajectory.kind = TrajectoryKind::kHandheld;
  cfg.trajectory.fps = 10;  // large motion per frame
  return cfg;
}

TEST(SyntheticRenderOptions, MotionBlurSmoothsAMovingCameraAndKeepsDepth) {
  std::vector<std::vector<uint8_t>> plain, blurred;
  std::vector<float> d_plain, d_blur;
  render_set(moving_config(), &plain, &d_plain);
  SyntheticConfig cfg = moving_config();
  cfg.render.motion_blur = 1.0f;
  cfg.render.blur_samples = 8;
  render_set(cfg, &blurred, &d_blur);
  ASSERT_EQ(plain.size(), blurred.size());
  for (size_t i = 0; i < plain.size(); ++i) {
    const double ep = gradient_energy(plain[i]), eb = gradient_energy(blurred[i]);
    std::printf("frame %zu: gradient energy blurred / plain = %.3f\n", i, eb / ep);
    EXPECT_LT(eb, 0.95 * ep) << "frame " << i;
    EXPECT_FALSE(plain[i] == blurred[i]);
  }
  EXPECT_TRUE(d_plain == d_blur) << "depth is the mid-exposure depth";
}

TEST(SyntheticRenderOptions, EffectsAreIdenticalForAnyThreadCount) {
  SyntheticConfig cfg = moving_config();
  cfg.render = RenderOptions();  // sensor noise on
  cfg.frames = 2;
  cfg.render.motion_blur = 0.5f;
  cfg.render.blur_samples = 3;
  cfg.render.ao = true;
  cfg.render.supersample = 2;
  std::vector<std::vector<uint8_t>> a, b;
  std::vector<float> da, db;
  cfg.threads = 1;
  render_set(cfg, &a, &da);
  cfg.threads = 3;
  render_set(cfg, &b, &db);
  EXPECT_TRUE(a == b);
  EXPECT_TRUE(da == db);
}

// Box (grey, tinted) standing on a floor quad, lit from above; camera looking down at it.
struct BoxOnFloor {
  TextureLibrary lib;
  Scene scene{&lib};
  Isometry3d T = Isometry3d::Identity();
  BoxOnFloor() {
    std::vector<uint8_t> grey(16 * 16 * 3, 160);
    lib.add_rgb(grey.data(), 16, 16, 16, false);
    Material floor, box;
    box.tint[0] = 0.3f, box.tint[1] = 0.5f, box.tint[2] = 0.9f;
    scene.add_quad(Vector3d(-5, -5, 0), Vector3d(10, 0, 0), Vector3d(0, 10, 0), floor);
    scene.add_box(Vector3d(0, 0, 0.3), Eigen::Matrix3d::Identity(), Vector3d(0.3, 0.3, 0.3), box,
                  box);
    scene.set_light(Vector3d(0.2, -0.3, 1.0).normalized(), 0.45, 0.55);
    // Camera at (0, -2, 1.6) looking at the box base: z forward, x right, y down.
    const Vector3d c(0.0, -2.0, 1.6), fwd = (Vector3d(0, 0, 0.2) - c).normalized();
    const Vector3d right = fwd.cross(Vector3d::UnitZ()).normalized(), down = fwd.cross(right);
    T.linear().col(0) = right;
    T.linear().col(1) = down;
    T.linear().col(2) = fwd;
    T.translation() = c;
  }
  Status render(const RenderOptions& o, Buffers* b, const Isometry3d* sub = nullptr, int n = 0) {
    Renderer r;
    DEEPTAM_RETURN_IF_ERROR(r.prepare(&scene, canonical_intrinsics(kW, kH), o));
    return r.render(T, o, 1.0f, 5, b->view(), nullptr, sub, n);
  }
};

TEST(SyntheticRenderOptions, MotionBlurOfAStillCameraIsThePlainRender) {
  BoxOnFloor s;
  Buffers plain, blur;
  RenderOptions o;  // sensor noise on: it is applied once, after averaging
  ASSERT_EQ(s.render(o, &plain), Status::kOk);
  o.motion_blur = 0.5f;
  o.blur_samples = 5;
  const Isometry3d same[5] = {s.T, s.T, s.T, s.T, s.T};
  ASSERT_EQ(s.render(o, &blur, same, 5), Status::kOk);
  EXPECT_TRUE(plain.rgb == blur.rgb);
  EXPECT_TRUE(plain.depth == blur.depth);
  EXPECT_TRUE(plain.face == blur.face);
}

TEST(SyntheticRenderOptions, AmbientOcclusionDarkensTheFloorAtTheBoxOnly) {
  BoxOnFloor s;
  Buffers plain, ao;
  RenderOptions o = clean_render_options();
  ASSERT_EQ(s.render(o, &plain), Status::kOk);
  o.ao = true;
  ASSERT_EQ(s.render(o, &ao, nullptr, 0), Status::kOk);
  EXPECT_TRUE(plain.depth == ao.depth);
  const Intrinsics k = canonical_intrinsics(kW, kH);
  double near_plain = 0, near_ao = 0;
  int near = 0, far = 0, far_same = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const size_t p = static_cast<size_t>(y * kW + x);
      const double z = plain.depth[p];
      const Vector3d X =
          s.T * Vector3d(z * (x + 0.5 - k.cx) / k.fx, z * (y + 0.5 - k.cy) / k.fy, z);
      if (std::fabs(X.z()) > 1e-3) continue;  // floor pixels only
      const double dx = std::max(std::fabs(X.x()) - 0.3, 0.0),
                   dy = std::max(std::fabs(X.y()) - 0.3, 0.0);
      const double dist = std::hypot(dx, dy);
      const double vp = plain.rgb[3 * p + 1], va = ao.rgb[3 * p + 1];
      if (dist < 0.05) {
        near_plain += vp, near_ao += va;
        ++near;
      } else if (dist > 0.4) {
        ++far;
        far_same += vp == va;
      }
    }
  ASSERT_GT(near, 200);
  ASSERT_GT(far, 20000);
  std::printf(
      "floor next to the box: mean green %.1f without AO, %.1f with; far floor unchanged %d / %d\n",
      near_plain / near, near_ao / near, far_same, far);
  EXPECT_LT(near_ao, 0.97 * near_plain);  // ambient is ~half the light there: ~6 % darker
  EXPECT_EQ(far_same, far);
}

TEST(SyntheticRenderOptions, SupersamplingGivesIntermediateEdgeValuesAndKeepsDepth) {
  BoxOnFloor s;
  Buffers plain, ss;
  RenderOptions o = clean_render_options();
  o.shading = false;  // two flat colours: box tint and floor
  ASSERT_EQ(s.render(o, &plain), Status::kOk);
  o.supersample = 2;
  ASSERT_EQ(s.render(o, &ss), Status::kOk);
  EXPECT_TRUE(plain.depth == ss.depth);
  EXPECT_TRUE(plain.face == ss.face);
  // Box silhouette pixels: the 4-neighbourhood shows the floor and the box.
  // face -1: no surface there (the view passes the floor's far edge); found by ASan.
  auto is_box = [&](int x, int y) {
    const int32_t f = plain.face[static_cast<size_t>(y * kW + x)];
    return f >= 0 && s.scene.face(f).tint[0] < 0.5f;
  };
  auto g = [](const Buffers& b, size_t p) { return b.rgb[3 * p]; };
  const size_t floor_p = 5 * kW + 5;
  const uint8_t floor_v = g(plain, floor_p);
  const uint8_t box_v = g(plain, static_cast<size_t>(kH / 2 * kW + kW / 2));
  ASSERT_NE(floor_v, box_v);
  int edges = 0, mid_plain = 0, mid_ss = 0, interior = 0, interior_same = 0;
  for (int y = 1; y + 1 < kH; ++y)
    for (int x = 1; x + 1 < kW; ++x) {
      const size_t p = static_cast<size_t>(y * kW + x);
      const bool b0 = is_box(x, y);
      const bool edge = is_box(x - 1, y) != b0 || is_box(x + 1, y) != b0 ||
                        is_box(x, y - 1) != b0 || is_box(x, y + 1) != b0;
      auto mid = [&](uint8_t v) {
        return v > std::min(floor_v, box_v) && v < std::max(floor_v, box_v);
      };
      if (edge) {
        ++edges;
        mid_plain += mid(g(plain, p));
        mid_ss += mid(g(ss, p));
      } else {
        ++interior;
        interior_same += g(plain, p) == g(ss, p);
      }
    }
  std::printf("silhouette: %d pixels, intermediate values %d without, %d with 2x2 supersampling\n",
              edges, mid_plain, mid_ss);
  ASSERT_GT(edges, 300);
  EXPECT_EQ(mid_plain, 0);
  // Edge pairs: about one pixel of each straddles the silhouette, the other is just outside it.
  EXPECT_GT(mid_ss, edges / 5);
  EXPECT_GT(interior_same, interior * 99 / 100);
}

TEST(SyntheticRenderOptions, RejectsUnpreparedOrOutOfRangeEffects) {
  BoxOnFloor s;
  Renderer r;
  RenderOptions o = clean_render_options();
  ASSERT_EQ(r.prepare(&s.scene, canonical_intrinsics(kW, kH)), Status::kOk);
  Buffers b;
  o.supersample = 2;
  EXPECT_EQ(r.render(s.T, o, 1.0f, 0, b.view(), nullptr), Status::kInvalidArgument);
  o.supersample = 5;
  EXPECT_EQ(r.prepare(&s.scene, canonical_intrinsics(kW, kH), o), Status::kInvalidArgument);
  o.supersample = 1;
  o.motion_blur = 1.5f;
  EXPECT_EQ(r.prepare(&s.scene, canonical_intrinsics(kW, kH), o), Status::kInvalidArgument);
}

}  // namespace
}  // namespace synthetic
}  // namespace deeptam
