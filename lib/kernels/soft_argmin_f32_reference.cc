// soft_argmin_f32_reference: out = m * sum_l softmax(-L)_l * labels[l] over the channel axis,
// float32, the accuracy reference of soft_argmin_s8_reference.
// Layouts: input 0 L NHWC f32 (pixel_stride >= K), input 1 labels f32 [K] (dense), optional
// input 2 m f32 [N, H, W, 1]; output f32 [N, H, W, 1]. ISA: reference (scalar).
//   e_l = expf(L_min - L_l);  out = (sum_l e_l * labels[l]) / (sum_l e_l) * m   (float, l order)
// supports(): shapes as above. Workspace: 0 bytes. Float: requant.h does not apply.
#include <cmath>

#include "lib/kernels/params/common.h"
#include "lib/kernels/reference_kernels.h"

namespace deeptam {

bool soft_argmin_f32_reference_supports(const KernelCall& call) {
  if (call.inputs == nullptr || call.outputs == nullptr) return false;
  if ((call.num_inputs != 2 && call.num_inputs != 3) || call.num_outputs != 1) return false;
  const TensorView& cost = call.inputs[0];
  const TensorView& labels = call.inputs[1];
  const TensorView& y = call.outputs[0];
  if (!view_shape_ok(cost) || cost.dtype != DType::kF32) return false;
  if (labels.dtype != DType::kF32 || !view_dense(labels) || labels.elements() != cost.c) {
    return false;
  }
  if (!view_shape_ok(y) || y.dtype != DType::kF32 || y.n != cost.n || y.h != cost.h ||
      y.w != cost.w || y.c != 1) {
    return false;
  }
  if (call.num_inputs == 3) {
    const TensorView& m = call.inputs[2];
    if (!view_shape_ok(m) || m.dtype != DType::kF32 || m.n != cost.n || m.h != cost.h ||
        m.w != cost.w || m.c != 1) {
      return false;
    }
  }
  return true;
}

size_t soft_argmin_f32_reference_workspace(const KernelCall&) { return 0; }

Status soft_argmin_f32_reference(const KernelCall& call) {
  if (!soft_argmin_f32_reference_supports(call)) return Status::kInvalidArgument;
  const TensorView& cost = call.inputs[0];
  const float* labels = call.inputs[1].as<const float>();
  const TensorView* m = call.num_inputs == 3 ? &call.inputs[2] : nullptr;
  const TensorView& y = call.outputs[0];
  for (int32_t b = 0; b < y.n; ++b) {
    for (int32_t iy = 0; iy < y.h; ++iy) {
      for (int32_t ix = 0; ix < y.w; ++ix) {
        const float* cost_px = cost.pixel<const float>(b, iy, ix);
        float min = cost_px[0];
        for (int32_t l = 1; l < cost.c; ++l) min = cost_px[l] < min ? cost_px[l] : min;
        float sum = 0.0f, num = 0.0f;
        for (int32_t l = 0; l < cost.c; ++l) {
          const float e = std::exp(min - cost_px[l]);
          sum += e;
          num += e * labels[l];
        }
        float out = num / sum;
        if (m != nullptr) out *= m->pixel<const float>(b, iy, ix)[0];
        y.pixel<float>(b, iy, ix)[0] = out;
      }
    }
  }
  return Status::kOk;
}

}  // namespace deeptam
