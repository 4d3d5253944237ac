// Canonical resampling (docs/design.md §2.6): PIL-compatible u8 RGB resize (BILINEAR/LANCZOS,
// 8-bit fixed point), scikit-image order-0 depth resize, crop with padding, optional
// radial-tangential undistortion. Only the cropped output pixels are computed: each resized
// pixel depends on the source alone, so the values equal a full resize followed by a crop.
#include "deeptam/geometry/resample.h"

#include <cmath>
#include <cstring>
#include <limits>

namespace deeptam {
namespace geometry {
namespace {

constexpr int kPrecisionBits = 32 - 8 - 2;  // PIL Resample.c PRECISION_BITS
constexpr double kPi = 3.14159265358979323846;
constexpr int32_t kMaxResized = 16384;

double bilinear_filter(double x) {
  if (x < 0.0) x = -x;
  return x < 1.0 ? 1.0 - x : 0.0;
}
double sinc_filter(double x) {
  if (x == 0.0) return 1.0;
  x = x * kPi;
  return std::sin(x) / x;
}
double lanczos_filter(double x) {
  return (-3.0 <= x && x < 3.0) ? sinc_filter(x) * sinc_filter(x / 3.0) : 0.0;
}

int ksize_of(int32_t in_size, int32_t out_size, bool bilinear) {
  double filterscale = static_cast<double>(in_size) / out_size;
  if (filterscale < 1.0) filterscale = 1.0;
  const double support = (bilinear ? 1.0 : 3.0) * filterscale;
  return static_cast<int>(std::ceil(support)) * 2 + 1;
}

// PIL precompute_coeffs + normalize_coeffs_8bpc for output indices [first, first + count).
void coeffs(int32_t in_size, int32_t out_size, bool bilinear, int32_t first, int32_t count,
            int ksize, int32_t* bounds, int32_t* kk, double* tmp) {
  const double scale = static_cast<double>(in_size) / out_size;
  const double filterscale = scale < 1.0 ? 1.0 : scale;
  const double support = (bilinear ? 1.0 : 3.0) * filterscale;
  for (int32_t n = 0; n < count; ++n) {
    const int32_t xx = first + n;
    int32_t* k = kk + static_cast<size_t>(n) * static_cast<size_t>(ksize);
    if (xx < 0 || xx >= out_size) {  // padding column / row: no taps
      bounds[2 * n] = 0;
      bounds[2 * n + 1] = 0;
      for (int i = 0; i < ksize; ++i) k[i] = 0;
      continue;
    }
    const double center = (xx + 0.5) * scale;
    const double ss = 1.0 / filterscale;
    int xmin = static_cast<int>(center - support + 0.5);
    if (xmin < 0) xmin = 0;
    int xmax = static_cast<int>(center + support + 0.5);
    if (xmax > in_size) xmax = in_size;
    xmax -= xmin;
    double ww = 0.0;
    for (int x = 0; x < xmax; ++x) {
      const double arg = (x + xmin - center + 0.5) * ss;
      const double w = bilinear ? bilinear_filter(arg) : lanczos_filter(arg);
      tmp[x] = w;
      ww += w;
    }
    for (int x = 0; x < ksize; ++x) {
      double v = x < xmax ? tmp[x] : 0.0;
      if (x < xmax && ww != 0.0) v /= ww;
      const double f = v * (1 << kPrecisionBits);
      k[x] = v < 0 ? static_cast<int32_t>(-0.5 + f) : static_cast<int32_t>(0.5 + f);
    }
    bounds[2 * n] = xmin;
    bounds[2 * n + 1] = xmax;
  }
}

inline uint8_t clip8(int32_t ss) {
  const int32_t v = ss >> kPrecisionBits;  // arithmetic shift, as PIL
  return static_cast<uint8_t>(v < 0 ? 0 : (v > 255 ? 255 : v));
}

// skimage order-0 source index for output i (n source, m output): round half away from zero.
int32_t nearest_source(int32_t i, int32_t n, int32_t m) {
  const double r = (i + 0.5) * (static_cast<double>(n) / m) - 0.5;
  return static_cast<int32_t>(r > 0.0 ? r + 0.5 : r - 0.5);
}

size_t align8(size_t n) { return (n + 7) & ~static_cast<size_t>(7); }

bool plan_ok(const ResamplePlan& p) {
  return p.out_width > 0 && p.out_height > 0 && p.resized_width > 0 && p.resized_height > 0 &&
         p.source.width > 0 && p.source.height > 0;
}

struct RgbScratch {
  size_t undist, hb, hk, vb, vk, tmp, temp, total;
  int kh, kv;
  int32_t row_first, row_count;  // source rows feeding the vertical pass
};

RgbScratch rgb_layout(const ResamplePlan& p) {
  RgbScratch s{};
  const size_t W = static_cast<size_t>(p.out_width), H = static_cast<size_t>(p.out_height);
  s.kh = ksize_of(p.source.width, p.resized_width, p.bilinear);
  s.kv = ksize_of(p.source.height, p.resized_height, p.bilinear);
  size_t off = 0;
  s.undist = off;
  if (p.source.has_distortion) {
    off += align8(static_cast<size_t>(p.source.width) * static_cast<size_t>(p.source.height) * 3);
  }
  s.hb = off;
  off += align8(W * 2 * sizeof(int32_t));
  s.hk = off;
  off += align8(W * static_cast<size_t>(s.kh) * sizeof(int32_t));
  s.vb = off;
  off += align8(H * 2 * sizeof(int32_t));
  s.vk = off;
  off += align8(H * static_cast<size_t>(s.kv) * sizeof(int32_t));
  s.tmp = off;
  off += align8(static_cast<size_t>(s.kh > s.kv ? s.kh : s.kv) * sizeof(double));
  s.temp = off;
  off += align8(static_cast<size_t>(p.source.height) * W * 3);
  s.total = off;
  return s;
}

// Radial-tangential model (OpenCV): distorted pixel of the undistorted integer-centred (x, y).
void distort(const CameraCalibration& c, double x, double y, double* u, double* v) {
  const double xn = (x - c.cx) / c.fx, yn = (y - c.cy) / c.fy;
  const double r2 = xn * xn + yn * yn;
  const double radial = 1.0 + r2 * (c.k1 + r2 * (c.k2 + r2 * c.k3));
  const double xd = xn * radial + 2.0 * c.p1 * xn * yn + c.p2 * (r2 + 2.0 * xn * xn);
  const double yd = yn * radial + c.p1 * (r2 + 2.0 * yn * yn) + 2.0 * c.p2 * xn * yn;
  *u = c.fx * xd + c.cx;
  *v = c.fy * yd + c.cy;
}

void undistort_rgb(const CameraCalibration& c, const uint8_t* rgb, size_t stride, uint8_t* out) {
  for (int32_t y = 0; y < c.height; ++y) {
    for (int32_t x = 0; x < c.width; ++x) {
      double u, v;
      distort(c, x, y, &u, &v);
      uint8_t* o =
          out +
          (static_cast<size_t>(y) * static_cast<size_t>(c.width) + static_cast<size_t>(x)) * 3;
      const double fu = std::floor(u), fv = std::floor(v);
      const double a = u - fu, b = v - fv;
      double acc[3] = {0, 0, 0};
      for (int n = 0; n < 4; ++n) {
        const double xi = fu + (n & 1), yi = fv + (n >> 1);
        const double w = ((n & 1) ? a : 1.0 - a) * ((n >> 1) ? b : 1.0 - b);
        if (!(xi >= 0 && yi >= 0 && xi < c.width && yi < c.height)) continue;  // border 0
        const uint8_t* px = rgb + static_cast<size_t>(yi) * stride + static_cast<size_t>(xi) * 3;
        for (int ch = 0; ch < 3; ++ch) acc[ch] += w * px[ch];
      }
      for (int ch = 0; ch < 3; ++ch) {
        const double r = std::floor(acc[ch] + 0.5);
        o[ch] = static_cast<uint8_t>(r < 0 ? 0 : (r > 255 ? 255 : r));
      }
    }
  }
}

template <typename In, typename Conv>
Status resample_depth_impl(const ResamplePlan& p, const In* depth, Conv conv, float* out,
                           void* scratch, size_t scratch_bytes) {
  if (!plan_ok(p) || depth == nullptr || out == nullptr ||
      scratch_bytes < resample_depth_scratch_bytes(p) ||
      (p.source.has_distortion &&
       (scratch == nullptr || reinterpret_cast<uintptr_t>(scratch) % 8 != 0))) {
    return Status::kInvalidArgument;
  }
  const CameraCalibration& c = p.source;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const size_t sw = static_cast<size_t>(c.width);
  float* und = static_cast<float*>(scratch);
  if (c.has_distortion) {
    for (int32_t y = 0; y < c.height; ++y) {
      for (int32_t x = 0; x < c.width; ++x) {
        double u, v;
        distort(c, x, y, &u, &v);
        const double ru = std::floor(u + 0.5), rv = std::floor(v + 0.5);
        float d = 0.0f;
        if (ru >= 0 && rv >= 0 && ru < c.width && rv < c.height) {
          d = conv(depth[static_cast<size_t>(rv) * sw + static_cast<size_t>(ru)]);
        }
        und[static_cast<size_t>(y) * sw + static_cast<size_t>(x)] = d;
      }
    }
  }
  for (int32_t y = 0; y < p.out_height; ++y) {
    const int32_t ry = y + p.y0;
    const int32_t sy = nearest_source(ry, c.height, p.resized_height);
    for (int32_t x = 0; x < p.out_width; ++x) {
      const int32_t rx = x + p.x0;
      float d = 0.0f;  // padding
      if (rx >= 0 && rx < p.resized_width && ry >= 0 && ry < p.resized_height) {
        const int32_t sx = nearest_source(rx, c.width, p.resized_width);
        if (sx >= 0 && sx < c.width && sy >= 0 && sy < c.height) {  // mode='constant', cval 0
          const size_t i = static_cast<size_t>(sy) * sw + static_cast<size_t>(sx);
          d = c.has_distortion ? und[i] : conv(depth[i]);
        }
      }
      out[static_cast<size_t>(y) * static_cast<size_t>(p.out_width) + static_cast<size_t>(x)] =
          (d > 0.0f && std::isfinite(d)) ? d : nan;
    }
  }
  return Status::kOk;
}

}  // namespace

Status plan_canonical_resample(const CameraCalibration& source, const NormalizedIntrinsics& k,
                               int32_t out_width, int32_t out_height, ResamplePlan* plan) {
  if (plan == nullptr || !(source.fx > 0) || !(source.fy > 0) || source.width < 1 ||
      source.height < 1 || out_width < 1 || out_height < 1 || !std::isfinite(source.cx) ||
      !std::isfinite(source.cy)) {
    return Status::kInvalidArgument;
  }
  const bool canonical = k.fx == kCanonicalIntrinsics.fx && k.fy == kCanonicalIntrinsics.fy &&
                         k.cx == kCanonicalIntrinsics.cx && k.cy == kCanonicalIntrinsics.cy;
  const double k0 = canonical ? 0.89115971 : static_cast<double>(k.fx);
  const double k1 = canonical ? 1.18821287 : static_cast<double>(k.fy);
  const double k2 = canonical ? 0.5 : static_cast<double>(k.cx);
  const double k3 = canonical ? 0.5 : static_cast<double>(k.cy);
  const double fxp = k0 * out_width, fyp = k1 * out_height;
  const double cxp = k2 * out_width, cyp = k3 * out_height;
  ResamplePlan p;
  p.source = source;
  p.out_width = out_width;
  p.out_height = out_height;
  p.sx = fxp / source.fx;
  p.sy = fyp / source.fy;
  const double rw = std::trunc(source.width * p.sx), rh = std::trunc(source.height * p.sy);
  if (!(rw >= 1 && rh >= 1 && rw <= kMaxResized && rh <= kMaxResized)) {
    return Status::kInvalidArgument;
  }
  p.resized_width = static_cast<int32_t>(rw);
  p.resized_height = static_cast<int32_t>(rh);
  const double x0 = std::nearbyint(source.cx * p.sx - cxp);  // half to even, like Python 3
  const double y0 = std::nearbyint(source.cy * p.sy - cyp);
  if (!(std::fabs(x0) <= kMaxResized && std::fabs(y0) <= kMaxResized)) {
    return Status::kInvalidArgument;
  }
  p.x0 = static_cast<int32_t>(x0);
  p.y0 = static_cast<int32_t>(y0);
  p.bilinear = p.sx > 1.0;
  p.needs_padding = p.x0 < 0 || p.y0 < 0 || p.x0 + out_width > p.resized_width ||
                    p.y0 + out_height > p.resized_height;
  *plan = p;
  return Status::kOk;
}

size_t resample_rgb_scratch_bytes(const ResamplePlan& plan) {
  return plan_ok(plan) ? rgb_layout(plan).total : 0;
}

size_t resample_depth_scratch_bytes(const ResamplePlan& plan) {
  if (!plan_ok(plan)) return 0;
  return plan.source.has_distortion ? static_cast<size_t>(plan.source.width) *
                                          static_cast<size_t>(plan.source.height) * sizeof(float)
                                    : 0;
}

Status resample_rgb_u8(const ResamplePlan& p, const uint8_t* rgb, size_t stride, uint8_t* out,
                       void* scratch, size_t scratch_bytes) {
  if (!plan_ok(p) || rgb == nullptr || out == nullptr || scratch == nullptr ||
      stride < static_cast<size_t>(p.source.width) * 3 ||
      scratch_bytes < resample_rgb_scratch_bytes(p) ||
      reinterpret_cast<uintptr_t>(scratch) % 8 != 0) {
    return Status::kInvalidArgument;
  }
  const RgbScratch s = rgb_layout(p);
  auto* base = static_cast<uint8_t*>(scratch);
  const CameraCalibration& c = p.source;
  const uint8_t* src = rgb;
  size_t src_stride = stride;
  if (c.has_distortion) {
    uint8_t* und = base + s.undist;
    undistort_rgb(c, rgb, stride, und);
    src = und;
    src_stride = static_cast<size_t>(c.width) * 3;
  }
  auto* hb = reinterpret_cast<int32_t*>(base + s.hb);
  auto* hk = reinterpret_cast<int32_t*>(base + s.hk);
  auto* vb = reinterpret_cast<int32_t*>(base + s.vb);
  auto* vk = reinterpret_cast<int32_t*>(base + s.vk);
  auto* tmp = reinterpret_cast<double*>(base + s.tmp);
  uint8_t* temp = base + s.temp;
  coeffs(c.width, p.resized_width, p.bilinear, p.x0, p.out_width, s.kh, hb, hk, tmp);
  coeffs(c.height, p.resized_height, p.bilinear, p.y0, p.out_height, s.kv, vb, vk, tmp);
  // Horizontal pass over every source row a cropped output row reads (PIL: horizontal first).
  int32_t row_lo = c.height, row_hi = 0;
  for (int32_t y = 0; y < p.out_height; ++y) {
    if (vb[2 * y + 1] == 0) continue;
    row_lo = vb[2 * y] < row_lo ? vb[2 * y] : row_lo;
    row_hi = vb[2 * y] + vb[2 * y + 1] > row_hi ? vb[2 * y] + vb[2 * y + 1] : row_hi;
  }
  const size_t W = static_cast<size_t>(p.out_width);
  for (int32_t yy = row_lo; yy < row_hi; ++yy) {
    const uint8_t* row = src + static_cast<size_t>(yy) * src_stride;
    uint8_t* trow = temp + static_cast<size_t>(yy) * W * 3;
    for (size_t xx = 0; xx < W; ++xx) {
      const int32_t xmin = hb[2 * xx], xmax = hb[2 * xx + 1];
      const int32_t* k = hk + xx * static_cast<size_t>(s.kh);
      int32_t ss0 = 1 << (kPrecisionBits - 1), ss1 = ss0, ss2 = ss0;
      for (int32_t x = 0; x < xmax; ++x) {
        const uint8_t* px = row + static_cast<size_t>(x + xmin) * 3;
        ss0 += px[0] * k[x];
        ss1 += px[1] * k[x];
        ss2 += px[2] * k[x];
      }
      trow[xx * 3] = clip8(ss0);
      trow[xx * 3 + 1] = clip8(ss1);
      trow[xx * 3 + 2] = clip8(ss2);
    }
  }
  for (int32_t y = 0; y < p.out_height; ++y) {
    const int32_t ymin = vb[2 * y], ymax = vb[2 * y + 1];
    const int32_t* k = vk + static_cast<size_t>(y) * static_cast<size_t>(s.kv);
    uint8_t* orow = out + static_cast<size_t>(y) * W * 3;
    for (size_t xx = 0; xx < W; ++xx) {
      const int32_t rx = p.x0 + static_cast<int32_t>(xx), ry = p.y0 + y;
      if (rx < 0 || rx >= p.resized_width || ry < 0 || ry >= p.resized_height) {
        orow[xx * 3] = orow[xx * 3 + 1] = orow[xx * 3 + 2] = 127;  // grey border (§2.6)
        continue;
      }
      int32_t ss[3] = {1 << (kPrecisionBits - 1), 1 << (kPrecisionBits - 1),
                       1 << (kPrecisionBits - 1)};
      for (int32_t j = 0; j < ymax; ++j) {
        const uint8_t* px = temp + (static_cast<size_t>(j + ymin) * W + xx) * 3;
        for (int ch = 0; ch < 3; ++ch) ss[ch] += px[ch] * k[j];
      }
      for (int ch = 0; ch < 3; ++ch) orow[xx * 3 + static_cast<size_t>(ch)] = clip8(ss[ch]);
    }
  }
  return Status::kOk;
}

Status resample_depth(const ResamplePlan& plan, const float* depth_m, float* out_depth,
                      void* scratch, size_t scratch_bytes) {
  return resample_depth_impl(
      plan, depth_m, [](float v) { return v; }, out_depth, scratch, scratch_bytes);
}

Status resample_depth_u16(const ResamplePlan& plan, const uint16_t* depth, float depth_factor,
                          float* out_depth, void* scratch, size_t scratch_bytes) {
  if (!(depth_factor > 0)) return Status::kInvalidArgument;
  return resample_depth_impl(
      plan, depth, [depth_factor](uint16_t v) { return static_cast<float>(v) / depth_factor; },
      out_depth, scratch, scratch_bytes);
}

void depth_to_inverse(const float* depth_m, size_t n, float* inverse_depth) {
  for (size_t i = 0; i < n; ++i) inverse_depth[i] = 1.0f / depth_m[i];  // NaN stays NaN
}

}  // namespace geometry
}  // namespace deeptam
