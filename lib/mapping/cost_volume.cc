// Cost volumes of the mapper (docs/design.md §7.1, §7.2): the float32 reference built on
// lib/geometry's DepthToFlow and warp, and the fixed-point fast path that writes the int8
// network input. Formats and bounds: docs/mapping.md.
#include "deeptam/mapping/cost_volume.h"

#include <cmath>
#include <cstring>
#include <limits>

#include "deeptam/geometry/image_ops.h"
#include "deeptam/geometry/render.h"
#include "deeptam/geometry/rotation.h"
#include "lib/core/model_lookup.h"
#include "lib/core/planner.h"
#include "lib/geometry/projection.h"
#include "lib/kernels/params/cost_volume_row.h"
#include "lib/kernels/reference_kernels.h"
#include "lib/kernels/requant.h"
#include "lib/mapping/cost_volume_row.h"

namespace deeptam {
namespace mapping {
namespace {

using internal::arena_align_up;

using geometry::NormalizedIntrinsics;
using geometry::PinholeCamera;

constexpr size_t kAlign = 64;
constexpr float kWeightR = 0.15625f, kWeightG = 0.5f, kWeightB = 0.34375f;  // 5/32 16/32 11/32
constexpr float kConfidenceAlpha = 10.0f;
// Fixed point: the g table has one entry per 2^15 cost units, i.e. a step of exactly 1/4590
// in ρ (denominator = 4590 · 2^15).
static_assert(kCostVolumeCostDenominator >> kCostVolumeGStepBits == kCostVolumeGEntries - 2,
              "table step");
static_assert((kCostVolumeCostDenominator & ((1 << kCostVolumeGStepBits) - 1)) == 0, "table step");

size_t plane_of(const CostVolumeConfig& c) {
  return static_cast<size_t>(c.cv_width()) * static_cast<size_t>(c.cv_height());
}
bool aligned(const void* p) { return (reinterpret_cast<uintptr_t>(p) % kAlign) == 0; }

// Bump allocator over caller scratch (layout only; sizes match the *_scratch_bytes queries).
// A null base sizes the layout: every take() then returns null (offsetting a null pointer is
// undefined behaviour, which clang's UBSan reports).
class Carve {
 public:
  explicit Carve(void* base) : p_(static_cast<uint8_t*>(base)) {}
  template <typename T>
  T* take(size_t count) {
    T* r = p_ != nullptr ? reinterpret_cast<T*>(p_ + used_) : nullptr;
    used_ += arena_align_up(count * sizeof(T));
    return r;
  }
  size_t used() const { return used_; }

 private:
  uint8_t* p_;
  size_t used_ = 0;
};

// M0 of §7.1: interior at border radius 2.
inline bool interior(int32_t x, int32_t y, int32_t w, int32_t h) {
  return x >= 2 && x <= w - 3 && y >= 2 && y <= h - 3;
}

Status check_pose_args(const CostVolumeConfig& config, const void* a, const void* b) {
  DEEPTAM_RETURN_IF_ERROR(validate_cost_volume_config(config));
  if (a == nullptr || b == nullptr) return Status::kInvalidArgument;
  return Status::kOk;
}

// ---- fixed-point sampling ---------------------------------------------------------------

// The packed g table of lib/kernels/params/cost_volume_row.h: G_i = round(g(i/4590)·2^20) and
// G_{i+1} − G_i (g increases by at most 2.7/4590 per step: < 2^10).
void fill_g_table(uint32_t* table) {
  const auto g_q = [](int32_t i) {
    const double r = static_cast<double>(i) / static_cast<double>(kCostVolumeGEntries - 2);
    return static_cast<uint32_t>(
        std::floor(-std::expm1(-10.0 * r * r) * double{1 << kCostVolumeGBits} + 0.5));
  };
  for (int32_t i = 0; i < kCostVolumeGEntries; ++i) {
    const uint32_t g0 = g_q(i), g1 = g_q(i + 1);
    table[i] = g0 | ((g1 - g0) << 21);
  }
}

// Shared by the workers: the exp table and the downsampled images. Per worker (its band of
// rows): the sampled rows of every frame, the box-filtered row and the aggregation sums.
struct S8Rows {
  uint32_t* ring;  // frames × 3 × N × w
  uint8_t* mask;   // frames × 3 × w
  uint32_t* cost;  // N × w (box-filtered row of one frame)
  uint32_t* best;  // w
  uint32_t* conf;  // w
  uint64_t* num;   // N × w
  uint64_t* den;   // w
};

struct S8Layout {
  uint32_t* table;
  uint8_t* key_ds;     // half resolution only
  uint8_t* frames_ds;  // half resolution only: frames × plane × 3
  S8Rows rows[kMaxThreads];
  size_t bytes;
};

S8Layout s8_layout(const CostVolumeConfig& c, int32_t threads, void* base) {
  const size_t w = static_cast<size_t>(c.cv_width()), n = static_cast<size_t>(c.labels);
  const size_t f = static_cast<size_t>(c.frames);
  const bool half = c.resolution == CostVolumeResolution::kHalf;
  Carve cv(base);
  S8Layout s{};
  s.table = cv.take<uint32_t>(static_cast<size_t>(kCostVolumeGEntries));
  s.key_ds = half ? cv.take<uint8_t>(plane_of(c) * 3) : nullptr;
  s.frames_ds = half ? cv.take<uint8_t>(f * plane_of(c) * 3) : nullptr;
  for (int32_t t = 0; t < threads; ++t) {
    S8Rows& r = s.rows[t];
    r.ring = cv.take<uint32_t>(f * 3 * n * w);
    r.mask = cv.take<uint8_t>(f * 3 * w);
    r.cost = cv.take<uint32_t>(n * w);
    r.best = cv.take<uint32_t>(w);
    r.conf = cv.take<uint32_t>(w);
    r.num = cv.take<uint64_t>(n * w);
    r.den = cv.take<uint64_t>(w);
  }
  s.bytes = cv.used();
  return s;
}

size_t f32_frame_bytes(const CostVolumeConfig& c) {
  return arena_align_up(12 * plane_of(c) * sizeof(float));
}

struct F32Layout {
  uint8_t* key_ds;
  uint8_t* frame_ds;
  float* key_chw;
  float* frame_chw;
  float* rho;
  float* conf;
  float* den;
  void* frame_scratch;
  size_t bytes;
};

F32Layout f32_layout(const CostVolumeConfig& c, void* base) {
  const size_t plane = plane_of(c), n = static_cast<size_t>(c.labels);
  const bool half = c.resolution == CostVolumeResolution::kHalf;
  Carve cv(base);
  F32Layout s{};
  s.key_ds = half ? cv.take<uint8_t>(plane * 3) : nullptr;
  s.frame_ds = half ? cv.take<uint8_t>(plane * 3) : nullptr;
  s.key_chw = cv.take<float>(3 * plane);
  s.frame_chw = cv.take<float>(3 * plane);
  s.rho = cv.take<float>(n * plane);
  s.conf = cv.take<float>(plane);
  s.den = cv.take<float>(plane);
  s.frame_scratch = cv.take<uint8_t>(f32_frame_bytes(c));
  s.bytes = cv.used();
  return s;
}

int8_t quantize_f32(float x, float scale, int32_t zp) {  // lib/kernels quantize_s8 rounding
  const float v = x / scale;
  float r = std::nearbyint(v);
  const auto lo = static_cast<float>(-128 - zp), hi = static_cast<float>(127 - zp);
  r = r < lo ? lo : (r > hi ? hi : r);
  return static_cast<int8_t>(zp + static_cast<int32_t>(r));
}

}  // namespace

// ---- configuration -----------------------------------------------------------------------

Status validate_cost_volume_config(const CostVolumeConfig& c) {
  if (c.labels < 2 || c.labels > kMaxCostVolumeLabels) return Status::kInvalidArgument;
  if (c.frames < 1 || c.frames > kMaxCostVolumeFrames) return Status::kInvalidArgument;
  if (c.band != CostVolumeBand::kFixed && c.band != CostVolumeBand::kNarrow) {
    return Status::kInvalidArgument;
  }
  if (c.resolution == CostVolumeResolution::kHalf) {
    if (c.width < 2 || c.height < 2 || (c.width % 2) != 0 || (c.height % 2) != 0) {
      return Status::kInvalidArgument;
    }
  } else if (c.resolution != CostVolumeResolution::kFull || c.width < 1 || c.height < 1) {
    return Status::kInvalidArgument;
  }
  if (c.width > 16384 || c.height > 16384) return Status::kInvalidArgument;
  return Status::kOk;
}

float cost_volume_label_scale(const CostVolumeConfig& config, int32_t l) {
  const bool fixed = config.band == CostVolumeBand::kFixed;
  const double start = fixed ? 0.01 : 0.8, stop = fixed ? 2.5 : 1.2;
  const int32_t n = config.labels;
  if (l >= n - 1) return static_cast<float>(stop);
  const double step = (stop - start) / static_cast<double>(n - 1);
  return static_cast<float>(static_cast<double>(l) * step + start);
}

void cost_volume_frame_pose(const geometry::Se3& world_to_key, const geometry::Se3& world_to_frame,
                            Eigen::Matrix3f* R, Eigen::Vector3f* t) {
  const geometry::RelativePose rp =
      geometry::to_relative_pose(geometry::relative_pose(world_to_key, world_to_frame));
  *R = geometry::angle_axis_to_rotation_matrix(rp.r);
  *t = rp.t;
}

Status downsample2_rgb_u8(const uint8_t* rgb, int32_t width, int32_t height, uint8_t* out) {
  if (rgb == nullptr || out == nullptr || width < 2 || height < 2) return Status::kInvalidArgument;
  const int32_t w2 = width / 2, h2 = height / 2;
  const auto W = static_cast<size_t>(width);
  for (int32_t y = 0; y < h2; ++y) {
    const uint8_t* r0 = rgb + 3 * W * static_cast<size_t>(2 * y);
    const uint8_t* r1 = r0 + 3 * W;
    uint8_t* o = out + 3 * static_cast<size_t>(w2) * static_cast<size_t>(y);
    for (int32_t x = 0; x < w2; ++x) {
      for (size_t c = 0; c < 3; ++c) {
        const size_t i = 6 * static_cast<size_t>(x) + c;
        const uint32_t s = uint32_t{r0[i]} + r0[i + 3] + r1[i] + r1[i + 3];
        o[3 * static_cast<size_t>(x) + c] = static_cast<uint8_t>((s + 2) >> 2);
      }
    }
  }
  return Status::kOk;
}

CostVolumeOps cost_volume_ops(const CostVolumeConfig& config, int32_t n) {
  CostVolumeOps ops;
  ops.label_pixels = int64_t{config.labels} * config.cv_width() * config.cv_height() * n;
  // Per label-pixel and frame: projection 12, 4-tap sampling of 3 channels 12, weighted
  // difference 3, separable 3x3 box 4, confidence term 2, aggregation 1 (docs/mapping.md).
  ops.mac_equivalent = ops.label_pixels * 34;
  return ops;
}

// ---- float32 reference -------------------------------------------------------------------

Status cost_volume_labels_f32(const CostVolumeConfig& config, const float* base, float* Z) {
  DEEPTAM_RETURN_IF_ERROR(validate_cost_volume_config(config));
  const bool narrow = config.band == CostVolumeBand::kNarrow;
  if (Z == nullptr || (narrow && base == nullptr)) return Status::kInvalidArgument;
  const size_t plane = plane_of(config);
  for (int32_t l = 0; l < config.labels; ++l) {
    const float lambda = cost_volume_label_scale(config, l);
    float* z = Z + static_cast<size_t>(l) * plane;
    for (size_t p = 0; p < plane; ++p) z[p] = narrow ? base[p] * lambda : lambda;
  }
  return Status::kOk;
}

size_t cost_volume_frame_f32_scratch_bytes(const CostVolumeConfig& config) {
  if (validate_cost_volume_config(config) != Status::kOk) return 0;
  return f32_frame_bytes(config);
}

Status cost_volume_frame_f32(const CostVolumeConfig& config, const NormalizedIntrinsics& k,
                             const float* key_chw, const float* frame_chw, const Eigen::Matrix3f& R,
                             const Eigen::Vector3f& t, const float* base, float* rho, float* conf,
                             void* scratch, size_t scratch_bytes) {
  DEEPTAM_RETURN_IF_ERROR(check_pose_args(config, key_chw, frame_chw));
  const bool narrow = config.band == CostVolumeBand::kNarrow;
  if (rho == nullptr || conf == nullptr || scratch == nullptr || (narrow && base == nullptr)) {
    return Status::kInvalidArgument;
  }
  if (!aligned(scratch)) return Status::kMisaligned;
  if (scratch_bytes < f32_frame_bytes(config)) return Status::kInvalidArgument;
  const int32_t w = config.cv_width(), h = config.cv_height(), n = config.labels;
  const size_t plane = plane_of(config);
  float* stacked = static_cast<float*>(scratch);  // [I_f R, G, B; M0]
  float* warped = stacked + 4 * plane;
  float* flow = warped + 4 * plane;
  float* z = flow + 2 * plane;
  float* a = z + plane;
  std::memcpy(stacked, frame_chw, 3 * plane * sizeof(float));
  for (int32_t y = 0; y < h; ++y) {
    for (int32_t x = 0; x < w; ++x) {
      const size_t p = static_cast<size_t>(y) * static_cast<size_t>(w) + static_cast<size_t>(x);
      const float m0 = interior(x, y, w, h) ? 1.0f : 0.0f;
      stacked[3 * plane + p] = m0;
      conf[p] = m0;  // the mask M while the labels are swept
    }
  }
  const float inv9 = 1.0f / 9.0f;
  for (int32_t l = 0; l < n; ++l) {
    const float lambda = cost_volume_label_scale(config, l);
    for (size_t p = 0; p < plane; ++p) z[p] = narrow ? base[p] * lambda : lambda;
    DEEPTAM_RETURN_IF_ERROR(geometry::depth_to_flow(z, w, h, k, R, t, true, false, flow));
    DEEPTAM_RETURN_IF_ERROR(geometry::warp_bilinear(stacked, 4, w, h, flow, w, h, warped));
    for (size_t p = 0; p < plane; ++p) {
      a[p] = kWeightR * std::fabs(key_chw[p] - warped[p]) +
             kWeightG * std::fabs(key_chw[plane + p] - warped[plane + p]) +
             kWeightB * std::fabs(key_chw[2 * plane + p] - warped[2 * plane + p]);
      if (warped[3 * plane + p] == 0.0f) conf[p] = 0.0f;
    }
    float* r = rho + static_cast<size_t>(l) * plane;
    for (int32_t y = 0; y < h; ++y) {
      for (int32_t x = 0; x < w; ++x) {
        float s = 0.0f;
        for (int32_t dy = -1; dy <= 1; ++dy) {
          const int32_t yy = y + dy;
          if (yy < 0 || yy >= h) continue;
          for (int32_t dx = -1; dx <= 1; ++dx) {
            const int32_t xx = x + dx;
            if (xx < 0 || xx >= w) continue;
            s += a[static_cast<size_t>(yy) * static_cast<size_t>(w) + static_cast<size_t>(xx)];
          }
        }
        r[static_cast<size_t>(y) * static_cast<size_t>(w) + static_cast<size_t>(x)] = s * inv9;
      }
    }
  }
  const auto nm1 = static_cast<float>(n - 1);
  for (size_t p = 0; p < plane; ++p) {
    float best = rho[p];
    for (int32_t l = 1; l < n; ++l) best = std::fmin(best, rho[static_cast<size_t>(l) * plane + p]);
    float sum = 0.0f;
    for (int32_t l = 0; l < n; ++l) {
      const float d = rho[static_cast<size_t>(l) * plane + p] - best;
      sum += std::exp(-kConfidenceAlpha * (d * d));
    }
    conf[p] = conf[p] * (1.0f - (sum - 1.0f) / nm1);
  }
  return Status::kOk;
}

Status cost_volume_clear_f32(const CostVolumeConfig& config, float* num, float* den) {
  DEEPTAM_RETURN_IF_ERROR(validate_cost_volume_config(config));
  if (num == nullptr || den == nullptr) return Status::kInvalidArgument;
  const size_t plane = plane_of(config);
  std::memset(num, 0, static_cast<size_t>(config.labels) * plane * sizeof(float));
  std::memset(den, 0, plane * sizeof(float));
  return Status::kOk;
}

Status cost_volume_accumulate_f32(const CostVolumeConfig& config, const float* rho,
                                  const float* conf, float* num, float* den) {
  DEEPTAM_RETURN_IF_ERROR(validate_cost_volume_config(config));
  if (rho == nullptr || conf == nullptr || num == nullptr || den == nullptr) {
    return Status::kInvalidArgument;
  }
  const size_t plane = plane_of(config);
  for (int32_t l = 0; l < config.labels; ++l) {
    const size_t o = static_cast<size_t>(l) * plane;
    for (size_t p = 0; p < plane; ++p) num[o + p] += conf[p] * rho[o + p];
  }
  for (size_t p = 0; p < plane; ++p) den[p] += conf[p];
  return Status::kOk;
}

Status cost_volume_finish_f32(const CostVolumeConfig& config, const float* num, const float* den,
                              float* C) {
  DEEPTAM_RETURN_IF_ERROR(validate_cost_volume_config(config));
  if (num == nullptr || den == nullptr || C == nullptr) return Status::kInvalidArgument;
  const size_t plane = plane_of(config);
  for (int32_t l = 0; l < config.labels; ++l) {
    const size_t o = static_cast<size_t>(l) * plane;
    for (size_t p = 0; p < plane; ++p) {
      const float v = num[o + p] / den[p];
      C[o + p] = std::isfinite(v) ? v : 0.0f;
    }
  }
  return Status::kOk;
}

size_t cost_volume_f32_scratch_bytes(const CostVolumeConfig& config) {
  if (validate_cost_volume_config(config) != Status::kOk) return 0;
  return f32_layout(config, nullptr).bytes;
}

Status cost_volume_f32(const CostVolumeConfig& config, const NormalizedIntrinsics& k,
                       const uint8_t* key_rgb, const CostVolumeFrame* frames, int32_t n,
                       const float* base, float* C, float* Z, void* scratch, size_t scratch_bytes) {
  DEEPTAM_RETURN_IF_ERROR(check_pose_args(config, key_rgb, frames));
  if (n < 1 || n > config.frames || C == nullptr || scratch == nullptr) {
    return Status::kInvalidArgument;
  }
  if (config.band == CostVolumeBand::kNarrow && base == nullptr) return Status::kInvalidArgument;
  if (!aligned(scratch)) return Status::kMisaligned;
  const F32Layout s = f32_layout(config, scratch);
  if (scratch_bytes < s.bytes) return Status::kInvalidArgument;
  for (int32_t i = 0; i < n; ++i) {
    if (frames[i].rgb == nullptr) return Status::kInvalidArgument;
  }
  const bool half = config.resolution == CostVolumeResolution::kHalf;
  const int32_t w = config.cv_width(), h = config.cv_height();
  const uint8_t* key = key_rgb;
  if (half) {
    DEEPTAM_RETURN_IF_ERROR(downsample2_rgb_u8(key_rgb, config.width, config.height, s.key_ds));
    key = s.key_ds;
  }
  DEEPTAM_RETURN_IF_ERROR(geometry::decimate_rgb_u8(key, w, h, 0, s.key_chw));
  DEEPTAM_RETURN_IF_ERROR(cost_volume_clear_f32(config, C, s.den));
  for (int32_t i = 0; i < n; ++i) {
    const uint8_t* img = frames[i].rgb;
    if (half) {
      DEEPTAM_RETURN_IF_ERROR(downsample2_rgb_u8(img, config.width, config.height, s.frame_ds));
      img = s.frame_ds;
    }
    DEEPTAM_RETURN_IF_ERROR(geometry::decimate_rgb_u8(img, w, h, 0, s.frame_chw));
    DEEPTAM_RETURN_IF_ERROR(cost_volume_frame_f32(config, k, s.key_chw, s.frame_chw, frames[i].R,
                                                  frames[i].t, base, s.rho, s.conf, s.frame_scratch,
                                                  f32_frame_bytes(config)));
    DEEPTAM_RETURN_IF_ERROR(cost_volume_accumulate_f32(config, s.rho, s.conf, C, s.den));
  }
  DEEPTAM_RETURN_IF_ERROR(cost_volume_finish_f32(config, C, s.den, C));
  if (Z != nullptr) DEEPTAM_RETURN_IF_ERROR(cost_volume_labels_f32(config, base, Z));
  return Status::kOk;
}

// ---- fixed-point fast path ---------------------------------------------------------------

Status cost_volume_prepare_s8(const CostVolumeConfig& config, const QuantParams& quant,
                              int32_t channels, int32_t cost_channel, bool write_rgb,
                              CostVolumeQuant* out) {
  DEEPTAM_RETURN_IF_ERROR(validate_cost_volume_config(config));
  if (out == nullptr || quant.scale == nullptr || quant.zero_point == nullptr) {
    return Status::kInvalidArgument;
  }
  if (cost_channel < 0 || cost_channel + config.labels > channels ||
      (write_rgb && cost_channel < 3)) {
    return Status::kInvalidArgument;
  }
  if (quant.count != 1 && !(quant.count == channels && quant.axis == 3)) {
    return Status::kInvalidArgument;
  }
  const auto at = [&](int32_t c, float* s, int32_t* zp) {
    const int32_t i = quant.count == 1 ? 0 : c;
    *s = quant.scale[i];
    *zp = quant.zero_point[i];
    return *s > 0.0f && std::isfinite(*s) && *zp >= -128 && *zp <= 127;
  };
  CostVolumeQuant q;
  q.labels = config.labels;
  q.channels = channels;
  q.cost_channel = cost_channel;
  q.write_rgb = write_rgb;
  if (write_rgb) {
    for (int32_t c = 0; c < 3; ++c) {
      float s;
      int32_t zp;
      if (!at(c, &s, &zp)) return Status::kInvalidArgument;
      for (int32_t v = 0; v < 256; ++v) {
        q.rgb_lut[c][v] = quantize_f32(geometry::u8_to_unit(static_cast<uint8_t>(v)), s, zp);
      }
    }
  }
  for (int32_t l = 0; l < config.labels; ++l) {
    float s;
    int32_t zp;
    if (!at(cost_channel + l, &s, &zp)) return Status::kInvalidArgument;
    // M = 1 / (denominator · s) = mult · 2^(shift − 31), docs/quantization.md's derivation.
    const double m = 1.0 / (static_cast<double>(kCostVolumeCostDenominator) * double{s});
    int e = 0;
    const double f = std::frexp(m, &e);
    auto mult = static_cast<int64_t>(std::llround(f * 2147483648.0));
    if (mult == (int64_t{1} << 31)) {
      mult = int64_t{1} << 30;
      ++e;
    }
    if (e > kRequantMaxShift) return Status::kInvalidArgument;
    if (e < kRequantMinShift) {
      mult = 0;
      e = 0;
    }
    q.mult[l] = static_cast<int32_t>(mult);
    q.shift[l] = e;
    q.zero_point[l] = zp;
  }
  *out = q;
  return Status::kOk;
}

void cost_volume_select_kernel(const KernelTable& kernels, const EngineOptions& options,
                               CostVolumeQuant* q) {
  if (q == nullptr) return;
  const IsaSet usable(kernels.runnable.bits() & options.allowed.bits());
  KernelCall probe;
  const CostVolumeRowArgs args;
  probe.args = &args;
  q->row_kernel =
      internal::choose_entry(kernels.stage(StageKernel::kCostVolumeRow), usable, options, probe);
  q->row_kernel_name = q->row_kernel != nullptr ? q->row_kernel->name : "cost_volume_row_reference";
}

size_t cost_volume_scratch_bytes(const CostVolumeConfig& config, int32_t threads) {
  if (validate_cost_volume_config(config) != Status::kOk) return 0;
  if (threads < 1 || threads > kMaxThreads) return 0;
  return s8_layout(config, threads, nullptr).bytes;
}

namespace {

// What every worker of one cost_volume_s8 call reads (set up once by the calling thread).
struct S8Call {
  const S8Layout* s;
  const CostVolumeQuant* q;
  const CostVolumeRowArgs* fa;  // per frame; each worker samples with its own copy
  const KernelEntry* row;       // the sampling-row kernel
  const uint8_t* key;
  const float* base;  // narrow band, else null
  const TensorView* out;
  int32_t n, w, h, nl, workers;
};

// Rows [h·worker/workers, h·(worker+1)/workers) of the output. A band samples the row above
// and below it again (the 3×3 box needs them); sampling is deterministic, so every row's bytes
// are those of a single-threaded call.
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
  CostVolumeRowArgs fa[kMaxCostVolumeFrames];
  for (int32_t i = 0; i < n; ++i) fa[i] = c.fa[i];
  const auto row_a = [&](int32_t i, int32_t y) {
    return r.ring + static_cast<size_t>(i) * ring_frame +
           static_cast<size_t>(y % 3) * static_cast<size_t>(nl) * W;
  };
  const auto row_m = [&](int32_t i, int32_t y) {
    return r.mask + (static_cast<size_t>(i) * 3 + static_cast<size_t>(y % 3)) * W;
  };
  // Samples row y_s of frame i (y_s < 0: none), then adds row y_a of it to the sums (y_a < 0:
  // none); the kernel samples first, so y_s = y_a + 1 is in the ring when y_a is box-filtered.
  const auto frame_row = [&](int32_t i, int32_t y_s, int32_t y_a) {
    CostVolumeRowArgs& g = fa[i];
    g.a = nullptr;
    g.num = nullptr;
    if (y_s >= 0) {
      g.y = y_s;
      g.base_row = c.base != nullptr ? c.base + static_cast<size_t>(y_s) * W : nullptr;
      g.key_row = c.key + 3 * static_cast<size_t>(y_s) * W;
      g.a = row_a(i, y_s);
      g.mask = row_m(i, y_s);
    }
    if (y_a >= 0) {
      g.rows[0] = y_a > 0 ? row_a(i, y_a - 1) : nullptr;
      g.rows[1] = row_a(i, y_a);
      g.rows[2] = y_a + 1 < h ? row_a(i, y_a + 1) : nullptr;
      g.acc_mask = row_m(i, y_a);
      g.table = c.s->table;
      g.cost = r.cost;
      g.best = r.best;
      g.conf = r.conf;
      g.num = r.num;
      g.den = r.den;
    }
    KernelCall call;
    call.args = &g;
    static_cast<void>(c.row->run(call));  // a row kernel accepts every row
  };
  for (int32_t i = 0; i < n; ++i) {
    if (y_begin > 0) frame_row(i, y_begin - 1, -1);
    frame_row(i, y_begin, -1);
  }
  for (int32_t y = y_begin; y < y_end; ++y) {
    std::memset(r.num, 0, static_cast<size_t>(nl) * W * sizeof(uint64_t));
    std::memset(r.den, 0, W * sizeof(uint64_t));
    for (int32_t i = 0; i < n; ++i) frame_row(i, y + 1 < h ? y + 1 : -1, y);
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

Status cost_volume_s8(const CostVolumeConfig& config, const CostVolumeQuant& q,
                      const NormalizedIntrinsics& k, const uint8_t* key_rgb,
                      const CostVolumeFrame* frames, int32_t n, const float* base,
                      const TensorView& out, void* scratch, size_t scratch_bytes,
                      ThreadPool* pool) {
  DEEPTAM_RETURN_IF_ERROR(check_pose_args(config, key_rgb, frames));
  const int32_t w = config.cv_width(), h = config.cv_height(), nl = config.labels;
  if (n < 1 || n > config.frames || scratch == nullptr || q.labels != nl) {
    return Status::kInvalidArgument;
  }
  if (config.band == CostVolumeBand::kNarrow && base == nullptr) return Status::kInvalidArgument;
  if (out.data == nullptr || out.dtype != DType::kS8 || out.n != 1 || out.h != h || out.w != w ||
      out.c != q.channels || out.pixel_stride < out.c) {
    return Status::kInvalidArgument;
  }
  for (int32_t i = 0; i < n; ++i) {
    if (frames[i].rgb == nullptr) return Status::kInvalidArgument;
  }
  const int32_t threads = pool != nullptr ? pool->num_threads() : 1;
  if (threads < 1 || threads > kMaxThreads) return Status::kInvalidArgument;
  if (!aligned(scratch)) return Status::kMisaligned;
  const S8Layout s = s8_layout(config, threads, scratch);
  if (scratch_bytes < s.bytes) return Status::kInvalidArgument;

  const bool half = config.resolution == CostVolumeResolution::kHalf;
  const size_t plane = plane_of(config);
  fill_g_table(s.table);
  const uint8_t* key = key_rgb;
  if (half) {
    DEEPTAM_RETURN_IF_ERROR(downsample2_rgb_u8(key_rgb, config.width, config.height, s.key_ds));
    key = s.key_ds;
  }
  float lambda[kMaxCostVolumeLabels];
  for (int32_t l = 0; l < nl; ++l) lambda[l] = cost_volume_label_scale(config, l);
  const bool narrow = config.band == CostVolumeBand::kNarrow;
  const PinholeCamera cam = PinholeCamera::from_normalized(k, w, h);
  CostVolumeRowArgs fa[kMaxCostVolumeFrames];
  for (int32_t i = 0; i < n; ++i) {
    CostVolumeRowArgs& g = fa[i];
    g.frame = frames[i].rgb;
    if (half) {
      uint8_t* dst = s.frames_ds + static_cast<size_t>(i) * plane * 3;
      DEEPTAM_RETURN_IF_ERROR(downsample2_rgb_u8(frames[i].rgb, config.width, config.height, dst));
      g.frame = dst;
    }
    set_row_frame(cam, frames[i].R, frames[i].t, w, h, nl, &g);
    g.lambda = lambda;
  }
  S8Call call{&s,
              &q,
              fa,
              q.row_kernel != nullptr
                  ? q.row_kernel
                  : reference_stage_kernels(StageKernel::kCostVolumeRow).entries,
              key,
              narrow ? base : nullptr,
              &out,
              n,
              w,
              h,
              nl,
              threads};
  if (threads > 1) {
    pool->run(s8_band, &call);
  } else {
    s8_band(&call, 0);
  }
  return Status::kOk;
}

}  // namespace mapping
}  // namespace deeptam
