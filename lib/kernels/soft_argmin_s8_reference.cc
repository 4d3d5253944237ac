// soft_argmin_s8_reference: out = m * sum_l softmax(-L)_l * labels[l] over the channel axis of
// an int8 cost tensor L, float32 output (the inverse depth of the narrow-band head, §7.4).
// Layouts: input 0 L NHWC s8 per tensor (pixel_stride >= K), input 1 labels f32 [K] (dense,
// constant), optional input 2 the multiplier m f32 [N, H, W, 1] (pixel_stride >= 1), LAST input
// the s32 exp table [256] T[d] = round_half_up(2^16 * exp(-s_L * d)) from quant/. Output f32
// [N, H, W, 1] (pixel_stride >= 1). ISA: reference (scalar). Scheme
// (lib/kernels/params/softmax.h), per pixel:
//   d_l = q_l - q_min;  e_l = T[d_l];  S = sum_l e_l              (exact int32)
//   num = sum_{l ascending} (double)e_l * (double)labels[l]      (exact products, double sums)
//   out = (float)(num / (double)S);  out *= m (float) when m is given
// Every step is an exactly specified IEEE operation in a fixed order, so ports are bit-exact.
// supports(): K <= 4096, s8 output is not supported (f32 only). Workspace: 0 bytes.
// No requant_s8 step (matches lib/kernels/requant.h trivially).
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/softmax.h"
#include "lib/kernels/reference_kernels.h"

namespace deeptam {

bool soft_argmin_s8_reference_supports(const KernelCall& call) {
  if (call.inputs == nullptr || call.outputs == nullptr) return false;
  if ((call.num_inputs != 3 && call.num_inputs != 4) || call.num_outputs != 1) return false;
  const TensorView& cost = call.inputs[0];
  const TensorView& labels = call.inputs[1];
  const TensorView& table = call.inputs[call.num_inputs - 1];
  const TensorView& y = call.outputs[0];
  if (!view_shape_ok(cost) || cost.dtype != DType::kS8 || !quant_per_tensor_ok(cost)) return false;
  if (cost.c > kSoftmaxMaxChannels) return false;
  if (labels.dtype != DType::kF32 || !view_dense(labels) || labels.elements() != cost.c) {
    return false;
  }
  if (!view_shape_ok(y) || y.dtype != DType::kF32 || y.n != cost.n || y.h != cost.h ||
      y.w != cost.w || y.c != 1) {
    return false;
  }
  if (call.num_inputs == 4) {
    const TensorView& m = call.inputs[2];
    if (!view_shape_ok(m) || m.dtype != DType::kF32 || m.n != cost.n || m.h != cost.h ||
        m.w != cost.w || m.c != 1) {
      return false;
    }
  }
  if (table.dtype != DType::kS32 || !view_dense(table) || table.elements() != kSoftmaxTableSize) {
    return false;
  }
  return table.data == nullptr || softmax_exp_table_ok(table.as<const int32_t>());
}

size_t soft_argmin_s8_reference_workspace(const KernelCall&) { return 0; }

Status soft_argmin_s8_reference(const KernelCall& call) {
  if (!soft_argmin_s8_reference_supports(call) ||
      call.inputs[call.num_inputs - 1].data == nullptr) {
    return Status::kInvalidArgument;
  }
  const TensorView& cost = call.inputs[0];
  const float* labels = call.inputs[1].as<const float>();
  const TensorView* m = call.num_inputs == 4 ? &call.inputs[2] : nullptr;
  const int32_t* table = call.inputs[call.num_inputs - 1].as<const int32_t>();
  const TensorView& y = call.outputs[0];
  for (int32_t b = 0; b < y.n; ++b) {
    for (int32_t iy = 0; iy < y.h; ++iy) {
      for (int32_t ix = 0; ix < y.w; ++ix) {
        const int8_t* q = cost.pixel<const int8_t>(b, iy, ix);
        int32_t q_min = 127;
        for (int32_t l = 0; l < cost.c; ++l) q_min = q[l] < q_min ? q[l] : q_min;
        int32_t sum = 0;
        double num = 0.0;
        for (int32_t l = 0; l < cost.c; ++l) {
          const int32_t e = table[q[l] - q_min];
          sum += e;
          num += static_cast<double>(e) * static_cast<double>(labels[l]);
        }
        float out = static_cast<float>(num / static_cast<double>(sum));
        if (m != nullptr) out *= m->pixel<const float>(b, iy, ix)[0];
        y.pixel<float>(b, iy, ix)[0] = out;
      }
    }
  }
  return Status::kOk;
}

}  // namespace deeptam
