// Cost volumes (docs/design.md §7.1, §7.2): the float32 reference against an independent naive
// float64 implementation written from the formulas; the cost minimum at the true label on
// rendered scenes (a textured fronto-parallel plane and a random SyntheticSource scene); reduced
// configurations against the full one; the fixed-point int8 fast path against the float
// reference quantized with the same parameters (32/16/8 labels, full/half, 1..10 frames, both
// bands); determinism; zero heap allocations; scratch checks.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "deeptam/dispatch.h"
#include "deeptam/geometry/camera.h"
#include "deeptam/geometry/image_ops.h"
#include "deeptam/geometry/rotation.h"
#include "deeptam/geometry/se3.h"
#include "deeptam/mapping/cost_volume.h"
#include "deeptam/thread_pool.h"
#include "host/synthetic/renderer.h"
#include "host/synthetic/scene.h"
#include "host/synthetic/synthetic_source.h"
#include "tests/support/alloc_counter.h"

namespace deeptam {
namespace mapping {
namespace {

using geometry::NormalizedIntrinsics;

// 64-byte aligned scratch filled with a pattern (results must not depend on its contents).
struct Scratch {
  explicit Scratch(size_t bytes, uint8_t fill = 0xA5) : storage(bytes + 64, fill) {}
  void* data() {
    auto p = reinterpret_cast<uintptr_t>(storage.data());
    return reinterpret_cast<void*>((p + 63) / 64 * 64);
  }
  std::vector<uint8_t> storage;
};

// ---- naive float64 implementation of §7.1 / §7.2, straight from the formulas ----------------

struct NaiveFrame {
  std::vector<double> rho, conf;
  std::vector<uint8_t> mask;
};

double naive_sample(const std::vector<double>& img, int w, int h, double sx, double sy) {
  if (!(sx > -1 && sy > -1 && sx < w && sy < h)) return 0.0;
  const double fx = std::floor(sx), fy = std::floor(sy);
  const double ax = fx + 1 - sx, ay = fy + 1 - sy;
  const auto P = [&](double i, double j) {
    if (i < 0 || j < 0 || i > w - 1 || j > h - 1) return 0.0;
    return img[static_cast<size_t>(j) * static_cast<size_t>(w) + static_cast<size_t>(i)];
  };
  return ax * ay * P(fx, fy) + (1 - ax) * (1 - ay) * P(fx + 1, fy + 1) +
         ax * (1 - ay) * P(fx, fy + 1) + (1 - ax) * ay * P(fx + 1, fy);
}

// key, frame: 3 planes of w*h values in [-0.5, 0.5]; base: inverse depth or empty (B = 1).
NaiveFrame naive_frame(int n, bool narrow, int w, int h, const NormalizedIntrinsics& k,
                       const std::vector<double>& key, const std::vector<double>& frame,
                       const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                       const std::vector<float>& base) {
  const size_t plane = static_cast<size_t>(w) * static_cast<size_t>(h);
  const double fx = double{k.fx} * w, fy = double{k.fy} * h, cx = double{k.cx} * w,
               cy = double{k.cy} * h;
  const double start = narrow ? 0.8 : 0.01, stop = narrow ? 1.2 : 2.5;
  std::vector<double> m0(plane), A(plane);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      m0[static_cast<size_t>(y * w + x)] = (x >= 2 && x <= w - 3 && y >= 2 && y <= h - 3) ? 1 : 0;
  NaiveFrame out;
  out.rho.assign(static_cast<size_t>(n) * plane, 0);
  out.mask.assign(plane, 1);
  std::vector<std::vector<double>> ch(3, std::vector<double>(plane));
  for (int c = 0; c < 3; ++c)
    for (size_t p = 0; p < plane; ++p)
      ch[static_cast<size_t>(c)][p] = frame[static_cast<size_t>(c) * plane + p];
  const double wc[3] = {5.0 / 32, 16.0 / 32, 11.0 / 32};
  for (int l = 0; l < n; ++l) {
    const double lambda = start + l * (stop - start) / (n - 1);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const size_t p = static_cast<size_t>(y * w + x);
        const double z = (narrow ? double{base[p]} : 1.0) * lambda;
        double s[3] = {0, 0, 0}, m = 0;
        if (z > 0 && std::isfinite(1.0 / z)) {
          const double d = 1.0 / z;
          const Eigen::Vector3d X(d * (x + 0.5 - cx) / fx, d * (y + 0.5 - cy) / fy, d);
          const Eigen::Vector3d Y = R * X + t;
          const double sx = fx * Y.x() / Y.z() + cx - 0.5, sy = fy * Y.y() / Y.z() + cy - 0.5;
          for (int c = 0; c < 3; ++c) s[c] = naive_sample(ch[static_cast<size_t>(c)], w, h, sx, sy);
          m = naive_sample(m0, w, h, sx, sy);
        }
        if (m == 0) out.mask[p] = 0;
        A[p] = 0;
        for (int c = 0; c < 3; ++c)
          A[p] += wc[c] * std::fabs(key[static_cast<size_t>(c) * plane + p] - s[c]);
      }
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        double sum = 0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int xx = x + dx, yy = y + dy;
            if (xx >= 0 && yy >= 0 && xx < w && yy < h) sum += A[static_cast<size_t>(yy * w + xx)];
          }
        out.rho[static_cast<size_t>(l) * plane + static_cast<size_t>(y * w + x)] = sum / 9;
      }
  }
  out.conf.assign(plane, 0);
  for (size_t p = 0; p < plane; ++p) {
    if (!m0[p]) out.mask[p] = 0;
    double best = 1e30;
    for (int l = 0; l < n; ++l) best = std::min(best, out.rho[static_cast<size_t>(l) * plane + p]);
    double e = 0;
    for (int l = 0; l < n; ++l) {
      const double d = out.rho[static_cast<size_t>(l) * plane + p] - best;
      e += std::exp(-10 * d * d);
    }
    out.conf[p] = out.mask[p] * (1 - (e - 1) / (n - 1));
  }
  return out;
}

// ---- scene helpers ---------------------------------------------------------------------------

std::vector<uint8_t> random_image(std::mt19937* rng, int w, int h) {
  // Smooth random texture plus noise: well textured, but with a meaningful bilinear gradient.
  std::uniform_real_distribution<double> ph(0, 6.283), fr(0.2, 0.9);
  std::normal_distribution<double> noise(0, 12);
  double a[3][4], f[3][4], g[3][4];
  for (auto& r : a)
    for (double& v : r) v = ph(*rng);
  for (auto& r : f)
    for (double& v : r) v = fr(*rng);
  for (auto& r : g)
    for (double& v : r) v = fr(*rng);
  std::vector<uint8_t> img(static_cast<size_t>(w * h * 3));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c) {
        double v = 128;
        for (int i = 0; i < 4; ++i) v += 25 * std::sin(f[c][i] * x + g[c][i] * y + a[c][i]);
        v += noise(*rng);
        img[static_cast<size_t>((y * w + x) * 3 + c)] =
            static_cast<uint8_t>(std::lround(std::clamp(v, 0.0, 255.0)));
      }
  return img;
}

std::vector<double> to_unit(const std::vector<uint8_t>& rgb, int w, int h) {
  const size_t plane = static_cast<size_t>(w * h);
  std::vector<double> out(3 * plane);
  for (size_t p = 0; p < plane; ++p)
    for (size_t c = 0; c < 3; ++c)
      out[c * plane + p] = double{geometry::u8_to_unit(rgb[3 * p + c])};
  return out;
}

std::vector<float> to_unit_f(const std::vector<uint8_t>& rgb, int w, int h) {
  std::vector<float> out(static_cast<size_t>(3 * w * h));
  EXPECT_EQ(geometry::decimate_rgb_u8(rgb.data(), w, h, 0, out.data()), Status::kOk);
  return out;
}

void random_pose(std::mt19937* rng, double max_angle, double max_t, Eigen::Matrix3f* R,
                 Eigen::Vector3f* t) {
  std::uniform_real_distribution<float> u(-1, 1);
  const Eigen::Vector3f aa =
      Eigen::Vector3f(u(*rng), u(*rng), u(*rng)) * static_cast<float>(max_angle);
  *R = geometry::angle_axis_to_rotation_matrix(aa);
  *t = Eigen::Vector3f(u(*rng), u(*rng), u(*rng)) * static_cast<float>(max_t);
}

geometry::Se3 to_se3(const Eigen::Isometry3d& T) {
  geometry::Se3 s;
  s.R = T.linear();
  s.t = T.translation();
  return s;
}

int8_t quantize_ref(float x, float scale, int32_t zp) {  // lib/kernels quantize_s8 rule
  float r = std::nearbyint(x / scale);
  const auto lo = static_cast<float>(-128 - zp), hi = static_cast<float>(127 - zp);
  r = r < lo ? lo : (r > hi ? hi : r);
  return static_cast<int8_t>(zp + static_cast<int32_t>(r));
}

// ---- labels and configuration ----------------------------------------------------------------

TEST(CostVolumeConfig, LabelsAreNumpyLinspace) {
  CostVolumeConfig c;
  EXPECT_EQ(cost_volume_label_scale(c, 0), 0.01f);
  EXPECT_EQ(cost_volume_label_scale(c, 31), 2.5f);
  EXPECT_EQ(cost_volume_label_scale(c, 1), static_cast<float>(0.01 + 2.49 / 31));
  EXPECT_NEAR(cost_volume_label_scale(c, 1) - cost_volume_label_scale(c, 0), 0.080322, 1e-6);
  c.band = CostVolumeBand::kNarrow;
  EXPECT_EQ(cost_volume_label_scale(c, 0), 0.8f);
  EXPECT_EQ(cost_volume_label_scale(c, 31), 1.2f);
  EXPECT_NEAR(cost_volume_label_scale(c, 1) - 0.8, 0.0129032, 1e-6);
  c.labels = 8;
  EXPECT_NEAR(cost_volume_label_scale(c, 4), 0.8 + 4 * 0.4 / 7, 1e-7);
  // Narrow-band labels follow the current depth: Z = D_prev · λ.
  c.width = 4, c.height = 2;
  std::vector<float> base = {0.5f, 1.0f, 2.0f, 0.25f, 1.5f, 0.3f, 0.7f, 2.2f}, Z(8 * 8);
  ASSERT_EQ(cost_volume_labels_f32(c, base.data(), Z.data()), Status::kOk);
  for (int l = 0; l < 8; ++l)
    for (int p = 0; p < 8; ++p)
      EXPECT_EQ(Z[static_cast<size_t>(l * 8 + p)],
                base[static_cast<size_t>(p)] * cost_volume_label_scale(c, l));
  EXPECT_EQ(cost_volume_labels_f32(c, nullptr, Z.data()), Status::kInvalidArgument);
}

TEST(CostVolumeConfig, Validation) {
  CostVolumeConfig c;
  EXPECT_EQ(validate_cost_volume_config(c), Status::kOk);
  c.labels = 1;
  EXPECT_EQ(validate_cost_volume_config(c), Status::kInvalidArgument);
  c.labels = 65;
  EXPECT_EQ(validate_cost_volume_config(c), Status::kInvalidArgument);
  c.labels = 5;
  c.frames = 0;
  EXPECT_EQ(validate_cost_volume_config(c), Status::kInvalidArgument);
  c.frames = 10;
  c.resolution = CostVolumeResolution::kHalf;
  c.width = 321;
  EXPECT_EQ(validate_cost_volume_config(c), Status::kInvalidArgument);
  c.width = 320;
  EXPECT_EQ(validate_cost_volume_config(c), Status::kOk);
  EXPECT_EQ(c.cv_width(), 160);
  EXPECT_EQ(c.cv_height(), 120);
  EXPECT_EQ(cost_volume_scratch_bytes(CostVolumeConfig{1}), 0u);
}

TEST(CostVolume, DownsampleIsRoundedBoxMean) {
  std::mt19937 rng(3);
  const std::vector<uint8_t> img = random_image(&rng, 10, 6);
  std::vector<uint8_t> out(5 * 3 * 3);
  ASSERT_EQ(downsample2_rgb_u8(img.data(), 10, 6, out.data()), Status::kOk);
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 5; ++x)
      for (int c = 0; c < 3; ++c) {
        int s = 0;
        for (int dy = 0; dy < 2; ++dy)
          for (int dx = 0; dx < 2; ++dx)
            s += img[static_cast<size_t>(((2 * y + dy) * 10 + 2 * x + dx) * 3 + c)];
        EXPECT_EQ(out[static_cast<size_t>((y * 5 + x) * 3 + c)], static_cast<uint8_t>((s + 2) / 4));
      }
}

// ---- float reference vs naive float64 --------------------------------------------------------

TEST(CostVolumeF32, MatchesNaiveOnRandomScenes) {
  std::mt19937 rng(20240601);
  const NormalizedIntrinsics k = geometry::kCanonicalIntrinsics;
  double max_rho = 0, max_conf = 0;
  int64_t mask_diff = 0, pixels = 0;
  for (int trial = 0; trial < 12; ++trial) {
    CostVolumeConfig c;
    const int labels_choice[] = {32, 16, 8, 5};
    c.labels = labels_choice[trial % 4];
    c.band = trial % 2 == 0 ? CostVolumeBand::kFixed : CostVolumeBand::kNarrow;
    c.width = 40 + 2 * (trial % 3);
    c.height = 30 + (trial % 2);
    c.frames = 1;
    const int w = c.width, h = c.height;
    const size_t plane = static_cast<size_t>(w * h);
    const std::vector<uint8_t> key = random_image(&rng, w, h), frame = random_image(&rng, w, h);
    std::vector<float> base(plane);
    std::uniform_real_distribution<float> bd(0.2f, 2.0f);
    for (float& b : base) b = bd(rng);
    if (c.band == CostVolumeBand::kNarrow) {  // invalid base values: no valid label there
      base[5] = std::numeric_limits<float>::quiet_NaN();
      base[plane / 2] = 0.0f;
      base[plane / 3] = -1.0f;
    }
    Eigen::Matrix3f R;
    Eigen::Vector3f t;
    random_pose(&rng, 0.03, 0.08, &R, &t);
    const std::vector<float> kf = to_unit_f(key, w, h), ff = to_unit_f(frame, w, h);
    std::vector<float> rho(static_cast<size_t>(c.labels) * plane), conf(plane);
    Scratch s(cost_volume_frame_f32_scratch_bytes(c));
    ASSERT_EQ(cost_volume_frame_f32(c, k, kf.data(), ff.data(), R, t, base.data(), rho.data(),
                                    conf.data(), s.data(), cost_volume_frame_f32_scratch_bytes(c)),
              Status::kOk);
    const NaiveFrame nv =
        naive_frame(c.labels, c.band == CostVolumeBand::kNarrow, w, h, k, to_unit(key, w, h),
                    to_unit(frame, w, h), R.cast<double>(), t.cast<double>(), base);
    for (size_t i = 0; i < rho.size(); ++i)
      max_rho = std::max(max_rho, std::fabs(rho[i] - nv.rho[i]));
    for (size_t p = 0; p < plane; ++p) {
      ++pixels;
      const double d = std::fabs(conf[p] - nv.conf[p]);
      if (d > 1e-4)
        ++mask_diff;  // a validity decision at the exact border of M0
      else
        max_conf = std::max(max_conf, d);
    }
    if (c.band == CostVolumeBand::kNarrow) {
      EXPECT_EQ(conf[5], 0.0f);
      EXPECT_EQ(conf[plane / 2], 0.0f);
    }
  }
  std::printf(
      "float reference vs naive float64: max |drho| %.3g, max |dconf| %.3g, validity "
      "disagreements %lld of %lld pixels\n",
      max_rho, max_conf, static_cast<long long>(mask_diff), static_cast<long long>(pixels));
  EXPECT_LT(max_rho, 2e-5);
  EXPECT_LT(max_conf, 1e-4);
  EXPECT_LE(mask_diff, pixels / 1000);
}

TEST(CostVolumeF32, AggregationMatchesNaive) {
  std::mt19937 rng(7);
  const NormalizedIntrinsics k = geometry::kCanonicalIntrinsics;
  CostVolumeConfig c;
  c.labels = 8;
  c.width = 36, c.height = 28, c.frames = 4;
  const int w = c.width, h = c.height;
  const size_t plane = static_cast<size_t>(w * h), vol = 8 * plane;
  const std::vector<uint8_t> key = random_image(&rng, w, h);
  std::vector<std::vector<uint8_t>> imgs;
  std::vector<CostVolumeFrame> frames(4);
  std::vector<double> num(vol, 0), den(plane, 0);
  for (int i = 0; i < 4; ++i) {
    imgs.push_back(random_image(&rng, w, h));
    random_pose(&rng, 0.02, 0.05, &frames[static_cast<size_t>(i)].R,
                &frames[static_cast<size_t>(i)].t);
    frames[static_cast<size_t>(i)].rgb = imgs.back().data();
    const NaiveFrame nv =
        naive_frame(8, false, w, h, k, to_unit(key, w, h), to_unit(imgs.back(), w, h),
                    frames[static_cast<size_t>(i)].R.cast<double>(),
                    frames[static_cast<size_t>(i)].t.cast<double>(), {});
    for (size_t p = 0; p < plane; ++p) {
      den[p] += nv.conf[p];
      for (int l = 0; l < 8; ++l)
        num[static_cast<size_t>(l) * plane + p] +=
            nv.conf[p] * nv.rho[static_cast<size_t>(l) * plane + p];
    }
  }
  std::vector<float> C(vol), Z(vol);
  Scratch s(cost_volume_f32_scratch_bytes(c));
  ASSERT_EQ(cost_volume_f32(c, k, key.data(), frames.data(), 4, nullptr, C.data(), Z.data(),
                            s.data(), cost_volume_f32_scratch_bytes(c)),
            Status::kOk);
  double max_err = 0;
  int zero_den = 0;
  for (size_t p = 0; p < plane; ++p)
    for (int l = 0; l < 8; ++l) {
      const size_t i = static_cast<size_t>(l) * plane + p;
      const double want = den[p] > 0 ? num[i] / den[p] : 0.0;
      if (den[p] == 0) {
        ++zero_den;
        EXPECT_EQ(C[i], 0.0f);  // 0/0 -> 0
      } else if (den[p] > 1e-3) {
        max_err = std::max(max_err, std::fabs(C[i] - want));
      }
      EXPECT_EQ(Z[i], cost_volume_label_scale(c, l));
    }
  std::printf("aggregation vs naive: max |dC| %.3g (%d border pixels with zero confidence)\n",
              max_err, zero_den / 8);
  EXPECT_GT(zero_den, 0);
  EXPECT_LT(max_err, 1e-4);
}

// ---- rendered scenes: the cost minimum at the true label --------------------------------------

struct Rendered {
  std::vector<uint8_t> rgb;
  std::vector<float> depth;
  geometry::Se3 w2c;
};

// Textured pixels: local RGB contrast in the 3x3 window of the keyframe.
bool textured(const std::vector<uint8_t>& rgb, int w, int h, int x, int y) {
  if (x < 3 || y < 3 || x >= w - 3 || y >= h - 3) return false;
  int lo = 255 * 3, hi = 0;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      const size_t p = static_cast<size_t>((y + dy) * w + x + dx) * 3;
      const int g = rgb[p] + rgb[p + 1] + rgb[p + 2];
      lo = std::min(lo, g), hi = std::max(hi, g);
    }
  return hi - lo >= 12;
}

int argmin_label(const std::vector<float>& C, size_t plane, int n, size_t p) {
  int best = 0;
  for (int l = 1; l < n; ++l)
    if (C[static_cast<size_t>(l) * plane + p] < C[static_cast<size_t>(best) * plane + p]) best = l;
  return best;
}

int nearest_label(const CostVolumeConfig& c, double inv_depth) {
  int best = 0;
  for (int l = 1; l < c.labels; ++l)
    if (std::fabs(cost_volume_label_scale(c, l) - inv_depth) <
        std::fabs(cost_volume_label_scale(c, best) - inv_depth))
      best = l;
  return best;
}

std::vector<float> run_f32(const CostVolumeConfig& c, const Rendered& key,
                           const std::vector<Rendered>& frames, const float* base = nullptr) {
  std::vector<CostVolumeFrame> fr(frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    fr[i].rgb = frames[i].rgb.data();
    cost_volume_frame_pose(key.w2c, frames[i].w2c, &fr[i].R, &fr[i].t);
  }
  std::vector<float> C(static_cast<size_t>(c.labels * c.cv_width() * c.cv_height()));
  Scratch s(cost_volume_f32_scratch_bytes(c));
  EXPECT_EQ(cost_volume_f32(c, geometry::kCanonicalIntrinsics, key.rgb.data(), fr.data(),
                            static_cast<int32_t>(fr.size()), base, C.data(), nullptr, s.data(),
                            cost_volume_f32_scratch_bytes(c)),
            Status::kOk);
  return C;
}

struct PlaneScene {
  Rendered key;
  std::vector<Rendered> frames;
};

// A textured plane facing the camera at z = plane_z, keyframe at the origin, frames translated
// sideways / up by a few centimetres.
PlaneScene plane_scene(double plane_z, int nframes, double baseline, double texels_per_m) {
  synthetic::TextureLibrary lib;
  lib.add_procedural(11, 1, 256);
  synthetic::Scene scene(&lib);
  synthetic::Material m;
  m.texels_per_m = texels_per_m;
  scene.add_quad(Eigen::Vector3d(-40, -40, plane_z), Eigen::Vector3d(0, 80, 0),
                 Eigen::Vector3d(80, 0, 0), m);
  synthetic::Renderer r;
  EXPECT_EQ(r.prepare(&scene, synthetic::canonical_intrinsics(320, 240)), Status::kOk);
  PlaneScene ps;
  const auto render = [&](const Eigen::Vector3d& c) {
    Rendered out;
    out.rgb.resize(320 * 240 * 3);
    out.depth.resize(320 * 240);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = c;
    EXPECT_EQ(r.render(T, synthetic::clean_render_options(), 1.0f, 0,
                       synthetic::FrameView{out.rgb.data(), out.depth.data(), nullptr}, nullptr),
              Status::kOk);
    out.w2c = to_se3(T.inverse());
    return out;
  };
  ps.key = render(Eigen::Vector3d::Zero());
  for (int i = 0; i < nframes; ++i) {
    const double a = 2.0 * M_PI * i / nframes;
    ps.frames.push_back(
        render(baseline * Eigen::Vector3d(std::cos(a), 0.7 * std::sin(a), 0.1 * i)));
  }
  return ps;
}

TEST(CostVolumeScene, FrontoParallelPlaneMinimumAtTrueLabel) {
  CostVolumeConfig c;
  c.frames = 4;
  // Between labels 11 and 12 (a third of a step from 12): the nearest label is 12.
  const double inv = cost_volume_label_scale(c, 12) -
                     0.3 * (cost_volume_label_scale(c, 12) - cost_volume_label_scale(c, 11));
  const PlaneScene ps = plane_scene(1.0 / inv, 4, 0.08, 256);
  const size_t plane = 320 * 240;
  const int want = nearest_label(c, inv);
  ASSERT_EQ(want, 12);
  for (const int nframes : {1, 4}) {
    const std::vector<Rendered> fr(ps.frames.begin(), ps.frames.begin() + nframes);
    const std::vector<float> C = run_f32(c, ps.key, fr);
    int64_t ok = 0, total = 0;
    for (int y = 0; y < 240; ++y)
      for (int x = 0; x < 320; ++x) {
        if (!textured(ps.key.rgb, 320, 240, x, y)) continue;
        const size_t p = static_cast<size_t>(y * 320 + x);
        ++total;
        ok += argmin_label(C, plane, c.labels, p) == want;
      }
    const double frac = static_cast<double>(ok) / static_cast<double>(total);
    std::printf(
        "fronto-parallel plane at %.3f m (%d frames): minimum at the true label for "
        "%.2f%% of %lld textured pixels\n",
        1.0 / inv, nframes, 100 * frac, static_cast<long long>(total));
    EXPECT_GT(total, 20000);
    if (nframes == 4) EXPECT_GE(frac, 0.95);
  }
}

TEST(CostVolumeScene, ReducedConfigurationsAgreeWithFull) {
  CostVolumeConfig full;
  full.frames = 4;
  const double inv = 1.077;
  const PlaneScene ps = plane_scene(1.0 / inv, 4, 0.03, 128);
  const std::vector<float> Cf = run_f32(full, ps.key, ps.frames);
  for (const int labels : {32, 16, 8})
    for (const auto res : {CostVolumeResolution::kFull, CostVolumeResolution::kHalf}) {
      CostVolumeConfig c = full;
      c.labels = labels;
      c.resolution = res;
      const std::vector<float> C = run_f32(c, ps.key, ps.frames);
      const int w = c.cv_width(), h = c.cv_height();
      const double step = cost_volume_label_scale(c, 1) - cost_volume_label_scale(c, 0);
      int64_t ok = 0, total = 0, at_true = 0;
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          const int fx = res == CostVolumeResolution::kHalf ? 2 * x : x;
          const int fy = res == CostVolumeResolution::kHalf ? 2 * y : y;
          if (!textured(ps.key.rgb, 320, 240, fx, fy)) continue;
          ++total;
          const int lf = argmin_label(Cf, 320 * 240, 32, static_cast<size_t>(fy * 320 + fx));
          const int lr =
              argmin_label(C, static_cast<size_t>(w * h), labels, static_cast<size_t>(y * w + x));
          ok += std::fabs(cost_volume_label_scale(c, lr) - cost_volume_label_scale(full, lf)) <=
                step * 1.0001;
          at_true += lr == nearest_label(c, inv);
        }
      const double frac = static_cast<double>(ok) / static_cast<double>(total);
      std::printf(
          "labels %2d %s: minimum within one label of the 32-label full one for %.2f%%, "
          "at the true label for %.2f%% of %lld textured pixels\n",
          labels, res == CostVolumeResolution::kHalf ? "half" : "full", 100 * frac,
          100.0 * static_cast<double>(at_true) / static_cast<double>(total),
          static_cast<long long>(total));
      EXPECT_GE(frac, 0.95);
    }
}

// A random scene of the training-data renderer: the minimum of ρ at the label nearest the
// true inverse depth, on textured interior pixels whose depth is locally smooth and in range.
TEST(CostVolumeScene, SyntheticSourceMinimumAtTrueLabel) {
  synthetic::SyntheticConfig cfg;
  cfg.seed = 5;
  cfg.frames = 51;
  cfg.render = synthetic::clean_render_options();
  cfg.trajectory.exposure_variation = 0;
  synthetic::SyntheticSource src;
  ASSERT_EQ(src.open(cfg), Status::kOk);
  std::vector<Rendered> all(11);  // frames 0, 5, ..., 50: the keyframe and 10 frames
  for (int i = 0; i < 11; ++i) {
    all[static_cast<size_t>(i)].rgb.resize(320 * 240 * 3);
    all[static_cast<size_t>(i)].depth.resize(320 * 240);
    synthetic::Frame f;
    f.rgb = all[static_cast<size_t>(i)].rgb.data();
    f.depth = all[static_cast<size_t>(i)].depth.data();
    ASSERT_EQ(src.render(0, 5 * i, &f), Status::kOk);
    all[static_cast<size_t>(i)].w2c = to_se3(f.T_w2c());
  }
  const Rendered& key = all[0];
  double baseline = 0;
  for (int i = 1; i < 11; ++i)
    baseline = std::max(
        baseline,
        (all[static_cast<size_t>(i)].w2c.camera_centre() - key.w2c.camera_centre()).norm());
  CostVolumeConfig c;
  c.frames = 10;
  const std::vector<Rendered> frames(all.begin() + 1, all.end());
  const std::vector<float> C = run_f32(c, key, frames);
  int64_t ok = 0, near = 0, total = 0;
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x) {
      if (!textured(key.rgb, 320, 240, x, y)) continue;
      const float z = key.depth[static_cast<size_t>(y * 320 + x)];
      if (!(z > 0.4f && z < 100.0f)) continue;
      bool smooth = true;
      for (int dy = -2; dy <= 2; ++dy)
        for (int dx = -2; dx <= 2; ++dx) {
          const float zz = key.depth[static_cast<size_t>((y + dy) * 320 + x + dx)];
          smooth = smooth && std::fabs(zz - z) < 0.02f * z;
        }
      if (!smooth) continue;
      ++total;
      const int want = nearest_label(c, 1.0 / z);
      const int got = argmin_label(C, 320 * 240, 32, static_cast<size_t>(y * 320 + x));
      ok += got == want;
      near += std::abs(got - want) <= 1;
    }
  const double frac = static_cast<double>(ok) / static_cast<double>(total);
  std::printf(
      "SyntheticSource scene 0 (10 frames, max baseline %.3f m): minimum at the true "
      "label for %.2f%%, within one label for %.2f%% of %lld textured smooth pixels\n",
      baseline, 100 * frac, 100.0 * static_cast<double>(near) / static_cast<double>(total),
      static_cast<long long>(total));
  EXPECT_GT(total, 5000);
  EXPECT_GE(frac, 0.6);
  EXPECT_GE(static_cast<double>(near) / static_cast<double>(total), 0.85);
}

// ---- fixed-point fast path -------------------------------------------------------------------

struct QuantSetup {
  std::vector<float> scale;
  std::vector<int32_t> zp;
  QuantParams params() const {
    QuantParams q;
    q.scale = scale.data();
    q.zero_point = zp.data();
    q.count = static_cast<int32_t>(scale.size());
    q.axis = 3;
    return q;
  }
};

QuantSetup input_quant(std::mt19937* rng, int labels, int cost_channel, float cost_range) {
  QuantSetup q;
  std::uniform_real_distribution<float> u(0.5f, 1.5f);
  std::uniform_int_distribution<int> z(-128, -110);
  const int ch = cost_channel + labels;
  for (int c = 0; c < ch; ++c) {
    if (c < 3) {
      q.scale.push_back(1.0f / 255.0f);
      q.zp.push_back(0);
    } else if (c < cost_channel) {  // D_nb1 of the refine input: not written here
      q.scale.push_back(0.01f);
      q.zp.push_back(-128);
    } else {
      q.scale.push_back(cost_range * u(*rng) / 255.0f);
      q.zp.push_back(z(*rng));
    }
  }
  return q;
}

// Below this Σ_i conf_i the float32 reference's weighted mean is dominated by the rounding of
// its own confidences (about 1e-7 each): such pixels are reported, not bounded.
constexpr double kWellConditioned = 1e-4;

struct FastCase {
  CostVolumeConfig c;
  int cost_channel = 3;
  float cost_range = 0.3f;
};

// Runs both paths on (key, frames); returns the number of cost entries whose codes differ by
// more than 1 LSB (and prints the statistics).
void compare_fast(const FastCase& fc, const Rendered& key, const std::vector<Rendered>& frames,
                  const float* base, std::mt19937* rng, int64_t* over1, int64_t* diff1,
                  int64_t* entries) {
  const CostVolumeConfig& c = fc.c;
  const int w = c.cv_width(), h = c.cv_height(), n = c.labels;
  const size_t plane = static_cast<size_t>(w * h);
  std::vector<CostVolumeFrame> fr(frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    fr[i].rgb = frames[i].rgb.data();
    cost_volume_frame_pose(key.w2c, frames[i].w2c, &fr[i].R, &fr[i].t);
  }
  const QuantSetup qs = input_quant(rng, n, fc.cost_channel, fc.cost_range);
  CostVolumeQuant q;
  ASSERT_EQ(cost_volume_prepare_s8(c, qs.params(), fc.cost_channel + n, fc.cost_channel, true, &q),
            Status::kOk);
  const int channels = fc.cost_channel + n;
  std::vector<int8_t> tensor(plane * static_cast<size_t>(channels), 77);
  TensorView out;
  out.data = tensor.data();
  out.dtype = DType::kS8;
  out.h = h, out.w = w, out.c = channels, out.pixel_stride = channels;
  out.quant = qs.params();
  const size_t bytes = cost_volume_scratch_bytes(c);
  Scratch s(bytes);
  const int64_t allocs = test::allocation_count();
  ASSERT_EQ(cost_volume_s8(c, q, geometry::kCanonicalIntrinsics, key.rgb.data(), fr.data(),
                           static_cast<int32_t>(fr.size()), base, out, s.data(), bytes),
            Status::kOk);
  if (test::alloc_counter_active()) EXPECT_EQ(test::allocation_count(), allocs) << "heap use";
  // Float reference, quantized with the same parameters.
  std::vector<float> C(static_cast<size_t>(n) * plane);
  Scratch sf(cost_volume_f32_scratch_bytes(c));
  ASSERT_EQ(cost_volume_f32(c, geometry::kCanonicalIntrinsics, key.rgb.data(), fr.data(),
                            static_cast<int32_t>(fr.size()), base, C.data(), nullptr, sf.data(),
                            cost_volume_f32_scratch_bytes(c)),
            Status::kOk);
  std::vector<uint8_t> key_cv(plane * 3);
  if (c.resolution == CostVolumeResolution::kHalf) {
    ASSERT_EQ(downsample2_rgb_u8(key.rgb.data(), 320, 240, key_cv.data()), Status::kOk);
  } else {
    key_cv = key.rgb;
  }
  // Σ_i conf_i of the float reference (conditioning of the weighted mean).
  std::vector<float> den(plane, 0.0f), key_chw(3 * plane), fr_chw(3 * plane),
      rho(static_cast<size_t>(n) * plane), conf(plane);
  {
    std::vector<uint8_t> img(plane * 3);
    Scratch sfr(cost_volume_frame_f32_scratch_bytes(c));
    for (size_t i = 0; i <= frames.size(); ++i) {
      const std::vector<uint8_t>& src = i == 0 ? key.rgb : frames[i - 1].rgb;
      if (c.resolution == CostVolumeResolution::kHalf) {
        ASSERT_EQ(downsample2_rgb_u8(src.data(), 320, 240, img.data()), Status::kOk);
      } else {
        img = src;
      }
      ASSERT_EQ(
          geometry::decimate_rgb_u8(img.data(), w, h, 0, i == 0 ? key_chw.data() : fr_chw.data()),
          Status::kOk);
      if (i == 0) continue;
      ASSERT_EQ(
          cost_volume_frame_f32(c, geometry::kCanonicalIntrinsics, key_chw.data(), fr_chw.data(),
                                fr[i - 1].R, fr[i - 1].t, base, rho.data(), conf.data(), sfr.data(),
                                cost_volume_frame_f32_scratch_bytes(c)),
          Status::kOk);
      for (size_t p = 0; p < plane; ++p) den[p] += conf[p];
    }
  }
  int max_d = 0, max_d_ill = 0;
  int64_t ill = 0;
  for (size_t p = 0; p < plane; ++p) {
    const int8_t* px = tensor.data() + p * static_cast<size_t>(channels);
    for (int ch = 0; ch < 3; ++ch)
      ASSERT_EQ(px[ch], quantize_ref(geometry::u8_to_unit(key_cv[3 * p + static_cast<size_t>(ch)]),
                                     1.0f / 255, 0));
    for (int ch = 3; ch < fc.cost_channel; ++ch) ASSERT_EQ(px[ch], 77) << "untouched channel";
    for (int l = 0; l < n; ++l) {
      const int cc = fc.cost_channel + l;
      const int want =
          quantize_ref(C[static_cast<size_t>(l) * plane + p], qs.scale[static_cast<size_t>(cc)],
                       qs.zp[static_cast<size_t>(cc)]);
      const int d = std::abs(px[cc] - want);
      if (den[p] < kWellConditioned) {  // Σ conf tiny: the float weights are rounding noise
        max_d_ill = std::max(max_d_ill, d);
        ill += d > 1;
        continue;
      }
      max_d = std::max(max_d, d);
      *over1 += d > 1;
      *diff1 += d == 1;
      ++*entries;
    }
  }
  // Bit-for-bit determinism, whatever the scratch held before.
  std::vector<int8_t> again(tensor.size(), -5);
  out.data = again.data();
  Scratch s2(bytes, 0x3C);
  ASSERT_EQ(cost_volume_s8(c, q, geometry::kCanonicalIntrinsics, key.rgb.data(), fr.data(),
                           static_cast<int32_t>(fr.size()), base, out, s2.data(), bytes),
            Status::kOk);
  for (size_t i = 0; i < tensor.size(); ++i) {
    const size_t ch = i % static_cast<size_t>(channels);
    if (ch >= 3 && ch < static_cast<size_t>(fc.cost_channel)) continue;
    ASSERT_EQ(tensor[i], again[i]) << "not deterministic at " << i;
  }
  std::printf(
      "fast vs float: labels %2d %s %s, %2zu frames, cost channel %d: max |dq| %d LSB, "
      "%.4f%% at 1 LSB, %lld entries > 1 LSB; sum conf < %.0e: %lld entries > 1 LSB (max "
      "%d); scratch %zu bytes\n",
      n, c.resolution == CostVolumeResolution::kHalf ? "half" : "full",
      c.band == CostVolumeBand::kNarrow ? "NB" : "FB", frames.size(), fc.cost_channel, max_d,
      100.0 * static_cast<double>(*diff1) / static_cast<double>(*entries),
      static_cast<long long>(*over1), kWellConditioned, static_cast<long long>(ill), max_d_ill,
      bytes);
}

class CostVolumeFast : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    synthetic::SyntheticConfig cfg;
    cfg.seed = 9;
    cfg.frames = 31;
    synthetic::SyntheticSource src;
    ASSERT_EQ(src.open(cfg), Status::kOk);
    frames_ = new std::vector<Rendered>(11);
    for (int i = 0; i < 11; ++i) {
      Rendered& r = (*frames_)[static_cast<size_t>(i)];
      r.rgb.resize(320 * 240 * 3);
      r.depth.resize(320 * 240);
      synthetic::Frame f;
      f.rgb = r.rgb.data();
      f.depth = r.depth.data();
      ASSERT_EQ(src.render(0, 3 * i, &f), Status::kOk);
      r.w2c = to_se3(f.T_w2c());
    }
  }
  static void TearDownTestSuite() { delete frames_; }
  static std::vector<Rendered>* frames_;
};
std::vector<Rendered>* CostVolumeFast::frames_ = nullptr;

TEST_F(CostVolumeFast, MatchesFloatWithinOneLsbAllConfigurations) {
  std::mt19937 rng(42);
  const Rendered& key = (*frames_)[0];
  int64_t over1 = 0, diff1 = 0, entries = 0;
  for (const int labels : {32, 16, 8})
    for (const auto res : {CostVolumeResolution::kFull, CostVolumeResolution::kHalf})
      for (const int nf : {1, 3, 10}) {
        if (res == CostVolumeResolution::kFull && labels != 8 && nf == 3) continue;  // time
        FastCase fc;
        fc.c.labels = labels;
        fc.c.resolution = res;
        fc.c.frames = 10;
        const std::vector<Rendered> fr(frames_->begin() + 1, frames_->begin() + 1 + nf);
        compare_fast(fc, key, fr, nullptr, &rng, &over1, &diff1, &entries);
      }
  std::printf(
      "fixed band, all configurations: %lld of %lld cost entries > 1 LSB, %.4f%% at 1 LSB\n",
      static_cast<long long>(over1), static_cast<long long>(entries),
      100.0 * static_cast<double>(diff1) / static_cast<double>(entries));
  EXPECT_EQ(over1, 0);
}

TEST_F(CostVolumeFast, NarrowBandAndRefineLayout) {
  std::mt19937 rng(43);
  const Rendered& key = (*frames_)[0];
  int64_t over1 = 0, diff1 = 0, entries = 0;
  for (const auto res : {CostVolumeResolution::kFull, CostVolumeResolution::kHalf}) {
    FastCase fc;
    fc.c.labels = 16;
    fc.c.band = CostVolumeBand::kNarrow;
    fc.c.resolution = res;
    fc.c.frames = 5;
    fc.cost_channel = 4;   // refine_input: RGB, D_nb1, C
    fc.cost_range = 0.1f;  // finer steps: 0.1/255 per LSB
    const int w = fc.c.cv_width(), h = fc.c.cv_height(),
              step = res == CostVolumeResolution::kHalf ? 2 : 1;
    // D_prev: the true inverse depth with a 5% bias and a few invalid pixels.
    std::vector<float> base(static_cast<size_t>(w * h));
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const float z = key.depth[static_cast<size_t>(y * step * 320 + x * step)];
        base[static_cast<size_t>(y * w + x)] = z > 0 ? 1.05f / z : 0.0f;
      }
    base[17] = std::numeric_limits<float>::quiet_NaN();
    const std::vector<Rendered> fr(frames_->begin() + 1, frames_->begin() + 6);
    compare_fast(fc, key, fr, base.data(), &rng, &over1, &diff1, &entries);
  }
  EXPECT_EQ(over1, 0);
}

TEST_F(CostVolumeFast, ScratchAndArgumentChecks) {
  CostVolumeConfig c;
  c.labels = 8;
  c.frames = 2;
  const Rendered& key = (*frames_)[0];
  std::vector<CostVolumeFrame> fr(1);
  fr[0].rgb = (*frames_)[1].rgb.data();
  cost_volume_frame_pose(key.w2c, (*frames_)[1].w2c, &fr[0].R, &fr[0].t);
  std::vector<float> scale(11, 0.001f);
  std::vector<int32_t> zp(11, -128);
  QuantParams qp{scale.data(), zp.data(), 11, 3};
  CostVolumeQuant q;
  ASSERT_EQ(cost_volume_prepare_s8(c, qp, 11, 3, true, &q), Status::kOk);
  EXPECT_EQ(cost_volume_prepare_s8(c, qp, 11, 2, true, &q), Status::kInvalidArgument);
  EXPECT_EQ(cost_volume_prepare_s8(c, qp, 10, 3, true, &q), Status::kInvalidArgument);
  std::vector<int8_t> tensor(320 * 240 * 11);
  TensorView out;
  out.data = tensor.data();
  out.dtype = DType::kS8;
  out.h = 240, out.w = 320, out.c = 11, out.pixel_stride = 11;
  const size_t bytes = cost_volume_scratch_bytes(c);
  Scratch s(bytes + 64);
  const auto run = [&](void* p, size_t b, int32_t n) {
    return cost_volume_s8(c, q, geometry::kCanonicalIntrinsics, key.rgb.data(), fr.data(), n,
                          nullptr, out, p, b);
  };
  EXPECT_EQ(run(s.data(), bytes, 1), Status::kOk);
  EXPECT_EQ(run(s.data(), bytes - 1, 1), Status::kInvalidArgument);
  EXPECT_EQ(run(static_cast<uint8_t*>(s.data()) + 8, bytes, 1), Status::kMisaligned);
  EXPECT_EQ(run(s.data(), bytes, 0), Status::kInvalidArgument);
  EXPECT_EQ(run(s.data(), bytes, 3), Status::kInvalidArgument);  // > config.frames
  out.h = 120;
  EXPECT_EQ(run(s.data(), bytes, 1), Status::kInvalidArgument);
  // Scratch does not grow with the number of rows (streaming), only with W, N, frames.
  CostVolumeConfig tall = c;
  tall.height = 480;
  EXPECT_EQ(cost_volume_scratch_bytes(tall), bytes);
}

// Split over 2, 3 and 4 threads (bands of rows, each worker with its own scratch rows): the same
// bytes as one thread, in every band, resolution and label count; the scratch is exact per count.
TEST_F(CostVolumeFast, AnyThreadCountGivesTheSameBytes) {
  const Rendered& key = (*frames_)[0];
  std::vector<CostVolumeFrame> fr(3);
  for (size_t i = 0; i < fr.size(); ++i) {
    fr[i].rgb = (*frames_)[i + 1].rgb.data();
    cost_volume_frame_pose(key.w2c, (*frames_)[i + 1].w2c, &fr[i].R, &fr[i].t);
  }
  for (const int labels : {8, 32}) {
    for (const bool half : {false, true}) {
      for (const bool narrow : {false, true}) {
        CostVolumeConfig c;
        c.labels = labels;
        c.frames = 3;
        c.resolution = half ? CostVolumeResolution::kHalf : CostVolumeResolution::kFull;
        c.band = narrow ? CostVolumeBand::kNarrow : CostVolumeBand::kFixed;
        SCOPED_TRACE(testing::Message() << labels << " labels, " << (half ? "half" : "full")
                                        << (narrow ? ", narrow" : ", fixed"));
        const int w = c.cv_width(), h = c.cv_height();
        std::vector<float> base(static_cast<size_t>(w * h));
        for (size_t p = 0; p < base.size(); ++p)
          base[p] = 0.3f + 0.001f * static_cast<float>(p % 997);
        const int channels = 3 + labels;
        std::vector<float> scale(static_cast<size_t>(channels), 0.002f);
        std::vector<int32_t> zp(static_cast<size_t>(channels), -128);
        QuantParams qp{scale.data(), zp.data(), channels, 3};
        CostVolumeQuant q;
        ASSERT_EQ(cost_volume_prepare_s8(c, qp, channels, 3, true, &q), Status::kOk);
        cost_volume_select_kernel(default_kernels(), EngineOptions{}, &q);
        std::vector<int8_t> one;
        for (int32_t t = 1; t <= 4; ++t) {
          WorkerPool pool;
          ASSERT_EQ(pool.start(t), Status::kOk);
          std::vector<int8_t> tensor(static_cast<size_t>(w * h * channels), 11);
          TensorView out;
          out.data = tensor.data();
          out.dtype = DType::kS8;
          out.h = h, out.w = w, out.c = channels, out.pixel_stride = channels;
          const size_t bytes = cost_volume_scratch_bytes(c, t);
          ASSERT_GE(bytes, cost_volume_scratch_bytes(c, 1));
          Scratch sc(bytes, static_cast<uint8_t>(0x30 + t));
          const auto run = [&](size_t b) {
            return cost_volume_s8(c, q, geometry::kCanonicalIntrinsics, key.rgb.data(), fr.data(),
                                  3, narrow ? base.data() : nullptr, out, sc.data(), b, &pool);
          };
          EXPECT_EQ(run(bytes - 1), Status::kInvalidArgument);
          ASSERT_EQ(run(bytes), Status::kOk);
          if (t == 1) {
            one = tensor;
          } else {
            EXPECT_EQ(tensor, one) << t << " threads";
          }
        }
      }
    }
  }
}

TEST(CostVolumeFastUnit, FlatCostsGiveZeroConfidenceAndZeroCost) {
  // A uniform grey scene: every label costs the same, conf = 0 everywhere, C = 0 -> zp.
  CostVolumeConfig c;
  c.labels = 8, c.width = 32, c.height = 24, c.frames = 1;
  std::vector<uint8_t> grey(32 * 24 * 3, 100);
  CostVolumeFrame f;
  f.rgb = grey.data();
  f.t = Eigen::Vector3f(0.05f, 0, 0);
  std::vector<float> scale(11, 0.001f);
  std::vector<int32_t> zp(11, -100);
  QuantParams qp{scale.data(), zp.data(), 11, 3};
  CostVolumeQuant q;
  ASSERT_EQ(cost_volume_prepare_s8(c, qp, 11, 3, true, &q), Status::kOk);
  std::vector<int8_t> tensor(32 * 24 * 11);
  TensorView out;
  out.data = tensor.data();
  out.dtype = DType::kS8;
  out.h = 24, out.w = 32, out.c = 11, out.pixel_stride = 11;
  Scratch s(cost_volume_scratch_bytes(c));
  ASSERT_EQ(cost_volume_s8(c, q, geometry::kCanonicalIntrinsics, grey.data(), &f, 1, nullptr, out,
                           s.data(), cost_volume_scratch_bytes(c)),
            Status::kOk);
  for (size_t p = 0; p < 32 * 24; ++p)
    for (int l = 0; l < 8; ++l) ASSERT_EQ(tensor[p * 11 + 3 + static_cast<size_t>(l)], -100);
  std::vector<float> C(8 * 32 * 24);
  Scratch sf(cost_volume_f32_scratch_bytes(c));
  ASSERT_EQ(cost_volume_f32(c, geometry::kCanonicalIntrinsics, grey.data(), &f, 1, nullptr,
                            C.data(), nullptr, sf.data(), cost_volume_f32_scratch_bytes(c)),
            Status::kOk);
  for (const float v : C) ASSERT_EQ(v, 0.0f);
}

TEST(CostVolumeF32, NoHeapAllocation) {
  if (!test::alloc_counter_active()) GTEST_SKIP() << "allocation counter inactive";
  CostVolumeConfig c;
  c.labels = 8, c.width = 40, c.height = 30, c.frames = 2,
  c.resolution = CostVolumeResolution::kHalf;
  std::mt19937 rng(1);
  const std::vector<uint8_t> key = random_image(&rng, 40, 30), img = random_image(&rng, 40, 30);
  CostVolumeFrame f[2];
  f[0].rgb = f[1].rgb = img.data();
  f[1].t = Eigen::Vector3f(0.02f, 0.01f, 0);
  std::vector<float> C(8 * 20 * 15), Z(8 * 20 * 15);
  Scratch s(cost_volume_f32_scratch_bytes(c));
  const int64_t before = test::allocation_count();
  ASSERT_EQ(cost_volume_f32(c, geometry::kCanonicalIntrinsics, key.data(), f, 2, nullptr, C.data(),
                            Z.data(), s.data(), cost_volume_f32_scratch_bytes(c)),
            Status::kOk);
  EXPECT_EQ(test::allocation_count(), before);
}

}  // namespace
}  // namespace mapping
}  // namespace deeptam
