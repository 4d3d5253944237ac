// conv2d_s8_neon_dot: 2-D convolution, int8 in/out, exact int32 accumulator, aarch64 dot product
// (SDOT, -march=armv8.2-a+dotprod on this object only; chosen only when HWCAP_ASIMDDP is set).
// Layouts: x NHWC s8 or u8 (pixel_stride >= Cin; zero points per tensor or per channel), weights
// OHWI [Cout, kh, kw, Cin] s8, bias s32 [Cout], requant s32 [Cout, 4], y NHWC s8 (pixel_stride >=
// Cout). Any kernel size, strides >= 1, pads >= 0.
// Method: per output row, the kh input rows it reads are copied into the workspace with the
// horizontal pads filled with the input zero point (rows outside the image: all zero point), so
// every output pixel and kernel row reduce over one contiguous vector of K = kw * Cin bytes.
// Padded taps hold zp, and the uniform correction bias - sum_k w[o,k] * zp[k], folded into the
// packed bias, makes them contribute exactly nothing. u8 inputs are flipped to s8 (x - 128,
// zp - 128), which leaves x - zp unchanged. Register tile: 4 output pixels x 16 output channels
// (16 int32x4 accumulators), K in groups of 4 (SDOT by lane), weights zero-padded to Kp.
// supports(): conv2d_s8_reference's contract, with zero points present at plan time and in range
// (s8 [-128, 127], u8 [0, 255]).
// Packed (pack_bytes(), filled once by pack() at init): kh * Kp * round_up(Cout, 4) bytes of
// weights (Kp = round_up(kw * Cin, 4); blocks of 16 channels, the last one its live groups), then 7
// * ceil(Cout/16) * 64 bytes of bias and requant arrays (pack_requant's six) and the layer's
// RequantKind, 64-aligned. Workspace: zero-point pixel (Cin bytes) and row buffer (kh * ((out_w -
// 1) * sw + kw) * Cin + 64 bytes), 64-aligned, plus the packed size again so that run() can pack
// into the workspace itself when call.packed is null. Requantization matches lib/kernels/requant.h
// (requant_tile: SQDMULH and SRSHL, exact round half toward +inf of the 64-bit product, then
// saturate, add zp_out, clamp).
#include <arm_neon.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "deeptam/kernel_abi.h"
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/conv.h"
#include "lib/kernels/requant.h"
#include "ports/arm/conv_s8_core_neon_dot.h"
#include "ports/arm/conv_s8_entry_arm.h"

namespace deeptam {
namespace ports {
namespace neon_dot {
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
  const size_t w_bytes = size_t(g.kernel_h) * size_t(l.kpad) * packed_channels(g.out_c);
  const size_t p_bytes =
      (size_t{1 + kRequantArrays} * size_t(l.blocks) * kNr + 1) * sizeof(int32_t);
  const size_t row_bytes = size_t(g.kernel_h) * size_t(l.row_w) * size_t(g.in_c) + 64;
  l.weights = 0;
  l.params = align64(l.weights + w_bytes);
  l.packed = align64(l.params + p_bytes);
  l.zp = 0;
  l.rows = align64(l.zp + size_t(g.in_c));
  l.scratch = align64(l.rows + row_bytes);
  l.total = l.scratch + l.packed;
  return l;
}

bool accepts(const KernelCall& call, ConvGeometry* g) {
  if (!conv_geometry(call, /*transposed=*/false, /*s8=*/true, g) || !conv_s8_types_ok(call)) {
    return false;
  }
  return g->out_h >= 1 && g->out_w >= 1 && zero_points_ok(call.inputs[0]);
}

// The s8 zero point of channel c as the row buffer holds it (u8 inputs are flipped by -128).
int32_t zp_s8(const TensorView& x, int32_t c) {
  return quant_zero_point(x.quant, c) - (x.dtype == DType::kU8 ? 128 : 0);
}

void pack(const KernelCall& call, const ConvGeometry& g, const Layout& l, uint8_t* ws) {
  const int8_t* w = call.inputs[1].as<const int8_t>();
  const int32_t* bias = call.inputs[2].as<const int32_t>();
  const int32_t* table = call.inputs[3].as<const int32_t>();
  int8_t* pw = reinterpret_cast<int8_t*>(ws + l.weights);
  const int64_t row = l.kdim;  // OHWI: (o, u) row of kw * Cin contiguous weights
  for (int32_t ob = 0; ob < l.blocks; ++ob) {
    const int32_t width = block_width(g.out_c, ob);  // the live 4-channel groups
    for (int32_t u = 0; u < g.kernel_h; ++u) {
      for (int32_t k0 = 0; k0 < l.kpad; k0 += 4) {
        for (int32_t j = 0; j < width; ++j) {
          const int32_t o = ob * kNr + j;
          const int8_t* src = w + (int64_t{o} * g.kernel_h + u) * row;
          for (int32_t kk = 0; kk < 4; ++kk) {
            const int32_t k = k0 + kk;
            *pw++ = (o < g.out_c && k < l.kdim) ? src[k] : int8_t{0};
          }
        }
      }
    }
  }
  const int32_t n = l.blocks * kNr;
  int32_t* pb = reinterpret_cast<int32_t*>(ws + l.params);
  const int64_t taps = int64_t{g.kernel_h} * g.kernel_w;
  for (int32_t o = 0; o < n; ++o) {
    if (o >= g.out_c) {
      pb[o] = 0;
      continue;
    }
    int64_t corr = 0;  // sum_k w[o,k] * zp[k]: what the zero-point-filled pads and x add
    const int8_t* src = w + int64_t{o} * taps * g.in_c;
    for (int64_t t = 0; t < taps; ++t) {
      for (int32_t c = 0; c < g.in_c; ++c)
        corr += int32_t{src[t * g.in_c + c]} * zp_s8(call.inputs[0], c);
    }
    pb[o] = wrap_s32(int64_t{bias[o]} - corr);
  }
  pb[(1 + kRequantArrays) * n] = pack_requant(table, g.out_c, n, pb + n);
}

template <typename T>
void fill_rows(const TensorView& x, const ConvGeometry& g, const Layout& l, int32_t b, int32_t oy,
               const int8_t* zp8, int8_t* rows) {
  const size_t cin = size_t(g.in_c);
  for (int32_t u = 0; u < g.kernel_h; ++u) {
    int8_t* dst = rows + size_t(u) * size_t(l.row_w) * cin;
    const int32_t iy = oy * g.stride_h + u - g.pad_top;
    for (int32_t p = 0; p < l.row_w; ++p, dst += cin) {
      const int32_t ix = p - g.pad_left;
      if (iy < 0 || iy >= g.in_h || ix < 0 || ix >= g.in_w) {
        std::memcpy(dst, zp8, cin);
      } else {
        copy_pixel(x.pixel<const T>(b, iy, ix), cin, dst);
      }
    }
  }
  std::memset(rows + size_t(g.kernel_h) * size_t(l.row_w) * cin, 0, 64);
}

template <typename T>
void run_typed(const KernelCall& call, const ConvGeometry& g, const Layout& l, const uint8_t* pk,
               uint8_t* ws) {
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  int8_t* zp8 = reinterpret_cast<int8_t*>(ws + l.zp);
  for (int32_t c = 0; c < g.in_c; ++c) {
    const int32_t z = quant_zero_point(x.quant, c);
    zp8[c] = static_cast<int8_t>(std::is_signed<T>::value ? z : z - 128);
  }
  const int8_t* pw = reinterpret_cast<const int8_t*>(pk + l.weights);
  const int32_t n = l.blocks * kNr;
  const int32_t* p = reinterpret_cast<const int32_t*>(pk + l.params);
  int8_t* rows = reinterpret_cast<int8_t*>(ws + l.rows);
  const size_t wblock = size_t(g.kernel_h) * size_t(l.kpad) * kNr;
  const int32_t zp_out = y.zero_point();
  Block blk;
  blk.q = p + n;
  blk.n = n;
  blk.kind = p[(1 + kRequantArrays) * n];
  blk.kh = g.kernel_h;
  blk.kpad = l.kpad;
  blk.row_step = size_t(l.row_w) * size_t(g.in_c);
  blk.zp = vdupq_n_s16(static_cast<int16_t>(zp_out));
  blk.qmin = vdupq_n_s8(static_cast<int8_t>(activation_qmin(g.activation, zp_out)));
  for (int32_t b = 0; b < g.batch; ++b) {
    int32_t y0 = 0, y1 = 0;
    if (!tile_rows(call, b, g.out_h, &y0, &y1)) continue;
    for (int32_t oy = y0; oy < y1; ++oy) {
      fill_rows<T>(x, g, l, b, oy, zp8, rows);
      for (int32_t ob = 0; ob < l.blocks; ++ob) {
        const int32_t c0 = ob * kNr;
        Block b_ob = blk;
        b_ob.weights = pw + size_t(ob) * wblock;
        b_ob.bias = p + c0;
        b_ob.q += c0;
        b_ob.nc = block_channels(g.out_c, ob);
        for (int32_t ox0 = 0; ox0 < g.out_w; ox0 += kMr) {
          const int32_t mr = g.out_w - ox0 < kMr ? g.out_w - ox0 : kMr;
          const int8_t* xp0[kMr];
          int8_t* dst[kMr];
          for (int m = 0; m < kMr; ++m) {
            const int32_t ox = ox0 + (m < mr ? m : mr - 1);
            xp0[m] = rows + size_t(ox) * size_t(g.stride_w) * size_t(g.in_c);
            dst[m] = y.pixel<int8_t>(b, oy, ox) + c0;
          }
          compute_tile(b_ob, xp0, dst, mr);
        }
      }
    }
  }
}

}  // namespace

bool conv2d_s8_neon_dot_supports(const KernelCall& call) {
  return arm_entry::conv_supports(call, accepts);
}

size_t conv2d_s8_neon_dot_workspace(const KernelCall& call) {
  return arm_entry::conv_workspace(call, accepts, layout);
}

size_t conv2d_s8_neon_dot_pack_bytes(const KernelCall& call) {
  return arm_entry::conv_pack_bytes(call, accepts, layout);
}

Status conv2d_s8_neon_dot_pack(const KernelCall& call, void* packed) {
  return arm_entry::conv_pack(call, packed, accepts, layout, pack);
}

Status conv2d_s8_neon_dot(const KernelCall& call) {
  return arm_entry::conv_run(call, accepts, layout, pack, run_typed<uint8_t>, run_typed<int8_t>);
}

}  // namespace neon_dot
}  // namespace ports
}  // namespace deeptam
