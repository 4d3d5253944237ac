// dequantize_s8_reference: s8 (or u8) -> float32, x = s[c] * (float)(q - zp[c]), per tensor or
// per channel (count == C, axis 3). ISA: reference (scalar).
// Layouts: input NHWC s8/u8 (pixel_stride >= C), output NHWC f32 of the same shape
// (pixel_stride >= C). supports(): equal shapes, quantized input. Workspace: 0 bytes.
// No rounding to int8 (requant.h does not apply); one float multiply, exact for |q - zp| <= 255.
// Tiles: output rows (output_row_tiles).
#include "lib/kernels/params/common.h"
#include "lib/kernels/reference_kernels.h"

namespace deeptam {
namespace {

template <typename T>
void run(const KernelCall& call, const TensorView& x, const TensorView& y) {
  for (int32_t b = 0; b < y.n; ++b) {
    int32_t y0 = 0, y1 = 0;
    if (!tile_rows(call, b, y.h, &y0, &y1)) continue;
    for (int32_t iy = y0; iy < y1; ++iy) {
      for (int32_t ix = 0; ix < y.w; ++ix) {
        const T* in = x.pixel<const T>(b, iy, ix);
        float* out = y.pixel<float>(b, iy, ix);
        for (int32_t c = 0; c < y.c; ++c) {
          out[c] = quant_scale(x.quant, c) *
                   static_cast<float>(int32_t{in[c]} - quant_zero_point(x.quant, c));
        }
      }
    }
  }
}

}  // namespace

bool dequantize_s8_reference_supports(const KernelCall& call) {
  if (call.inputs == nullptr || call.outputs == nullptr) return false;
  if (call.num_inputs != 1 || call.num_outputs != 1) return false;
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  return view_shape_ok(x) && view_shape_ok(y) && same_shape(x, y) &&
         (x.dtype == DType::kS8 || x.dtype == DType::kU8) && quant_per_tensor_or_channel_ok(x) &&
         x.quant.scale != nullptr && y.dtype == DType::kF32;
}

size_t dequantize_s8_reference_workspace(const KernelCall&) { return 0; }

Status dequantize_s8_reference(const KernelCall& call) {
  if (!dequantize_s8_reference_supports(call)) return Status::kInvalidArgument;
  if (call.inputs[0].dtype == DType::kU8) {
    run<uint8_t>(call, call.inputs[0], call.outputs[0]);
  } else {
    run<int8_t>(call, call.inputs[0], call.outputs[0]);
  }
  return Status::kOk;
}

}  // namespace deeptam
