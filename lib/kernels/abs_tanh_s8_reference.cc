// abs_tanh_s8_reference: y = |tanh(x)| on int8 through a lookup table (fixed-band output, §7.3).
// Layouts: input 0 x NHWC s8 (pixel_stride >= C), input 1 the s8 table [256] (dense) computed
// offline by quant/: lut[q + 128] = clamp(zp_out + round(|tanh(s_in * (q - zp_in))| / s_out)),
// output NHWC s8 of the input's shape (pixel_stride >= C). ISA: reference (scalar).
// supports(): shapes equal, both s8 per tensor, table of 256 s8. Workspace: 0 bytes.
// No requantization at run time (the table holds the rounded values; matches
// lib/kernels/requant.h trivially).
#include "lib/kernels/params/common.h"
#include "lib/kernels/reference_kernels.h"

namespace deeptam {

bool abs_tanh_s8_reference_supports(const KernelCall& call) {
  if (call.inputs == nullptr || call.outputs == nullptr) return false;
  if (call.num_inputs != 2 || call.num_outputs != 1) return false;
  const TensorView& x = call.inputs[0];
  const TensorView& lut = call.inputs[1];
  const TensorView& y = call.outputs[0];
  return view_shape_ok(x) && view_shape_ok(y) && x.dtype == DType::kS8 && y.dtype == DType::kS8 &&
         quant_per_tensor_ok(x) && quant_per_tensor_ok(y) && same_shape(x, y) &&
         lut.dtype == DType::kS8 && view_dense(lut) && lut.elements() == 256;
}

size_t abs_tanh_s8_reference_workspace(const KernelCall&) { return 0; }

Status abs_tanh_s8_reference(const KernelCall& call) {
  if (!abs_tanh_s8_reference_supports(call)) return Status::kInvalidArgument;
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  const int8_t* lut = call.inputs[1].as<const int8_t>();
  for (int32_t b = 0; b < y.n; ++b) {
    for (int32_t iy = 0; iy < y.h; ++iy) {
      for (int32_t ix = 0; ix < y.w; ++ix) {
        const int8_t* in = x.pixel<const int8_t>(b, iy, ix);
        int8_t* out = y.pixel<int8_t>(b, iy, ix);
        for (int32_t c = 0; c < y.c; ++c) out[c] = lut[int32_t{in[c]} + 128];
      }
    }
  }
  return Status::kOk;
}

}  // namespace deeptam
