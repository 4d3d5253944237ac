// fc_s8_neon_dot: fully connected layer, int8 in/out, exact int32 accumulator, aarch64 dot
// product (SDOT, -march=armv8.2-a+dotprod on this object only; chosen only when HWCAP_ASIMDDP).
// Layouts: x NHWC s8 or u8 of any shape (pixel_stride >= C; zero points per tensor or per
// channel), flattened per attrs[kFlattenOrder]; weights [Nout, 1, 1, Nin] s8, used in place (a
// GEMV streams them once, so packing buys nothing); bias s32 [Nout]; requant s32 [Nout, 4];
// y [N, 1, 1, Nout] s8.
// Method: x is flattened into the workspace as s8 (u8 flipped: x - 128, zp - 128) next to the
// flattened zero points; 4 weight rows at a time, SDOT accumulates sum w * x and sum w * zp over
// 16-byte chunks, and their difference is the exact sum w * (x - zp); the < 16 tail is scalar.
// The epilogue is requant_s8_act itself (Nout scalars per sample).
// supports(): fc_s8_reference's contract, with zero points present at plan time and in range.
// Workspace: 2 * round_up(Nin, 64) bytes. Requantization matches lib/kernels/requant.h.
#include <arm_neon.h>

#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "deeptam/kernel_abi.h"
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/conv.h"
#include "lib/kernels/params/fc.h"
#include "lib/kernels/requant.h"
#include "ports/arm/conv_s8_entry_arm.h"

namespace deeptam {
namespace ports {
namespace neon_dot {
namespace {

using arm_entry::align64;
using arm_entry::zero_points_ok;

bool accepts(const KernelCall& call, FcGeometry* g) {
  return fc_geometry(call, /*s8=*/true, g) && conv_s8_types_ok(call) &&
         zero_points_ok(call.inputs[0]);
}

template <typename T>
void flatten(const TensorView& x, const FcGeometry& g, int32_t b, int8_t* xf, int8_t* zf) {
  for (int32_t iy = 0; iy < g.in_h; ++iy) {
    for (int32_t ix = 0; ix < g.in_w; ++ix) {
      const T* px = x.pixel<const T>(b, iy, ix);
      for (int32_t c = 0; c < g.in_c; ++c) {
        const int64_t k = fc_flat_index(g, iy, ix, c);
        const int32_t z = quant_zero_point(x.quant, c);
        xf[k] = static_cast<int8_t>(std::is_signed<T>::value ? int32_t{px[c]} : px[c] - 128);
        zf[k] = static_cast<int8_t>(std::is_signed<T>::value ? z : z - 128);
      }
    }
  }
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
  int8_t* xf = reinterpret_cast<int8_t*>(ws);
  int8_t* zf = xf + align64(size_t(nin));
  const int32_t nmain = nin & ~15;
  int32_t c0 = 0, c1 = 0;
  tile_channels(call, g.out_features, &c0, &c1);
  for (int32_t b = 0; b < g.batch; ++b) {
    flatten<T>(x, g, b, xf, zf);
    int8_t* out = y.pixel<int8_t>(b, 0, 0);
    int32_t o = c0;
    for (; o + 4 <= c1; o += 4) {
      const int8_t* w0 = w + int64_t{o} * nin;
      const int8_t* w1 = w0 + nin;
      const int8_t* w2 = w1 + nin;
      const int8_t* w3 = w2 + nin;
      int32x4_t a0 = vdupq_n_s32(0), a1 = a0, a2 = a0, a3 = a0;
      int32x4_t z0 = a0, z1 = a0, z2 = a0, z3 = a0;
      for (int32_t k = 0; k < nmain; k += 16) {
        const int8x16_t xv = vld1q_s8(xf + k), zv = vld1q_s8(zf + k);
        const int8x16_t v0 = vld1q_s8(w0 + k), v1 = vld1q_s8(w1 + k), v2 = vld1q_s8(w2 + k),
                        v3 = vld1q_s8(w3 + k);
        a0 = vdotq_s32(a0, v0, xv);
        z0 = vdotq_s32(z0, v0, zv);
        a1 = vdotq_s32(a1, v1, xv);
        z1 = vdotq_s32(z1, v1, zv);
        a2 = vdotq_s32(a2, v2, xv);
        z2 = vdotq_s32(z2, v2, zv);
        a3 = vdotq_s32(a3, v3, xv);
        z3 = vdotq_s32(z3, v3, zv);
      }
      const int32x4_t sums = vpaddq_s32(vpaddq_s32(vsubq_s32(a0, z0), vsubq_s32(a1, z1)),
                                        vpaddq_s32(vsubq_s32(a2, z2), vsubq_s32(a3, z3)));
      int32_t acc[4];
      vst1q_s32(acc, sums);
      const int8_t* rows[4] = {w0, w1, w2, w3};
      for (int r = 0; r < 4; ++r) {
        uint32_t s = static_cast<uint32_t>(acc[r]) + static_cast<uint32_t>(bias[o + r]);
        for (int32_t k = nmain; k < nin; ++k) {
          s += static_cast<uint32_t>(int32_t{rows[r][k]} * (int32_t{xf[k]} - int32_t{zf[k]}));
        }
        out[o + r] = requant_s8_act(static_cast<int32_t>(s), requant_channel(table, o + r), zp_out,
                                    qmin, 127);
      }
    }
    for (; o < c1; ++o) {
      const int8_t* w0 = w + int64_t{o} * nin;
      int32x4_t a0 = vdupq_n_s32(0), z0 = a0;
      for (int32_t k = 0; k < nmain; k += 16) {
        const int8x16_t v0 = vld1q_s8(w0 + k);
        a0 = vdotq_s32(a0, v0, vld1q_s8(xf + k));
        z0 = vdotq_s32(z0, v0, vld1q_s8(zf + k));
      }
      uint32_t s =
          static_cast<uint32_t>(vaddvq_s32(vsubq_s32(a0, z0))) + static_cast<uint32_t>(bias[o]);
      for (int32_t k = nmain; k < nin; ++k) {
        s += static_cast<uint32_t>(int32_t{w0[k]} * (int32_t{xf[k]} - int32_t{zf[k]}));
      }
      out[o] =
          requant_s8_act(static_cast<int32_t>(s), requant_channel(table, o), zp_out, qmin, 127);
    }
  }
}

}  // namespace

bool fc_s8_neon_dot_supports(const KernelCall& call) {
  FcGeometry g;
  return accepts(call, &g);
}

size_t fc_s8_neon_dot_workspace(const KernelCall& call) {
  FcGeometry g;
  if (!accepts(call, &g)) return 0;
  return 2 * align64(size_t(g.in_features));
}

Status fc_s8_neon_dot(const KernelCall& call) {
  FcGeometry g;
  if (!accepts(call, &g)) return Status::kInvalidArgument;
  if (call.workspace == nullptr || call.workspace_bytes < 2 * align64(size_t(g.in_features))) {
    return Status::kInvalidArgument;
  }
  uint8_t* ws = static_cast<uint8_t*>(call.workspace);
  if (call.inputs[0].dtype == DType::kU8) {
    run_typed<uint8_t>(call, g, ws);
  } else {
    run_typed<int8_t>(call, g, ws);
  }
  return Status::kOk;
}

}  // namespace neon_dot
}  // namespace ports
}  // namespace deeptam
