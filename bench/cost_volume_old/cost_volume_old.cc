// The fixed-point cost volume as it was before issue #25's new normative row (per-pixel 3-D
// transform, two float divisions, float warped-mask sum; then the scalar box, confidence and
// aggregation with a 64-bit division per label-pixel-frame), single thread, AVX2 row. Kept only
// so that deeptam_mapping_bench times old and new in one run (docs/mapping.md "Cost rows"); not
// part of libdeeptam, never called by it.
#include "bench/cost_volume_old/cost_volume_old.h"

#include <cmath>
#include <cstring>

#include "deeptam/geometry/camera.h"
#include "lib/core/model_lookup.h"
#include "lib/geometry/projection.h"
#include "lib/kernels/requant.h"

namespace deeptam {
namespace bench_old {
namespace {

using internal::arena_align_up;
using mapping::CostVolumeConfig;
using mapping::CostVolumeQuant;
using mapping::CostVolumeResolution;
using mapping::kCostVolumeCostDenominator;
using mapping::kMaxCostVolumeFrames;
using mapping::kMaxCostVolumeLabels;

constexpr int32_t kExpStepBits = 15;
constexpr int32_t kExpEntries =
    static_cast<int32_t>(kCostVolumeCostDenominator >> kExpStepBits) + 2;

size_t plane_of(const CostVolumeConfig& c) {
  return static_cast<size_t>(c.cv_width()) * static_cast<size_t>(c.cv_height());
}

// Bump allocator over caller scratch (layout only; sizes match the *_scratch_bytes queries).
class Carve {
 public:
  explicit Carve(void* base) : p_(static_cast<uint8_t*>(base)) {}
  template <typename T>
  T* take(size_t count) {
    T* r = reinterpret_cast<T*>(p_ + used_);
    used_ += arena_align_up(count * sizeof(T));
    return r;
  }
  size_t used() const { return used_; }

 private:
  uint8_t* p_;
  size_t used_ = 0;
};
// φ(r) = (1 − exp(−10·r²)) / r² (φ(0) = 10) in Q26 at r = i/4590, i.e. one entry per 2^15
// cost units. With g = 1 − exp(−10Δ²) = Δ²·φ(Δ), g keeps full absolute precision near Δ = 0.
void fill_phi_table(int32_t* table) {
  for (int32_t i = 0; i < kExpEntries; ++i) {
    const double r = static_cast<double>(i) / static_cast<double>(kExpEntries - 2);
    const double phi = i == 0 ? 10.0 : -std::expm1(-10.0 * r * r) / (r * r);
    table[i] = static_cast<int32_t>(std::floor(phi * 67108864.0 + 0.5));
  }
}

// g(Δ) = 1 − exp(−10·Δ²) in Q30 for Δ = ds / denominator: Δ²·2^30 = ds² / 4590² exactly
// (denominator = 4590·2^15), rounded; φ linearly interpolated from the table.
inline uint64_t one_minus_exp_q30(const int32_t* table, uint32_t ds) {
  const auto i = static_cast<size_t>(ds >> kExpStepBits);
  const auto frac = static_cast<int64_t>(ds & ((1u << kExpStepBits) - 1));
  const int64_t t0 = table[i], t1 = table[i + 1];
  const auto phi =
      static_cast<uint64_t>(t0 + (((t1 - t0) * frac + (1 << (kExpStepBits - 1))) >> kExpStepBits));
  constexpr uint64_t kSq = uint64_t{4590} * 4590;
  const uint64_t d2 = (uint64_t{ds} * ds + kSq / 2) / kSq;  // Q30, <= 2^30
  return (d2 * phi + (uint64_t{1} << 25)) >> 26;            // Q30
}

// Shared by the workers: the exp table and the downsampled images. Per worker (its band of
struct S8Rows {
  uint32_t* ring;
  uint8_t* mask;
  uint32_t* cost;
  uint64_t* num;
  uint64_t* den;
};

struct S8Layout {
  int32_t* table;
  uint8_t* key_ds;
  uint8_t* frames_ds;
  S8Rows rows[1];
  size_t bytes;
};

S8Layout s8_layout(const CostVolumeConfig& c, void* base) {
  const size_t w = static_cast<size_t>(c.cv_width()), n = static_cast<size_t>(c.labels);
  const size_t f = static_cast<size_t>(c.frames);
  const bool half = c.resolution == CostVolumeResolution::kHalf;
  Carve cv(base);
  S8Layout s{};
  s.table = cv.take<int32_t>(static_cast<size_t>(kExpEntries));
  s.key_ds = half ? cv.take<uint8_t>(plane_of(c) * 3) : nullptr;
  s.frames_ds = half ? cv.take<uint8_t>(f * plane_of(c) * 3) : nullptr;
  S8Rows& r = s.rows[0];
  r.ring = cv.take<uint32_t>(f * 3 * n * w);
  r.mask = cv.take<uint8_t>(f * 3 * w);
  r.cost = cv.take<uint32_t>(n * w);
  r.num = cv.take<uint64_t>(n * w);
  r.den = cv.take<uint64_t>(w);
  s.bytes = cv.used();
  return s;
}

struct S8Call {
  const S8Layout* s;
  const CostVolumeQuant* q;
  const OldRowArgs* fa;
  const uint8_t* key;
  const float* base;
  const TensorView* out;
  int32_t n, w, h, nl, workers;
};

void s8_band(void* ctx, int32_t worker) {
  const S8Call& c = *static_cast<const S8Call*>(ctx);
  const int32_t y_begin = static_cast<int32_t>(int64_t{c.h} * worker / c.workers);
  const int32_t y_end = static_cast<int32_t>(int64_t{c.h} * (worker + 1) / c.workers);
  if (y_begin >= y_end) return;
  const S8Rows& r = c.s->rows[worker];
  const CostVolumeQuant& q = *c.q;
  const int32_t n = c.n, h = c.h, nl = c.nl;
  const size_t W = static_cast<size_t>(c.w);
  const size_t ring_frame = 3 * static_cast<size_t>(nl) * W;
  OldRowArgs fa[kMaxCostVolumeFrames];
  for (int32_t i = 0; i < n; ++i) fa[i] = c.fa[i];
  const auto row_a = [&](int32_t i, int32_t y) {
    return r.ring + static_cast<size_t>(i) * ring_frame +
           static_cast<size_t>(y % 3) * static_cast<size_t>(nl) * W;
  };
  const auto row_m = [&](int32_t i, int32_t y) {
    return r.mask + (static_cast<size_t>(i) * 3 + static_cast<size_t>(y % 3)) * W;
  };
  const auto sample_row = [&](int32_t i, int32_t y) {
    OldRowArgs& g = fa[i];
    g.y = y;
    g.base_row = c.base != nullptr ? c.base + static_cast<size_t>(y) * W : nullptr;
    g.key_row = c.key + 3 * static_cast<size_t>(y) * W;
    g.a = row_a(i, y);
    g.mask = row_m(i, y);
    static_cast<void>(old_row_avx2(g));
  };
  for (int32_t i = 0; i < n; ++i) {
    if (y_begin > 0) sample_row(i, y_begin - 1);
    sample_row(i, y_begin);
  }
  const auto nm1 = static_cast<uint64_t>(nl - 1);
  const int32_t* table = c.s->table;
  for (int32_t y = y_begin; y < y_end; ++y) {
    std::memset(r.num, 0, static_cast<size_t>(nl) * W * sizeof(uint64_t));
    std::memset(r.den, 0, W * sizeof(uint64_t));
    for (int32_t i = 0; i < n; ++i) {
      if (y + 1 < h) sample_row(i, y + 1);
      // 3×3 box sum with zero padding: S = Σ rows Σ columns A (exact, < 2^28).
      const uint32_t* r0 = y > 0 ? row_a(i, y - 1) : nullptr;
      const uint32_t* r1 = row_a(i, y);
      const uint32_t* r2 = y + 1 < h ? row_a(i, y + 1) : nullptr;
      for (int32_t l = 0; l < nl; ++l) {
        const size_t o = static_cast<size_t>(l) * W;
        uint32_t* cost = r.cost + o;
        for (size_t x = 0; x < W; ++x) {
          cost[x] = r1[o + x] + (r0 != nullptr ? r0[o + x] : 0u) + (r2 != nullptr ? r2[o + x] : 0u);
        }
        uint32_t prev = 0;
        for (size_t x = 0; x < W; ++x) {
          const uint32_t cur = cost[x];
          const uint32_t next = x + 1 < W ? cost[x + 1] : 0u;
          cost[x] = prev + cur + next;
          prev = cur;
        }
      }
      // Confidence (Q30) and the aggregation sums (exact in uint64: < 16 · 2^30 · 2^27.2).
      const uint8_t* m = row_m(i, y);
      for (size_t x = 0; x < W; ++x) {
        if (m[x] == 0) continue;  // conf = 0: adds nothing
        uint32_t best = r.cost[x];
        for (int32_t l = 1; l < nl; ++l) {
          const uint32_t v = r.cost[static_cast<size_t>(l) * W + x];
          best = v < best ? v : best;
        }
        // conf = (Σ_l g_l) / (N − 1): the minimum's own term g(0) = 0 is the "− 1".
        uint64_t g = 0;
        for (int32_t l = 0; l < nl; ++l) {
          g += one_minus_exp_q30(table, r.cost[static_cast<size_t>(l) * W + x] - best);
        }
        const uint64_t conf = (g + nm1 / 2) / nm1;  // Q30, < 2^30
        if (conf == 0) continue;
        r.den[x] += conf;
        for (int32_t l = 0; l < nl; ++l) {
          const size_t o = static_cast<size_t>(l) * W + x;
          r.num[o] += conf * r.cost[o];
        }
      }
    }
    // Quantize the row into the network input: S̄ = round(num / den) (< 2^28), then the
    // normative requantization with M = 1/(denominator · s_l).
    for (size_t x = 0; x < W; ++x) {
      int8_t* px = c.out->pixel<int8_t>(0, y, static_cast<int32_t>(x));
      if (q.write_rgb) {
        const uint8_t* kp = c.key + 3 * (static_cast<size_t>(y) * W + x);
        px[0] = q.rgb_lut[0][kp[0]];
        px[1] = q.rgb_lut[1][kp[1]];
        px[2] = q.rgb_lut[2][kp[2]];
      }
      int8_t* pc = px + q.cost_channel;
      const uint64_t d = r.den[x];
      if (d == 0) {
        for (int32_t l = 0; l < nl; ++l) pc[l] = static_cast<int8_t>(q.zero_point[l]);
        continue;
      }
      for (int32_t l = 0; l < nl; ++l) {
        const uint64_t v = (r.num[static_cast<size_t>(l) * W + x] + d / 2) / d;
        pc[l] =
            requant_s8(static_cast<int32_t>(v), q.mult[l], q.shift[l], q.zero_point[l], -128, 127);
      }
    }
  }
}

}  // namespace

size_t old_cost_volume_scratch_bytes(const CostVolumeConfig& config) {
  return s8_layout(config, nullptr).bytes;
}

Status old_cost_volume_s8(const CostVolumeConfig& config, const CostVolumeQuant& q,
                          const geometry::NormalizedIntrinsics& k, const uint8_t* key_rgb,
                          const mapping::CostVolumeFrame* frames, int32_t n, const TensorView& out,
                          void* scratch) {
  const int32_t w = config.cv_width(), h = config.cv_height(), nl = config.labels;
  const S8Layout s = s8_layout(config, scratch);
  const bool half = config.resolution == CostVolumeResolution::kHalf;
  const size_t plane = plane_of(config);
  fill_phi_table(s.table);
  const uint8_t* key = key_rgb;
  if (half) {
    DEEPTAM_RETURN_IF_ERROR(
        mapping::downsample2_rgb_u8(key_rgb, config.width, config.height, s.key_ds));
    key = s.key_ds;
  }
  float lambda[kMaxCostVolumeLabels];
  for (int32_t l = 0; l < nl; ++l) lambda[l] = mapping::cost_volume_label_scale(config, l);
  float fixed_d[kMaxCostVolumeLabels];
  uint8_t fixed_ok[kMaxCostVolumeLabels];
  for (int32_t l = 0; l < nl; ++l) {
    fixed_d[l] = 0.0f;
    fixed_ok[l] = geometry::detail::metric_depth(1.0f * lambda[l], true, &fixed_d[l]);
  }
  const geometry::PinholeCamera cam = geometry::PinholeCamera::from_normalized(k, w, h);
  OldRowArgs fa[kMaxCostVolumeFrames];
  for (int32_t i = 0; i < n; ++i) {
    OldRowArgs& g = fa[i];
    g.frame = frames[i].rgb;
    if (half) {
      uint8_t* dst = s.frames_ds + static_cast<size_t>(i) * plane * 3;
      DEEPTAM_RETURN_IF_ERROR(
          mapping::downsample2_rgb_u8(frames[i].rgb, config.width, config.height, dst));
      g.frame = dst;
    }
    g.fx = cam.fx, g.fy = cam.fy, g.cx = cam.cx, g.cy = cam.cy;
    g.inv_fx = cam.inv_fx, g.inv_fy = cam.inv_fy;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) g.r[3 * r + c] = frames[i].R(r, c);
      g.t[r] = frames[i].t[r];
    }
    g.width = w, g.height = h, g.labels = nl;
    g.lambda = lambda;
    g.depth = fixed_d;
    g.depth_ok = fixed_ok;
  }
  S8Call call{&s, &q, fa, key, nullptr, &out, n, w, h, nl, 1};
  s8_band(&call, 0);
  return Status::kOk;
}

}  // namespace bench_old
}  // namespace deeptam
