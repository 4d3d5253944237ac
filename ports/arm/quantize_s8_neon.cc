// quantize_s8_neon (aarch64): quantize_s8_reference for float32 inputs, eight elements per step
// (two registers) and bit-identical with it: the same IEEE division x / s (vdivq_f32), round to
// nearest even (FRINTN; the reference's nearbyint in the default rounding mode), the same clamp
// in float, NaN -> zp. Integer inputs (a zero-point change) stay with the reference. armv7 NEON
// has neither the division nor FRINTN, so an armv7 build runs the reference. Runs and per-lane
// parameter tables: lib/kernels/params/quantize.h. Workspace: the tables (64 bytes per channel
// per channel-quantized output, 64 bytes per tensor). Tiles: output rows (output_row_tiles).
#if defined(__aarch64__)
#include <arm_neon.h>

#include <cstddef>
#include <cstdint>

#include "deeptam/kernel_abi.h"
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/quantize.h"

namespace deeptam {
namespace ports {
namespace neon {
namespace {

constexpr int32_t kLanes = 8;

inline int16x4_t quantize4(float32x4_t x, float32x4_t scale, int32x4_t zp) {
  const float32x4_t v = vdivq_f32(x, scale);
  const uint32x4_t number = vceqq_f32(v, v);
  const float32x4_t lo = vcvtq_f32_s32(vsubq_s32(vdupq_n_s32(-128), zp));
  const float32x4_t hi = vcvtq_f32_s32(vsubq_s32(vdupq_n_s32(127), zp));
  float32x4_t r = vminq_f32(vmaxq_f32(vrndnq_f32(v), lo), hi);
  r = vreinterpretq_f32_u32(vandq_u32(vreinterpretq_u32_f32(r), number));  // NaN: the zero point
  return vqmovn_s32(vaddq_s32(zp, vcvtq_s32_f32(r)));
}

inline int8x8_t quantize8(const float* x, const float* scale, const int32_t* zp) {
  return vqmovn_s16(
      vcombine_s16(quantize4(vld1q_f32(x), vld1q_f32(scale), vld1q_s32(zp)),
                   quantize4(vld1q_f32(x + 4), vld1q_f32(scale + 4), vld1q_s32(zp + 4))));
}

// kLanes floats at x into kLanes bytes at y (quantize_f32_runs' block).
void quantize_block(const float* x, const float* scale, const int32_t* zp, int8_t* y) {
  vst1_s8(y, quantize8(x, scale, zp));
}

}  // namespace

bool quantize_s8_neon_supports(const KernelCall& call) { return quantize_f32_supported(call); }

size_t quantize_s8_neon_workspace(const KernelCall& call) {
  return quantize_tables_bytes(call, kLanes);
}

Status quantize_s8_neon(const KernelCall& call) {
  return quantize_f32_runs<kLanes>(call, quantize_block);
}

}  // namespace neon
}  // namespace ports
}  // namespace deeptam
#endif  // defined(__aarch64__)
