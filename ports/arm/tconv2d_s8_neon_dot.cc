// tconv2d_s8_neon_dot: transposed 2-D convolution (scatter form of deeptam/ops.h), int8 in/out,
// exact int32 accumulator, aarch64 dot product (SDOT, -march=armv8.2-a+dotprod on this object
// only; chosen only when HWCAP_ASIMDDP is set). Per-channel weights (OHWI, quant axis 0).
// Layouts: x NHWC s8 or u8 (pixel_stride >= Cin; zero points per tensor or per channel), weights
// OHWI [Cout, kh, kw, Cin] s8, bias s32 [Cout], requant s32 [Cout, 4], y NHWC s8 (pixel_stride >=
// Cout); the output size is the output view's.
// Method: the gather form splits by output phase (ry, rx) = ((Y + pt) mod sh, (X + pl) mod sw).
// Output row Y reads input rows by - t (by = (Y + pt) / sh) with taps u = ry + sh t; output
// pixels of x-phase rx read the contiguous input pixels bx - nv + 1 .. bx with taps
// v = rx + sw (nv - 1 - j), so weights packed per phase in that order reduce over one contiguous
// vector of K = nv * Cin bytes, exactly like conv2d_s8_neon_dot. Rows and pixels outside the
// input hold the input zero point, and the per-phase correction bias - sum w * zp (folded into
// the packed biases) makes them contribute nothing. u8 inputs are flipped to s8.
// Register tile: 4 output pixels of one phase x 16 output channels, SDOT by lane.
// supports(): tconv2d_s8_reference's contract, with zero points present at plan time and in range.
// Packed (pack_bytes(), filled once by pack() at init): round_up(Cout, 4) * (sum_ry nu(ry)) *
// (sum_rx Kp(rx)) bytes of weights (nu(r) = ceil((kh - r) / sh), Kp = round_up(nv * Cin, 4)),
// then (sh * sw + 6) * ceil(Cout/16) * 64 bytes of per-phase biases and requant arrays
// (pack_requant's six) and the layer's RequantKind.
// Workspace: zero-point pixel (Cin bytes) and row buffer (ceil(kh / sh) * row_w * Cin + 64
// bytes), plus the packed size again so that run() can pack itself when call.packed is null.
// Requantization matches lib/kernels/requant.h (requant_tile: exact round half toward +inf).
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

// Taps of phase r on one axis: r, r + s, ... < k.
int32_t phase_taps(int32_t r, int32_t k, int32_t s) { return r < k ? (k - r + s - 1) / s : 0; }
int32_t round4(int32_t v) { return (v + 3) & ~3; }

struct Layout {
  int32_t blocks = 0, nu_total = 0, kp_total = 0, nu_max = 0, nv_max = 0, ix0 = 0, row_w = 0;
  size_t weights = 0, params = 0, packed = 0;       // packed region: offsets, size
  size_t zp = 0, rows = 0, scratch = 0, total = 0;  // scratch region; total = scratch + packed
};

Layout layout(const ConvGeometry& g) {
  Layout l;
  l.blocks = (g.out_c + kNr - 1) / kNr;
  for (int32_t r = 0; r < g.stride_h; ++r) l.nu_total += phase_taps(r, g.kernel_h, g.stride_h);
  for (int32_t r = 0; r < g.stride_w; ++r) {
    l.kp_total += round4(phase_taps(r, g.kernel_w, g.stride_w) * g.in_c);
  }
  l.nu_max = phase_taps(0, g.kernel_h, g.stride_h);
  l.nv_max = phase_taps(0, g.kernel_w, g.stride_w);
  l.ix0 = g.pad_left / g.stride_w - l.nv_max + 1;
  l.row_w = (g.out_w - 1 + g.pad_left) / g.stride_w - l.ix0 + 1;
  const size_t w_bytes = packed_channels(g.out_c) * size_t(l.nu_total) * size_t(l.kp_total);
  const size_t p_bytes =
      (size_t(g.stride_h * g.stride_w + kRequantArrays) * size_t(l.blocks) * kNr + 1) *
      sizeof(int32_t);
  const size_t row_bytes = size_t(l.nu_max) * size_t(l.row_w) * size_t(g.in_c) + 64;
  l.weights = 0;
  l.params = align64(l.weights + w_bytes);
  l.packed = align64(l.params + p_bytes);
  l.zp = 0;
  l.rows = align64(l.zp + size_t(g.in_c));
  l.scratch = align64(l.rows + row_bytes);
  l.total = l.scratch + l.packed;
  return l;
}

// Byte offset of phase (ry, rx) in the packed weights:
// [ry][rx][block][t][Kp(rx)][16, the last block its live groups].
size_t phase_offset(const ConvGeometry& g, const Layout& l, int32_t ry, int32_t rx) {
  int32_t nu_before = 0, kp_before = 0;
  for (int32_t r = 0; r < ry; ++r) nu_before += phase_taps(r, g.kernel_h, g.stride_h);
  for (int32_t r = 0; r < rx; ++r)
    kp_before += round4(phase_taps(r, g.kernel_w, g.stride_w) * g.in_c);
  const int32_t nu = phase_taps(ry, g.kernel_h, g.stride_h);
  return packed_channels(g.out_c) *
         (size_t(nu_before) * size_t(l.kp_total) + size_t(nu) * size_t(kp_before));
}

bool accepts(const KernelCall& call, ConvGeometry* g) {
  if (!conv_geometry(call, /*transposed=*/true, /*s8=*/true, g) || !conv_s8_types_ok(call)) {
    return false;
  }
  return zero_points_ok(call.inputs[0]);
}

// The s8 zero point of channel c as the row buffer holds it (u8 inputs are flipped by -128).
int32_t zp_s8(const TensorView& x, int32_t c) {
  return quant_zero_point(x.quant, c) - (x.dtype == DType::kU8 ? 128 : 0);
}

void pack(const KernelCall& call, const ConvGeometry& g, const Layout& l, uint8_t* ws) {
  const int8_t* w = call.inputs[1].as<const int8_t>();
  const int32_t* bias = call.inputs[2].as<const int32_t>();
  const int32_t* table = call.inputs[3].as<const int32_t>();
  const int32_t n = l.blocks * kNr;
  int32_t* p = reinterpret_cast<int32_t*>(ws + l.params);
  const int32_t cin = g.in_c;
  auto wat = [&](int32_t o, int32_t u, int32_t v) {
    return w + ((int64_t{o} * g.kernel_h + u) * g.kernel_w + v) * cin;
  };
  for (int32_t ry = 0; ry < g.stride_h; ++ry) {
    const int32_t nu = phase_taps(ry, g.kernel_h, g.stride_h);
    for (int32_t rx = 0; rx < g.stride_w; ++rx) {
      const int32_t nv = phase_taps(rx, g.kernel_w, g.stride_w);
      const int32_t kdim = nv * cin, kp = round4(kdim);
      int8_t* pw = reinterpret_cast<int8_t*>(ws + l.weights + phase_offset(g, l, ry, rx));
      for (int32_t ob = 0; ob < l.blocks; ++ob) {
        const int32_t width = block_width(g.out_c, ob);  // the live 4-channel groups
        for (int32_t t = 0; t < nu; ++t) {
          const int32_t u = ry + g.stride_h * t;
          for (int32_t k0 = 0; k0 < kp; k0 += 4) {
            for (int32_t j = 0; j < width; ++j) {
              const int32_t o = ob * kNr + j;
              for (int32_t k = k0; k < k0 + 4; ++k) {
                if (o >= g.out_c || k >= kdim) {
                  *pw++ = 0;
                  continue;
                }
                const int32_t v = rx + g.stride_w * (nv - 1 - k / cin);
                *pw++ = wat(o, u, v)[k % cin];
              }
            }
          }
        }
      }
      // Per-phase bias: the zero-point-filled taps of this phase are all
      // counted.
      int32_t* pb = p + (ry * g.stride_w + rx) * n;
      for (int32_t o = 0; o < n; ++o) {
        if (o >= g.out_c) {
          pb[o] = 0;
          continue;
        }
        int64_t corr = 0;
        for (int32_t t = 0; t < nu; ++t) {
          for (int32_t j = 0; j < nv; ++j) {
            const int8_t* src = wat(o, ry + g.stride_h * t, rx + g.stride_w * j);
            for (int32_t c = 0; c < cin; ++c) corr += int32_t{src[c]} * zp_s8(call.inputs[0], c);
          }
        }
        pb[o] = wrap_s32(int64_t{bias[o]} - corr);
      }
    }
  }
  int32_t* q = p + g.stride_h * g.stride_w * n;
  q[kRequantArrays * n] = pack_requant(table, g.out_c, n, q);
}

template <typename T>
void fill_rows(const TensorView& x, const ConvGeometry& g, const Layout& l, int32_t b, int32_t by,
               int32_t nu, const int8_t* zp8, int8_t* rows) {
  const size_t cin = size_t(g.in_c);
  for (int32_t t = 0; t < nu; ++t) {
    int8_t* dst = rows + size_t(t) * size_t(l.row_w) * cin;
    const int32_t iy = by - t;
    for (int32_t p = 0; p < l.row_w; ++p, dst += cin) {
      const int32_t ix = p + l.ix0;
      if (iy < 0 || iy >= g.in_h || ix < 0 || ix >= g.in_w) {
        std::memcpy(dst, zp8, cin);
      } else {
        copy_pixel(x.pixel<const T>(b, iy, ix), cin, dst);
      }
    }
  }
  std::memset(rows + size_t(nu) * size_t(l.row_w) * cin, 0, 64);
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
  const int32_t n = l.blocks * kNr;
  const int32_t* p = reinterpret_cast<const int32_t*>(pk + l.params);
  const int32_t* q = p + g.stride_h * g.stride_w * n;
  int8_t* rows = reinterpret_cast<int8_t*>(ws + l.rows);
  const size_t cin = size_t(g.in_c);
  const int32_t zp_out = y.zero_point();
  Block blk;
  blk.q = q;
  blk.n = n;
  blk.kind = q[kRequantArrays * n];
  blk.row_step = size_t(l.row_w) * cin;
  blk.zp = vdupq_n_s16(static_cast<int16_t>(zp_out));
  blk.qmin = vdupq_n_s8(static_cast<int8_t>(activation_qmin(g.activation, zp_out)));
  for (int32_t b = 0; b < g.batch; ++b) {
    int32_t y0 = 0, y1 = 0;
    if (!tile_rows(call, b, g.out_h, &y0, &y1)) continue;
    for (int32_t oy = y0; oy < y1; ++oy) {
      const int32_t ry = (oy + g.pad_top) % g.stride_h, by = (oy + g.pad_top) / g.stride_h;
      const int32_t nu = phase_taps(ry, g.kernel_h, g.stride_h);
      fill_rows<T>(x, g, l, b, by, nu, zp8, rows);
      for (int32_t rx = 0; rx < g.stride_w; ++rx) {
        const int32_t x_first = ((rx - g.pad_left) % g.stride_w + g.stride_w) % g.stride_w;
        if (x_first >= g.out_w) continue;
        const int32_t count = (g.out_w - 1 - x_first) / g.stride_w + 1;
        const int32_t nv = phase_taps(rx, g.kernel_w, g.stride_w);
        const int32_t kp = round4(nv * g.in_c);
        const int8_t* pw =
            reinterpret_cast<const int8_t*>(pk + l.weights + phase_offset(g, l, ry, rx));
        const int32_t* pb = p + (ry * g.stride_w + rx) * n;
        for (int32_t ob = 0; ob < l.blocks; ++ob) {
          const int32_t c0 = ob * kNr;
          Block b_ob = blk;
          b_ob.weights = pw + size_t(ob) * size_t(nu) * size_t(kp) * kNr;
          b_ob.bias = pb + c0;
          b_ob.q += c0;
          b_ob.kh = nu;
          b_ob.kpad = kp;
          b_ob.nc = block_channels(g.out_c, ob);
          for (int32_t i0 = 0; i0 < count; i0 += kMr) {
            const int32_t mr = count - i0 < kMr ? count - i0 : kMr;
            const int8_t* xp0[kMr];
            int8_t* dst[kMr];
            for (int m = 0; m < kMr; ++m) {
              const int32_t ox = x_first + g.stride_w * (i0 + (m < mr ? m : mr - 1));
              const int32_t start = (ox + g.pad_left) / g.stride_w - nv + 1 - l.ix0;
              xp0[m] = rows + size_t(start) * cin;
              dst[m] = y.pixel<int8_t>(b, oy, ox) + c0;
            }
            compute_tile(b_ob, xp0, dst, mr);
          }
        }
      }
    }
  }
}

}  // namespace

bool tconv2d_s8_neon_dot_supports(const KernelCall& call) {
  return arm_entry::conv_supports(call, accepts);
}

size_t tconv2d_s8_neon_dot_workspace(const KernelCall& call) {
  return arm_entry::conv_workspace(call, accepts, layout);
}

size_t tconv2d_s8_neon_dot_pack_bytes(const KernelCall& call) {
  return arm_entry::conv_pack_bytes(call, accepts, layout);
}

Status tconv2d_s8_neon_dot_pack(const KernelCall& call, void* packed) {
  return arm_entry::conv_pack(call, packed, accepts, layout, pack);
}

Status tconv2d_s8_neon_dot(const KernelCall& call) {
  return arm_entry::conv_run(call, accepts, layout, pack, run_typed<uint8_t>, run_typed<int8_t>);
}

}  // namespace neon_dot
}  // namespace ports
}  // namespace deeptam
