// conv2d_s8_neon: 2-D convolution, int8 in/out, exact int32 accumulator, plain NEON (aarch64
// ASIMD, or armv7 NEON behind the HWCAP_NEON check: -mfpu=neon on this object only).
// Layouts: x NHWC s8 or u8 (pixel_stride >= Cin; zero points per tensor or per channel), weights
// OHWI [Cout, kh, kw, Cin] s8, bias s32 [Cout], requant s32 [Cout, 4], y NHWC s8 (pixel_stride >=
// Cout). Any kernel size, strides >= 1, pads >= 0.
// Method: per output row, the kh input rows it reads are widened into the workspace as int16
// x - zp (padded taps: 0, so they contribute nothing), so every output pixel and kernel row
// reduce over one contiguous vector of K = kw * Cin int16 values. Products are int16 x int16 ->
// int32 (VMLAL by lane; |w * (x - zp)| <= 128 * 255), never accumulated in saturating int16
// lanes. Register tile: kMr output pixels (8 on aarch64, 4 on armv7) x 8 output channels,
// weights widened to int16 and zero-padded to Kp.
// supports(): conv2d_s8_reference's contract, with zero points present at plan time and in range
// (s8 [-128, 127], u8 [0, 255]).
// Packed (pack_bytes(), filled once by pack() at init): ceil(Cout/8) * kh * Kp * 8 * 2 bytes of
// int16 weights (Kp = round_up(kw * Cin, 4)), then 7 * ceil(Cout/8) * 32 bytes of bias and
// requant arrays (arm_requant::pack_requant's six) and the layer's kind, 64-aligned. Workspace:
// zero points (Cin * 2 bytes) and row buffer
// ((kh * ((out_w - 1) * sw + kw) * Cin + 16) * 2 bytes), 64-aligned, plus the packed size again
// so that run() can pack into the workspace itself when call.packed is null.
// Requantization matches lib/kernels/requant.h (ports/arm/requant_neon.h: exact round half toward
// +inf of the 64-bit product in 32-bit lanes, then saturate, add zp_out, clamp).
#include <arm_neon.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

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

struct Layout {
  int32_t kdim = 0, kpad = 0, blocks = 0, row_w = 0;
  size_t weights = 0, params = 0, packed = 0;       // packed region: offsets, size
  size_t zp = 0, rows = 0, scratch = 0, total = 0;  // scratch region; total = scratch + packed
};

Layout layout(const ConvGeometry& g) {
  Layout l;
  l.kdim = g.kernel_w * g.in_c;
  l.kpad = (l.kdim + 3) & ~3;
  l.blocks = (g.out_c + kNr - 1) / kNr;
  l.row_w = (g.out_w - 1) * g.stride_w + g.kernel_w;
  const size_t w_bytes = size_t(l.blocks) * size_t(g.kernel_h) * size_t(l.kpad) * kNr * 2;
  const size_t p_bytes =
      (size_t{1 + kRequantArrays} * size_t(l.blocks) * kNr + 1) * sizeof(int32_t);
  const size_t row_bytes = (size_t(g.kernel_h) * size_t(l.row_w) * size_t(g.in_c) + kSlack) * 2;
  l.weights = 0;
  l.params = align64(l.weights + w_bytes);
  l.packed = align64(l.params + p_bytes);
  l.zp = 0;
  l.rows = align64(l.zp + size_t(g.in_c) * 2);
  l.scratch = align64(l.rows + row_bytes);
  l.total = l.scratch + l.packed;
  return l;
}

bool accepts(const KernelCall& call, ConvGeometry* g) {
  if (!conv_geometry(call, /*transposed=*/false, /*s8=*/true, g) || !conv_s8_types_ok(call)) {
    return false;
  }
  return zero_points_ok(call.inputs[0]);
}

void pack(const KernelCall& call, const ConvGeometry& g, const Layout& l, uint8_t* ws) {
  const int8_t* w = call.inputs[1].as<const int8_t>();
  const int32_t* bias = call.inputs[2].as<const int32_t>();
  const int32_t* table = call.inputs[3].as<const int32_t>();
  int16_t* pw = reinterpret_cast<int16_t*>(ws + l.weights);
  for (int32_t ob = 0; ob < l.blocks; ++ob) {
    for (int32_t u = 0; u < g.kernel_h; ++u) {
      for (int32_t k = 0; k < l.kpad; ++k) {
        for (int32_t j = 0; j < kNr; ++j) {
          const int32_t o = ob * kNr + j;
          *pw++ = (o < g.out_c && k < l.kdim)
                      ? int16_t{w[(int64_t{o} * g.kernel_h + u) * l.kdim + k]}
                      : int16_t{0};
        }
      }
    }
  }
  const int32_t n = l.blocks * kNr;
  int32_t* p = reinterpret_cast<int32_t*>(ws + l.params);
  for (int32_t o = 0; o < n; ++o) p[o] = o < g.out_c ? bias[o] : 0;
  p[(1 + kRequantArrays) * n] = pack_requant(table, g.out_c, n, p + n);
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

template <typename T>
void run_typed(const KernelCall& call, const ConvGeometry& g, const Layout& l, const uint8_t* pk,
               uint8_t* ws) {
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  int16_t* zp = reinterpret_cast<int16_t*>(ws + l.zp);
  for (int32_t c = 0; c < g.in_c; ++c) zp[c] = static_cast<int16_t>(quant_zero_point(x.quant, c));
  const int16_t* pw = reinterpret_cast<const int16_t*>(pk + l.weights);
  const int32_t n = l.blocks * kNr;
  const int32_t* p = reinterpret_cast<const int32_t*>(pk + l.params);
  int16_t* rows = reinterpret_cast<int16_t*>(ws + l.rows);
  const size_t row_step = size_t(l.row_w) * size_t(g.in_c);
  const size_t wblock = size_t(g.kernel_h) * size_t(l.kpad) * kNr;
  const int32_t kind = p[(1 + kRequantArrays) * n];
  const int32_t zp_out = y.zero_point();
  const int16x8_t vzp = vdupq_n_s16(static_cast<int16_t>(zp_out));
  const int8x8_t vqmin = vdup_n_s8(static_cast<int8_t>(activation_qmin(g.activation, zp_out)));
  for (int32_t b = 0; b < g.batch; ++b) {
    int32_t y0 = 0, y1 = 0;
    if (!tile_rows(call, b, g.out_h, &y0, &y1)) continue;
    for (int32_t oy = y0; oy < y1; ++oy) {
      fill_rows<T>(x, g, l, b, oy, zp, rows);
      for (int32_t ob = 0; ob < l.blocks; ++ob) {
        const int32_t c0 = ob * kNr;
        const int32_t nc = g.out_c - c0 < kNr ? g.out_c - c0 : kNr;
        for (int32_t ox0 = 0; ox0 < g.out_w; ox0 += kMr) {
          const int32_t mr = g.out_w - ox0 < kMr ? g.out_w - ox0 : kMr;
          const int16_t* xp0[kMr];
          for (int m = 0; m < kMr; ++m) {
            const int32_t ox = ox0 + (m < mr ? m : mr - 1);
            xp0[m] = rows + size_t(ox) * size_t(g.stride_w) * size_t(g.in_c);
          }
          int32x4_t acc[kMr][2];
          tile(xp0, row_step, pw + size_t(ob) * wblock, g.kernel_h, l.kpad, p + c0, acc);
          int8_t* dst[kMr];
          for (int m = 0; m < kMr; ++m)
            dst[m] = y.pixel<int8_t>(b, oy, ox0 + (m < mr ? m : 0)) + c0;
          store_tile(acc, p + n + c0, n, kind, vzp, vqmin, dst, mr, nc);
        }
      }
    }
  }
}

}  // namespace

bool conv2d_s8_neon_supports(const KernelCall& call) {
  return arm_entry::conv_supports(call, accepts);
}

size_t conv2d_s8_neon_workspace(const KernelCall& call) {
  return arm_entry::conv_workspace(call, accepts, layout);
}

size_t conv2d_s8_neon_pack_bytes(const KernelCall& call) {
  return arm_entry::conv_pack_bytes(call, accepts, layout);
}

Status conv2d_s8_neon_pack(const KernelCall& call, void* packed) {
  return arm_entry::conv_pack(call, packed, accepts, layout, pack);
}

Status conv2d_s8_neon(const KernelCall& call) {
  return arm_entry::conv_run(call, accepts, layout, pack, run_typed<uint8_t>, run_typed<int8_t>);
}

}  // namespace neon
}  // namespace ports
}  // namespace deeptam
