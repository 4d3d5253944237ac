// add_f32_reference: element-wise sum of 2..4 float32 tensors of equal shape, no activation.
// Layouts: inputs and output NHWC f32 (pixel_stride >= C each). ISA: reference (scalar).
// y = x_0 + x_1 (+ x_2 (+ x_3)), summed in input order in float.
// supports(): 2..4 inputs, all of the output's shape. Workspace: 0 bytes. Float: requant.h does
// not apply.
#include "lib/kernels/params/add.h"
#include "lib/kernels/params/common.h"
#include "lib/kernels/reference_kernels.h"

namespace deeptam {

bool add_f32_reference_supports(const KernelCall& call) {
  if (call.inputs == nullptr || call.outputs == nullptr || call.num_outputs != 1) return false;
  if (call.num_inputs < kAddMinSummands || call.num_inputs > kAddMaxSummands) return false;
  const TensorView& y = call.outputs[0];
  if (!view_shape_ok(y) || y.dtype != DType::kF32) return false;
  for (int32_t i = 0; i < call.num_inputs; ++i) {
    const TensorView& x = call.inputs[i];
    if (!view_shape_ok(x) || x.dtype != DType::kF32 || !same_shape(x, y)) return false;
  }
  return true;
}

size_t add_f32_reference_workspace(const KernelCall&) { return 0; }

Status add_f32_reference(const KernelCall& call) {
  if (!add_f32_reference_supports(call)) return Status::kInvalidArgument;
  const TensorView& y = call.outputs[0];
  for (int32_t b = 0; b < y.n; ++b) {
    for (int32_t iy = 0; iy < y.h; ++iy) {
      for (int32_t ix = 0; ix < y.w; ++ix) {
        float* out = y.pixel<float>(b, iy, ix);
        for (int32_t c = 0; c < y.c; ++c) {
          float sum = call.inputs[0].pixel<const float>(b, iy, ix)[c];
          for (int32_t i = 1; i < call.num_inputs; ++i) {
            sum += call.inputs[i].pixel<const float>(b, iy, ix)[c];
          }
          out[c] = sum;
        }
      }
    }
  }
  return Status::kOk;
}

}  // namespace deeptam
