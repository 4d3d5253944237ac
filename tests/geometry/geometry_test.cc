// lib/geometry beyond the fixtures: SE(3) conventions, increment composition, decimation vs a
// naive implementation, a synthetic plane with analytic flow / warp / rendering, the tracking
// input layout, argument checks and zero heap allocations per call.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "deeptam/geometry/camera.h"
#include "deeptam/geometry/image_ops.h"
#include "deeptam/geometry/render.h"
#include "deeptam/geometry/resample.h"
#include "deeptam/geometry/rotation.h"
#include "deeptam/geometry/se3.h"
#include "deeptam/geometry/tracking_input.h"
#include "deeptam/thread_pool.h"
#include "tests/support/alloc_counter.h"

namespace deeptam {
namespace geometry {
namespace {

constexpr float kNan = std::numeric_limits<float>::quiet_NaN();

TEST(Se3, ConventionsOfArchitecture24) {
  const Se3 K = Se3::from_angle_axis({0.1, -0.2, 0.05}, {0.3, 0.1, -0.2});
  const Se3 C = Se3::from_angle_axis({-0.05, 0.15, 0.2}, {-0.1, 0.4, 0.25});
  const Se3 KC = relative_pose(K, C);
  // X_C = R_KC·X_K + t_KC for every world point.
  const Eigen::Vector3d Xw(0.7, -1.1, 2.3);
  EXPECT_LT((KC.apply(K.apply(Xw)) - C.apply(Xw)).norm(), 1e-12);
  EXPECT_LT((KC.R - C.R * K.R.transpose()).norm(), 1e-12);
  EXPECT_LT((KC.t - (C.t - KC.R * K.t)).norm(), 1e-12);
  const Se3 C2 = absolute_from_relative(K, KC);
  EXPECT_LT((C2.R - C.R).norm(), 1e-12);
  EXPECT_LT((C2.t - C.t).norm(), 1e-12);
  EXPECT_LT((C.camera_centre() - (-C.R.transpose() * C.t)).norm(), 1e-15);
  EXPECT_LT((C.inverse().apply(C.apply(Xw)) - Xw).norm(), 1e-12);
  // TUM camera-to-world round trip.
  Eigen::Vector3d t;
  Eigen::Vector4d q;
  C.to_tum_camera_to_world(&t, &q);
  EXPECT_LT((t - C.camera_centre()).norm(), 1e-12);
  const Se3 back = Se3::from_tum_camera_to_world(t, q);
  EXPECT_LT((back.R - C.R).norm(), 1e-12);
  EXPECT_LT((back.t - C.t).norm(), 1e-12);
  // Angle-axis round trip (double) and agreement with Eigen.
  const Eigen::Vector3d aa(0.3, -0.4, 0.5);
  const Eigen::Matrix3d R = angle_axis_to_rotation_matrix(aa);
  EXPECT_LT((R - Eigen::AngleAxisd(aa.norm(), aa.normalized()).toRotationMatrix()).norm(), 1e-14);
  EXPECT_LT((rotation_matrix_to_angle_axis(R) - aa).norm(), 1e-12);
}

TEST(ComposeIncrement, LeftMultiplicationInGuessFrame) {
  RelativePose prev, inc;
  prev.r = {0.02f, -0.01f, 0.03f};
  prev.t = {0.1f, -0.05f, 0.02f};
  inc.r = {-0.004f, 0.006f, 0.002f};
  inc.t = {0.003f, 0.001f, -0.002f};
  const RelativePose next = compose_increment(prev, inc);
  const Se3 expect = from_relative_pose(inc) * from_relative_pose(prev);  // δT ∘ T_prev
  EXPECT_LT((next.r.cast<double>() - expect.angle_axis()).norm(), 1e-6);
  EXPECT_LT((next.t.cast<double>() - expect.t).norm(), 1e-6);
  // A zero increment is the identity up to the angle-axis round trip.
  const RelativePose same = compose_increment(prev, RelativePose{});
  EXPECT_LT((same.r - prev.r).norm(), 1e-6f);
  EXPECT_EQ(same.t, prev.t);
}

TEST(Camera, NormalizedIntrinsicsAtEveryLevel) {
  const PinholeCamera c3 = PinholeCamera::from_normalized(kCanonicalIntrinsics, 320, 240);
  EXPECT_FLOAT_EQ(c3.fx, 285.171107f);
  EXPECT_FLOAT_EQ(c3.fy, 285.171089f);
  EXPECT_EQ(c3.cx, 160.0f);
  EXPECT_EQ(c3.cy, 120.0f);
  const PinholeCamera c1 = PinholeCamera::from_normalized(kCanonicalIntrinsics, 80, 60);
  EXPECT_FLOAT_EQ(c1.fx * 4, c3.fx);
  // The pixel centre (x+0.5) projects back onto itself.
  const Eigen::Vector3f p = c3.unproject(17, 200, 2.5f);
  const Eigen::Vector2f uv = c3.project(p);
  EXPECT_NEAR(uv[0], 17.5f, 1e-4f);
  EXPECT_NEAR(uv[1], 200.5f, 1e-4f);
}

TEST(Decimation, MatchesNaiveTopLeftSampling) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> U(-0.5f, 0.5f);
  for (const auto& [w, h] : {std::pair<int, int>{320, 240}, {160, 120}, {8, 6}, {7, 5}, {2, 2}}) {
    std::vector<float> in(static_cast<size_t>(3 * w * h));
    for (float& v : in) v = U(rng);
    in[5] = kNan;
    const int ow = w / 2, oh = h / 2;
    std::vector<float> out(static_cast<size_t>(3 * ow * oh));
    ASSERT_EQ(decimate2(in.data(), 3, w, h, out.data()), Status::kOk);
    for (int c = 0; c < 3; ++c)
      for (int y = 0; y < oh; ++y)
        for (int x = 0; x < ow; ++x) {
          // TF resize_nearest (align_corners=false): floor(y·h/oh), = 2y for even sizes.
          const int sy = std::min(
              static_cast<int>(std::floor(static_cast<float>(y) *
                                          (static_cast<float>(h) / static_cast<float>(oh)))),
              h - 1);
          const int sx = std::min(
              static_cast<int>(std::floor(static_cast<float>(x) *
                                          (static_cast<float>(w) / static_cast<float>(ow)))),
              w - 1);
          if (w % 2 == 0) ASSERT_EQ(sx, 2 * x);
          const float want = in[static_cast<size_t>((c * h + sy) * w + sx)];
          const float got = out[static_cast<size_t>((c * oh + y) * ow + x)];
          ASSERT_TRUE(got == want || (std::isnan(got) && std::isnan(want)))
              << w << " " << x << "," << y;
        }
  }
  // 320x240 → 80x60 reads full-res pixel (4x, 4y) (§2.5), and equals two single steps.
  std::vector<float> in(320 * 240), two(80 * 60), mid(160 * 120), twice(80 * 60);
  for (size_t i = 0; i < in.size(); ++i) in[i] = static_cast<float>(i);
  ASSERT_EQ(decimate(in.data(), 1, 320, 240, 2, two.data()), Status::kOk);
  ASSERT_EQ(decimate2(in.data(), 1, 320, 240, mid.data()), Status::kOk);
  ASSERT_EQ(decimate2(mid.data(), 1, 160, 120, twice.data()), Status::kOk);
  EXPECT_EQ(two, twice);
  EXPECT_EQ(two[static_cast<size_t>(7 * 80 + 9)], in[static_cast<size_t>(28 * 320 + 36)]);
  // u8 path: decimate then convert == convert then decimate.
  std::vector<uint8_t> rgb(320 * 240 * 3);
  for (size_t i = 0; i < rgb.size(); ++i) rgb[i] = static_cast<uint8_t>(i * 7);
  std::vector<float> chw(3 * 320 * 240), ref(3 * 80 * 60), got(3 * 80 * 60);
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x)
      for (int c = 0; c < 3; ++c)
        chw[static_cast<size_t>((c * 240 + y) * 320 + x)] =
            u8_to_unit(rgb[static_cast<size_t>((y * 320 + x) * 3 + c)]);
  ASSERT_EQ(decimate(chw.data(), 3, 320, 240, 2, ref.data()), Status::kOk);
  ASSERT_EQ(decimate_rgb_u8(rgb.data(), 320, 240, 2, got.data()), Status::kOk);
  EXPECT_EQ(ref, got);
  EXPECT_EQ(decimate(in.data(), 1, 320, 240, -1, two.data()), Status::kInvalidArgument);
}

// A fronto-parallel plane at z = Z0 seen at 320x240 with the canonical camera.
struct Plane {
  static constexpr int W = 320, H = 240;
  static constexpr float Z0 = 2.0f;
  PinholeCamera cam = PinholeCamera::from_normalized(kCanonicalIntrinsics, W, H);
  std::vector<float> inv_depth = std::vector<float>(W * H, 1.0f / Z0);
  // Analytic target position (double) of source pixel (x, y) for motion (R, t).
  Eigen::Vector2d target(int x, int y, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) const {
    const double fx = cam.fx, fy = cam.fy, cx = cam.cx, cy = cam.cy;
    const Eigen::Vector3d X(Z0 * (x + 0.5 - cx) / fx, Z0 * (y + 0.5 - cy) / fy, Z0);
    const Eigen::Vector3d Y = R * X + t;
    return {fx * Y[0] / Y[2] + cx, fy * Y[1] / Y[2] + cy};
  }
};

double smooth(double u, double v) { return 0.3 * std::sin(0.05 * u) * std::cos(0.04 * v); }

TEST(SyntheticPlane, AnalyticFlowAndWarpedImage) {
  const Plane pl;
  const Eigen::Vector3d r(0.01, -0.015, 0.005), t(0.05, -0.02, 0.03);
  const Eigen::Matrix3d R = angle_axis_to_rotation_matrix(r);
  std::vector<float> flow(2 * Plane::W * Plane::H);
  ASSERT_EQ(depth_to_flow(pl.inv_depth.data(), Plane::W, Plane::H, kCanonicalIntrinsics,
                          R.cast<float>(), t.cast<float>(), true, false, flow.data()),
            Status::kOk);
  const size_t P = Plane::W * Plane::H;
  double max_flow_err = 0;
  for (int y = 0; y < Plane::H; ++y)
    for (int x = 0; x < Plane::W; ++x) {
      const Eigen::Vector2d uv = pl.target(x, y, R, t);
      const size_t q = static_cast<size_t>(y * Plane::W + x);
      max_flow_err = std::max({max_flow_err, std::fabs(flow[q] - (uv[0] - (x + 0.5))),
                               std::fabs(flow[P + q] - (uv[1] - (y + 0.5)))});
    }
  EXPECT_LT(max_flow_err, 1e-3);  // the fixtures README's flow tolerance
  // Current image = smooth(u, v) at pixel centres; warping it with the flow gives the keyframe
  // view smooth(u(x, y), v(x, y)) wherever the sample lies inside the image.
  std::vector<float> cur(P), warped(P);
  for (int y = 0; y < Plane::H; ++y)
    for (int x = 0; x < Plane::W; ++x)
      cur[static_cast<size_t>(y * Plane::W + x)] = static_cast<float>(smooth(x + 0.5, y + 0.5));
  ASSERT_EQ(warp_bilinear(cur.data(), 1, Plane::W, Plane::H, flow.data(), Plane::W, Plane::H,
                          warped.data()),
            Status::kOk);
  double max_err = 0;
  int checked = 0;
  for (int y = 0; y < Plane::H; ++y)
    for (int x = 0; x < Plane::W; ++x) {
      const Eigen::Vector2d uv = pl.target(x, y, R, t);
      if (uv[0] < 1 || uv[1] < 1 || uv[0] > Plane::W - 1 || uv[1] > Plane::H - 1) continue;
      max_err = std::max(
          max_err, std::fabs(warped[static_cast<size_t>(y * Plane::W + x)] - smooth(uv[0], uv[1])));
      ++checked;
    }
  EXPECT_GT(checked, 60000);
  EXPECT_LT(max_err, 2e-4);  // bilinear interpolation error of the smooth pattern
}

TEST(SyntheticPlane, RenderingAnIntegerShiftMovesTheImage) {
  // t_x = 2·Z0/fx shifts the plane by exactly 2 px (up to float rounding of the projection).
  const Plane pl;
  const float tx = 2.0f * Plane::Z0 / pl.cam.fx;
  const size_t P = Plane::W * Plane::H;
  std::vector<float> img(3 * P);
  for (size_t i = 0; i < img.size(); ++i)
    img[i] = static_cast<float>((i * 37) % 255) / 255.0f - 0.5f;
  std::vector<float> img2(3 * P), dep2(P);
  std::vector<uint8_t> scratch(transfer_keyframe_scratch_bytes(Plane::W, Plane::H, 3));
  ASSERT_EQ(transfer_keyframe(img.data(), 3, pl.inv_depth.data(), Plane::W, Plane::H,
                              kCanonicalIntrinsics, Eigen::Matrix3f::Identity(), {tx, 0, 0}, {},
                              img2.data(), dep2.data(), scratch.data(), scratch.size()),
            Status::kOk);
  int holes = 0;
  double max_err = 0, max_dep = 0;
  for (int c = 0; c < 3; ++c)
    for (int y = 0; y < Plane::H; ++y)
      for (int x = 0; x < Plane::W; ++x) {
        const float v = img2[static_cast<size_t>(c) * P + static_cast<size_t>(y * Plane::W + x)];
        if (x < 2) {
          holes += std::isnan(v) ? 1 : 0;  // nothing lands left of the shifted plane...
          continue;
        }
        if (x < 3) continue;  // ...and column 2 mixes with zero-weight border taps
        max_err = std::max(
            max_err,
            static_cast<double>(std::fabs(
                v - img[static_cast<size_t>(c) * P + static_cast<size_t>(y * Plane::W + x - 2)])));
        if (c == 0)
          max_dep = std::max(
              max_dep, static_cast<double>(std::fabs(dep2[static_cast<size_t>(y * Plane::W + x)] -
                                                     1.0f / Plane::Z0)));
      }
  EXPECT_EQ(holes, 3 * 2 * Plane::H);
  EXPECT_LT(max_err, 2e-3);  // fixtures README image2 tolerance
  EXPECT_LT(max_dep, 1e-6);
}

TEST(Warp, BorderFadesToZeroAndOutsideIsZero) {
  const float in[4] = {1, 2, 3, 4};  // 2x2
  // Displacements: (−0.5, 0) at (0,0) → sample (−0.5, 0): half of P(0,0), half of the zero tap.
  const float flow[2 * 4] = {-0.5f, 0.0f, kNan, 5.0f, 0.0f, 0.0f, 0.0f, 0.0f};
  float out[4];
  ASSERT_EQ(warp_bilinear(in, 1, 2, 2, flow, 2, 2, out), Status::kOk);
  EXPECT_FLOAT_EQ(out[0], 0.5f);
  EXPECT_EQ(out[1], 2.0f);  // integer position: exact
  EXPECT_EQ(out[2], 0.0f);  // NaN position
  EXPECT_EQ(out[3], 0.0f);  // x = 6 > W
}

TEST(TrackingInput, ChannelLayoutOfArchitecture51) {
  const int W = 320, H = 240;
  const size_t P = W * H;
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> U8(0, 255);
  std::vector<uint8_t> key(P * 3), cur(P * 3);
  for (auto& v : key) v = static_cast<uint8_t>(U8(rng));
  for (auto& v : cur) v = static_cast<uint8_t>(U8(rng));
  std::vector<float> inv(P);
  for (size_t i = 0; i < P; ++i) inv[i] = 0.4f + 0.3f * static_cast<float>((i * 13) % 97) / 97.0f;
  inv[1000] = kNan;
  RelativePose guess;
  guess.r = {0.01f, -0.02f, 0.005f};
  guess.t = {0.02f, 0.01f, 0.08f};  // moving back shrinks the view: border holes
  for (int level = 1; level <= 3; ++level) {
    const int steps = tracking_level_steps(level), w = W >> steps, h = H >> steps;
    const size_t p = static_cast<size_t>(w * h);
    std::vector<float> flow_in(p * 14), depth_in(p * 2);
    std::vector<uint8_t> scratch(tracking_input_scratch_bytes(W, H, level));
    ASSERT_EQ(build_tracking_input({key.data(), ImageFormat::kRgbU8Hwc, W, H}, inv.data(),
                                   {cur.data(), ImageFormat::kRgbU8Hwc, W, H}, kCanonicalIntrinsics,
                                   guess, level, flow_in.data(), depth_in.data(), scratch.data(),
                                   scratch.size()),
              Status::kOk);
    // Reference composition from the individual ops.
    std::vector<float> kimg(3 * p), kdep(p), kdep12(p), cimg(3 * p);
    ASSERT_EQ(decimate_rgb_u8(key.data(), W, H, steps, kimg.data()), Status::kOk);
    ASSERT_EQ(decimate_rgb_u8(cur.data(), W, H, steps, cimg.data()), Status::kOk);
    ASSERT_EQ(decimate(inv.data(), 1, W, H, steps, kdep.data()), Status::kOk);
    for (size_t i = 0; i < p; ++i) kdep12[i] = 1.2f * kdep[i];
    const Eigen::Matrix3f R = angle_axis_to_rotation_matrix(guess.r);
    std::vector<float> ni(3 * p), nd(p), fi(3 * p), fd(p), n2i(3 * p), n2d(p);
    std::vector<uint8_t> ts(transfer_keyframe_scratch_bytes(w, h, 3));
    TransferOptions far;
    far.pass_near = false;
    ASSERT_EQ(transfer_keyframe(kimg.data(), 3, kdep.data(), w, h, kCanonicalIntrinsics, R, guess.t,
                                {}, ni.data(), nd.data(), ts.data(), ts.size()),
              Status::kOk);
    ASSERT_EQ(transfer_keyframe(kimg.data(), 3, kdep.data(), w, h, kCanonicalIntrinsics, R, guess.t,
                                far, fi.data(), fd.data(), ts.data(), ts.size()),
              Status::kOk);
    ASSERT_EQ(transfer_keyframe(kimg.data(), 3, kdep12.data(), w, h, kCanonicalIntrinsics, R,
                                guess.t, {}, n2i.data(), n2d.data(), ts.data(), ts.size()),
              Status::kOk);
    const auto z = [](float v) { return std::isfinite(v) ? v : 0.0f; };
    int holes = 0;
    for (size_t q = 0; q < p; ++q) {
      const float* o = &flow_in[q * 14];
      for (size_t c = 0; c < 3; ++c) {
        ASSERT_EQ(o[c], z(ni[c * p + q]));
        ASSERT_EQ(o[3 + c], z(fi[c * p + q]));
        ASSERT_EQ(o[6 + c], z(n2i[c * p + q]));
        ASSERT_EQ(o[11 + c], cimg[c * p + q]);
      }
      ASSERT_EQ(o[9], z(nd[q]));
      ASSERT_EQ(o[10], z(fd[q]));
      ASSERT_EQ(depth_in[q * 2], o[9]);
      ASSERT_EQ(depth_in[q * 2 + 1], o[10]);
      for (int c = 0; c < 14; ++c) ASSERT_TRUE(std::isfinite(o[c]));
      holes += o[9] == 0.0f ? 1 : 0;
    }
    EXPECT_GT(holes, 0) << level;  // the motion opens holes at the border
    // Float CHW input gives the same tensors as u8 input.
    std::vector<float> kchw(3 * P), cchw(3 * P);
    for (size_t i = 0; i < P; ++i)
      for (size_t c = 0; c < 3; ++c) {
        kchw[c * P + i] = u8_to_unit(key[i * 3 + c]);
        cchw[c * P + i] = u8_to_unit(cur[i * 3 + c]);
      }
    std::vector<float> flow_f(p * 14);
    ASSERT_EQ(
        build_tracking_input({kchw.data(), ImageFormat::kRgbF32Chw, W, H}, inv.data(),
                             {cchw.data(), ImageFormat::kRgbF32Chw, W, H}, kCanonicalIntrinsics,
                             guess, level, flow_f.data(), nullptr, scratch.data(), scratch.size()),
        Status::kOk);
    EXPECT_EQ(flow_f, flow_in) << level;
    EXPECT_EQ(build_tracking_input({key.data(), ImageFormat::kRgbU8Hwc, W, H}, inv.data(),
                                   {cur.data(), ImageFormat::kRgbU8Hwc, W, H}, kCanonicalIntrinsics,
                                   guess, level, flow_in.data(), nullptr, scratch.data(),
                                   scratch.size() - 1),
              Status::kInvalidArgument);
  }
  EXPECT_EQ(tracking_input_scratch_bytes(W, H, 0), 0u);
  EXPECT_EQ(tracking_input_scratch_bytes(322, 240, 1), 0u);  // not divisible by 4
}

// The pool splits the three renderings by rows: the same bytes as without it, for 1..4 threads,
// every level, odd level sizes (100x76 -> 25x19 at level 1), invalid depths and a motion that
// leaves holes.
TEST(TrackingInput, SameBytesForAnyThreadCount) {
  const int W = 100, H = 76;
  const size_t P = W * H;
  std::mt19937 rng(23);
  std::uniform_int_distribution<int> U8(0, 255);
  std::uniform_real_distribution<float> inv_depth(0.2f, 2.0f);
  std::vector<uint8_t> key(P * 3), cur(P * 3);
  for (auto& v : key) v = static_cast<uint8_t>(U8(rng));
  for (auto& v : cur) v = static_cast<uint8_t>(U8(rng));
  std::vector<float> inv(P);
  for (float& v : inv) v = inv_depth(rng);
  for (size_t i = 0; i < P; i += 37) inv[i] = i % 2 ? kNan : -1.0f;
  RelativePose guess;
  guess.r = {0.03f, -0.02f, 0.01f};
  guess.t = {0.05f, -0.02f, 0.1f};
  for (int level = 1; level <= 3; ++level) {
    const int steps = tracking_level_steps(level);
    const size_t p = static_cast<size_t>((W >> steps) * (H >> steps));
    std::vector<uint8_t> scratch(tracking_input_scratch_bytes(W, H, level));
    std::vector<float> flow1(p * 14), depth1(p * 2);
    const ImageRef k_im{key.data(), ImageFormat::kRgbU8Hwc, W, H};
    const ImageRef c_im{cur.data(), ImageFormat::kRgbU8Hwc, W, H};
    ASSERT_EQ(build_tracking_input(k_im, inv.data(), c_im, kCanonicalIntrinsics, guess, level,
                                   flow1.data(), depth1.data(), scratch.data(), scratch.size()),
              Status::kOk);
    for (int32_t threads = 1; threads <= 4; ++threads) {
      WorkerPool pool;
      ASSERT_EQ(pool.start(threads), Status::kOk);
      std::vector<float> flow(p * 14, -7.0f), depth(p * 2, -7.0f);
      std::fill(scratch.begin(), scratch.end(), uint8_t{0xAB});
      ASSERT_EQ(
          build_tracking_input(k_im, inv.data(), c_im, kCanonicalIntrinsics, guess, level,
                               flow.data(), depth.data(), scratch.data(), scratch.size(), &pool),
          Status::kOk);
      EXPECT_EQ(0, std::memcmp(flow.data(), flow1.data(), flow.size() * sizeof(float)))
          << "level " << level << ", " << threads << " threads";
      EXPECT_EQ(0, std::memcmp(depth.data(), depth1.data(), depth.size() * sizeof(float)))
          << "level " << level << ", " << threads << " threads";
    }
  }
}

// The two phases over random row partitions (empty bands, single rows, uneven bands), each phase
// split its own way, give transfer_keyframe's bytes: near and far pass, inverse and metric
// depth, invalid depths, points behind the camera and footprints across band borders.
TEST(TransferKeyFrame, AnyRowSplitGivesTheSameBytes) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  for (int it = 0; it < 40; ++it) {
    const int W = 3 + static_cast<int>(unit(rng) * 40), H = 2 + static_cast<int>(unit(rng) * 30);
    const int C = 1 + it % 3;
    const size_t P = static_cast<size_t>(W * H);
    std::vector<float> img(P * C), dep(P);
    for (float& v : img) v = unit(rng);
    for (size_t i = 0; i < P; ++i) {
      dep[i] = i % 29 == 0 ? kNan : 0.2f + 3.0f * unit(rng);
      if (i % 31 == 0) dep[i] = -1.0f;
    }
    TransferArgs a;
    a.image = img.data();
    a.channels = C;
    a.depth = dep.data();
    a.width = W;
    a.height = H;
    a.k = kCanonicalIntrinsics;
    a.R = angle_axis_to_rotation_matrix(
        Eigen::Vector3f(0.2f * unit(rng) - 0.1f, 0.2f * unit(rng) - 0.1f, 0.1f * unit(rng)));
    a.t =
        Eigen::Vector3f(0.6f * unit(rng) - 0.3f, 0.4f * unit(rng) - 0.2f, 0.8f * unit(rng) - 0.4f);
    a.options.pass_near = it % 2 == 0;
    a.options.inverse_depth = it % 4 < 2;
    std::vector<uint8_t> scratch(transfer_keyframe_scratch_bytes(W, H, C));
    std::vector<float> img_ref(P * C), dep_ref(P), img_out(P * C, -3.0f), dep_out(P, -3.0f);
    ASSERT_EQ(transfer_keyframe(img.data(), C, dep.data(), W, H, a.k, a.R, a.t, a.options,
                                img_ref.data(), dep_ref.data(), scratch.data(), scratch.size()),
              Status::kOk);
    std::fill(scratch.begin(), scratch.end(), uint8_t{0xCD});
    a.image2 = img_out.data();
    a.depth2 = dep_out.data();
    a.scratch = scratch.data();
    a.scratch_bytes = scratch.size();
    for (int phase = 0; phase < 2; ++phase) {
      std::vector<int> cuts = {0, H};
      for (int c = static_cast<int>(unit(rng) * 6); c > 0; --c) {
        cuts.push_back(static_cast<int>(unit(rng) * static_cast<float>(H + 1)));
      }
      std::sort(cuts.begin(), cuts.end());
      for (size_t b = 0; b + 1 < cuts.size(); ++b) {
        ASSERT_EQ(phase == 0 ? transfer_keyframe_project(a, cuts[b], cuts[b + 1])
                             : transfer_keyframe_render(a, cuts[b], cuts[b + 1]),
                  Status::kOk);
      }
    }
    ASSERT_EQ(0, std::memcmp(img_out.data(), img_ref.data(), img_ref.size() * sizeof(float)))
        << "image, case " << it;
    ASSERT_EQ(0, std::memcmp(dep_out.data(), dep_ref.data(), dep_ref.size() * sizeof(float)))
        << "depth, case " << it;
    EXPECT_EQ(transfer_keyframe_project(a, 0, H + 1), Status::kInvalidArgument);
    EXPECT_EQ(transfer_keyframe_render(a, 2, 1), Status::kInvalidArgument);
    // The other pass from these projections (TransferArgs::projections), no phase 1 of its own.
    TransferArgs b = a;
    b.options.pass_near = !a.options.pass_near;
    std::vector<uint8_t> scratch_b(scratch.size(), uint8_t{0xEF});
    std::vector<float> img_b(P * C), dep_b(P);
    b.scratch = scratch_b.data();
    b.projections = scratch.data();
    b.image2 = img_out.data();
    b.depth2 = dep_out.data();
    ASSERT_EQ(transfer_keyframe(img.data(), C, dep.data(), W, H, b.k, b.R, b.t, b.options,
                                img_b.data(), dep_b.data(), scratch_b.data(), scratch_b.size()),
              Status::kOk);
    std::fill(scratch_b.begin(), scratch_b.end(), uint8_t{0xEF});
    ASSERT_EQ(transfer_keyframe_render(b, 0, H / 2), Status::kOk);
    ASSERT_EQ(transfer_keyframe_render(b, H / 2, H), Status::kOk);
    ASSERT_EQ(0, std::memcmp(img_out.data(), img_b.data(), img_b.size() * sizeof(float)))
        << "image from shared projections, case " << it;
    ASSERT_EQ(0, std::memcmp(dep_out.data(), dep_b.data(), dep_b.size() * sizeof(float)))
        << "depth from shared projections, case " << it;
    // Both passes, band by band, with one set of splat sums outside the scratches
    // (TransferArgs::sums): b then needs no scratch at all.
    std::vector<float> sums(transfer_keyframe_sums_bytes(W, H, C) / sizeof(float), -7.0f);
    std::vector<float> img_c(P * C, -5.0f), dep_c(P, -5.0f);
    TransferArgs sa = a, sb = b;
    sa.sums = sb.sums = sums.data();
    sa.scratch_bytes = transfer_keyframe_projection_bytes(W, H);  // the projections only
    sb.scratch = nullptr;
    sb.scratch_bytes = 0;
    sb.image2 = img_c.data();
    sb.depth2 = dep_c.data();
    EXPECT_EQ(transfer_keyframe_project(sb, 0, H), Status::kInvalidArgument);  // reads a's
    const int cut = static_cast<int>(unit(rng) * static_cast<float>(H + 1));
    for (const int band : {0, 1}) {
      const int lo = band == 0 ? 0 : cut, hi = band == 0 ? cut : H;
      ASSERT_EQ(transfer_keyframe_render(sa, lo, hi), Status::kOk);
      ASSERT_EQ(transfer_keyframe_render(sb, lo, hi), Status::kOk);
    }
    ASSERT_EQ(0, std::memcmp(img_out.data(), img_ref.data(), img_ref.size() * sizeof(float)))
        << "image with outside sums, case " << it;
    ASSERT_EQ(0, std::memcmp(dep_out.data(), dep_ref.data(), dep_ref.size() * sizeof(float)))
        << "depth with outside sums, case " << it;
    ASSERT_EQ(0, std::memcmp(img_c.data(), img_b.data(), img_b.size() * sizeof(float)))
        << "other pass with shared sums, case " << it;
    ASSERT_EQ(0, std::memcmp(dep_c.data(), dep_b.data(), dep_b.size() * sizeof(float)))
        << "other pass depth with shared sums, case " << it;
    sa.scratch_bytes -= 1;
    EXPECT_EQ(transfer_keyframe_render(sa, 0, H), Status::kInvalidArgument);
  }
}

TEST(TransferKeyFrame, RejectsBadArguments) {
  float img[12] = {}, dep[4] = {}, o[12], d[4];
  const size_t n = transfer_keyframe_scratch_bytes(2, 2, 3);
  ASSERT_LE(n, 256u);
  EXPECT_EQ(transfer_keyframe_scratch_bytes(2, 2, 0), 0u);
  EXPECT_GT(n, transfer_keyframe_scratch_bytes(2, 2, 1));  // the sums grow with the channels
  alignas(4) uint8_t s[256 + 4];
  const Eigen::Matrix3f I = Eigen::Matrix3f::Identity();
  EXPECT_EQ(
      transfer_keyframe(img, 3, dep, 2, 2, kCanonicalIntrinsics, I, {0, 0, 0}, {}, o, d, s, n - 1),
      Status::kInvalidArgument);
  EXPECT_EQ(
      transfer_keyframe(nullptr, 3, dep, 2, 2, kCanonicalIntrinsics, I, {0, 0, 0}, {}, o, d, s, n),
      Status::kInvalidArgument);
  EXPECT_EQ(
      transfer_keyframe(img, 3, dep, 2, 2, kCanonicalIntrinsics, I, {0, 0, 0}, {}, o, d, s + 1, n),
      Status::kInvalidArgument);
  EXPECT_EQ(
      transfer_keyframe(img, 3, dep, 2, 2, kCanonicalIntrinsics, I, {0, 0, 0}, {}, o, d, s, n),
      Status::kOk);
}

TEST(Memory, NoHeapAllocationPerCall) {
  if (!test::alloc_counter_active())
    GTEST_SKIP() << "allocation counter inactive (sanitizer build)";
  const int W = 320, H = 240;
  const size_t P = W * H;
  std::vector<uint8_t> key(P * 3, 100), cur(P * 3, 120), rgb640(640 * 480 * 3, 90), rgb_out(P * 3);
  std::vector<float> inv(P, 0.5f), img(3 * P, 0.1f), img2(3 * P), dep2(P), flow(2 * P),
      warped(3 * P), flow_in(14 * P), depth_in(2 * P), depth640(640 * 480, 1.5f), depth_out(P);
  std::vector<uint8_t> ts(transfer_keyframe_scratch_bytes(W, H, 3));
  std::vector<uint8_t> tis(tracking_input_scratch_bytes(W, H, 3));
  CameraCalibration cal;
  cal.fx = cal.fy = 525;
  cal.cx = 319.5;
  cal.cy = 239.5;
  cal.width = 640;
  cal.height = 480;
  cal.has_distortion = true;
  cal.k1 = 0.05;
  ResamplePlan plan;
  ASSERT_EQ(plan_canonical_resample(cal, kCanonicalIntrinsics, W, H, &plan), Status::kOk);
  std::vector<uint64_t> rs(resample_rgb_scratch_bytes(plan) / 8 + 1),
      ds(resample_depth_scratch_bytes(plan) / 8 + 1);
  RelativePose guess;
  guess.r = {0.01f, 0.0f, 0.0f};
  guess.t = {0.01f, 0.0f, 0.0f};
  const Eigen::Matrix3f R = angle_axis_to_rotation_matrix(guess.r);
  const int64_t before = test::allocation_count();
  for (int level = 1; level <= 3; ++level) {
    ASSERT_EQ(
        build_tracking_input({key.data(), ImageFormat::kRgbU8Hwc, W, H}, inv.data(),
                             {cur.data(), ImageFormat::kRgbU8Hwc, W, H}, kCanonicalIntrinsics,
                             guess, level, flow_in.data(), depth_in.data(), tis.data(), tis.size()),
        Status::kOk);
  }
  ASSERT_EQ(transfer_keyframe(img.data(), 3, inv.data(), W, H, kCanonicalIntrinsics, R, guess.t, {},
                              img2.data(), dep2.data(), ts.data(), ts.size()),
            Status::kOk);
  ASSERT_EQ(
      depth_to_flow(inv.data(), W, H, kCanonicalIntrinsics, R, guess.t, true, false, flow.data()),
      Status::kOk);
  ASSERT_EQ(warp_bilinear(img.data(), 3, W, H, flow.data(), W, H, warped.data()), Status::kOk);
  replace_nonfinite(img2.data(), img2.size(), 0.0f, img2.data());
  ASSERT_EQ(resample_rgb_u8(plan, rgb640.data(), 640 * 3, rgb_out.data(), rs.data(), rs.size() * 8),
            Status::kOk);
  ASSERT_EQ(resample_depth(plan, depth640.data(), depth_out.data(), ds.data(), ds.size() * 8),
            Status::kOk);
  const RelativePose next = compose_increment(guess, guess);
  EXPECT_EQ(test::allocation_count(), before);
  EXPECT_GT(next.t[0], 0.0f);
}

}  // namespace
}  // namespace geometry
}  // namespace deeptam
