// conv2d_s8_cout4_neon: 2-D convolution with 1-4 output channels, int8 in/out, exact int32
// accumulator, plain NEON (aarch64 ASIMD, or armv7 NEON behind the HWCAP_NEON check). First in
// the neon table for Cout <= 4 and, as conv2d_s8_cout2_neon (same code, Cout <= 2), in the
// neon_dot table: it runs on every core either table serves.
// Layouts: x NHWC s8 or u8 (pixel_stride >= Cin; zero points per tensor or per channel), weights
// OHWI s8, bias s32 [Cout], requant s32 [Cout, 4], y NHWC s8 (pixel_stride >= Cout).
// Method: conv2d_s8_neon's row buffer (per output row, the kh input rows as int16 x - zp, pads 0)
// holds for output pixel ox and kernel row u one contiguous run of K = kw * Cin values. With
// Cout <= 4 the output-channel tile of conv2d_s8_neon fills 1-4 of its 8 lanes, so here the
// reduction runs along the lanes: each (pixel, channel) accumulates VMLAL products of 8-value
// run chunks against weights packed in run order ([kh][Kp/8][Cout][8] int16, Kp = round_up(K,
// 8), zero beyond K: the over-read tail meets zero weights), then 4 accumulators are summed
// pairwise into one int32x4 whose lane j is pixel j / Cout, channel j % Cout (Cout 3: 3 lanes),
// plus the lane bias, requantized by arm_requant::requant_lanes with per-lane constants.
// Products are int16 x int16 -> int32 (|w * (x - zp)| <= 128 * 255), never a saturating int16
// sum.
// supports(): conv2d_s8_neon's contract with Cout <= 4. Packed (pack hook): weights
// kh * (Kp/8) * Cout * 16 bytes, then the lane bias and requant arrays (5 x 4 int32), 64-aligned.
// Workspace: zero points, row buffer ((kh * row_w * Cin + 16) * 2 bytes), plus the packed size
// (the no-pack case). Requantization matches lib/kernels/requant.h.
#include <arm_neon.h>

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "deeptam/kernel_abi.h"
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/conv.h"
#include "lib/kernels/requant.h"
#include "ports/arm/conv_s8_core_neon.h"
#include "ports/arm/conv_s8_entry_arm.h"

namespace deeptam {
namespace ports {
namespace neon {
namespace {

using arm_entry::align64;
using arm_entry::zero_points_ok;

#if defined(__aarch64__)
constexpr size_t kVecs = 2;  // reduced vectors (4 outputs each) per group
#else
constexpr size_t kVecs = 1;
#endif

struct Layout {
  int32_t kdim = 0, kpad = 0, row_w = 0;
  size_t weights = 0, params = 0, packed = 0;
  size_t zp = 0, rows = 0, scratch = 0, total = 0;
};

Layout layout(const ConvGeometry& g) {
  Layout l;
  l.kdim = g.kernel_w * g.in_c;
  l.kpad = (l.kdim + 7) & ~7;
  l.row_w = (g.out_w - 1) * g.stride_w + g.kernel_w;
  const size_t w_bytes = size_t(g.kernel_h) * size_t(l.kpad) * size_t(g.out_c) * 2;
  const size_t row_bytes = (size_t(g.kernel_h) * size_t(l.row_w) * size_t(g.in_c) + kSlack) * 2;
  l.weights = 0;
  l.params = align64(w_bytes);
  l.packed = align64(l.params + (1 + arm_requant::kRequantArrays) * 4 * sizeof(int32_t));
  l.zp = 0;
  l.rows = align64(size_t(g.in_c) * 2);
  l.scratch = align64(l.rows + row_bytes);
  l.total = l.scratch + l.packed;
  return l;
}

bool accepts(const KernelCall& call, ConvGeometry* g) {
  if (!conv_geometry(call, /*transposed=*/false, /*s8=*/true, g) || !conv_s8_types_ok(call)) {
    return false;
  }
  return g->out_c <= 4 && zero_points_ok(call.inputs[0]);
}

// Pixels per reduced vector: 4 lanes of (pixel, channel).
constexpr int pixels_per_vec(int c) { return c == 1 ? 4 : (c == 2 ? 2 : 1); }

void pack(const KernelCall& call, const ConvGeometry& g, const Layout& l, uint8_t* ws) {
  const int8_t* w = call.inputs[1].as<const int8_t>();
  const int32_t* bias = call.inputs[2].as<const int32_t>();
  const int32_t* table = call.inputs[3].as<const int32_t>();
  const int32_t cout = g.out_c;
  int16_t* pw = reinterpret_cast<int16_t*>(ws + l.weights);
  for (int32_t u = 0; u < g.kernel_h; ++u) {
    for (int32_t k0 = 0; k0 < l.kpad; k0 += 8) {
      for (int32_t o = 0; o < cout; ++o) {
        for (int32_t e = 0; e < 8; ++e) {
          const int32_t k = k0 + e;
          *pw++ = k < l.kdim ? int16_t{w[(int64_t{o} * g.kernel_h + u) * l.kdim + k]} : int16_t{0};
        }
      }
    }
  }
  // Lane j: channel j % Cout (Cout 3: lane 3 repeats channel 0 and is never stored).
  int32_t* p = reinterpret_cast<int32_t*>(ws + l.params);
  int32_t lanes[4 * 4];
  for (int32_t j = 0; j < 4; ++j) {
    const int32_t o = j % cout;
    p[j] = bias[o];
    for (int32_t e = 0; e < 4; ++e) lanes[4 * j + e] = table[4 * o + e];
  }
  arm_requant::pack_requant(lanes, 4, 4, p + 4);
}

template <typename T>
void fill_rows(const TensorView& x, const ConvGeometry& g, const Layout& l, int32_t b, int32_t oy,
               const int16_t* zp, int16_t* rows) {
  const size_t cin = size_t(g.in_c);
  for (int32_t u = 0; u < g.kernel_h; ++u) {
    int16_t* dst = rows + size_t(u) * size_t(l.row_w) * cin;
    const int32_t iy = oy * g.stride_h + u - g.pad_top;
    for (int32_t p = 0; p < l.row_w; ++p, dst += cin) {
      const int32_t ix = p - g.pad_left;
      if (iy < 0 || iy >= g.in_h || ix < 0 || ix >= g.in_w) {
        std::memset(dst, 0, cin * sizeof(int16_t));
        continue;
      }
      widen_pixel(x.pixel<const T>(b, iy, ix), zp, cin, dst);
    }
  }
  std::memset(rows + size_t(g.kernel_h) * size_t(l.row_w) * cin, 0, kSlack * sizeof(int16_t));
}

// Lane j of the result = sum of the lanes of v[j].
__attribute__((always_inline)) inline int32x4_t reduce4(int32x4_t a, int32x4_t b, int32x4_t c,
                                                        int32x4_t d) {
#if defined(__aarch64__)
  return vpaddq_s32(vpaddq_s32(a, b), vpaddq_s32(c, d));
#else
  const int32x2_t ab = vpadd_s32(vadd_s32(vget_low_s32(a), vget_high_s32(a)),
                                 vadd_s32(vget_low_s32(b), vget_high_s32(b)));
  const int32x2_t cd = vpadd_s32(vadd_s32(vget_low_s32(c), vget_high_s32(c)),
                                 vadd_s32(vget_low_s32(d), vget_high_s32(d)));
  return vcombine_s32(ab, cd);
#endif
}

struct RowArgs {
  const int16_t* rows = nullptr;
  size_t row_step = 0, pix_step = 0;  // int16 elements
  int32_t kh = 0, kpad = 0, out_w = 0;
  const int16_t* weights = nullptr;
  const int32_t* params = nullptr;
  int32x4_t zp, qmin, qmax;
  int8_t* out = nullptr;
  int64_t out_step = 0;
};

// kVecs * pixels_per_vec(C) pixels from ox0 (n of them stored; the others repeat the last).
template <int C>
void group(const RowArgs& a, int32_t ox0, int32_t n) {
  constexpr int kPpv = pixels_per_vec(C);
  constexpr int kPx = static_cast<int>(kVecs) * kPpv;
  constexpr size_t kN = static_cast<size_t>(kPx), kC = static_cast<size_t>(C);
  const int16_t* xp[kN];
  for (int i = 0; i < kPx; ++i) xp[i] = a.rows + size_t(ox0 + (i < n ? i : n - 1)) * a.pix_step;
  int32x4_t acc[kN][kC];
  for (int i = 0; i < kPx; ++i) {
    for (int o = 0; o < C; ++o) acc[i][o] = vdupq_n_s32(0);
  }
  const int16_t* wp = a.weights;
  for (int32_t u = 0; u < a.kh; ++u) {
    const size_t ru = size_t(u) * a.row_step;
    for (int32_t k = 0; k < a.kpad; k += 8, wp += 8 * C) {
      int16x8_t w[kC];
      for (int o = 0; o < C; ++o) w[o] = vld1q_s16(wp + 8 * o);
      for (int i = 0; i < kPx; ++i) {
        const int16x8_t x = vld1q_s16(xp[i] + ru + k);
        for (int o = 0; o < C; ++o) {
          acc[i][o] = vmlal_s16(acc[i][o], vget_low_s16(x), vget_low_s16(w[o]));
          acc[i][o] = vmlal_s16(acc[i][o], vget_high_s16(x), vget_high_s16(w[o]));
        }
      }
    }
  }
  const int32_t* p = a.params;
  for (int v = 0; v < static_cast<int>(kVecs); ++v) {
    int32x4_t l[4];
    for (int j = 0; j < 4; ++j) {
      const int i = v * kPpv + j / C, o = j % C;
      l[j] = j < kPpv * C ? acc[i][o] : vdupq_n_s32(0);
    }
    int32x4_t s = vaddq_s32(reduce4(l[0], l[1], l[2], l[3]), vld1q_s32(p));
    s = arm_requant::requant_lanes(s, p + 4, 4);
    s = vminq_s32(vmaxq_s32(vqaddq_s32(s, a.zp), a.qmin), a.qmax);
    int32_t q[4];
    vst1q_s32(q, s);
    for (int j = 0; j < kPpv * C; ++j) {
      const int32_t i = v * kPpv + j / C;
      if (i < n) a.out[int64_t{ox0 + i} * a.out_step + j % C] = static_cast<int8_t>(q[j]);
    }
  }
}

template <int C>
void row(const RowArgs& a) {
  constexpr int kPx = static_cast<int>(kVecs) * pixels_per_vec(C);
  for (int32_t ox = 0; ox < a.out_w; ox += kPx)
    group<C>(a, ox, a.out_w - ox < kPx ? a.out_w - ox : kPx);
}

template <typename T>
void run_typed(const KernelCall& call, const ConvGeometry& g, const Layout& l, const uint8_t* pk,
               uint8_t* ws) {
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  int16_t* zp = reinterpret_cast<int16_t*>(ws + l.zp);
  for (int32_t c = 0; c < g.in_c; ++c) zp[c] = static_cast<int16_t>(quant_zero_point(x.quant, c));
  int16_t* rows = reinterpret_cast<int16_t*>(ws + l.rows);
  RowArgs a;
  a.rows = rows;
  a.row_step = size_t(l.row_w) * size_t(g.in_c);
  a.pix_step = size_t(g.stride_w) * size_t(g.in_c);
  a.kh = g.kernel_h;
  a.kpad = l.kpad;
  a.out_w = g.out_w;
  a.weights = reinterpret_cast<const int16_t*>(pk + l.weights);
  a.params = reinterpret_cast<const int32_t*>(pk + l.params);
  const int32_t zp_out = y.zero_point();
  a.zp = vdupq_n_s32(zp_out);
  a.qmin = vdupq_n_s32(activation_qmin(g.activation, zp_out));
  a.qmax = vdupq_n_s32(127);
  a.out_step = y.pixel_stride;
  for (int32_t b = 0; b < g.batch; ++b) {
    int32_t y0 = 0, y1 = 0;
    if (!tile_rows(call, b, g.out_h, &y0, &y1)) continue;
    for (int32_t oy = y0; oy < y1; ++oy) {
      fill_rows<T>(x, g, l, b, oy, zp, rows);
      a.out = y.pixel<int8_t>(b, oy, 0);
      switch (g.out_c) {
        case 1:
          row<1>(a);
          break;
        case 2:
          row<2>(a);
          break;
        case 3:
          row<3>(a);
          break;
        default:
          row<4>(a);
          break;
      }
    }
  }
}

}  // namespace

bool conv2d_s8_cout4_neon_supports(const KernelCall& call) {
  return arm_entry::conv_supports(call, accepts);
}

// The neon_dot table's entry: with 3-4 output channels the SDOT tile (4 px x 16 oc, 4 MACs per
// lane) still outruns VMLAL at 4 MACs per instruction, with 1-2 it does not.
bool conv2d_s8_cout2_neon_supports(const KernelCall& call) {
  ConvGeometry g;
  return accepts(call, &g) && g.out_c <= 2;
}

size_t conv2d_s8_cout4_neon_workspace(const KernelCall& call) {
  return arm_entry::conv_workspace(call, accepts, layout);
}

size_t conv2d_s8_cout4_neon_pack_bytes(const KernelCall& call) {
  return arm_entry::conv_pack_bytes(call, accepts, layout);
}

Status conv2d_s8_cout4_neon_pack(const KernelCall& call, void* packed) {
  return arm_entry::conv_pack(call, packed, accepts, layout, pack);
}

Status conv2d_s8_cout4_neon(const KernelCall& call) {
  return arm_entry::conv_run(call, accepts, layout, pack, run_typed<uint8_t>, run_typed<int8_t>);
}

}  // namespace neon
}  // namespace ports
}  // namespace deeptam
