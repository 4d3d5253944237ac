// quantize_s8_reference: float32 (or s8/u8 with other zero points) -> s8 with the output
// tensor's quantization, per tensor or per channel (count == C, axis 3). ISA: reference.
// Layouts: x NHWC (pixel_stride >= C), y NHWC s8 of the same shape (pixel_stride >= C).
//   f32 input:    q = clamp(zp[c] + nearbyint(x / s[c]), -128, 127)  IEEE division, ties to
//                 even (the default rounding mode, like cvtps2dq, vcvtnq_s32_f32, numpy.round);
//                 NaN maps to zp[c] (real 0).
//   s8/u8 input:  only a zero-point change: s_in[c] == s_out[c] is required, then
//                 q = clamp(q_in - zp_in[c] + zp_out[c], -128, 127) (exact, no rounding).
// supports(): equal shapes; output s8 with per-tensor or per-channel params; integer inputs
// quantized per tensor or per channel with scales equal to the output's. Workspace: 0 bytes.
// No int32 accumulator is requantized here (requant.h does not apply). Tiles: output rows
// (output_row_tiles); each element is computed alone, so any split gives the same bytes.
#include <cmath>

#include "lib/kernels/params/common.h"
#include "lib/kernels/reference_kernels.h"

namespace deeptam {
namespace {

int8_t clamp_s8(int32_t v) { return static_cast<int8_t>(v < -128 ? -128 : (v > 127 ? 127 : v)); }

int8_t quantize_one(float x, float scale, int32_t zp) {
  const float v = x / scale;
  if (std::isnan(v)) return clamp_s8(zp);
  // Clamp in float first so the int conversion is always defined.
  float r = std::nearbyint(v);
  const float lo = static_cast<float>(-128 - zp), hi = static_cast<float>(127 - zp);
  r = r < lo ? lo : (r > hi ? hi : r);
  return clamp_s8(zp + static_cast<int32_t>(r));
}

template <typename T>
void requantize_zero_point(const KernelCall& call, const TensorView& x, const TensorView& y) {
  for (int32_t b = 0; b < y.n; ++b) {
    int32_t y0 = 0, y1 = 0;
    if (!tile_rows(call, b, y.h, &y0, &y1)) continue;
    for (int32_t iy = y0; iy < y1; ++iy) {
      for (int32_t ix = 0; ix < y.w; ++ix) {
        const T* in = x.pixel<const T>(b, iy, ix);
        int8_t* out = y.pixel<int8_t>(b, iy, ix);
        for (int32_t c = 0; c < y.c; ++c) {
          out[c] = clamp_s8(int32_t{in[c]} - quant_zero_point(x.quant, c) +
                            quant_zero_point(y.quant, c));
        }
      }
    }
  }
}

}  // namespace

bool quantize_s8_reference_supports(const KernelCall& call) {
  if (call.inputs == nullptr || call.outputs == nullptr) return false;
  if (call.num_inputs != 1 || call.num_outputs != 1) return false;
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  if (!view_shape_ok(x) || !view_shape_ok(y) || !same_shape(x, y)) return false;
  if (y.dtype != DType::kS8 || !quant_per_tensor_or_channel_ok(y) || y.quant.scale == nullptr) {
    return false;
  }
  if (x.dtype == DType::kF32) return true;
  if (x.dtype != DType::kS8 && x.dtype != DType::kU8) return false;
  if (!quant_per_tensor_or_channel_ok(x) || x.quant.scale == nullptr) return false;
  for (int32_t c = 0; c < x.c; ++c) {
    if (quant_scale(x.quant, c) != quant_scale(y.quant, c)) return false;
  }
  return true;
}

size_t quantize_s8_reference_workspace(const KernelCall&) { return 0; }

Status quantize_s8_reference(const KernelCall& call) {
  if (!quantize_s8_reference_supports(call)) return Status::kInvalidArgument;
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  if (x.dtype == DType::kU8) {
    requantize_zero_point<uint8_t>(call, x, y);
    return Status::kOk;
  }
  if (x.dtype == DType::kS8) {
    requantize_zero_point<int8_t>(call, x, y);
    return Status::kOk;
  }
  for (int32_t b = 0; b < y.n; ++b) {
    int32_t y0 = 0, y1 = 0;
    if (!tile_rows(call, b, y.h, &y0, &y1)) continue;
    for (int32_t iy = y0; iy < y1; ++iy) {
      for (int32_t ix = 0; ix < y.w; ++ix) {
        const float* in = x.pixel<const float>(b, iy, ix);
        int8_t* out = y.pixel<int8_t>(b, iy, ix);
        for (int32_t c = 0; c < y.c; ++c) {
          out[c] = quantize_one(in[c], quant_scale(y.quant, c), quant_zero_point(y.quant, c));
        }
      }
    }
  }
  return Status::kOk;
}

}  // namespace deeptam
