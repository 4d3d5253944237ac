// add_s8_reference: element-wise sum of 2..4 int8 tensors of equal shape, no activation.
// Layouts: inputs 0..n-1 NHWC s8 per-tensor quantized (pixel_stride >= C each), input n the s32
// table [n + 1, 2] of (mult, shift) rows, output NHWC s8 per tensor (pixel_stride >= C).
// ISA: reference (scalar). Integer scheme (lib/kernels/params/add.h, docs/quantization.md):
//   t_i = requant_round((q_i - zp_i) * 2^20, mult_i, shift_i),  S = sum_i t_i  (exact int32)
//   out = requant_s8(S, mult_n, shift_n, zp_out, -128, 127)
// supports(): 2..4 summands, valid table rows with summand shifts <= 0 (checked at run time when
// the table is constant data; at plan time only its shape). Workspace: 0 bytes.
// Requantization matches lib/kernels/requant.h.
#include "lib/kernels/params/add.h"
#include "lib/kernels/params/common.h"
#include "lib/kernels/reference_kernels.h"
#include "lib/kernels/requant.h"

namespace deeptam {

bool add_s8_reference_supports(const KernelCall& call) {
  if (call.inputs == nullptr || call.outputs == nullptr || call.num_outputs != 1) return false;
  const int32_t n = call.num_inputs - 1;
  if (n < kAddMinSummands || n > kAddMaxSummands) return false;
  const TensorView& y = call.outputs[0];
  if (!view_shape_ok(y) || y.dtype != DType::kS8 || !quant_per_tensor_ok(y)) return false;
  for (int32_t i = 0; i < n; ++i) {
    const TensorView& x = call.inputs[i];
    if (!view_shape_ok(x) || x.dtype != DType::kS8 || !quant_per_tensor_ok(x) ||
        !same_shape(x, y)) {
      return false;
    }
  }
  const TensorView& table = call.inputs[n];
  if (table.dtype != DType::kS32 || !view_dense(table) || table.elements() != 2 * (n + 1)) {
    return false;
  }
  return table.data == nullptr || add_s8_table_ok(table.as<const int32_t>(), n);
}

size_t add_s8_reference_workspace(const KernelCall&) { return 0; }

Status add_s8_reference(const KernelCall& call) {
  if (!add_s8_reference_supports(call) || call.inputs[call.num_inputs - 1].data == nullptr) {
    return Status::kInvalidArgument;
  }
  const int32_t n = call.num_inputs - 1;
  const int32_t* table = call.inputs[n].as<const int32_t>();
  const TensorView& y = call.outputs[0];
  const int32_t zp_out = y.zero_point();
  for (int32_t b = 0; b < y.n; ++b) {
    for (int32_t iy = 0; iy < y.h; ++iy) {
      for (int32_t ix = 0; ix < y.w; ++ix) {
        int8_t* out = y.pixel<int8_t>(b, iy, ix);
        for (int32_t c = 0; c < y.c; ++c) {
          int32_t sum = 0;
          for (int32_t i = 0; i < n; ++i) {
            const TensorView& x = call.inputs[i];
            sum += add_s8_term(x.pixel<const int8_t>(b, iy, ix)[c], x.zero_point(), table[2 * i],
                               table[2 * i + 1]);
          }
          out[c] = requant_s8(sum, table[2 * n], table[2 * n + 1], zp_out, -128, 127);
        }
      }
    }
  }
  return Status::kOk;
}

}  // namespace deeptam
