// softmax_s8_reference: softmax over the channel axis, int8 in, int8 out (scale 1/256, zp -128).
// Layouts: input 0 x NHWC s8 per tensor (pixel_stride >= K), input 1 the s32 exp table [256]
// T[d] = round_half_up(2^16 * exp(-s_in * d)) from quant/ (T[0] = 65536), output NHWC s8 of the
// input's shape (pixel_stride >= K). ISA: reference (scalar). Integer scheme
// (lib/kernels/params/softmax.h, docs/quantization.md), per pixel:
//   d_k = q_max - q_k;  S = sum_k T[d_k];  out_k = min((512*T[d_k] + S) / (2*S) - 128, 127)
// supports(): K <= 4096, attrs[kAxis] = 3 (or -1), output scale exactly 1/256 and zp -128;
// the table is validated (T[0] = 2^16, entries in [0, 2^16]) when its data is there.
// Workspace: 0 bytes. The only rounding is the documented division (no requant_s8 step).
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/layout.h"
#include "lib/kernels/params/softmax.h"
#include "lib/kernels/reference_kernels.h"

namespace deeptam {

bool softmax_s8_reference_supports(const KernelCall& call) {
  if (call.inputs == nullptr || call.outputs == nullptr) return false;
  if (call.num_inputs != 2 || call.num_outputs != 1 || !channel_axis_ok(call.attrs)) return false;
  const TensorView& x = call.inputs[0];
  const TensorView& table = call.inputs[1];
  const TensorView& y = call.outputs[0];
  if (!view_shape_ok(x) || !view_shape_ok(y) || !same_shape(x, y)) return false;
  if (x.dtype != DType::kS8 || y.dtype != DType::kS8 || !quant_per_tensor_ok(x) ||
      !quant_per_tensor_ok(y)) {
    return false;
  }
  if (y.scale() != kSoftmaxOutputScale || y.zero_point() != kSoftmaxOutputZeroPoint) return false;
  if (x.c > kSoftmaxMaxChannels) return false;
  if (table.dtype != DType::kS32 || !view_dense(table) || table.elements() != kSoftmaxTableSize) {
    return false;
  }
  return table.data == nullptr || softmax_exp_table_ok(table.as<const int32_t>());
}

size_t softmax_s8_reference_workspace(const KernelCall&) { return 0; }

Status softmax_s8_reference(const KernelCall& call) {
  if (!softmax_s8_reference_supports(call) || call.inputs[1].data == nullptr) {
    return Status::kInvalidArgument;
  }
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  const int32_t* table = call.inputs[1].as<const int32_t>();
  for (int32_t b = 0; b < y.n; ++b) {
    for (int32_t iy = 0; iy < y.h; ++iy) {
      for (int32_t ix = 0; ix < y.w; ++ix) {
        const int8_t* in = x.pixel<const int8_t>(b, iy, ix);
        int8_t* out = y.pixel<int8_t>(b, iy, ix);
        int32_t q_max = -128;
        for (int32_t k = 0; k < x.c; ++k) q_max = in[k] > q_max ? in[k] : q_max;
        int32_t sum = 0;
        for (int32_t k = 0; k < x.c; ++k) sum += table[q_max - in[k]];
        for (int32_t k = 0; k < x.c; ++k) out[k] = softmax_s8_output(table[q_max - in[k]], sum);
      }
    }
  }
  return Status::kOk;
}

}  // namespace deeptam
