// softmax_f32_reference: softmax over the channel axis in float32, the accuracy reference.
// Layouts: x and y NHWC f32 of equal shape (pixel_stride >= K each). ISA: reference (scalar).
//   y_k = exp(x_k - max) / sum_j exp(x_j - max)   (expf, float sums in channel order)
// supports(): attrs[kAxis] = 3 (or -1). Workspace: 0 bytes. Float: requant.h does not apply.
#include <cmath>

#include "lib/kernels/params/common.h"
#include "lib/kernels/params/layout.h"
#include "lib/kernels/reference_kernels.h"

namespace deeptam {

bool softmax_f32_reference_supports(const KernelCall& call) {
  if (call.inputs == nullptr || call.outputs == nullptr) return false;
  if (call.num_inputs != 1 || call.num_outputs != 1 || !channel_axis_ok(call.attrs)) return false;
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  return view_shape_ok(x) && view_shape_ok(y) && same_shape(x, y) && x.dtype == DType::kF32 &&
         y.dtype == DType::kF32;
}

size_t softmax_f32_reference_workspace(const KernelCall&) { return 0; }

Status softmax_f32_reference(const KernelCall& call) {
  if (!softmax_f32_reference_supports(call)) return Status::kInvalidArgument;
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  for (int32_t b = 0; b < y.n; ++b) {
    for (int32_t iy = 0; iy < y.h; ++iy) {
      for (int32_t ix = 0; ix < y.w; ++ix) {
        const float* in = x.pixel<const float>(b, iy, ix);
        float* out = y.pixel<float>(b, iy, ix);
        float max = in[0];
        for (int32_t k = 1; k < x.c; ++k) max = in[k] > max ? in[k] : max;
        float sum = 0.0f;
        for (int32_t k = 0; k < x.c; ++k) {
          out[k] = std::exp(in[k] - max);
          sum += out[k];
        }
        for (int32_t k = 0; k < x.c; ++k) out[k] /= sum;
      }
    }
  }
  return Status::kOk;
}

}  // namespace deeptam
