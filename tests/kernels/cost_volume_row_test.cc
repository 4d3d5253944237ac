// The cost-volume sampling-row port kernels (ports/x86/cost_volume_row_<isa>.cc,
// ports/arm/cost_volume_row_neon.cc) against the scalar reference of lib/kernels, byte for byte
// (docs/style.md 2.7): every port entry of default_kernels().stage(StageKernel::kCostVolumeRow)
// this CPU runs, the others printed by name as "[ NOT RUN  ]". Two levels: single rows (random
// sizes 1..9, primes, SIMD width ± 1, random poses with warps far outside the image or behind the
// camera, identity poses whose sample positions are exact integers, narrow-band bases with 0 /
// negative / NaN / tiny values, labels 2..64), and whole cost_volume_s8 calls (labels 8/16/32, full
// and half resolution, odd widths and heights, 1..10 frames, fixed and narrow band, pixel_stride >
// channels) compared with the reference row kernel's output, gaps between pixels included. Also
// checks the selection (cost_volume_select_kernel, the planner's rule): the best runnable entry by
// default, the reference when forced. Seeds: DEEPTAM_TEST_SEED replays a failure.
#include "lib/kernels/params/cost_volume_row.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "deeptam/dispatch.h"
#include "deeptam/geometry/camera.h"
#include "deeptam/mapping/cost_volume.h"
#include "lib/kernels/reference_kernels.h"
#include "lib/mapping/cost_volume_row.h"
#include "support/kernel_test_util.h"

namespace deeptam {
namespace {

using mapping::CostVolumeBand;
using mapping::CostVolumeConfig;
using mapping::CostVolumeFrame;
using mapping::CostVolumeQuant;
using mapping::CostVolumeResolution;
using test::Rng;

const KernelList& row_kernels() { return default_kernels().stage(StageKernel::kCostVolumeRow); }

// The port entries this CPU runs; the others are printed once.
std::vector<const KernelEntry*> runnable_entries() { return test::runnable_ports(row_kernels()); }

struct Pose {
  Eigen::Matrix3f R = Eigen::Matrix3f::Identity();
  Eigen::Vector3f t = Eigen::Vector3f::Zero();
};

// Mostly small motions (warps near the pixel), some large ones (far outside, behind the
// camera), and identity poses (integer sample positions: dx = dy = 1).
Pose random_pose(Rng* rng) {
  Pose p;
  const int kind = rng->uniform(0, 9);
  if (kind == 0) return p;
  const double angle = kind <= 6 ? rng->real(0.0, 0.03) : rng->real(0.0, 1.5);
  const double ts = kind <= 6 ? 0.05 : 1.5;
  Eigen::Vector3f axis(static_cast<float>(rng->real(-1, 1)), static_cast<float>(rng->real(-1, 1)),
                       static_cast<float>(rng->real(-1, 1)));
  if (axis.norm() < 1e-3f) axis = Eigen::Vector3f::UnitY();
  p.R = Eigen::AngleAxisf(static_cast<float>(angle), axis.normalized()).toRotationMatrix();
  for (int i = 0; i < 3; ++i) p.t[i] = static_cast<float>(rng->real(-ts, ts));
  return p;
}

std::vector<uint8_t> random_image(Rng* rng, int32_t w, int32_t h) {
  std::vector<uint8_t> img(3 * static_cast<size_t>(w) * static_cast<size_t>(h));
  const int style = rng->uniform(0, 3);
  for (size_t i = 0; i < img.size(); ++i) {
    const int32_t v = style == 0 ? 0 : style == 1 ? 255 : rng->uniform(0, 255);
    img[i] = static_cast<uint8_t>(v);
  }
  return img;
}

int32_t random_width(Rng* rng) {
  static const std::vector<int32_t> kWidths = {1,  2,  3,  4,  5,  6,  7,  8,  9,  11, 13,
                                               15, 16, 17, 31, 32, 33, 47, 64, 65, 97};
  return rng->pick(kWidths);
}

// ---- single rows -------------------------------------------------------------------------

struct RowCase {
  int32_t w = 1, h = 1, labels = 2, y = 0;
  bool narrow = false;
  Pose pose;
  geometry::NormalizedIntrinsics k = geometry::kCanonicalIntrinsics;
  std::vector<float> lambda, base;
  std::vector<uint8_t> key, frame;

  std::string describe() const {
    char b[160];
    std::snprintf(b, sizeof b, "w %d h %d y %d labels %d %s", w, h, y, labels,
                  narrow ? "narrow" : "fixed");
    return b;
  }
};

RowCase random_row_case(Rng* rng) {
  RowCase c;
  const bool realistic = rng->chance(0.5);  // sizes and motions with many valid pixels
  c.w = realistic ? rng->pick(std::vector<int32_t>{31, 32, 33, 47, 64, 65, 97}) : random_width(rng);
  c.h = realistic ? rng->pick(std::vector<int32_t>{9, 13, 24})
                  : rng->pick(std::vector<int32_t>{1, 2, 3, 4, 5, 6, 7, 9, 13, 24});
  c.y = realistic ? rng->uniform(2, c.h - 3) : rng->uniform(0, c.h - 1);
  c.labels = rng->chance(0.6) ? rng->pick(std::vector<int32_t>{8, 16, 32}) : rng->uniform(2, 64);
  c.narrow = rng->chance(0.5);
  c.pose = random_pose(rng);
  if (realistic) {
    c.pose.R = Eigen::AngleAxisf(static_cast<float>(rng->real(0.0, 0.01)),
                                 Eigen::Vector3f(0.3f, 0.9f, 0.1f).normalized())
                   .toRotationMatrix();
    for (int i = 0; i < 3; ++i) c.pose.t[i] = static_cast<float>(rng->real(-0.01, 0.01));
  }
  if (rng->chance(0.2)) {  // another camera
    c.k.fx = static_cast<float>(rng->real(0.3, 2.0));
    c.k.fy = static_cast<float>(rng->real(0.3, 2.0));
    c.k.cx = static_cast<float>(rng->real(0.3, 0.7));
    c.k.cy = static_cast<float>(rng->real(0.3, 0.7));
  }
  CostVolumeConfig cfg;
  cfg.labels = c.labels;
  cfg.band = c.narrow ? CostVolumeBand::kNarrow : CostVolumeBand::kFixed;
  for (int32_t l = 0; l < c.labels; ++l) {
    float lam = mapping::cost_volume_label_scale(cfg, l);
    if (rng->chance(0.03)) lam = rng->pick(std::vector<float>{0.0f, -0.5f, 1e-30f, 1e30f});
    c.lambda.push_back(lam);
  }
  if (c.narrow) {
    for (int32_t x = 0; x < c.w; ++x) {
      float b = static_cast<float>(rng->real(0.05, 3.0));
      if (rng->chance(0.05)) {
        b = rng->pick(std::vector<float>{0.0f, -1.0f, 1e-39f,
                                         std::numeric_limits<float>::quiet_NaN(),
                                         std::numeric_limits<float>::infinity()});
      }
      c.base.push_back(b);
    }
  }
  c.key = random_image(rng, c.w, 1);
  c.frame = random_image(rng, c.w, c.h);
  return c;
}

CostVolumeRowArgs row_args(const RowCase& c) {
  const geometry::PinholeCamera cam = geometry::PinholeCamera::from_normalized(c.k, c.w, c.h);
  CostVolumeRowArgs g;
  mapping::set_row_frame(cam, c.pose.R, c.pose.t, c.w, c.h, c.labels, &g);
  g.y = c.y;
  g.lambda = c.lambda.data();
  g.base_row = c.narrow ? c.base.data() : nullptr;
  g.key_row = c.key.data();
  g.frame = c.frame.data();
  return g;
}

constexpr size_t kCanary = 16;

// Runs `fn` on the case into freshly filled outputs (fill pattern, then canaries after the
// last element); returns a then mask bytes (canaries included).
std::vector<uint8_t> run_row(KernelFn fn, const RowCase& c, uint8_t fill) {
  const size_t na = static_cast<size_t>(c.labels) * static_cast<size_t>(c.w);
  std::vector<uint32_t> a(na + kCanary, 0xA5A5A5A5u * fill);
  std::vector<uint8_t> mask(static_cast<size_t>(c.w) + kCanary, fill);
  // The frame and key in exactly sized heap blocks, so a read past them is an ASan error.
  std::vector<uint8_t> frame(c.frame), key(c.key);
  CostVolumeRowArgs g = row_args(c);
  g.frame = frame.data();
  g.key_row = key.data();
  g.a = a.data();
  g.mask = mask.data();
  KernelCall call;
  call.args = &g;
  EXPECT_EQ(fn(call), Status::kOk);
  for (size_t i = na; i < a.size(); ++i) EXPECT_EQ(a[i], 0xA5A5A5A5u * fill) << "a canary " << i;
  for (size_t i = static_cast<size_t>(c.w); i < mask.size(); ++i) {
    EXPECT_EQ(mask[i], fill) << "mask canary " << i;
  }
  std::vector<uint8_t> out(na * 4 + static_cast<size_t>(c.w));
  std::memcpy(out.data(), a.data(), na * 4);
  std::memcpy(out.data() + na * 4, mask.data(), static_cast<size_t>(c.w));
  return out;
}

TEST(CostVolumeRow, EveryKernelMatchesTheReferenceRow) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  Rng rng(seed);
  const std::vector<const KernelEntry*> entries = runnable_entries();
  const int n = test::iterations(400);
  int64_t rows = 0, valid_px = 0, px = 0;
  for (int i = 0; i < n; ++i) {
    const RowCase c = random_row_case(&rng);
    const std::vector<uint8_t> want = run_row(cost_volume_row_reference, c, 0x11);
    const size_t na = static_cast<size_t>(c.labels) * static_cast<size_t>(c.w);
    for (int32_t x = 0; x < c.w; ++x) valid_px += want[na * 4 + static_cast<size_t>(x)];
    px += c.w;
    for (const KernelEntry* e : entries) {
      const std::vector<uint8_t> got = run_row(e->run, c, 0x22);
      ASSERT_EQ(got.size(), want.size());
      for (size_t b = 0; b < want.size(); ++b) {
        if (got[b] != want[b]) {
          const bool in_mask = b >= na * 4;
          FAIL() << e->name << " differs from the reference, " << c.describe() << ", "
                 << (in_mask ? "mask x " : "a entry (l*w+x) ") << (in_mask ? b - na * 4 : b / 4)
                 << ": " << int{got[b]} << " vs " << int{want[b]};
        }
      }
      ++rows;
    }
  }
  std::printf("%lld kernel rows compared (%zu kernels); %.1f%% of the pixels valid\n",
              static_cast<long long>(rows), entries.size(),
              100.0 * static_cast<double>(valid_px) / static_cast<double>(px > 0 ? px : 1));
}

// A sample position within 2^-16 px below the far edge (x just below w, or y just below h)
// rounds to p = w·2^15 (h·2^15): its tap index is w (h), outside the image, so every tap is 0
// and a = 5·|K_R| + 16·|K_G| + 11·|K_B|. Every kernel, the reference included, must give that and
// read nothing past the frame (an exactly sized heap block: ASan's stage catches a read past it).
TEST(CostVolumeRow, PositionsRoundedOntoTheFarEdgeSampleZero) {
  Rng rng(test::test_seed() ^ 0xed9e);
  const std::vector<const KernelEntry*> entries = runnable_entries();
  const std::vector<float> lambda = {0.5f, 1.0f};
  int checked = 0;
  for (const int32_t w : {5, 9, 17, 40, 160, 255}) {
    for (const int32_t h : {3, 8, 120, 240}) {
      for (const bool along_y : {true, false}) {
        const std::vector<uint8_t> key = random_image(&rng, w, 1);
        std::vector<uint8_t> frame = random_image(&rng, w, h);
        for (uint8_t& v : frame) v = static_cast<uint8_t>(v | 1);  // no tap is 0 by chance
        CostVolumeRowArgs g;
        // sx = x, sy = just below h (or sx = just below w, sy = h / 2): D = 1, no q terms.
        const float edge_x = std::nextafter(static_cast<float>(w), 0.0f);
        const float edge_y = std::nextafter(static_cast<float>(h), 0.0f);
        g.eu[0] = along_y ? 0.0f : edge_x;
        g.eu[1] = along_y ? 1.0f : 0.0f;
        g.ev[0] = along_y ? edge_y : static_cast<float>(h / 2);
        g.ed[0] = 1.0f;
        g.width = w;
        g.height = h;
        g.labels = 2;
        g.y = h / 2;
        g.lambda = lambda.data();
        g.key_row = key.data();
        g.frame = frame.data();
        std::vector<KernelFn> fns = {cost_volume_row_reference};
        for (const KernelEntry* e : entries) fns.push_back(e->run);
        for (const KernelFn fn : fns) {
          std::vector<uint32_t> a(2 * static_cast<size_t>(w), 0xA5A5A5A5u);
          std::vector<uint8_t> mask(static_cast<size_t>(w), 7);
          g.a = a.data();
          g.mask = mask.data();
          KernelCall call;
          call.args = &g;
          ASSERT_EQ(fn(call), Status::kOk);
          for (int32_t x = 0; x < w; ++x) {
            const uint8_t* k = key.data() + 3 * static_cast<size_t>(x);
            const auto kq = [&](int c) {
              const int32_t v = (2 * int32_t{k[c]} - 255) * 1024;
              return static_cast<uint32_t>(v < 0 ? -v : v);
            };
            const uint32_t want = 5u * kq(0) + 16u * kq(1) + 11u * kq(2);
            for (int l = 0; l < 2; ++l) {
              ASSERT_EQ(a[static_cast<size_t>(l * w + x)], want)
                  << (fn == cost_volume_row_reference ? "reference" : "port") << ", w " << w
                  << " h " << h << (along_y ? " y" : " x") << " edge, x " << x << " label " << l;
            }
            ASSERT_EQ(mask[static_cast<size_t>(x)], 0) << "x " << x;
          }
          ++checked;
        }
      }
    }
  }
  EXPECT_EQ(checked, 48 * static_cast<int>(1 + entries.size()));  // 48 edge rows per kernel
}

// ---- whole cost volumes ------------------------------------------------------------------

struct Scratch {
  explicit Scratch(size_t bytes, uint8_t fill) : storage(bytes + 64, fill) {}
  void* data() {
    auto p = reinterpret_cast<uintptr_t>(storage.data());
    return reinterpret_cast<void*>((p + 63) / 64 * 64);
  }
  std::vector<uint8_t> storage;
};

struct VolumeCase {
  CostVolumeConfig c;
  int32_t n = 1;
  int32_t cost_channel = 3;
  int32_t pixel_stride = 0;
  std::vector<uint8_t> key;
  std::vector<std::vector<uint8_t>> images;
  std::vector<CostVolumeFrame> frames;
  std::vector<float> base;
  std::vector<float> scale;
  std::vector<int32_t> zp;

  std::string describe() const {
    char b[200];
    std::snprintf(b, sizeof b, "%dx%d %s, %d labels, %s band, %d frames", c.width, c.height,
                  c.resolution == CostVolumeResolution::kHalf ? "half" : "full", c.labels,
                  c.band == CostVolumeBand::kNarrow ? "narrow" : "fixed", n);
    return b;
  }
};

VolumeCase random_volume_case(Rng* rng) {
  VolumeCase v;
  v.c.labels = rng->chance(0.8) ? rng->pick(std::vector<int32_t>{8, 16, 32}) : rng->uniform(2, 64);
  v.c.band = rng->chance(0.5) ? CostVolumeBand::kNarrow : CostVolumeBand::kFixed;
  const bool half = rng->chance(0.5);
  v.c.resolution = half ? CostVolumeResolution::kHalf : CostVolumeResolution::kFull;
  if (half) {  // even input sizes; the cost volume may be odd
    v.c.width = 2 * random_width(rng);
    v.c.height = 2 * rng->pick(std::vector<int32_t>{1, 2, 3, 5, 7, 8, 9, 12});
  } else {
    v.c.width = random_width(rng);
    v.c.height = rng->pick(std::vector<int32_t>{1, 2, 3, 4, 5, 7, 9, 13, 17});
  }
  v.c.frames = 10;
  v.n = rng->uniform(1, 10);
  v.cost_channel = rng->chance(0.5) ? 3 : 4;
  v.pixel_stride = v.cost_channel + v.c.labels + rng->uniform(0, 5);
  v.key = random_image(rng, v.c.width, v.c.height);
  // Frames: the key shifted by a little noise (costs near zero matter for the confidence) or
  // unrelated images.
  for (int32_t i = 0; i < v.n; ++i) {
    std::vector<uint8_t> img = v.key;
    if (rng->chance(0.3)) {
      img = random_image(rng, v.c.width, v.c.height);
    } else {
      for (uint8_t& b : img)
        b = static_cast<uint8_t>(std::min(255, std::max(0, b + rng->uniform(-6, 6))));
    }
    v.images.push_back(std::move(img));
  }
  for (int32_t i = 0; i < v.n; ++i) {
    CostVolumeFrame f;
    f.rgb = v.images[static_cast<size_t>(i)].data();
    const Pose p = random_pose(rng);
    f.R = p.R;
    f.t = p.t;
    v.frames.push_back(f);
  }
  if (v.c.band == CostVolumeBand::kNarrow) {
    const size_t plane = static_cast<size_t>(v.c.cv_width()) * static_cast<size_t>(v.c.cv_height());
    for (size_t p = 0; p < plane; ++p) {
      v.base.push_back(rng->chance(0.03) ? 0.0f : static_cast<float>(rng->real(0.1, 2.5)));
    }
  }
  const int32_t channels = v.cost_channel + v.c.labels;
  for (int32_t ch = 0; ch < channels; ++ch) {
    v.scale.push_back(ch < 3 ? 1.0f / 255 : static_cast<float>(rng->real(0.05, 0.45) / 255));
    v.zp.push_back(ch < 3 ? 0 : rng->uniform(-128, 127));
  }
  return v;
}

// cost_volume_s8 with row kernel `row` (null: the reference) into a tensor pre-filled with
// `fill`; scratch pre-filled with `scratch_fill`. Returns the whole tensor buffer.
std::vector<int8_t> run_volume(const VolumeCase& v, const KernelEntry* row, int8_t fill,
                               uint8_t scratch_fill) {
  const int32_t channels = v.cost_channel + v.c.labels;
  QuantParams qp;
  qp.count = channels;
  qp.axis = 3;
  qp.scale = v.scale.data();
  qp.zero_point = v.zp.data();
  CostVolumeQuant q;
  EXPECT_EQ(mapping::cost_volume_prepare_s8(v.c, qp, channels, v.cost_channel, true, &q),
            Status::kOk);
  q.row_kernel = row;
  const int32_t w = v.c.cv_width(), h = v.c.cv_height();
  std::vector<int8_t> tensor(
      static_cast<size_t>(w) * static_cast<size_t>(h) * static_cast<size_t>(v.pixel_stride), fill);
  TensorView out;
  out.data = tensor.data();
  out.dtype = DType::kS8;
  out.n = 1;
  out.h = h;
  out.w = w;
  out.c = channels;
  out.pixel_stride = v.pixel_stride;
  out.quant = qp;
  const size_t bytes = mapping::cost_volume_scratch_bytes(v.c);
  Scratch s(bytes, scratch_fill);
  EXPECT_EQ(
      mapping::cost_volume_s8(v.c, q, geometry::kCanonicalIntrinsics, v.key.data(), v.frames.data(),
                              v.n, v.base.empty() ? nullptr : v.base.data(), out, s.data(), bytes),
      Status::kOk);
  return tensor;
}

TEST(CostVolumeRow, EveryKernelGivesTheReferenceCostVolume) {
  const uint64_t seed = test::test_seed() ^ 0x5eed;
  DEEPTAM_TRACE_SEED(seed);
  Rng rng(seed);
  const std::vector<const KernelEntry*> entries = runnable_entries();
  const int n = test::iterations(60);
  int64_t volumes = 0;
  for (int i = 0; i < n; ++i) {
    const VolumeCase v = random_volume_case(&rng);
    const std::vector<int8_t> want = run_volume(v, nullptr, 77, 0xA5);
    for (const KernelEntry* e : entries) {
      const std::vector<int8_t> got = run_volume(v, e, 77, 0x3C);
      ASSERT_EQ(got.size(), want.size());
      for (size_t b = 0; b < want.size(); ++b) {
        ASSERT_EQ(got[b], want[b])
            << e->name << ", " << v.describe() << ", byte " << b << " (pixel "
            << b / static_cast<size_t>(v.pixel_stride) << ", channel "
            << b % static_cast<size_t>(v.pixel_stride) << ")";
      }
      ++volumes;
    }
  }
  std::printf("%lld cost volumes compared (%zu kernels)\n", static_cast<long long>(volumes),
              entries.size());
}

// A realistic size (half of 320x240, 32 labels, 3 frames, smooth motion) once per kernel.
TEST(CostVolumeRow, HalfResolution32LabelsMatches) {
  Rng rng(7);
  VolumeCase v;
  v.c.labels = 32;
  v.c.resolution = CostVolumeResolution::kHalf;
  v.c.frames = 3;
  v.n = 3;
  v.pixel_stride = 35;
  for (int band = 0; band < 2; ++band) {
    v.c.band = band == 0 ? CostVolumeBand::kFixed : CostVolumeBand::kNarrow;
    v.key = random_image(&rng, 320, 240);
    v.images.clear();
    v.frames.clear();
    for (int i = 0; i < 3; ++i) v.images.push_back(random_image(&rng, 320, 240));
    for (int i = 0; i < 3; ++i) {
      CostVolumeFrame f;
      f.rgb = v.images[static_cast<size_t>(i)].data();
      f.R = Eigen::AngleAxisf(0.01f * static_cast<float>(i + 1), Eigen::Vector3f::UnitY())
                .toRotationMatrix();
      f.t = Eigen::Vector3f(0.02f * static_cast<float>(i + 1), -0.01f, 0.005f);
      v.frames.push_back(f);
    }
    v.base.assign(160 * 120, 0.7f);
    if (band == 0) v.base.clear();
    v.scale.assign(35, 0.3f / 255);
    v.zp.assign(35, -20);
    const std::vector<int8_t> want = run_volume(v, nullptr, 9, 0);
    for (const KernelEntry* e : runnable_entries()) {
      EXPECT_EQ(run_volume(v, e, 9, 0xFF), want) << e->name << ", " << v.describe();
    }
  }
}

// ---- selection ---------------------------------------------------------------------------

TEST(CostVolumeRow, SelectionFollowsTheTableAndTheOverride) {
  const IsaSet runnable = default_kernels().runnable;
  const KernelList& k = row_kernels();
  ASSERT_GE(k.count, 1);
  EXPECT_EQ(k.entries[k.count - 1].isa, Isa::kReference) << "the reference row is last";
  EXPECT_STREQ(k.entries[k.count - 1].name, "cost_volume_row_reference");
  const KernelEntry* best = nullptr;
  for (int32_t i = 0; i < k.count && best == nullptr; ++i) {
    if (runnable.contains(k.entries[i].isa)) best = &k.entries[i];
  }
  ASSERT_NE(best, nullptr);
  CostVolumeQuant q;
  mapping::cost_volume_select_kernel(default_kernels(), EngineOptions{}, &q);
  EXPECT_EQ(q.row_kernel, best);
  EXPECT_STREQ(q.row_kernel_name, best->name);
  std::printf("default row kernel: %s\n", q.row_kernel_name);
  EngineOptions ref;
  ref.force_isa = true;
  ref.forced = Isa::kReference;
  mapping::cost_volume_select_kernel(default_kernels(), ref, &q);
  ASSERT_NE(q.row_kernel, nullptr);
  EXPECT_EQ(q.row_kernel->isa, Isa::kReference);
  EXPECT_STREQ(q.row_kernel_name, "cost_volume_row_reference");
  EngineOptions none;
  none.allowed = IsaSet::of(Isa::kReference);
  mapping::cost_volume_select_kernel(default_kernels(), none, &q);
  ASSERT_NE(q.row_kernel, nullptr);
  EXPECT_EQ(q.row_kernel->isa, Isa::kReference);
  for (int32_t i = 0; i < k.count; ++i) {
    if (!runnable.contains(k.entries[i].isa)) continue;
    EngineOptions o;
    o.force_isa = true;
    o.forced = k.entries[i].isa;
    mapping::cost_volume_select_kernel(default_kernels(), o, &q);
    EXPECT_EQ(q.row_kernel, &k.entries[i]) << k.entries[i].name;
  }
  // The kernels this port must provide (a missing registration would silently run scalar).
#if defined(__aarch64__)
  if (runnable.contains(Isa::kNeon))
    EXPECT_STREQ(best != nullptr ? best->name : "", "cost_volume_row_neon");
#elif defined(__x86_64__)
  if (compiled_isa().contains(Isa::kAvx512Vnni) && runnable.contains(Isa::kAvx512Vnni)) {
    EXPECT_STREQ(best != nullptr ? best->name : "", "cost_volume_row_avx512vnni");
  } else if (compiled_isa().contains(Isa::kAvx2) && runnable.contains(Isa::kAvx2)) {
    EXPECT_STREQ(best != nullptr ? best->name : "", "cost_volume_row_avx2");
  }
#endif
}

}  // namespace
}  // namespace deeptam
