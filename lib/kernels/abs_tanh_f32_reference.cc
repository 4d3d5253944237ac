// abs_tanh_f32_reference: y = |tanh(x)| in float32 (fabsf(tanhf(x))), the fixed-band output.
// Layouts: x and y NHWC f32 of equal shape (pixel_stride >= C each). ISA: reference (scalar).
// supports(): one input, one output, equal shapes. Workspace: 0 bytes. Float: requant.h does not
// apply.
#include <cmath>

#include "lib/kernels/params/common.h"
#include "lib/kernels/reference_kernels.h"

namespace deeptam {

bool abs_tanh_f32_reference_supports(const KernelCall& call) {
  if (call.inputs == nullptr || call.outputs == nullptr) return false;
  if (call.num_inputs != 1 || call.num_outputs != 1) return false;
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  return view_shape_ok(x) && view_shape_ok(y) && x.dtype == DType::kF32 && y.dtype == DType::kF32 &&
         same_shape(x, y);
}

size_t abs_tanh_f32_reference_workspace(const KernelCall&) { return 0; }

Status abs_tanh_f32_reference(const KernelCall& call) {
  if (!abs_tanh_f32_reference_supports(call)) return Status::kInvalidArgument;
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  for (int32_t b = 0; b < y.n; ++b) {
    for (int32_t iy = 0; iy < y.h; ++iy) {
      for (int32_t ix = 0; ix < y.w; ++ix) {
        const float* in = x.pixel<const float>(b, iy, ix);
        float* out = y.pixel<float>(b, iy, ix);
        for (int32_t c = 0; c < y.c; ++c) out[c] = std::fabs(std::tanh(in[c]));
      }
    }
  }
  return Status::kOk;
}

}  // namespace deeptam
