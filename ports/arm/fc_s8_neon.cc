// fc_s8_neon: fully connected layer, int8 in/out, exact int32 accumulator, plain NEON (aarch64
// ASIMD, or armv7 NEON behind the HWCAP_NEON check: -mfpu=neon on this object only).
// Layouts: x NHWC s8 or u8 of any shape (pixel_stride >= C; zero points per tensor or per
// channel), flattened per attrs[kFlattenOrder]; weights [Nout, 1, 1, Nin] s8, used in place (a
// GEMV streams them once, so packing buys nothing); bias s32 [Nout]; requant s32 [Nout, 4];
// y [N, 1, 1, Nout] s8.
// Method: x is flattened into the workspace as int16 x - zp; 4 weight rows at a time are widened
// to int16 (VMOVL) and multiplied into int32 lanes (VMLAL: |w * (x - zp)| <= 128 * 255, never a
// saturating int16 accumulation); the < 16 tail is scalar. The epilogue is requant_s8_act itself
// (Nout scalars per sample).
// supports(): fc_s8_reference's contract, with zero points present at plan time and in range.
// Workspace: round_up(2 * Nin, 64) bytes. Requantization matches lib/kernels/requant.h.
#include <arm_neon.h>

#include <cstddef>
#include <cstdint>

#include "deeptam/kernel_abi.h"
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/conv.h"
#include "lib/kernels/params/fc.h"
#include "lib/kernels/requant.h"
#include "ports/arm/conv_s8_entry_arm.h"

namespace deeptam {
namespace ports {
namespace neon {
namespace {

using arm_entry::align64;
using arm_entry::zero_points_ok;

bool accepts(const KernelCall& call, FcGeometry* g) {
  return fc_geometry(call, /*s8=*/true, g) && conv_s8_types_ok(call) &&
         zero_points_ok(call.inputs[0]);
}

int32_t hsum(int32x4_t v) {
#if defined(__aarch64__)
  return vaddvq_s32(v);
#else
  const int32x2_t s = vadd_s32(vget_low_s32(v), vget_high_s32(v));
  return vget_lane_s32(vpadd_s32(s, s), 0);
#endif
}

template <typename T>
void flatten(const TensorView& x, const FcGeometry& g, int32_t b, int16_t* xf) {
  for (int32_t iy = 0; iy < g.in_h; ++iy) {
    for (int32_t ix = 0; ix < g.in_w; ++ix) {
      const T* px = x.pixel<const T>(b, iy, ix);
      for (int32_t c = 0; c < g.in_c; ++c) {
        xf[fc_flat_index(g, iy, ix, c)] =
            static_cast<int16_t>(int32_t{px[c]} - quant_zero_point(x.quant, c));
      }
    }
  }
}

// Accumulates 16 products of one weight row into acc.
__attribute__((always_inline)) inline int32x4_t mac16(int32x4_t acc, const int8_t* w, int16x8_t x0,
                                                      int16x8_t x1) {
  const int8x16_t wv = vld1q_s8(w);
  const int16x8_t w0 = vmovl_s8(vget_low_s8(wv)), w1 = vmovl_s8(vget_high_s8(wv));
  acc = vmlal_s16(acc, vget_low_s16(w0), vget_low_s16(x0));
  acc = vmlal_s16(acc, vget_high_s16(w0), vget_high_s16(x0));
  acc = vmlal_s16(acc, vget_low_s16(w1), vget_low_s16(x1));
  return vmlal_s16(acc, vget_high_s16(w1), vget_high_s16(x1));
}

template <typename T>
void run_typed(const KernelCall& call, const FcGeometry& g, uint8_t* ws) {
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  const int8_t* w = call.inputs[1].as<const int8_t>();
  const int32_t* bias = call.inputs[2].as<const int32_t>();
  const int32_t* table = call.inputs[3].as<const int32_t>();
  const int32_t zp_out = y.zero_point();
  const int32_t qmin = activation_qmin(g.activation, zp_out);
  const int32_t nin = g.in_features;
  int16_t* xf = reinterpret_cast<int16_t*>(ws);
  const int32_t nmain = nin & ~15;
  int32_t c0 = 0, c1 = 0;
  tile_channels(call, g.out_features, &c0, &c1);
  for (int32_t b = 0; b < g.batch; ++b) {
    flatten<T>(x, g, b, xf);
    int8_t* out = y.pixel<int8_t>(b, 0, 0);
    int32_t o = c0;
    for (; o + 4 <= c1; o += 4) {
      const int8_t* rows[4] = {w + int64_t{o} * nin, w + int64_t{o + 1} * nin,
                               w + int64_t{o + 2} * nin, w + int64_t{o + 3} * nin};
      int32x4_t a0 = vdupq_n_s32(0), a1 = a0, a2 = a0, a3 = a0;
      for (int32_t k = 0; k < nmain; k += 16) {
        const int16x8_t x0 = vld1q_s16(xf + k), x1 = vld1q_s16(xf + k + 8);
        a0 = mac16(a0, rows[0] + k, x0, x1);
        a1 = mac16(a1, rows[1] + k, x0, x1);
        a2 = mac16(a2, rows[2] + k, x0, x1);
        a3 = mac16(a3, rows[3] + k, x0, x1);
      }
      const int32_t acc[4] = {hsum(a0), hsum(a1), hsum(a2), hsum(a3)};
      for (int r = 0; r < 4; ++r) {
        uint32_t s = static_cast<uint32_t>(acc[r]) + static_cast<uint32_t>(bias[o + r]);
        for (int32_t k = nmain; k < nin; ++k) {
          s += static_cast<uint32_t>(int32_t{rows[r][k]} * int32_t{xf[k]});
        }
        out[o + r] = requant_s8_act(static_cast<int32_t>(s), requant_channel(table, o + r), zp_out,
                                    qmin, 127);
      }
    }
    for (; o < c1; ++o) {
      const int8_t* w0 = w + int64_t{o} * nin;
      int32x4_t a0 = vdupq_n_s32(0);
      for (int32_t k = 0; k < nmain; k += 16) {
        a0 = mac16(a0, w0 + k, vld1q_s16(xf + k), vld1q_s16(xf + k + 8));
      }
      uint32_t s = static_cast<uint32_t>(hsum(a0)) + static_cast<uint32_t>(bias[o]);
      for (int32_t k = nmain; k < nin; ++k) {
        s += static_cast<uint32_t>(int32_t{w0[k]} * int32_t{xf[k]});
      }
      out[o] =
          requant_s8_act(static_cast<int32_t>(s), requant_channel(table, o), zp_out, qmin, 127);
    }
  }
}

}  // namespace

bool fc_s8_neon_supports(const KernelCall& call) {
  FcGeometry g;
  return accepts(call, &g);
}

size_t fc_s8_neon_workspace(const KernelCall& call) {
  FcGeometry g;
  if (!accepts(call, &g)) return 0;
  return align64(2 * size_t(g.in_features));
}

Status fc_s8_neon(const KernelCall& call) {
  FcGeometry g;
  if (!accepts(call, &g)) return Status::kInvalidArgument;
  if (call.workspace == nullptr || call.workspace_bytes < align64(2 * size_t(g.in_features))) {
    return Status::kInvalidArgument;
  }
  if ((reinterpret_cast<uintptr_t>(call.workspace) & 63u) != 0) return Status::kMisaligned;
  uint8_t* ws = static_cast<uint8_t*>(call.workspace);
  if (call.inputs[0].dtype == DType::kU8) {
    run_typed<uint8_t>(call, g, ws);
  } else {
    run_typed<int8_t>(call, g, ws);
  }
  return Status::kOk;
}

}  // namespace neon
}  // namespace ports
}  // namespace deeptam
